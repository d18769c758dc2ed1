//! Any bytes: the reader returns a log or an error, never panics.
//! Run with `scripts/fuzz.sh 60 read_log` (seed corpus: `tests/data/`, the shipped logs
//! and `sysid synth` logs in every style, their first 40 lines).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use sysid::log::{read_bytes, ReadOptions};
use sysid::Error;

fuzz_target!(|data: &[u8]| {
    match read_bytes(data, Path::new("fuzz.csv"), &ReadOptions::default()) {
        Ok(log) => {
            assert_eq!(log.row_lines.len(), log.rows);
            for c in &log.channels {
                assert_eq!(c.values.len(), log.rows);
            }
        }
        // A parse error comes before the specimen is picked, or from a file of at most one
        // specimen, where specimen 2 is refused: picking one changes nothing (half the cost).
        Err(Error::Parse { .. }) => return,
        Err(_) => {}
    }
    let picked = ReadOptions {
        specimen: Some(2),
        ..Default::default()
    };
    let _ = read_bytes(data, Path::new("fuzz.csv"), &picked);
});
