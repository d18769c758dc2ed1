//! The integration tests: one binary, one module per area (ripgrep's layout).

mod actuator;
mod common;
mod custom_effect;
mod diagnose;
mod export;
mod fuzz_regressions;
mod pump;
mod reader_props;
mod realworld;
mod roundtrip;
mod schema;
mod signatures;
mod transient;
mod validate;
mod walkthrough;
