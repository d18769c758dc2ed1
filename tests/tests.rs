//! The integration tests: one binary, one module per area (ripgrep's layout).

mod absolute;
mod actuator;
mod bounds;
mod cli_exit;
mod common;
mod custom_effect;
mod diagnose;
mod export;
mod export_python;
mod flagged;
mod fuzz_regressions;
mod load_cell_offset;
mod onset;
mod outliers;
mod progress;
mod pump;
mod reader_props;
mod realworld;
mod roundtrip;
mod schema;
mod signatures;
mod transient;
mod validate;
mod walkthrough;
