//! Issue 25's one fit path: a user effect is fitted by the kind's own solver (the same
//! normal equations, bounds, covariance and intervals as a catalogue effect). Textbook
//! formulas converge from their declared starts; a parameter that cannot be fitted is
//! named before any solving (exit 2); a fit worse than its parent writes nothing; and
//! `diagnose` of a model that holds a user effect goes on to the next effect.

use crate::common::{assert_exit, run_in};
use std::path::Path;

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Pump logs at 2, 5 and 12 mm/s (20 Hz) with `term` hidden, the baseline fitted as
/// `fits/pump/v0001.json`, and `effects` written as the data set's effect file.
fn setup(dir: &Path, seed: &str, term: &str, effects: &str) {
    let out = run_in(
        dir,
        &[
            "synth",
            "set",
            "--kinds",
            "pump",
            "--instron-hz",
            "20",
            "--seed",
            seed,
            "--pump-speeds",
            "2,5,12",
            "--pump-start",
            "0,50,100",
            "--force-term",
            term,
        ],
    );
    assert_exit(&out, 0, &[]);
    std::fs::write(dir.join("set/effects.toml"), effects).unwrap();
    assert_exit(&run_in(dir, &["fit-pump", "set", "--out", "fits"]), 0, &[]);
}

fn add(dir: &Path, from: &str, effect: &str) -> std::process::Output {
    run_in(
        dir,
        &[
            "fit-pump",
            "set",
            "--from",
            from,
            "--add",
            effect,
            "--out",
            "fits",
            "--intervals",
            "covariance",
            "--json",
        ],
    )
}

const STRIBECK: &str = r#"
[effects.stribeck]
kinds = ["pump"]
force = "-(Fc + (Fs - Fc) * exp(-(v / vs)^2)) * sgn(v)"
[effects.stribeck.params]
Fc = { unit = "N", start = 0.5, min = 0.0, max = 20.0 }
Fs = { unit = "N", start = 1.0, min = 0.0, max = 20.0 }
vs = { unit = "mm/s", start = 1.0, min = 0.01, max = 100.0 }

[effects.expabs]
kinds = ["pump"]
force = "-(Fc + (Fs - Fc) * exp(-abs(v) / vs)) * sgn(v)"
[effects.expabs.params]
Fc = { unit = "N", start = 0.5, min = 0.0, max = 20.0 }
Fs = { unit = "N", start = 1.0, min = 0.0, max = 20.0 }
vs = { unit = "mm/s", start = 1.0, min = 0.01, max = 100.0 }

[effects.cancel]
kinds = ["pump"]
force = "-(Fc + (Fs - Fc)) * sgn(v)"
[effects.cancel.params]
Fc = { unit = "N", start = 0.5, min = 0.0, max = 20.0 }
Fs = { unit = "N", start = 1.0, min = 0.0, max = 20.0 }

[effects.together]
kinds = ["pump"]
force = "-(a + b) * sgn(v)"
[effects.together.params]
a = { unit = "N", start = 0.5, min = 0.0, max = 20.0 }
b = { unit = "N", start = 0.5, min = 0.0, max = 20.0 }
"#;

/// The issue's Stribeck friction: `F_c = 0.4 N`, `F_s = 1.6 N`, `v_s = 4 mm/s`.
const HIDDEN: &str = "-(0.4 + 1.2*exp(-(v/4)^2))*sgn(v)";

#[test]
fn the_textbook_stribeck_form_converges_from_its_declared_start() {
    for seed in ["1", "7"] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        setup(dir, seed, HIDDEN, STRIBECK);
        let fit = json(&add(dir, "fits/pump/v0001.json", "stribeck"));
        let (rmse, floor) = (&fit["rmse"], &fit["noise_floor"]);
        let (r, f) = (
            rmse["force_n"].as_f64().unwrap(),
            floor["force_n"].as_f64().unwrap(),
        );
        assert!(r <= 1.1 * f, "seed {seed}: force {r} against the floor {f}");
        let p = |n: &str| {
            fit["parameters"][n]["value"]
                .as_f64()
                .unwrap_or_else(|| panic!("{n} in {fit}"))
        };
        for (name, truth) in [("Fc", 0.4), ("Fs", 1.6), ("vs", 4.0)] {
            let v = p(name);
            assert!(
                (v - truth).abs() <= 0.05 * truth,
                "seed {seed}: {name} {v} against {truth}"
            );
        }
        // the other form converges to its own optimum, never above the parent's cost
        let parent: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("fits/pump/v0001.json")).unwrap())
                .unwrap();
        let out = add(dir, "fits/pump/v0001.json", "expabs");
        if out.status.success() {
            let m: serde_json::Value = serde_json::from_slice(
                &std::fs::read(
                    json(&out)["model_file"]
                        .as_str()
                        .map(|p| dir.join(p))
                        .unwrap(),
                )
                .unwrap(),
            )
            .unwrap();
            let (new, old) = (
                m["metrics"]["chi2"].as_f64().unwrap(),
                parent["metrics"]["chi2"].as_f64().unwrap(),
            );
            assert!(
                new < old,
                "seed {seed}: chi2 {new} against the parent's {old}"
            );
        } else {
            assert_exit(&out, 1, &["no model file was written"]);
        }
    }
}

/// The textbook form with a start so far below the data's `v_s` (0.05 mm/s, against
/// logs at 2 mm/s and up) that `F_s` and `v_s` do not change the model there.
const STRIBECK_FAR: &str = r#"
[effects.stribeck]
kinds = ["pump"]
force = "-(Fc + (Fs - Fc) * exp(-(v / vs)^2)) * sgn(v)"
[effects.stribeck.params]
Fc = { unit = "N", start = 0.5, min = 0.0, max = 20.0 }
Fs = { unit = "N", start = 1.0, min = 0.0, max = 20.0 }
vs = { unit = "mm/s", start = 0.05, min = 0.01, max = 100.0 }
"#;

/// Without a parent a user effect starts where the data put it, as a refit from a parent
/// does: the model without it is fitted first, and its parameters start from the linear
/// solve on that model's residuals over a grid of `v_s`. From the declared start alone
/// `F_s` and `v_s` change nothing, and the rank check refuses the fit.
#[test]
fn without_a_parent_a_user_effect_starts_from_the_data() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    setup(dir, "5", HIDDEN, STRIBECK_FAR);
    let fit = json(&run_in(
        dir,
        &[
            "fit-pump",
            "set",
            "--effects",
            "stribeck",
            "--out",
            "alone",
            "--intervals",
            "covariance",
            "--json",
        ],
    ));
    assert!(fit["parent"].is_null(), "{}", fit["parent"]);
    let (r, f) = (
        fit["rmse"]["force_n"].as_f64().unwrap(),
        fit["noise_floor"]["force_n"].as_f64().unwrap(),
    );
    assert!(r <= 1.1 * f, "force {r} against the floor {f}");
    // the same optimum as the refit from the baseline, to a small part of a standard error
    let refit = json(&add(dir, "fits/pump/v0001.json", "stribeck"));
    for (name, truth) in [("Fc", 0.4), ("Fs", 1.6), ("vs", 4.0)] {
        let p = &fit["parameters"][name];
        let (v, se) = (p["value"].as_f64().unwrap(), p["stderr"].as_f64().unwrap());
        let w = refit["parameters"][name]["value"].as_f64().unwrap();
        assert!(
            (v - truth).abs() <= 0.05 * truth,
            "{name} {v} against {truth}"
        );
        assert!(
            (v - w).abs() <= 0.05 * se,
            "{name} {v} against the refit's {w} (se {se})"
        );
    }
}

#[test]
fn a_parameter_that_cannot_be_fitted_is_named_before_solving() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    setup(dir, "3", HIDDEN, STRIBECK);
    let out = add(dir, "fits/pump/v0001.json", "cancel");
    assert_exit(&out, 2, &["`Fc` does not change the model"]);
    let out = add(dir, "fits/pump/v0001.json", "together");
    assert_exit(&out, 2, &["`a` and `b` change the model only together"]);
    assert!(
        !dir.join("fits/pump/v0002.json").exists(),
        "nothing is written"
    );
}

const DRIFT: &str = r#"
[effects.zero-drift]
kinds = ["pump"]
force = "r * t"
[effects.zero-drift.params]
r = { unit = "N/s", start = 0.0, min = -1.0, max = 1.0 }
"#;

/// Seal friction and a load-cell zero drift (+0.002 N/s) hidden: after `zero-drift` from
/// the effect file, diagnose of that model recommends `seal-friction`, and the two
/// together reach the floor.
#[test]
fn the_loop_goes_on_after_a_user_effect() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = run_in(
        dir,
        &[
            "synth",
            "set",
            "--kinds",
            "pump",
            "--instron-hz",
            "20",
            "--seed",
            "4",
            "--effects",
            "pump.seal-friction",
            "--force-term",
            "0.002*t",
        ],
    );
    assert_exit(&out, 0, &[]);
    std::fs::write(dir.join("set/effects.toml"), DRIFT).unwrap();
    assert_exit(&run_in(dir, &["fit-pump", "set", "--out", "fits"]), 0, &[]);
    let v2 = json(&add(dir, "fits/pump/v0001.json", "zero-drift"));
    let v2 = v2["model_file"].as_str().unwrap().to_string();
    let d = json(&run_in(dir, &["diagnose", &v2, "set", "--json"]));
    assert_eq!(d["recommended"], "seal-friction", "{}", d["verdict"]);
    let v3 = json(&add(dir, &v2, "seal-friction"));
    let (r, f) = (
        v3["rmse"]["force_n"].as_f64().unwrap(),
        v3["noise_floor"]["force_n"].as_f64().unwrap(),
    );
    assert!(r <= 1.1 * f, "force {r} against the floor {f}");
    let rate = v3["parameters"]["r"]["value"]
        .as_f64()
        .expect("the drift's rate is kept");
    assert!((rate - 0.002).abs() < 0.1 * 0.002, "r {rate}");
}

const TANH: &str = r#"
[effects.tanhf]
kinds = ["actuator"]
force = "-F * tanh(v / v0)"
[effects.tanhf.params]
F = { unit = "N", start = 0.5, min = 0.0, max = 20.0 }
v0 = { unit = "mm/s", start = 1.0, min = 0.01, max = 100.0 }
"#;

/// Friction `-0.8 tanh(v / 3 mm/s)` hidden in actuator logs at four speeds: `fit-actuator
/// --add` reaches the floor with both parameters inside their ranges (the old joint fit
/// ended with both on their bounds at 2.6x the floor), and `plan` on that model scores
/// tests positive, every standard error falling but none to zero.
#[test]
fn an_actuator_user_effect_fits_and_plans() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = run_in(
        dir,
        &[
            "synth",
            "a",
            "--kinds",
            "actuator",
            "--seed",
            "2",
            "--actuator-speeds",
            "2,5,12,3",
            "--force-term",
            "-0.8*tanh(v/3)",
        ],
    );
    assert_exit(&out, 0, &[]);
    std::fs::write(dir.join("a/effects.toml"), TANH).unwrap();
    let base = json(&run_in(dir, &["fit-actuator", "a", "--out", "f", "--json"]));
    let v1 = base["model_file"].as_str().unwrap().to_string();
    let fit = json(&run_in(
        dir,
        &[
            "fit-actuator",
            "a",
            "--from",
            &v1,
            "--add",
            "tanhf",
            "--out",
            "f",
            "--json",
        ],
    ));
    let (r, f) = (
        fit["rmse"]["force_n"].as_f64().unwrap(),
        fit["noise_floor"]["force_n"].as_f64().unwrap(),
    );
    assert!(r <= 1.1 * f, "force {r} against the floor {f}");
    for (name, truth) in [("F", 0.8), ("v0", 3.0)] {
        let v = fit["parameters"][name]["value"].as_f64().unwrap();
        assert!(
            (v - truth).abs() <= 0.05 * truth,
            "{name} {v} against {truth}"
        );
    }
    let v2 = fit["model_file"].as_str().unwrap().to_string();
    let plan = json(&run_in(dir, &["plan", &v2, "a", "--json"]));
    let best = &plan["candidates"][0];
    assert!(best["score"].as_f64().unwrap() > 0.0, "{best}");
    for (name, after) in best["stderr_after"].as_object().unwrap() {
        let (after, before) = (
            after.as_f64().unwrap(),
            best["stderr_before"][name].as_f64().unwrap(),
        );
        assert!(
            after > 0.0 && after <= before * (1.0 + 1e-9),
            "{name}: {before} -> {after}"
        );
    }
}

/// Stribeck friction seen at two speeds only (3 and 8 mm/s, logs that start in motion):
/// its three parameters cannot all be pinned. The fit still reaches the floor, names the
/// confounded set, and no interval reaches past the effect file's declared ranges.
#[test]
fn a_confounded_user_effect_is_named_and_kept_inside_its_ranges() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = run_in(
        dir,
        &[
            "synth",
            "set",
            "--kinds",
            "pump",
            "--seed",
            "9",
            "--pump-speeds",
            "3,8",
            "--pump-start",
            "20,120",
            "--pump-start-in-motion",
            "--force-term",
            "-(0.3 + 0.9*exp(-(v/5)^2))*sgn(v)",
        ],
    );
    assert_exit(&out, 0, &[]);
    std::fs::write(dir.join("set/effects.toml"), STRIBECK).unwrap();
    assert_exit(&run_in(dir, &["fit-pump", "set", "--out", "fits"]), 0, &[]);
    let fit = json(&run_in(
        dir,
        &[
            "fit-pump",
            "set",
            "--from",
            "fits/pump/v0001.json",
            "--add",
            "stribeck",
            "--out",
            "fits",
            "--json",
        ],
    ));
    let (r, f) = (
        fit["rmse"]["force_n"].as_f64().unwrap(),
        fit["noise_floor"]["force_n"].as_f64().unwrap(),
    );
    assert!(r <= 1.1 * f, "force {r} against the floor {f}");
    for (name, lo, hi) in [("Fc", 0.0, 20.0), ("Fs", 0.0, 20.0), ("vs", 0.01, 100.0)] {
        let iv = &fit["parameters"][name]["interval"];
        let (a, b) = (iv[0].as_f64().unwrap(), iv[1].as_f64().unwrap());
        assert!(
            a >= lo && b <= hi && a <= b,
            "{name}: [{a}, {b}] outside [{lo}, {hi}]"
        );
    }
    let named: Vec<String> = (fit["confounded"].as_array().unwrap().iter())
        .flat_map(|c| {
            c["parameters"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p.to_string())
        })
        .collect();
    assert!(
        named.iter().any(|p| p.contains("vs")),
        "confounded: {}",
        fit["confounded"]
    );
}
