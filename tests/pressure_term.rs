//! A user effect on the tank-pressure channel (issue 9, part 4: `pressure = "..."`, kPa,
//! added to the measured tank pressure): logs simulated with a pressure transducer whose
//! zero creeps with time (`synth --pressure-term`), the drift written in `effects.toml`,
//! fitted by `fit-* --add`, and read back by `compare` and `validate` from the model file.

use crate::common::{assert_ok, sysid};
use std::path::Path;

/// The drift as a user writes it: one parameter, used by the pressure term only.
const EFFECTS: &str = r#"[effects.sensor-drift]
kinds = ["pump", "actuator"]
pressure = "c_t * t"   # the transducer's zero creeps as it warms, kPa
[effects.sensor-drift.params]
c_t = { unit = "kPa/s", start = 0.0, min = -1.0, max = 1.0 }
"#;

fn run(args: &[&str], cwd: &Path) -> std::process::Output {
    sysid().args(args).current_dir(cwd).output().unwrap()
}

fn json(args: &[&str], cwd: &Path) -> serde_json::Value {
    let out = run(args, cwd);
    assert_ok(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

fn pressure_over_floor(v: &serde_json::Value) -> f64 {
    v["rmse"]["pressure_kpa"].as_f64().unwrap() / v["noise_floor"]["pressure_kpa"].as_f64().unwrap()
}

/// Simulate `kind` logs with the drift `rate` kPa/s hidden, fit the baseline and then the
/// baseline plus `sensor-drift`; check what the issue asks of a user effect: the error
/// falls to the floor and the coefficient comes back.
fn drift_is_found(kind: &str, seed: &str, rate: f64, extra: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let hidden = format!("{rate}*t");
    let mut args = vec!["synth", "d", "--kinds", kind, "--seed", seed];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--pressure-term", &hidden]);
    assert_ok(&run(&args, dir));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("d/truth.json")).unwrap()).unwrap();
    assert_eq!(truth["pressure_terms"][0], hidden.as_str());
    std::fs::write(dir.join("d/effects.toml"), EFFECTS).unwrap();
    let fit = format!("fit-{kind}");
    let base = json(&[&fit, "d", "--out", "f", "--json"], dir);
    // the drift reaches rate x the log's length, several noise floors (0.15 kPa) by
    // the end: the baseline cannot follow it
    assert!(
        pressure_over_floor(&base) > 1.3,
        "{kind} seed {seed}: {base}"
    );
    let v1 = base["model_file"].as_str().unwrap();
    let add = json(
        &[
            &fit,
            "d",
            "--from",
            v1,
            "--add",
            "sensor-drift",
            "--out",
            "f",
            "--json",
        ],
        dir,
    );
    assert_eq!(add["effects"], serde_json::json!(["sensor-drift"]), "{add}");
    let c = &add["parameters"]["c_t"];
    let (value, stderr) = (c["value"].as_f64().unwrap(), c["stderr"].as_f64().unwrap());
    // recovered within 4 of its standard errors, and those are small: the drift is
    // measured over hundreds (pump) or thousands (actuator) of samples
    assert!(
        (value - rate).abs() <= 4.0 * stderr && stderr < 0.02 * rate,
        "{kind} seed {seed}: c_t = {value} +- {stderr}, truth {rate}"
    );
    // the issue's own bar for a user effect: within 1.2x the floor, on both channels
    assert!(
        pressure_over_floor(&add) <= 1.2,
        "{kind} seed {seed}: {add}"
    );
    let force =
        add["rmse"]["force_n"].as_f64().unwrap() / add["noise_floor"]["force_n"].as_f64().unwrap();
    assert!(force <= 1.2, "{kind} seed {seed}: {add}");
    // the model file records the formula; `compare` evaluates it again from there
    let v2 = add["model_file"].as_str().unwrap();
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(v2)).unwrap()).unwrap();
    let rec = &file["extra"]["user_effects"][0];
    assert_eq!(rec["pressure"], "c_t * t", "{rec}");
    assert!(rec.get("force").is_none(), "{rec}");
    let cmp = json(&["compare", v2, "d", "--json"], dir);
    let p = cmp["overall"]["rmse_pressure_kpa"].as_f64().unwrap();
    let fitted = add["rmse"]["pressure_kpa"].as_f64().unwrap();
    assert!(
        (p - fitted).abs() <= 1e-6 * fitted,
        "compare {p} against the fit's {fitted}"
    );
    let out = run(&["validate", "f", "--data", "d"], dir);
    assert_ok(&out);
}

#[test]
fn a_pressure_drift_in_effects_toml_is_fitted_on_pump_logs() {
    // a pump log runs about 550 s at these settings: 0.003 kPa/s ends near 1.6 kPa
    for seed in ["4", "9"] {
        drift_is_found("pump", seed, 0.003, &["--instron-hz", "20"]);
    }
}

#[test]
fn a_pressure_drift_in_effects_toml_is_fitted_on_actuator_logs() {
    // an actuator log runs about 24 s: 0.4 kPa/s ends near 10 kPa
    drift_is_found("actuator", "5", 0.4, &[]);
}

#[test]
fn a_bad_pressure_term_exits_2_naming_the_term_and_its_position() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    assert_ok(&run(
        &["synth", "d", "--kinds", "actuator", "--seed", "2"],
        dir,
    ));
    assert_ok(&run(&["fit-actuator", "d", "--out", "f"], dir));
    let cases = [
        // a syntax error in the pressure term: line 3, inside its quotes
        (
            EFFECTS.replace("c_t * t", "c_t * (t"),
            "effects.toml:3:",
            "pressure = \"c_t * (t\"",
        ),
        // neither term
        (
            EFFECTS.replace("pressure = \"c_t * t\"", ""),
            "effects.toml:1:",
            "neither a `force` nor a `pressure`",
        ),
        // a parameter neither term uses
        (
            EFFECTS.replace("c_t * t", "0.1 * t"),
            "effects.toml:5:",
            "does not use it",
        ),
    ];
    for (text, at, what) in cases {
        std::fs::write(dir.join("d/effects.toml"), &text).unwrap();
        let out = run(
            &[
                "fit-actuator",
                "d",
                "--from",
                "f/actuator/v0001.json",
                "--add",
                "sensor-drift",
                "--out",
                "f",
            ],
            dir,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(at) && err.contains(what) && err.contains("sensor-drift"),
            "{err}"
        );
    }
}
