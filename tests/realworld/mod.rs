//! The reader against real exports (`tests/data/realworld/`, provenance in its PROVENANCE.md)
//! and against each variation FORMATS.md lists, as small inline files.

mod exports;
mod inspect;
mod variations;

use crate::common::fixture;
use std::path::Path;
use sysid::log::{read_bytes, read_log, Log, Quantity, ReadOptions, Sign};

fn read(name: &str) -> Log {
    read_log(
        &fixture(&format!("realworld/{name}")),
        &ReadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn bytes(b: &[u8]) -> sysid::Result<Log> {
    read_bytes(b, Path::new("inline.csv"), &ReadOptions::default())
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + b.abs())
}

/// rows; time, displacement and force names; first row in s, mm, N with the file's sign.
fn check(log: &Log, rows: usize, names: [&str; 3], first: [f64; 3]) {
    assert_eq!(log.rows, rows, "{}", log.path.display());
    assert_eq!(log.row_lines.len(), rows);
    let per = [1.0, 1e-3, 1.0];
    for (k, q) in [Quantity::Time, Quantity::Displacement, Quantity::Force]
        .into_iter()
        .enumerate()
    {
        let c = log
            .channel(q)
            .unwrap_or_else(|| panic!("{}: no {q:?}", log.path.display()));
        assert_eq!(c.name, names[k], "{}", log.path.display());
        assert_eq!(c.values.len(), rows);
        assert!(
            close(c.values[0] / per[k], first[k]),
            "{} {q:?}: {} vs {}",
            log.path.display(),
            c.values[0] / per[k],
            first[k]
        );
        assert_eq!(c.sign, Sign::TensionPositive);
    }
}

fn first3(log: &Log) -> [f64; 3] {
    [Quantity::Time, Quantity::Displacement, Quantity::Force]
        .map(|q| log.channel(q).unwrap().values[0])
}

fn parse_error(text: &[u8]) -> (usize, usize, String) {
    match bytes(text) {
        Err(sysid::Error::Parse {
            line,
            column,
            message,
            ..
        }) => (line, column, message),
        other => panic!("expected a parse error, got {other:?}"),
    }
}
