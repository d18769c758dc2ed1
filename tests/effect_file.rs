//! User-defined effects in a file (issue 9, parts 4 and 7): logs simulated with a force
//! term the catalogue does not hold (`synth --force-term`), found again through an
//! `effects.toml`, and the bad inputs of such a file.

use crate::common::{assert_exit, assert_ok, run_in};
use std::path::Path;

/// The issue's pressure-dependent seal friction, as an effect file declares it.
const EFFECTS: &str = r#"[effects.pressure-friction]
kinds = ["pump"]
force = "-(F0 + k_p * P_c) * sgn(v)"   # extra force, pump convention (compressive +), N
[effects.pressure-friction.params]
F0  = { unit = "N",     start = 0.5, min = 0.0,  max = 50.0 }
k_p = { unit = "N/kPa", start = 0.0, min = -1.0, max = 1.0 }
"#;

/// The hidden term: friction against the motion (v = dd/dt < 0 compressing, so
/// -sgn(v) > 0 adds to the compressive force), 0.8 N plus 0.01 N per kPa of chamber pressure.
const HIDDEN: &str = "-(0.8 + 0.01*P_c)*sgn(v)";

fn run(args: &[&str], cwd: &Path) -> std::process::Output {
    run_in(cwd, args)
}

fn json(args: &[&str], cwd: &Path) -> serde_json::Value {
    let out = run(args, cwd);
    assert_ok(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

fn synth(dir: &Path, seed: &str) {
    let out = run(
        &[
            "synth",
            "d",
            "--kinds",
            "pump",
            "--instron-hz",
            "20",
            "--seed",
            seed,
            "--force-term",
            HIDDEN,
        ],
        dir,
    );
    assert_ok(&out);
}

/// `FIT d --from V1 --add pressure-friction`: the model then holds the physics that made
/// the logs (white noise is left: within 1.2x the floor) and k_p is within 10 % of the
/// hidden 0.01 N/kPa; returns the fit's JSON. `what` names the case in messages.
fn add_pressure_friction(fit: &str, v1: &str, dir: &Path, what: &str) -> serde_json::Value {
    let args = [
        fit,
        "d",
        "--from",
        v1,
        "--add",
        "pressure-friction",
        "--out",
        "f",
        "--json",
    ];
    let user = json(&args, dir);
    assert_eq!(user["effects"], serde_json::json!(["pressure-friction"]));
    assert!(
        rmse_over_floor(&user) <= 1.2,
        "{what}: {:.2}x the floor",
        rmse_over_floor(&user)
    );
    let k_p = user["parameters"]["k_p"]["value"].as_f64().unwrap();
    assert!((k_p - 0.01).abs() <= 0.1 * 0.01, "{what}: k_p = {k_p}");
    user
}

fn rmse_over_floor(v: &serde_json::Value) -> f64 {
    v["rmse"]["force_n"].as_f64().unwrap() / v["noise_floor"]["force_n"].as_f64().unwrap()
}

#[test]
fn a_user_effect_in_effects_toml_brings_the_error_to_the_floor_and_recovers_k_p() {
    for seed in ["3", "8"] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        synth(dir, seed);
        let truth: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("d/truth.json")).unwrap())
                .unwrap();
        assert_eq!(truth["force_terms"][0], HIDDEN);
        let base = json(&["fit-pump", "d", "--out", "f", "--json"], dir);
        let v1 = base["model_file"].as_str().unwrap().to_string();
        // the catalogue's best guess leaves the pressure-dependent part (errors of 0.1-1 N
        // against a 0.05 N floor): well above 1.2x the floor
        let seal = json(
            &[
                "fit-pump",
                "d",
                "--from",
                &v1,
                "--add",
                "seal-friction",
                "--out",
                "f",
                "--json",
            ],
            dir,
        );
        assert!(
            rmse_over_floor(&seal) > 2.0,
            "seed {seed}: seal-friction already at {:.2}x",
            rmse_over_floor(&seal)
        );
        std::fs::write(dir.join("d/effects.toml"), EFFECTS).unwrap();
        let user = add_pressure_friction("fit-pump", &v1, dir, &format!("seed {seed}"));
        assert_eq!(user["parameters"]["k_p"]["unit"], "N/kPa");
        if seed == "3" {
            model_file_with_a_user_effect(dir, user["model_file"].as_str().unwrap());
        }
    }
}

/// (c) The model file works with validate --data, compare, report, history and export.
fn model_file_with_a_user_effect(dir: &Path, model: &str) {
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(model)).unwrap()).unwrap();
    let rec = &m["extra"]["user_effects"][0];
    assert_eq!(rec["force"], "-(F0 + k_p * P_c) * sgn(v)");
    assert_eq!(rec["file"], "effects.toml");
    assert_eq!(rec["sha256"].as_str().unwrap().len(), 64);
    std::fs::create_dir_all(dir.join("v/pump")).unwrap();
    std::fs::copy(dir.join(model), dir.join("v/pump/v0001.json")).unwrap();
    assert_ok(&run(&["validate", "v", "--data", "d"], dir));
    let cmp = json(&["compare", model, "d", "--json"], dir);
    assert!(cmp.is_object());
    assert_ok(&run(&["report", model, "--out", "rep"], dir));
    assert_ok(&run(&["history", "f/pump", "--out", "rep"], dir));
    // export writes the user effect into the code (tests/export/user.rs checks its values)
    assert_ok(&run(&["export", model, "--out", "ex"], dir));
    let c = std::fs::read_to_string(dir.join("ex/sysid_pump.c")).unwrap();
    assert!(c.contains("sysid_pump_user_pressure_friction_force"), "{c}");
    // an effect file edited since the fit is not silently refitted with
    std::fs::write(
        dir.join("d/effects.toml"),
        EFFECTS.replace("start = 0.5", "start = 0.6"),
    )
    .unwrap();
    assert_exit(
        &run(&["validate", "v", "--data", "d"], dir),
        1,
        &["effect file has changed"],
    );
}

/// The `diagnose --json` candidate called `name`.
fn candidate<'a>(d: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    d["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["effect"] == name)
        .unwrap_or_else(|| panic!("no candidate `{name}`: {d}"))
}

/// `diagnose` scores a user effect with the fit `fit-pump --add` runs, so the candidate
/// it recommends is the model the user then gets; and after seal friction, whose `F_c`
/// is the effect's `F0` again, it does not propose what `fit-pump` would refuse.
#[test]
fn diagnose_scores_a_user_effect_as_fit_pump_then_fits_it() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    synth(dir, "5");
    let base = json(&["fit-pump", "d", "--out", "f", "--json"], dir);
    let v1 = base["model_file"].as_str().unwrap().to_string();
    let seal = json(
        &[
            "fit-pump",
            "d",
            "--from",
            &v1,
            "--add",
            "seal-friction",
            "--out",
            "f",
            "--json",
        ],
        dir,
    );
    let v2 = seal["model_file"].as_str().unwrap().to_string();
    std::fs::write(dir.join("d/effects.toml"), EFFECTS).unwrap();
    let diag = json(&["diagnose", &v1, "d", "--json"], dir);
    assert_eq!(diag["recommended"], "pressure-friction", "{diag}");
    let c = candidate(&diag, "pressure-friction");
    let user = json(
        &[
            "fit-pump",
            "d",
            "--from",
            &v1,
            "--add",
            "pressure-friction",
            "--out",
            "f",
            "--json",
        ],
        dir,
    );
    // Both run the same joint fit from the same model and stop once a step moves each
    // parameter by under 5 % of its standard error, so they agree well inside one
    // standard error (the block descent diagnose ran before stopped at k_p = 0.0059
    // against 0.01, dozens of standard errors off).
    for p in ["F0", "k_p"] {
        let (a, b) = (
            c["parameters"][p]["value"].as_f64().unwrap(),
            user["parameters"][p]["value"].as_f64().unwrap(),
        );
        let se = user["parameters"][p]["stderr"].as_f64().unwrap();
        assert!(
            (a - b).abs() <= se,
            "{p}: diagnose {a}, fit-pump {b} +- {se}"
        );
    }
    // the same residual: the RMSE agrees to 1 % (a parameter moved by 1 stderr changes
    // chi^2 by about 1 in thousands of samples)
    let (a, b) = (
        c["rmse"]["force_n"].as_f64().unwrap(),
        user["rmse"]["force_n"].as_f64().unwrap(),
    );
    assert!(
        (a - b).abs() <= 0.01 * b,
        "RMSE: diagnose {a}, fit-pump {b}"
    );
    // after seal friction the candidate is not proposed, and says why
    let diag2 = json(&["diagnose", &v2, "d", "--json"], dir);
    assert_ne!(diag2["recommended"], "pressure-friction", "{diag2}");
    let c2 = candidate(&diag2, "pressure-friction");
    assert_eq!(c2["earns"], false, "{c2}");
    let why = c2["why_not"].as_str().unwrap();
    assert!(why.contains("F0") && why.contains("F_c"), "{why}");
    let refused = run(
        &[
            "fit-pump",
            "d",
            "--from",
            &v2,
            "--add",
            "pressure-friction",
            "--out",
            "f",
        ],
        dir,
    );
    assert_exit(&refused, 2, &[]);
}

/// The same friction hidden in actuator logs (pushing positive; the actuator extends, so
/// `-sgn(v)` is -1 while it moves and 0 at rest) and declared for both kinds: `fit-actuator
/// --add` fits it, `diagnose` recommends it with the same numbers, `validate` refits it.
#[test]
fn fit_actuator_adds_a_user_effect_and_diagnose_agrees() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = run(
        &[
            "synth",
            "d",
            "--kinds",
            "actuator",
            "--seed",
            "4",
            "--force-term",
            HIDDEN,
        ],
        dir,
    );
    assert_ok(&out);
    let both = EFFECTS.replace(r#"kinds = ["pump"]"#, r#"kinds = ["pump", "actuator"]"#);
    std::fs::write(dir.join("d/effects.toml"), both).unwrap();
    let base = json(&["fit-actuator", "d", "--out", "f", "--json"], dir);
    let v1 = base["model_file"].as_str().unwrap().to_string();
    assert!(
        rmse_over_floor(&base) > 2.0,
        "the baseline is already at {:.2}x the floor",
        rmse_over_floor(&base)
    );
    let user = add_pressure_friction("fit-actuator", &v1, dir, "actuator");
    let diag = json(&["diagnose", &v1, "d", "--json"], dir);
    assert_eq!(diag["recommended"], "pressure-friction", "{diag}");
    let c = candidate(&diag, "pressure-friction");
    for p in ["F0", "k_p"] {
        let (a, b) = (
            c["parameters"][p]["value"].as_f64().unwrap(),
            user["parameters"][p]["value"].as_f64().unwrap(),
        );
        let se = user["parameters"][p]["stderr"].as_f64().unwrap();
        assert!(
            (a - b).abs() <= se,
            "{p}: diagnose {a}, fit-actuator {b} +- {se}"
        );
    }
    let model = user["model_file"].as_str().unwrap();
    // compare predicts with the recorded term: the floor, where the baseline is > 2x
    let cmp = json(&["compare", model, "d", "--json"], dir);
    let ratio = cmp["overall"]["rmse_force_n"].as_f64().unwrap()
        / cmp["noise_floor_force_n"].as_f64().unwrap();
    assert!(ratio <= 1.2, "compare: {ratio:.2}x the floor");
    std::fs::create_dir_all(dir.join("v/actuator")).unwrap();
    std::fs::copy(dir.join(model), dir.join("v/actuator/v0001.json")).unwrap();
    assert_ok(&run(&["validate", "v", "--data", "d"], dir));
}

#[test]
fn each_bad_effect_file_exits_2_naming_file_effect_expression_and_position() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = run(
        &[
            "synth",
            "d",
            "--kinds",
            "pump",
            "--instron-hz",
            "10",
            "--seed",
            "2",
        ],
        dir,
    );
    assert_ok(&out);
    let cases = [
        (
            "unknown-variable",
            EFFECTS.replace("sgn(v)", "sgn(w)"),
            "pressure-friction",
            ":3:",
        ),
        (
            "undeclared",
            EFFECTS.replace("k_p * P_c", "k_q * P_c"),
            "pressure-friction",
            ":3:",
        ),
        (
            "syntax",
            EFFECTS.replace("-(F0", "-((F0"),
            "pressure-friction",
            ":3:",
        ),
        (
            "clash",
            EFFECTS.replace("pressure-friction", "seal-friction"),
            "seal-friction",
            ":1:",
        ),
    ];
    for (name, text, effect, line) in cases {
        let file = format!("{name}.toml");
        std::fs::write(dir.join(&file), text).unwrap();
        let out = run(
            &[
                "fit-pump",
                "d",
                "--effect-file",
                &file,
                "--add",
                effect,
                "--out",
                "f",
            ],
            dir,
        );
        assert_exit(&out, 2, &[&format!("{file}{line}"), effect, "force = \""]);
    }
}
