//! `sysid validate`: sound model files pass; each kind of tampering fails with its own
//! message (issue 6). Runs the binary on a temporary copy of a small simulated data set.

use crate::common::sysid;
use std::path::Path;

fn run(args: &[&str], cwd: &Path) -> (i32, String) {
    let out = sysid().args(args).current_dir(cwd).output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code().unwrap_or(-1), text)
}

/// A data set and its fitted models, inside `dir`: `dir/data`, `dir/fits/{pump,transient}`.
fn setup(dir: &Path) {
    let (c, t) = run(
        &[
            "synth",
            "data",
            "--seed",
            "9",
            "--kinds",
            "pump,transient",
            "--instron-hz",
            "20",
            "--effects",
            "transient.valve-delay=8",
        ],
        dir,
    );
    assert_eq!(c, 0, "{t}");
    for args in [
        vec!["fit-pump", "data", "--out", "fits"],
        vec!["fit-transient", "data", "--out", "fits"],
        vec![
            "fit-transient",
            "data",
            "--from",
            "fits/transient/v0001.json",
            "--add",
            "valve-delay",
            "--out",
            "fits",
        ],
    ] {
        let (c, t) = run(&args, dir);
        assert_eq!(c, 0, "{args:?}: {t}");
    }
}

fn edit(path: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

#[test]
fn sound_fits_pass_and_every_tampering_fails_with_its_own_message() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    setup(dir);
    let (c, t) = run(&["validate", "fits", "--data", "data"], dir);
    assert_eq!(c, 0, "{t}");
    assert!(t.contains("3 model file(s) hold"), "{t}");

    let pump = dir.join("fits/pump/v0001.json");
    let original = std::fs::read_to_string(&pump).unwrap();
    let restore = || std::fs::write(&pump, &original).unwrap();
    let cases: Vec<(&str, Box<dyn Fn()>, &str)> = vec![
        (
            "a NaN",
            Box::new(|| {
                std::fs::write(
                    &pump,
                    original.replacen("\"value\": ", "\"value\": NaN, \"was\": ", 1),
                )
                .unwrap()
            }),
            "line",
        ),
        (
            "a missing field",
            Box::new(|| {
                edit(&pump, |v| {
                    drop(v.as_object_mut().unwrap().remove("metrics"))
                })
            }),
            "missing field `metrics`",
        ),
        (
            "a newer schema",
            Box::new(|| edit(&pump, |v| v["schema_version"] = 7.into())),
            "newer than this sysid reads",
        ),
        (
            "a coefficient far outside its error",
            Box::new(|| {
                edit(&pump, |v| {
                    let p = &mut v["parameters"]["V_t"];
                    let x = p["value"].as_f64().unwrap() + 50.0 * p["stderr"].as_f64().unwrap();
                    p["value"] = x.into();
                })
            }),
            "refit moved V_t",
        ),
        (
            "an unphysical value",
            Box::new(|| edit(&pump, |v| v["parameters"]["bore1"]["value"] = (-3.0).into())),
            "outside its physical bounds",
        ),
    ];
    for (what, tamper, expect) in &cases {
        tamper();
        let (c, t) = run(&["validate", "fits", "--data", "data"], dir);
        assert_eq!(c, 1, "{what}: {t}");
        assert!(
            t.contains(expect) && t.contains("pump/v0001.json"),
            "{what}: expected `{expect}` in\n{t}"
        );
        restore();
    }

    // an edited data file: the model is stale
    let log = dir.join("data/transient/transient_01.csv");
    let mut text = std::fs::read_to_string(&log).unwrap();
    text.push('\n');
    std::fs::write(&log, text).unwrap();
    let (c, t) = run(&["validate", "fits"], dir);
    assert_eq!(c, 1, "{t}");
    assert!(t.contains("stale") && t.contains("transient_01.csv"), "{t}");
}

#[test]
fn limits_the_lab_sets_are_checked() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    setup(dir);
    std::fs::write(
        dir.join("limits.toml"),
        "[transient]\nmax_rmse_force_n = 0.001\n",
    )
    .unwrap();
    let (c, t) = run(&["validate", "fits", "--limits", "limits.toml"], dir);
    assert_eq!(c, 1, "{t}");
    assert!(t.contains("exceeds the limit"), "{t}");
    std::fs::write(dir.join("limits.toml"), "[transiant]\n").unwrap();
    let (c, t) = run(&["validate", "fits", "--limits", "limits.toml"], dir);
    assert_eq!(c, 2, "{t}");
    assert!(t.contains("transiant"), "{t}");
}

#[test]
fn a_model_file_in_another_kinds_folder_fails() {
    let tmp = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::create_dir_all(tmp.path().join("pump")).unwrap();
    std::fs::copy(
        root.join("fits/actuator/v0001.json"),
        tmp.path().join("pump/v0001.json"),
    )
    .unwrap();
    let out = crate::common::sysid()
        .arg("validate")
        .arg(tmp.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("kind actuator in a pump/ folder"), "{text}");
}
