//! Reading speed: a 1-million-row pump-like log (Time, Extension, Load, Tank pressure with
//! a units row), written once into a temporary file, read with `sysid::log::read_log`.
//! `cargo bench --bench read`; MB/s and rows/s follow from divan's time and the sizes
//! printed at the start.

use std::io::Write;
use std::path::PathBuf;
use std::sync::OnceLock;
use sysid::log::{read_log, ReadOptions};

const ROWS: usize = 1_000_000;

/// The generated log, kept for the whole run (deleted when the process ends).
fn log_file() -> &'static PathBuf {
    static FILE: OnceLock<(tempfile::TempPath, PathBuf)> = OnceLock::new();
    &FILE
        .get_or_init(|| {
            let tmp = tempfile::Builder::new()
                .prefix("sysid-bench-")
                .suffix(".csv")
                .tempfile()
                .expect("temp file");
            let mut w = std::io::BufWriter::new(tmp.as_file());
            writeln!(w, "Time,Extension,Load,Tank pressure").unwrap();
            writeln!(w, "(s),(mm),(N),(kPa)").unwrap();
            for i in 0..ROWS {
                let t = i as f64 * 0.001;
                let phase = (t * 0.5).fract();
                let ext = -60.0 * (1.0 - (2.0 * phase - 1.0).abs());
                let load = 40.0 + 300.0 * (-ext / 60.0).powi(3);
                let p = 100.0 + 0.0004 * i as f64;
                writeln!(w, "{t:.3},{ext:.5},{load:.4},{p:.3}").unwrap();
            }
            w.flush().unwrap();
            drop(w);
            let path = tmp.path().to_path_buf();
            let size = std::fs::metadata(&path).unwrap().len();
            eprintln!(
                "bench log: {} ({ROWS} rows, {:.1} MB)",
                path.display(),
                size as f64 / 1e6
            );
            (tmp.into_temp_path(), path)
        })
        .1
}

fn main() {
    log_file();
    divan::main();
}

#[divan::bench(sample_count = 10, sample_size = 1)]
fn read_1m_rows(bencher: divan::Bencher) {
    let path = log_file();
    let bytes = std::fs::metadata(path).unwrap().len();
    bencher
        .counter(divan::counter::BytesCount::new(bytes))
        .bench(|| {
            let log = read_log(divan::black_box(path), &ReadOptions::default())
                .expect("the bench log reads");
            assert_eq!(log.rows, ROWS);
            log
        });
}
