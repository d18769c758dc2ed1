//! DAQ dropouts do not stop a fit (issue 26, section 2): a cell written empty, `NaN`,
//! `nan`, `-`, `NA` or `#N/A` is flagged `missing` with its channel and line, its row is
//! left out of the fits, `compare` and `diagnose` and listed in `"excluded"` (a pump
//! row missing only its tank pressure keeps its force in `fit-pump`), and
//! `--keep-flagged` refuses it as before. Any other text is still an error naming the
//! file, line and column. And two runs pasted into one file (section 5) are named as
//! such, with the commands that split them.

use crate::common::{assert_exit, assert_ok, sysid};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;
use sysid::dataset::FlagPolicy;
use sysid::log::{read_bytes, FlagKind, Quantity, ReadOptions};

/// The spellings of a dropout the issue names, and two more of the same words.
const SPELLINGS: [&str; 8] = ["", "NaN", "nan", "-", "NA", "#N/A", "N/A", "\"NaN\""];

/// An actuator-like log of every canonical channel, 12 rows from line 3.
fn table(cell: Option<(usize, usize, &str)>) -> String {
    let mut s = String::from("Time,Extension,Load,Tank pressure,Valve\n(s),(mm),(N),(kPa),()\n");
    for i in 0..12 {
        let mut row: Vec<String> = vec![
            format!("{:.2}", 0.01 * i as f64),
            format!("{:.3}", 0.5 * i as f64),
            format!("{:.3}", -2.0 - 0.1 * i as f64),
            format!("{:.2}", 150.0 - i as f64),
            (i / 6).to_string(),
        ];
        if let Some((r, c, text)) = cell.filter(|(r, _, _)| *r == i) {
            row[c] = text.to_string();
            let _ = r;
        }
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

#[test]
fn every_spelling_on_every_channel_is_a_missing_sample_with_its_line() {
    let clean = read_bytes(
        table(None).as_bytes(),
        Path::new("x.csv"),
        &Default::default(),
    )
    .unwrap();
    assert!(clean.flags.iter().all(|f| f.kind != FlagKind::Missing));
    let quantities = [
        Quantity::Time,
        Quantity::Displacement,
        Quantity::Force,
        Quantity::Pressure,
        Quantity::Valve,
    ];
    for (column, q) in quantities.into_iter().enumerate() {
        for spelling in SPELLINGS {
            let text = table(Some((7, column, spelling)));
            let log = read_bytes(text.as_bytes(), Path::new("x.csv"), &ReadOptions::default())
                .unwrap_or_else(|e| panic!("{q:?} {spelling:?}: {e}"));
            let missing: Vec<_> = log
                .flags
                .iter()
                .filter(|f| f.kind == FlagKind::Missing)
                .collect();
            let c = log.channel(q).unwrap();
            assert_eq!(missing.len(), 1, "{q:?} {spelling:?}: {:?}", log.flags);
            assert_eq!((missing[0].line, missing[0].last_line), (10, 10));
            assert_eq!(missing[0].channel.as_deref(), Some(c.name.as_str()));
            // that cell alone is missing; every other value reads as in the clean log
            for (k, (a, b)) in c
                .values
                .iter()
                .zip(&clean.channel(q).unwrap().values)
                .enumerate()
            {
                if k == 7 {
                    assert!(a.is_nan(), "{q:?} {spelling:?}");
                } else {
                    assert_eq!(a, b, "{q:?} {spelling:?} row {k}");
                }
            }
            // the default policy leaves the row out, naming the line; --keep-flagged
            // refuses it as the reader did before it read dropouts
            let (keep, excluded) = FlagPolicy::default().apply(&log);
            assert_eq!(keep.iter().filter(|k| !**k).count(), 1);
            assert!(!keep[7]);
            assert_eq!(excluded.len(), 1);
            assert_eq!(excluded[0].lines, [10, 10]);
            assert!(
                excluded[0].reason.starts_with("missing"),
                "{}",
                excluded[0].reason
            );
            FlagPolicy::default().refuse_kept_missing(&log).unwrap();
            let e = FlagPolicy::keep_all()
                .refuse_kept_missing(&log)
                .unwrap_err();
            let s = e.to_string();
            assert!(s.starts_with(&format!("x.csv:10:{}:", column + 1)), "{s}");
            let found = if spelling.is_empty() {
                "found an empty cell".to_string()
            } else {
                format!("found \"{}\"", spelling.trim_matches('"'))
            };
            let want = format!(
                "expected a number for the {} channel \"{}\", {found}",
                q.name(),
                c.name
            );
            assert!(s.contains(&want), "{s}");
        }
        // text that is no dropout is an error naming its line and column, as it was
        for bad in ["abc", "--", "NaN1", "n/a/", "1.5x", "#VALUE!", "null"] {
            let text = table(Some((7, column, bad)));
            let e = read_bytes(text.as_bytes(), Path::new("x.csv"), &ReadOptions::default());
            match e {
                Err(sysid::Error::Parse {
                    line,
                    column: col,
                    message,
                    ..
                }) => {
                    assert_eq!((line, col), (10, column + 1), "{bad}: {message}");
                    assert!(message.contains("expected a number"), "{bad}: {message}");
                }
                other => panic!("{q:?} {bad:?}: {other:?}"),
            }
        }
    }
    // consecutive dropouts of one channel are one flag over their lines
    let text = table(None).replace("\n0.04,2.000,-2.400,146.00", "\n0.04,2.000,-2.400,NaN");
    let text = text.replace("\n0.05,2.500,-2.500,145.00", "\n0.05,2.500,-2.500,NaN");
    let log = read_bytes(text.as_bytes(), Path::new("x.csv"), &Default::default()).unwrap();
    let f: Vec<_> = log
        .flags
        .iter()
        .filter(|f| f.kind == FlagKind::Missing)
        .collect();
    assert_eq!(f.len(), 1, "{:?}", log.flags);
    assert_eq!((f[0].line, f[0].last_line), (7, 8));
}

/// A small data set of `kinds` written by `sysid synth`.
fn synth(dir: &Path, args: &[&str]) {
    let out = sysid().arg("synth").arg(dir).args(args).output().unwrap();
    assert_ok(&out);
}

/// Write `text` into column `column` of the data rows of `path` for which `pick(k, row)`
/// holds (`k` counts data rows from 0); the 1-based lines written.
fn write_cells(
    path: &Path,
    column: usize,
    text: &str,
    mut pick: impl FnMut(usize, &[f64]) -> bool,
) -> Vec<usize> {
    let body = std::fs::read_to_string(path).unwrap();
    let mut k = 0;
    let mut lines = Vec::new();
    let out: Vec<String> = body
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut fields: Vec<String> = l.split(',').map(str::to_string).collect();
            let row: Option<Vec<f64>> = fields.iter().map(|x| x.parse().ok()).collect();
            let Some(row) = row.filter(|r| r.len() >= 3) else {
                return l.to_string();
            };
            k += 1;
            if pick(k - 1, &row) {
                fields[column] = text.to_string();
                lines.push(i + 1);
                fields.join(",")
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(path, out.join("\n") + "\n").unwrap();
    lines
}

fn json(dir: &Path, args: &[&str]) -> Value {
    let out = sysid()
        .args(args)
        .arg("--json")
        .current_dir(dir)
        .output()
        .unwrap();
    assert_ok(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Every line an `"excluded"` list names.
fn excluded_lines(v: &Value) -> BTreeSet<usize> {
    v["excluded"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|e| {
            let l = &e["lines"];
            l[0].as_u64().unwrap() as usize..=l[1].as_u64().unwrap() as usize
        })
        .collect()
}

/// Every parameter of `b` within half the standard error of `a`'s.
fn within_half_a_stderr(a: &Value, b: &Value, what: &str) {
    let ps = a["parameters"].as_object().unwrap();
    assert!(!ps.is_empty());
    for (name, p) in ps {
        let (va, sa) = (p["value"].as_f64().unwrap(), p["stderr"].as_f64());
        let vb = b["parameters"][name]["value"].as_f64().unwrap();
        let Some(sa) = sa.filter(|s| s.is_finite() && *s > 0.0) else {
            continue;
        };
        assert!(
            (va - vb).abs() < 0.5 * sa,
            "{what} {name}: {va} vs {vb} (stderr {sa})"
        );
    }
}

#[test]
fn a_pump_log_with_dropouts_fits_as_its_clean_twin_and_lists_exactly_their_lines() {
    let tmp = tempfile::tempdir().unwrap();
    let args = [
        "--kinds",
        "pump",
        "--seed",
        "41",
        "--pump-target",
        "120",
        "--effects",
        "pump.seal-friction=1.4",
    ];
    synth(&tmp.path().join("clean"), &args);
    synth(&tmp.path().join("drop"), &args);
    let log = tmp.path().join("drop/instron/pump/pump_01.csv");
    let rows = std::fs::read_to_string(&log).unwrap().lines().count();
    // one empty load cell a third of the way in, four "NaN" tank pressures past the middle
    let mut lines = write_cells(&log, 2, "", |k, _| k == rows / 3);
    lines.extend(write_cells(&log, 3, "NaN", |k, _| {
        [rows / 2, rows / 2 + 1, rows / 2 + 2, rows / 2 + 40].contains(&k)
    }));
    assert_eq!(lines.len(), 5);
    let want: BTreeSet<usize> = lines.iter().copied().collect();

    let inspect = json(tmp.path(), &["inspect", "drop/instron/pump/pump_01.csv"]);
    let flagged: BTreeSet<usize> = inspect["files"][0]["flags"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["kind"] == "missing")
        .flat_map(|f| {
            f["line"].as_u64().unwrap() as usize..=f["last_line"].as_u64().unwrap() as usize
        })
        .collect();
    assert_eq!(flagged, want);

    let fit = ["--effects", "seal-friction", "--out"];
    let a = json(
        tmp.path(),
        &[&["fit-pump", "clean"][..], &fit, &["fa"]].concat(),
    );
    let b = json(
        tmp.path(),
        &[&["fit-pump", "drop"][..], &fit, &["fb"]].concat(),
    );
    assert!(a["excluded"].as_array().unwrap().is_empty());
    assert_eq!(excluded_lines(&b), want, "{}", b["excluded"]);
    let reasons = |v: &Value| -> Vec<(usize, String)> {
        v["excluded"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| {
                assert!(e["path"].as_str().unwrap().ends_with("pump_01.csv"));
                let r = e["reason"].as_str().unwrap().to_string();
                assert!(r.starts_with("missing"), "{r}");
                (e["lines"][0].as_u64().unwrap() as usize, r)
            })
            .collect()
    };
    // the load's row is left out whole; the pressures' rows keep their force
    for (line, r) in reasons(&b) {
        let pressure_only = line != lines[0];
        assert_eq!(
            r.contains("only the pressure left out") && r.contains("rest of each row kept"),
            pressure_only,
            "line {line}: {r}"
        );
        assert_eq!(
            r.contains("left out, the model bridges the gap"),
            !pressure_only,
            "{r}"
        );
    }
    // every reading but those five: the load row's force and pressure and four
    // pressures, the four rows' forces fitted
    let n = |v: &Value| v["n_samples"].as_u64().unwrap();
    assert_eq!(n(&a) - n(&b), 2 + 4, "{} vs {}", n(&a), n(&b));
    within_half_a_stderr(&a, &b, "pump");

    // compare and diagnose, which pair every force with its pressure, leave the same
    // rows out whole and say so
    let model = tmp.path().join("fb/pump/v0001.json");
    let model = model.to_str().unwrap();
    let c = json(tmp.path(), &["compare", model, "drop"]);
    assert_eq!(excluded_lines(&c), want);
    let d = json(tmp.path(), &["diagnose", model, "drop"]);
    assert_eq!(excluded_lines(&d), want);
    for v in [&c, &d] {
        assert!(reasons(v)
            .iter()
            .all(|(_, r)| r.contains("left out, the model bridges the gap")));
    }

    // kept as written, the first is refused as before, naming file, line and column
    let out = sysid()
        .args(["fit-pump", "drop", "--keep-flagged", "--out", "fk"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let at = format!("pump_01.csv:{}:3:", lines[0]);
    assert_exit(
        &out,
        2,
        &[
            &at,
            "expected a number for the force channel \"Load\", found an empty cell",
        ],
    );
}

#[test]
fn an_actuator_log_with_dropouts_on_every_channel_fits_as_its_clean_twin() {
    let tmp = tempfile::tempdir().unwrap();
    let args = ["--kinds", "actuator", "--seed", "42"];
    synth(&tmp.path().join("clean"), &args);
    synth(&tmp.path().join("drop"), &args);
    let log = tmp.path().join("drop/instron/actuator/actuator_02.csv");
    let rows = std::fs::read_to_string(&log).unwrap().lines().count();
    // each spelling on each channel, spread over the log (time, extension, load,
    // pressure, valve)
    let mut lines = Vec::new();
    for (c, column) in (0..5).enumerate() {
        for (s, spelling) in ["", "NaN", "nan", "-", "NA", "#N/A"].iter().enumerate() {
            let k = (rows / 40) * (1 + c * 6 + s);
            lines.extend(write_cells(&log, column, spelling, |i, _| i == k));
        }
    }
    assert_eq!(lines.len(), 30);
    let want: BTreeSet<usize> = lines.iter().copied().collect();
    let a = json(tmp.path(), &["fit-actuator", "clean", "--out", "fa"]);
    let b = json(tmp.path(), &["fit-actuator", "drop", "--out", "fb"]);
    assert_eq!(excluded_lines(&b), want, "{}", b["excluded"]);
    within_half_a_stderr(&a, &b, "actuator");
}

/// The data rows of a synthesised pump log, and its header lines.
fn split_log(path: &Path) -> (Vec<String>, Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let is_row =
        |l: &str| l.split(',').count() >= 3 && l.split(',').all(|x| x.parse::<f64>().is_ok());
    let first = text.lines().position(is_row).unwrap();
    let lines: Vec<String> = text.lines().map(str::to_string).collect();
    (lines[..first].to_vec(), lines[first..].to_vec())
}

#[test]
fn two_runs_pasted_into_one_file_are_named_with_the_line_to_split_at() {
    let tmp = tempfile::tempdir().unwrap();
    synth(
        &tmp.path().join("set"),
        &["--kinds", "pump", "--seed", "43", "--pump-target", "120"],
    );
    let path = tmp.path().join("set/instron/pump/pump_01.csv");
    let (head, rows) = split_log(&path);
    // the same run pasted twice: time restarts at its first stamp, the tank pressure at
    // its first reading
    let twice = [head.clone(), rows.clone(), rows.clone()]
        .concat()
        .join("\n")
        + "\n";
    std::fs::write(tmp.path().join("twice.csv"), &twice).unwrap();
    let n = head.len() + rows.len() + 1;
    let out = sysid()
        .args(["inspect", "twice.csv"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let split = format!("head -n {} twice.csv > run1.csv", n - 1);
    let second = format!(
        "(head -n {} twice.csv; tail -n +{n} twice.csv) > run2.csv",
        head.len()
    );
    let starts = format!("a second run seems to start at line {n}");
    assert_exit(&out, 2, &["time goes backwards", &starts, &split, &second]);
    // the commands it gives do split the file into the two runs
    for cmd in [&split, &second] {
        let st = std::process::Command::new("sh")
            .arg("-c")
            .arg(cmd.as_str())
            .current_dir(tmp.path())
            .status()
            .unwrap();
        assert!(st.success(), "{cmd}");
    }
    let original = std::fs::read_to_string(&path).unwrap();
    for run in ["run1.csv", "run2.csv"] {
        let got = std::fs::read_to_string(tmp.path().join(run)).unwrap();
        assert_eq!(
            got.lines().collect::<Vec<_>>(),
            original.lines().collect::<Vec<_>>(),
            "{run}"
        );
    }

    // time back to the start with the tank pressure elsewhere (50 kPa above its first
    // reading) is only time going backwards
    let shifted: Vec<String> = rows
        .iter()
        .map(|r| {
            let mut f: Vec<String> = r.split(',').map(str::to_string).collect();
            let p: f64 = f[3].parse().unwrap();
            f[3] = format!("{:.4}", p + 50.0);
            f.join(",")
        })
        .collect();
    let text = [head.clone(), rows.clone(), shifted].concat().join("\n") + "\n";
    std::fs::write(tmp.path().join("other.csv"), text).unwrap();
    let out = sysid()
        .args(["inspect", "other.csv"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert_exit(
        &out,
        2,
        &["time goes backwards", &format!("other.csv:{n}:1:")],
    );
    assert!(!String::from_utf8_lossy(&out.stderr).contains("second run"));
    // and time back to the middle of the run is no second run either
    let late: Vec<String> = rows[rows.len() / 2..].to_vec();
    let text = [head, rows.clone(), late].concat().join("\n") + "\n";
    std::fs::write(tmp.path().join("late.csv"), text).unwrap();
    let out = sysid()
        .args(["inspect", "late.csv"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert_exit(&out, 2, &["time goes backwards"]);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("second run"));
}
