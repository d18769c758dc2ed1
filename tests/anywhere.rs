//! A model file's answers do not depend on the folder a command runs from (issue 26,
//! section 1). A model file records each log by its path under the data set's root and
//! its sha256; before, it kept the path as the fit was given it, and its per-log values
//! (each actuator log's start pressure `P_t0`, each transient's command instant and
//! `F_ref`) fell silently back to values taken from the readings wherever that path did
//! not resolve: an actuator model read 0.0518 N from the fit's folder and 0.1127 N from
//! another. Here the models are fitted from one folder, and `compare`, `diagnose`,
//! `report`, `history` and `validate --data` run from another folder, from inside the
//! data set and after the data set moved: every figure the same to 1e-12 relative, every
//! verdict the same, nothing unmatched.

use crate::common::sysid;
use serde_json::Value;
use std::path::Path;

/// `sysid ARGS` in `cwd`: exit code, stdout, stderr.
fn run(cwd: &Path, args: &[&str]) -> (i32, String, String) {
    let out = sysid().args(args).current_dir(cwd).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `sysid ARGS --json` in `cwd`, which must exit 0 without a warning: its JSON.
fn json(cwd: &Path, args: &[&str]) -> Value {
    let mut all = args.to_vec();
    all.push("--json");
    let (code, out, err) = run(cwd, &all);
    assert_eq!(code, 0, "{args:?} in {}: {err}", cwd.display());
    assert!(
        !err.contains("warning"),
        "{args:?} in {}: {err}",
        cwd.display()
    );
    serde_json::from_str(&out).unwrap()
}

/// What one place reports: every RMSE (labelled) and every verdict.
#[derive(Debug, Default)]
struct Answers {
    rmse: Vec<(String, f64)>,
    verdicts: Vec<String>,
}

fn unmatched_none(v: &Value, what: &str) {
    assert_eq!(v["unmatched"], serde_json::json!([]), "{what}: {v}");
}

/// Every command of the issue run in `cwd` on the data set `data` and the fits in `fits`
/// (both as `cwd` names them); `rep` is where the figures go.
fn answers(cwd: &Path, data: &str, fits: &str, rep: &Path) -> Answers {
    let mut a = Answers::default();
    let rep = rep.display().to_string();
    let models = [
        "actuator/v0001.json",
        "actuator/v0002.json",
        "transient/v0001.json",
    ];
    for m in models {
        let model = format!("{fits}/{m}");
        let c = json(cwd, &["compare", &model, data]);
        unmatched_none(&c, &model);
        a.rmse.push((
            format!("compare {m}"),
            c["overall"]["rmse_force_n"].as_f64().unwrap(),
        ));
        for f in c["files"].as_array().unwrap() {
            a.rmse.push((
                format!("compare {m} file {}", f["n"]),
                f["rmse_force_n"].as_f64().unwrap(),
            ));
        }
    }
    for m in ["actuator/v0001.json", "transient/v0001.json"] {
        let model = format!("{fits}/{m}");
        let d = json(cwd, &["diagnose", &model, data]);
        unmatched_none(&d, &model);
        a.rmse.push((
            format!("diagnose {m}"),
            d["rmse"]["force_n"].as_f64().unwrap(),
        ));
        a.verdicts.push(d["verdict"].to_string());
        a.verdicts.push(d["recommended"].to_string());
        for c in d["candidates"].as_array().unwrap() {
            a.rmse.push((
                format!("diagnose {m} candidate {}", c["effect"]),
                c["rmse"]["force_n"].as_f64().unwrap(),
            ));
        }
    }
    let h = json(
        cwd,
        &[
            "history",
            &format!("{fits}/actuator"),
            "--data",
            data,
            "--out",
            &rep,
        ],
    );
    for v in h["versions"].as_array().unwrap() {
        unmatched_none(v, "history");
        a.rmse.push((
            format!("history v{}", v["version"]),
            v["heldout_rmse_force_n"].as_f64().unwrap(),
        ));
    }
    let (code, out, err) = run(
        cwd,
        &[
            "report",
            &format!("{fits}/actuator/v0001.json"),
            "--data",
            data,
            "--out",
            &rep,
        ],
    );
    assert_eq!(code, 0, "report: {err}");
    assert!(!err.contains("warning"), "report: {err}");
    assert!(out.contains("force.svg"), "report: {out}");
    let (code, out, err) = run(cwd, &["validate", fits, "--data", data]);
    assert_eq!(code, 0, "validate from {}: {out}{err}", cwd.display());
    assert!(out.contains("3 model file(s) hold"), "{out}");
    a
}

fn same(place: &str, got: &Answers, want: &Answers) {
    assert_eq!(
        got.rmse.len(),
        want.rmse.len(),
        "{place}: {got:?} against {want:?}"
    );
    for ((label, g), (_, w)) in got.rmse.iter().zip(&want.rmse) {
        assert!(
            (g - w).abs() <= 1e-12 * w.abs(),
            "{place}: {label} is {g} against {w} from the fit's folder"
        );
    }
    assert_eq!(got.verdicts, want.verdicts, "{place}");
}

#[test]
fn the_answers_are_the_same_from_any_folder_and_after_the_data_set_moved() {
    let tmp = tempfile::tempdir().unwrap();
    let top = tmp.path().canonicalize().unwrap();
    let (w, other) = (top.join("W"), top.join("other"));
    std::fs::create_dir_all(&other).unwrap();
    std::fs::create_dir_all(&w).unwrap();
    // an actuator with a leak and seal friction, as the issue's, and transients
    let synth = [
        "synth",
        "cases/act",
        "--kinds",
        "actuator,transient",
        "--seed",
        "3",
        "--instron-hz",
        "20",
        "--effects",
        "actuator.leak=300,actuator.seal-friction",
    ];
    assert_eq!(run(&w, &synth).0, 0);
    for fit in [
        vec!["fit-actuator", "cases/act", "--out", "fits"],
        vec![
            "fit-actuator",
            "cases/act",
            "--from",
            "fits/actuator/v0001.json",
            "--add",
            "leak,seal-friction",
            "--out",
            "fits",
        ],
        vec!["fit-transient", "cases/act", "--out", "fits"],
    ] {
        let (code, _, err) = run(&w, &fit);
        assert_eq!(code, 0, "{fit:?}: {err}");
    }
    // the model file names its logs under the data set, not under the fit's folder
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(w.join("fits/actuator/v0002.json")).unwrap())
            .unwrap();
    let paths: Vec<&str> = m["data"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["path"].as_str().unwrap())
        .collect();
    assert_eq!(paths.len(), 4, "{paths:?}");
    assert!(
        paths.iter().all(|p| p.starts_with("instron/actuator/")),
        "{paths:?}"
    );
    assert!(m["nuisance"]
        .as_object()
        .unwrap()
        .keys()
        .all(|k| k.starts_with("instron/actuator/") && k.ends_with(":P_t0")));

    let data = w.join("cases/act");
    let (data_abs, fits_abs) = (
        data.display().to_string(),
        w.join("fits").display().to_string(),
    );
    let here = answers(&w, "cases/act", "fits", &top.join("rep0"));
    // the leak and friction model fits the logs, and would not without its P_t0 values
    let v0002 = here
        .rmse
        .iter()
        .find(|(l, _)| l == "compare actuator/v0002.json");
    let noise = m["metrics"]["noise_floor"]["force_n"].as_f64().unwrap();
    assert!(v0002.unwrap().1 < 1.2 * noise, "{here:?}, noise {noise}");

    let from_other = answers(&other, &data_abs, &fits_abs, &top.join("rep1"));
    same("from another folder", &from_other, &here);
    let inside = answers(&data, ".", &fits_abs, &top.join("rep2"));
    same("from inside the data set", &inside, &here);
    let kind_folder = data.join("instron");
    let c = json(
        &kind_folder,
        &[
            "compare",
            &format!("{fits_abs}/actuator/v0002.json"),
            "actuator",
        ],
    );
    unmatched_none(&c, "from instron/, its actuator folder");
    let want = v0002.unwrap().1;
    let got = c["overall"]["rmse_force_n"].as_f64().unwrap();
    assert!((got - want).abs() <= 1e-12 * want, "{got} against {want}");

    // the data set moved: found by --data, not where the fit saw it
    let moved = top.join("elsewhere/renamed-set");
    std::fs::create_dir_all(moved.parent().unwrap()).unwrap();
    std::fs::rename(&data, &moved).unwrap();
    let (code, out, _) = run(&other, &["validate", &fits_abs]);
    assert_eq!(
        code, 1,
        "without --data the moved data cannot be found: {out}"
    );
    assert!(out.contains("cannot be read"), "{out}");
    let after = answers(&top, "elsewhere/renamed-set", &fits_abs, &top.join("rep3"));
    same("after the data set moved", &after, &here);
}

#[test]
fn a_renamed_log_is_still_found_and_a_changed_one_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let synth = [
        "synth",
        "d",
        "--kinds",
        "actuator",
        "--seed",
        "5",
        "--instron-hz",
        "20",
    ];
    assert_eq!(run(dir, &synth).0, 0);
    let (code, _, err) = run(
        dir,
        &[
            "fit-actuator",
            "d",
            "--effects",
            "seal-friction",
            "--out",
            "f",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let model = "f/actuator/v0001.json";
    let rmse = |v: &Value| v["overall"]["rmse_force_n"].as_f64().unwrap();
    let before = rmse(&json(dir, &["compare", model, "d"]));

    let logs = dir.join("d/instron/actuator");
    std::fs::rename(logs.join("actuator_02.csv"), logs.join("run-b.csv")).unwrap();
    let renamed = json(dir, &["compare", model, "d"]);
    unmatched_none(&renamed, "a renamed log");
    assert!((rmse(&renamed) - before).abs() <= 1e-12 * before);

    // a log edited after the fit: its record and the log are named, on stderr and in
    // --json, and its start pressure is its own readings' again
    let edited = logs.join("actuator_03.csv");
    let mut text = std::fs::read_to_string(&edited).unwrap();
    text.push('\n');
    std::fs::write(&edited, text).unwrap();
    let (code, out, err) = run(dir, &["compare", model, "d", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let u = v["unmatched"].as_array().unwrap();
    assert_eq!(u.len(), 2, "{u:?}");
    assert_eq!(u[0]["side"], "record");
    assert_eq!(u[0]["path"], "instron/actuator/actuator_03.csv");
    assert!(u[0]["changed"]
        .as_str()
        .unwrap()
        .ends_with("actuator_03.csv"));
    assert_eq!(u[1]["side"], "log");
    assert!(u[1]["path"].as_str().unwrap().ends_with("actuator_03.csv"));
    assert!(
        err.contains("warning") && err.contains("actuator_03.csv") && err.contains("P_t0"),
        "{err}"
    );
    // validate --data calls it stale and still refits the same logs
    let (code, out, _) = run(dir, &["validate", "f", "--data", "d"]);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("stale") && out.contains("actuator_03.csv"),
        "{out}"
    );
    assert!(!out.contains("not the ones"), "{out}");
}

#[test]
fn the_shipped_fits_validate_from_any_folder_with_data_given() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    let (fits, data) = (root.join("fits"), root.join("data"));
    let (fits, data) = (fits.to_str().unwrap(), data.to_str().unwrap());
    let (code, out, err) = run(tmp.path(), &["validate", fits, "--data", data]);
    assert_eq!(code, 0, "{out}{err}");
    // their paths are relative to the repository's root, the data set's parent: found by
    // the path under the data set and the bytes
    let model = root.join("fits/actuator/v0001.json");
    let model = model.to_str().unwrap();
    let far = json(tmp.path(), &["compare", model, data]);
    unmatched_none(&far, "the shipped actuator model");
    let near = json(root, &["compare", "fits/actuator/v0001.json", "data"]);
    let (a, b) = (
        far["overall"]["rmse_force_n"].as_f64().unwrap(),
        near["overall"]["rmse_force_n"].as_f64().unwrap(),
    );
    assert!((a - b).abs() <= 1e-12 * b, "{a} against {b}");
}
