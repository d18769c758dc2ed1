//! The integration tests: one binary, one module per area (ripgrep's layout).

mod common;
mod realworld;
mod roundtrip;
mod schema;
mod signatures;
