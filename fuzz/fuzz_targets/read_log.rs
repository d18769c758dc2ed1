//! Any bytes: the reader returns a log or an error, never panics.
//! Run with `cargo +nightly fuzz run read_log` from the repository root (seed corpus:
//! `tests/data/realworld/`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use sysid::log::{read_bytes, ReadOptions};

fuzz_target!(|data: &[u8]| {
    let opts = ReadOptions::default();
    if let Ok(log) = read_bytes(data, Path::new("fuzz.csv"), &opts) {
        assert_eq!(log.row_lines.len(), log.rows);
        for c in &log.channels {
            assert_eq!(c.values.len(), log.rows);
        }
    }
    let picked = ReadOptions {
        specimen: Some(2),
        ..Default::default()
    };
    let _ = read_bytes(data, Path::new("fuzz.csv"), &picked);
});
