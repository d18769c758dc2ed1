//! Flagged rows do not break a fit (issue 13): a decimal slip or a clock that steps back
//! is flagged by the reader, left out of fits, `compare` and `diagnose` by default, listed
//! with its lines, and `--keep-flagged` keeps it with an error naming the file and line.

use crate::common::sysid;
use serde_json::Value;
use std::path::Path;

/// A small pump data set (two logs) written by `sysid synth`.
fn pump_set(dir: &Path) {
    let out = sysid()
        .arg("synth")
        .arg(dir)
        .args(["--kinds", "pump", "--seed", "31", "--pump-target", "120"])
        .args(["--effects", "pump.seal-friction=1.4"])
        .output()
        .unwrap();
    crate::common::assert_ok(&out);
}

/// Rewrite data rows of a Bluehill CSV: `f(line, fields)` may change any field. Returns
/// the 1-based lines it changed.
fn edit_rows(path: &Path, mut f: impl FnMut(usize, &mut Vec<String>) -> bool) -> Vec<usize> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut changed = Vec::new();
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut fields: Vec<String> = l.split(',').map(str::to_string).collect();
            let numeric = fields.len() >= 3 && fields.iter().all(|x| x.parse::<f64>().is_ok());
            if numeric && f(i + 1, &mut fields) {
                changed.push(i + 1);
                fields.join(",")
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
    changed
}

/// Multiply `column` by 10 on `rows` consecutive data rows from the first one whose
/// fields `from` accepts (a misplaced decimal mark).
fn decimal_slip(
    path: &Path,
    column: usize,
    from: impl Fn(&[f64]) -> bool,
    rows: usize,
) -> Vec<usize> {
    let mut left = rows;
    edit_rows(path, |_, f| {
        let row: Vec<f64> = f.iter().map(|x| x.parse().unwrap()).collect();
        let v = row[column];
        if left > 0 && (left < rows || from(&row)) {
            left -= 1;
            f[column] = format!("{}", v * 10.0);
            return true;
        }
        false
    })
}

fn json(args: &[&str], dir: &Path) -> (Value, std::process::Output) {
    let out = sysid()
        .args(args)
        .arg("--json")
        .current_dir(dir)
        .output()
        .unwrap();
    let v = serde_json::from_slice(&out.stdout).unwrap_or(Value::Null);
    (v, out)
}

fn param(v: &Value, name: &str) -> (f64, f64) {
    let p = &v["parameters"][name];
    (p["value"].as_f64().unwrap(), p["stderr"].as_f64().unwrap())
}

#[test]
fn a_decimal_slip_in_extension_is_left_out_and_the_fit_lands_on_the_clean_one() {
    let tmp = tempfile::tempdir().unwrap();
    let (clean, slipped) = (tmp.path().join("clean"), tmp.path().join("slipped"));
    pump_set(&clean);
    pump_set(&slipped);
    let log = slipped.join("instron/pump/pump_01.csv");
    // three rows deep in a compression (Extension about -60 mm), x10
    let lines = decimal_slip(&log, 1, |r| r[1] < -60.0, 3);
    assert_eq!(lines.len(), 3);

    let (inspect, _) = json(&["inspect", "slipped"], tmp.path());
    let flags = inspect["files"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|f| f["flags"].as_array().cloned().unwrap_or_default())
        .find(|f| f["kind"] == "decimal-jump")
        .expect("inspect flags the slip");
    assert_eq!(flags["line"], lines[0]);
    assert_eq!(flags["last_line"], lines[2]);

    let (a, out) = json(
        &[
            "fit-pump",
            "clean",
            "--effects",
            "seal-friction",
            "--out",
            "fa",
        ],
        tmp.path(),
    );
    crate::common::assert_ok(&out);
    let (b, out) = json(
        &[
            "fit-pump",
            "slipped",
            "--effects",
            "seal-friction",
            "--out",
            "fb",
        ],
        tmp.path(),
    );
    crate::common::assert_ok(&out);
    let ex = b["excluded"].as_array().unwrap();
    assert_eq!(ex.len(), 1, "{ex:?}");
    assert!(ex[0]["path"].as_str().unwrap().ends_with("pump_01.csv"));
    assert_eq!(ex[0]["lines"], serde_json::json!([lines[0], lines[2]]));
    assert!(ex[0]["reason"].as_str().unwrap().contains("decimal-jump"));
    assert!(a["excluded"].as_array().unwrap().is_empty());
    // three rows fewer carry almost no information: every parameter within a fraction
    // of its standard error of the clean fit
    for name in ["V_t", "F_c", "bore1", "bore2"] {
        let ((va, sa), (vb, _)) = (param(&a, name), param(&b, name));
        assert!(
            (va - vb).abs() < 0.5 * sa + 1e-9 * va.abs(),
            "{name}: {va} vs {vb} (stderr {sa})"
        );
    }
    let (ra, rb) = (
        a["rmse"]["force_n"].as_f64().unwrap(),
        b["rmse"]["force_n"].as_f64().unwrap(),
    );
    assert!((rb / ra - 1.0).abs() < 0.01, "RMSE {ra} vs {rb}");

    // kept as written, the fit cannot start, and says where (bad input: exit 2)
    let out = sysid()
        .args(["fit-pump", "slipped", "--keep-flagged", "--out", "fc"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("pump_01.csv:{}:", lines[0])), "{err}");
    assert!(err.contains("--keep-flagged"), "{err}");
    assert!(
        !tmp.path().join("fc/pump").exists(),
        "no model file from a failed fit"
    );

    // compare and diagnose leave the rows out too, and say so
    let model = tmp.path().join("fb/pump/v0001.json");
    let (c, out) = json(&["compare", model.to_str().unwrap(), "slipped"], tmp.path());
    crate::common::assert_ok(&out);
    assert_eq!(
        c["excluded"][0]["lines"],
        serde_json::json!([lines[0], lines[2]])
    );
    // the model file records the stretch and the policy, so validate refits alike
    let mf: Value = serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    assert_eq!(
        mf["excluded"][0]["lines"],
        serde_json::json!([lines[0], lines[2]])
    );
    assert_eq!(
        mf["exclude_flags"],
        serde_json::json!(["decimal-jump", "time-backwards"])
    );
}

#[test]
fn a_clock_that_steps_back_is_left_out_and_unknown_kinds_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    pump_set(&set);
    let log = set.join("instron/pump/pump_02.csv");
    // one row's time a third of a sample interval before the previous row's
    let mut prev = None;
    let mut done = false;
    let lines = edit_rows(&log, |_, f| {
        let t: f64 = f[0].parse().unwrap();
        let hit = !done && t > 30.0;
        if hit {
            let p: f64 = prev.unwrap();
            f[0] = format!("{:.4}", p - (t - p) / 3.0);
            done = true;
        }
        prev = Some(t);
        hit
    });
    assert_eq!(lines.len(), 1);
    let (v, out) = json(&["fit-pump", "set", "--out", "f"], tmp.path());
    crate::common::assert_ok(&out);
    let ex = &v["excluded"][0];
    assert_eq!(ex["lines"], serde_json::json!([lines[0], lines[0]]));
    assert!(
        ex["reason"].as_str().unwrap().contains("time-backwards"),
        "{ex}"
    );
    let out = sysid()
        .args(["fit-pump", "set", "--keep-flagged", "--out", "g"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("pump_02.csv:{}:", lines[0])), "{err}");
    for bad in ["decimal-jumps", "time-gap"] {
        let out = sysid()
            .args(["fit-pump", "set", "--exclude-flags", bad, "--out", "h"])
            .current_dir(tmp.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains(bad) && err.contains("time-repeat"), "{err}");
    }
}

#[test]
fn a_slip_in_the_load_of_actuator_and_transient_logs_is_left_out() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    let out = sysid()
        .arg("synth")
        .arg(&set)
        .args(["--kinds", "actuator,transient", "--seed", "32"])
        .output()
        .unwrap();
    crate::common::assert_ok(&out);
    // Load is tension-positive: the pushing actuator logs a negative load
    // mid-extension (Extension > 50 mm) and on the plateau (Time > 0.3 s)
    let act = decimal_slip(
        &set.join("instron/actuator/actuator_04.csv"),
        2,
        |r| r[1] > 50.0,
        2,
    );
    let tr = decimal_slip(
        &set.join("transient/transient_03.csv"),
        1,
        |r| r[0] > 0.3,
        4,
    );
    for (cmd, lines) in [("fit-actuator", act), ("fit-transient", tr)] {
        let (v, out) = json(&[cmd, "set", "--out", "f"], tmp.path());
        crate::common::assert_ok(&out);
        assert_eq!(
            v["excluded"][0]["lines"],
            serde_json::json!([lines[0], lines[lines.len() - 1]]),
            "{cmd}"
        );
        let (rmse, floor) = (
            v["rmse"]["force_n"].as_f64().unwrap(),
            v["noise_floor"]["force_n"].as_f64().unwrap(),
        );
        assert!(
            rmse < 1.2 * floor,
            "{cmd}: RMSE {rmse} against a floor of {floor}"
        );
        // kept as written the slip shows: a worse fit, or (the transient's plateau no
        // longer settles) bad input naming the file and the first flagged line
        let (k, out) = json(&[cmd, "set", "--keep-flagged", "--out", "k"], tmp.path());
        if out.status.success() {
            let kept = k["rmse"]["force_n"].as_f64().unwrap();
            assert!(kept > 1.5 * rmse, "{cmd}: {kept} vs {rmse}");
        } else {
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{cmd}: {err}");
            // the first line at fault, named
            assert!(
                err.contains(&format!("transient_03.csv:{}", lines[0])),
                "{cmd}: {err}"
            );
        }
    }
}

#[test]
fn the_real_24zack_slip_is_the_stretch_a_fit_leaves_out() {
    use sysid::dataset::FlagPolicy;
    use sysid::log::{read_log, FlagKind, ReadOptions};
    let path = crate::common::fixture("realworld/24Zack__Tensile_test_PE__first60.csv");
    let log = read_log(&path, &ReadOptions::default()).unwrap();
    let flag = log
        .flags
        .iter()
        .find(|f| f.kind == FlagKind::DecimalJump)
        .expect("the reader flags the slip");
    let (keep, excluded) = FlagPolicy::default().apply(&log);
    // exactly the flagged rows go, and the record names them
    let dropped: Vec<usize> = (0..log.rows)
        .filter(|&i| !keep[i])
        .filter_map(|i| log.row_lines.get(i))
        .collect();
    assert_eq!(dropped.first(), Some(&flag.line), "{dropped:?}");
    assert_eq!(dropped.last(), Some(&flag.last_line), "{dropped:?}");
    assert_eq!(dropped.len(), flag.last_line - flag.line + 1);
    assert_eq!(excluded.len(), 1);
    assert_eq!(excluded[0].lines, [flag.line, flag.last_line]);
    // the slipped value itself (x10 on line 57) is among them, its neighbours are not
    let d = &log
        .channel(sysid::log::Quantity::Displacement)
        .unwrap()
        .values;
    let i = log.row_lines.iter().position(|l| l == 57).unwrap();
    assert!(!keep[i] && keep[i - 1], "line 57 out, line 56 in");
    assert!(d[i] > 5.0 * d[i - 1], "the slip is the x10 row");
    // --keep-flagged keeps every row
    let (all, none) = FlagPolicy::keep_all().apply(&log);
    assert!(all.iter().all(|k| *k) && none.is_empty());
}

#[test]
fn synth_hides_a_decimal_slip_and_an_offset_where_it_is_told() {
    let tmp = tempfile::tempdir().unwrap();
    let out = sysid()
        .arg("synth")
        .arg(tmp.path().join("set"))
        .args(["--kinds", "pump", "--seed", "33", "--pump-target", "120"])
        .args(["--decimal-slip", "pump_01:400:3", "--offset", "0.7"])
        .output()
        .unwrap();
    crate::common::assert_ok(&out);
    let (inspect, _) = json(&["inspect", "set/instron/pump/pump_01.csv"], tmp.path());
    let flag = inspect["files"][0]["flags"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["kind"] == "decimal-jump")
        .cloned()
        .expect("the slip is flagged");
    assert_eq!(
        (flag["line"].as_u64(), flag["last_line"].as_u64()),
        (Some(400), Some(402))
    );
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("set/truth.json")).unwrap())
            .unwrap();
    // `--offset` is the catalogue's load-cell-offset (F_off), not a defect of its own
    assert_eq!(
        truth["effects"]["pump"]["load-cell-offset"][0]["value"],
        0.7
    );
    assert_eq!(truth["defects"]["decimal_slips"][0]["line"], 400);
    // at rest before the first stroke the force is the offset alone: Load = -0.7 N
    let text = std::fs::read_to_string(tmp.path().join("set/instron/pump/pump_01.csv")).unwrap();
    let loads: Vec<f64> = text
        .lines()
        .skip(6)
        .take(40)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let mean = loads.iter().sum::<f64>() / loads.len() as f64;
    assert!((mean + 0.7).abs() < 0.05, "mean Load at rest {mean}");
    // a slip in a log that does not exist is refused, naming the logs there are
    let out = sysid()
        .arg("synth")
        .arg(tmp.path().join("other"))
        .args(["--kinds", "pump", "--decimal-slip", "pump_07:400:3"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("pump_07") && err.contains("pump_01, pump_02"),
        "{err}"
    );
}
