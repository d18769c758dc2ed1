//! The integration tests: one binary, one module per area (ripgrep's layout).

mod common;
mod custom_effect;
mod diagnose;
mod reader_props;
mod realworld;
mod roundtrip;
mod schema;
mod signatures;
mod transient;
mod actuator;
mod pump;
mod export;
mod validate;
