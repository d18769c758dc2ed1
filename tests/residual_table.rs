//! `compare --residuals FILE` (issue 9, "the residual table for people who analyse
//! elsewhere"): one row per compared sample, each naming the log line it came from, its
//! residuals measured - modelled, and RMS values that are the ones `compare` prints.

use crate::common::{assert_ok, sysid};
use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;

fn run(dir: &Path, args: &[&str]) -> std::process::Output {
    sysid().args(args).current_dir(dir).output().unwrap()
}

fn run_json(dir: &Path, args: &[&str]) -> Value {
    let out = run(dir, args);
    assert_ok(&out);
    serde_json::from_slice(&out.stdout).unwrap_or(Value::Null)
}

/// A residual table read back with the csv crate: header, and each column's fields.
struct Table {
    names: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn read(path: &Path) -> Table {
        let mut r = csv::Reader::from_path(path).unwrap();
        let names = r.headers().unwrap().iter().map(String::from).collect();
        let rows = r
            .records()
            .map(|rec| rec.unwrap().iter().map(String::from).collect())
            .collect();
        Table { names, rows }
    }

    fn text(&self, name: &str) -> Vec<&str> {
        let k = self.names.iter().position(|n| n == name).unwrap();
        self.rows.iter().map(|r| r[k].as_str()).collect()
    }

    /// A numeric column, NaN for an empty field.
    fn numbers(&self, name: &str) -> Vec<f64> {
        self.text(name)
            .iter()
            .map(|s| {
                if s.is_empty() {
                    f64::NAN
                } else {
                    s.parse().unwrap()
                }
            })
            .collect()
    }
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// A small pump set with a misplaced decimal mark on three rows of `pump_01` (lines
/// 400-402), which `compare` leaves out, so that sample index and line part ways; and
/// its baseline model. Returns the model file.
fn pump_set(dir: &Path) -> String {
    assert_ok(&run(
        dir,
        &[
            "synth",
            "set",
            "--kinds",
            "pump",
            "--seed",
            "61",
            "--pump-target",
            "100",
            "--effects",
            "pump.seal-friction=1.2",
            "--decimal-slip",
            "pump_01:400:3",
        ],
    ));
    let fit = run_json(dir, &["fit-pump", "set", "--out", "f", "--json"]);
    fit["model_file"].as_str().unwrap().to_string()
}

/// The rows compare left out (the slipped decimal mark): file stem, first and last line.
type Excluded = Vec<(String, u64, u64)>;

#[test]
fn pump_rows_name_their_log_lines_and_agree_with_compare() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = pump_set(dir);
    // a file already there is replaced: the table is derived output
    std::fs::write(dir.join("r.csv"), "stale\n").unwrap();
    let c = run_json(
        dir,
        &["compare", &model, "set", "--json", "--residuals", "r.csv"],
    );
    let t = Table::read(&dir.join("r.csv"));

    // one row per compared sample: every data row of the logs less the ones left out
    let (logs, data_rows) = pump_log_lines(dir);
    let excluded = excluded(&c);
    let left_out: u64 = excluded.iter().map(|(_, a, b)| b - a + 1).sum();
    assert!(left_out >= 3, "{}", c["excluded"]);
    assert_eq!(t.rows.len() as u64, data_rows as u64 - left_out);
    assert_eq!(t.rows.len() as u64, c["overall"]["n"].as_u64().unwrap());

    rows_hold_their_line_times(&t, &logs, &excluded);
    residuals_are_measured_less_modelled_with_the_rmse_of_compare(&t, &c);
    v_is_dd_dt(&t);
    assert!(t.text("regime").iter().all(|r| !r.is_empty()));
}

/// The lines of each pump log of `dir/set` by file stem, and how many data rows they hold.
fn pump_log_lines(dir: &Path) -> (HashMap<String, Vec<String>>, usize) {
    let mut logs: HashMap<String, Vec<String>> = HashMap::new();
    let mut data_rows = 0;
    for name in ["pump_01", "pump_02"] {
        let text =
            std::fs::read_to_string(dir.join(format!("set/instron/pump/{name}.csv"))).unwrap();
        let lines: Vec<String> = text.lines().map(String::from).collect();
        // Bluehill layout: 4 metadata lines, names, units; data from line 7
        data_rows += lines[6..].iter().filter(|l| !l.trim().is_empty()).count();
        logs.insert(name.to_string(), lines);
    }
    (logs, data_rows)
}

/// The rows `compare` (its `--json` output `c`) leaves out, by file stem and line.
fn excluded(c: &Value) -> Excluded {
    c["excluded"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| {
            let path = Path::new(x["path"].as_str().unwrap());
            let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
            (
                stem,
                x["lines"][0].as_u64().unwrap(),
                x["lines"][1].as_u64().unwrap(),
            )
        })
        .collect()
}

/// Each row's line holds its time (the log writes time as text, read back exactly), and
/// no row is one compare left out.
fn rows_hold_their_line_times(t: &Table, logs: &HashMap<String, Vec<String>>, excluded: &Excluded) {
    let (files, lines, time) = (t.text("file"), t.numbers("line"), t.numbers("t_s"));
    for i in 0..t.rows.len() {
        let name = Path::new(files[i]).file_stem().unwrap().to_str().unwrap();
        let line = lines[i] as u64;
        let out = excluded
            .iter()
            .any(|(f, a, b)| f == name && (*a..=*b).contains(&line));
        assert!(!out, "{name}:{line} was left out");
        let cell: f64 = logs[name][line as usize - 1]
            .split(',')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(cell, time[i], "{name}:{line}");
    }
}

/// The residual columns are measured - modelled, and their RMS values are the RMSE
/// `compare` (its `--json` output `c`) reports.
fn residuals_are_measured_less_modelled_with_the_rmse_of_compare(t: &Table, c: &Value) {
    // residual = measured - modelled. The force columns are the evaluation's own, so the
    // difference is exact; the modelled pressure is derived from the measured one, so
    // only rounding of numbers near 100 kPa (an ulp ~1e-14) separates them.
    let (fm, fo, fr) = (
        t.numbers("force_measured_n"),
        t.numbers("force_modelled_n"),
        t.numbers("force_residual_n"),
    );
    let (pm, po, pr) = (
        t.numbers("pressure_measured_kpa"),
        t.numbers("pressure_modelled_kpa"),
        t.numbers("pressure_residual_kpa"),
    );
    for i in 0..t.rows.len() {
        assert_eq!(fr[i], fm[i] - fo[i], "row {i}");
        assert!((pr[i] - (pm[i] - po[i])).abs() <= 1e-9, "row {i}");
    }

    // the RMS of each residual column is the RMSE compare reports (the same numbers in
    // the same order, written in round-trip form: equal but for summation rounding)
    let rmse_f = c["overall"]["rmse_force_n"].as_f64().unwrap();
    let rmse_p = c["overall"]["rmse_pressure_kpa"].as_f64().unwrap();
    assert!(
        (rms(&fr) - rmse_f).abs() <= 1e-12 * rmse_f,
        "{} vs {rmse_f}",
        rms(&fr)
    );
    assert!(
        (rms(&pr) - rmse_p).abs() <= 1e-12 * rmse_p,
        "{} vs {rmse_p}",
        rms(&pr)
    );
}

/// v = dd/dt: its sign is the `sgn_v` column, and the pump shortens while it compresses
/// (the d column agrees).
fn v_is_dd_dt(t: &Table) {
    let files = t.text("file");
    let (d, v, s) = (t.numbers("d_mm"), t.numbers("v_mm_s"), t.numbers("sgn_v"));
    for i in 1..t.rows.len() {
        assert!(
            s[i] == 0.0 || s[i] == v[i].signum(),
            "row {i}: v {} sgn {}",
            v[i],
            s[i]
        );
    }
    let falling = (1..t.rows.len())
        .filter(|&i| files[i] == files[i - 1] && v[i] < 0.0)
        .filter(|&i| d[i] < d[i - 1])
        .count();
    let moving_in = (1..t.rows.len())
        .filter(|&i| files[i] == files[i - 1] && v[i] < 0.0)
        .count();
    // d has 1 um of noise on a 10 mm/s ramp (0.2 mm a sample): nearly every step falls
    assert!(
        falling as f64 >= 0.95 * moving_in as f64,
        "{falling} of {moving_in}"
    );
}

#[test]
fn transient_tables_leave_what_the_kind_lacks_empty() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    assert_ok(&run(
        dir,
        &["synth", "set", "--kinds", "transient", "--seed", "62"],
    ));
    let fit = run_json(dir, &["fit-transient", "set", "--out", "f", "--json"]);
    let model = fit["model_file"].as_str().unwrap();
    let out = run(dir, &["compare", model, "set", "--residuals", "out/r.csv"]);
    assert_ok(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("rows written to out/r.csv"));
    let t = Table::read(&dir.join("out/r.csv"));
    assert!(!t.rows.is_empty());
    for name in [
        "d_mm",
        "v_mm_s",
        "pressure_measured_kpa",
        "pressure_residual_kpa",
    ] {
        assert!(t.text(name).iter().all(|s| s.is_empty()), "{name}");
    }
    for name in ["t_s", "force_residual_n", "t_since_edge_s", "p_tank0_kpa"] {
        assert!(t.numbers(name).iter().all(|x| x.is_finite()), "{name}");
    }
}

#[test]
fn a_table_path_the_build_cannot_write_is_refused_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let mut bad = vec!["r.txt"];
    if !cfg!(feature = "polars") {
        bad.push("r.parquet");
    }
    for path in bad {
        // the model and data need not exist: the flag is checked first
        let out = run(dir, &["compare", "no.json", "none", "--residuals", path]);
        assert_eq!(out.status.code(), Some(2), "{path}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(path), "{err}");
        if path.ends_with(".parquet") {
            assert!(err.contains("--features polars"), "{err}");
        }
        assert!(!dir.join(path).exists());
    }
}

/// The Parquet table read back with polars: the CSV's columns, in order, with the same
/// values, empty CSV fields as nulls.
#[cfg(feature = "polars")]
#[test]
fn parquet_reads_back_as_the_csv() {
    use polars::prelude::*;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = pump_set(dir);
    for path in ["r.csv", "r.parquet"] {
        assert_ok(&run(dir, &["compare", &model, "set", "--residuals", path]));
    }
    let csv = Table::read(&dir.join("r.csv"));
    let file = std::fs::File::open(dir.join("r.parquet")).unwrap();
    let df = ParquetReader::new(file).finish().unwrap();
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    assert_eq!(names, csv.names);
    assert_eq!(df.height(), csv.rows.len());
    for name in ["file", "regime"] {
        let col = df.column(name).unwrap().str().unwrap();
        let got: Vec<&str> = col.iter().map(|s| s.unwrap()).collect();
        assert_eq!(got, csv.text(name), "{name}");
    }
    let line: Vec<Option<i64>> = df.column("line").unwrap().i64().unwrap().iter().collect();
    let want: Vec<Option<i64>> = csv
        .numbers("line")
        .iter()
        .map(|x| Some(*x as i64))
        .collect();
    assert_eq!(line, want);
    for name in &csv.names[2..] {
        if name == "regime" {
            continue;
        }
        let col = df.column(name).unwrap().f64().unwrap();
        let got: Vec<f64> = col.iter().map(|x| x.unwrap_or(f64::NAN)).collect();
        let want = csv.numbers(name);
        // both carry the same f64s: the CSV in round-trip form, Parquet as bits
        let same = got
            .iter()
            .zip(&want)
            .all(|(a, b)| a == b || (a.is_nan() && b.is_nan()));
        assert!(same, "{name}");
    }
}
