//! Issue 25 item 7 for the valve transient: a user effect whose kinds hold `transient`
//! adds its force term to each transient log's reading and is fitted by the transient's
//! own solver. A drift that grows with the tank pressure, hidden in `synth`'s transient
//! logs, is found again to the noise floor with its coefficient inside the fit's own
//! error (itself checked against what the data can give); a parameter the transient
//! cannot see (it multiplies `v`, 0 on a held actuator) is named before any solving;
//! a `pressure` term or a variable the transient does not give (`P_c`, `stroke`) is
//! refused where the effect file says it. Every refusal exits 2.

use crate::common::{assert_exit, run_in};
use std::path::Path;

/// The hidden drift's coefficient, N/(kPa s): 7.5 N at the end of a 0.4 s log at 250 kPa,
/// so the baseline ends well above its noise floor.
const C_TRUE: f64 = 0.03;

/// The transient logs' design (synth's defaults): tank gauge pressures (kPa), sample
/// rate (Hz) and length (s).
const PRESSURES: [f64; 4] = [100.0, 150.0, 200.0, 250.0];
const SAMPLE_HZ: f64 = 5000.0;
const DURATION_S: f64 = 0.4;

const EFFECTS: &str = r#"
[effects.drift]
kinds = ["transient"]
force = "c * P_t * t"
[effects.drift.params]
c = { unit = "N/(kPa s)", start = 0.0, min = -0.1, max = 0.1 }

[effects.stuck]
kinds = ["transient"]
force = "b * t + c * v"
[effects.stuck.params]
b = { unit = "N/s", start = 0.0, min = -10.0, max = 10.0 }
c = { unit = "N s/mm", start = 0.5, min = -1.0, max = 1.0 }
"#;

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn force_over_floor(fit: &serde_json::Value) -> f64 {
    fit["rmse"]["force_n"].as_f64().unwrap() / fit["noise_floor"]["force_n"].as_f64().unwrap()
}

/// Transient logs with the drift hidden, `EFFECTS` as the data set's effect file, and
/// the baseline fitted as `fits/transient/v0001.json` (returned).
fn setup(dir: &Path, seed: &str) -> serde_json::Value {
    let term = format!("{C_TRUE} * P_t * t");
    let out = run_in(
        dir,
        &[
            "synth",
            "set",
            "--kinds",
            "transient",
            "--seed",
            seed,
            "--force-term",
            &term,
        ],
    );
    assert_exit(&out, 0, &[]);
    std::fs::write(dir.join("set/effects.toml"), EFFECTS).unwrap();
    json(&run_in(
        dir,
        &["fit-transient", "set", "--out", "fits", "--json"],
    ))
}

fn add(dir: &Path, effect: &str, more: &[&str]) -> std::process::Output {
    let mut args = vec![
        "fit-transient",
        "set",
        "--from",
        "fits/transient/v0001.json",
        "--add",
        effect,
        "--out",
        "fits",
        "--json",
    ];
    args.extend_from_slice(more);
    run_in(dir, &args)
}

/// The smallest standard error of `c` any fit of these logs can have: that of `c` alone,
/// every other parameter known, `sigma_F / sqrt(sum_i (P_t t_i)^2)` over every sample.
fn lone_stderr(sigma_f: f64) -> f64 {
    let n = (SAMPLE_HZ * DURATION_S).round() as usize;
    let info: f64 = PRESSURES
        .iter()
        .map(|p| {
            (0..=n)
                .map(|k| (p * k as f64 / SAMPLE_HZ).powi(2))
                .sum::<f64>()
        })
        .sum();
    sigma_f / info.sqrt()
}

#[test]
fn a_hidden_pressure_drift_is_found_again_to_the_floor_on_two_seeds() {
    for seed in ["1", "2"] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let base = setup(dir, seed);
        // the drift is there to find: the baseline cannot reach the floor without it
        assert!(
            force_over_floor(&base) > 1.5,
            "seed {seed}: the baseline is already at {:.3}x the floor",
            force_over_floor(&base)
        );
        let fit = json(&add(dir, "drift", &["--intervals", "covariance"]));
        assert!(
            force_over_floor(&fit) <= 1.1,
            "seed {seed}: force {:.3}x the floor with the drift",
            force_over_floor(&fit)
        );
        assert_eq!(fit["effects"], serde_json::json!(["drift"]), "{fit}");
        let c = &fit["parameters"]["c"];
        let (v, se) = (c["value"].as_f64().unwrap(), c["stderr"].as_f64().unwrap());
        // the fit's error is no smaller than the data allow for `c` alone (the model's
        // other parameters only add to it) and small enough to mean something
        let lone = lone_stderr(fit["noise_floor"]["force_n"].as_f64().unwrap());
        assert!(
            se >= lone && se <= 0.02 * C_TRUE,
            "seed {seed}: stderr of c {se:e}, the lone-parameter bound {lone:e}"
        );
        // white noise: 4 standard errors hold the truth but for 6e-5 of seeds
        assert!(
            (v - C_TRUE).abs() <= 4.0 * se,
            "seed {seed}: c = {v} +- {se}, hidden {C_TRUE}"
        );
        // the interval holds it too, inside the declared range
        let iv = c["interval"].as_array().unwrap();
        let (lo, hi) = (iv[0].as_f64().unwrap(), iv[1].as_f64().unwrap());
        assert!(lo > -0.1 && hi < 0.1 && lo < v && v < hi, "{iv:?}");

        // the model file marks the effect as a user one, beside the old fields
        let path = dir.join(fit["model_file"].as_str().unwrap());
        let file: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(
            file["all_effects"],
            serde_json::json!([{"name": "drift", "source": "user", "file": "effects.toml"}])
        );
        assert_eq!(file["effects"], serde_json::json!([]));
        assert_eq!(file["extra"]["user_effects"][0]["name"], "drift");
        // the model's prediction holds the term: compare scores it at the fit's RMSE,
        // and validate holds the file
        let cmp = run_in(dir, &["compare", path.to_str().unwrap(), "set", "--json"]);
        let cmp = json(&cmp);
        let rmse = fit["rmse"]["force_n"].as_f64().unwrap();
        let all = cmp["overall"]["rmse_force_n"].as_f64().unwrap();
        assert!(
            (all - rmse).abs() <= 1e-6 * rmse,
            "seed {seed}: compare {all} against the fit's {rmse}"
        );
        assert_exit(&run_in(dir, &["validate", "fits", "--data", "set"]), 0, &[]);
        // a file whose all_effects says otherwise than its older fields fails validate
        let mut edited = file.clone();
        edited["all_effects"][0]["source"] = "catalogue".into();
        std::fs::create_dir_all(dir.join("edited/transient")).unwrap();
        std::fs::write(
            dir.join("edited/transient/v0001.json"),
            serde_json::to_string_pretty(&edited).unwrap(),
        )
        .unwrap();
        assert_exit(
            &run_in(dir, &["validate", "edited", "--data", "set"]),
            1,
            &["all_effects lists drift (catalogue)", "drift (user)"],
        );
    }
}

#[test]
fn a_parameter_the_transient_cannot_see_is_named_before_solving() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    setup(dir, "3");
    // `v` is 0 on a held actuator: `c * v` is zero on every sample, whatever c
    let out = add(dir, "stuck", &[]);
    assert_exit(
        &out,
        2,
        &[
            "user effect `stuck`",
            "parameter `c`",
            "does not change the model",
        ],
    );
    assert!(
        !dir.join("fits/transient/v0002.json").exists(),
        "a model file was written"
    );
}

#[test]
fn a_pressure_term_or_a_variable_the_transient_does_not_give_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    setup(dir, "4");
    let cases = [
        (
            "pressure.toml",
            "[effects.gain]\nkinds = [\"transient\"]\nforce = \"c * t\"\npressure = \"c * P_t\"\n[effects.gain.params]\nc = { unit = \"\", start = 0.0, min = -1.0, max = 1.0 }\n",
            "gain",
            vec!["pressure.toml:4:12", "effect `gain`", "`force` term only"],
        ),
        (
            "chamber.toml",
            "[effects.chamber]\nkinds = [\"pump\", \"transient\"]\nforce = \"c * t * P_c\"\n[effects.chamber.params]\nc = { unit = \"N/(kPa s)\", start = 0.0, min = -1.0, max = 1.0 }\n",
            "chamber",
            vec!["chamber.toml:3:18", "effect `chamber`", "variable `P_c`"],
        ),
        (
            "stroke.toml",
            "[effects.strokes]\nkinds = [\"transient\"]\nforce = \"c * stroke + c * t\"\n[effects.strokes.params]\nc = { unit = \"N\", start = 0.0, min = -1.0, max = 1.0 }\n",
            "strokes",
            vec!["stroke.toml:3:14", "effect `strokes`", "variable `stroke`"],
        ),
    ];
    for (file, text, name, says) in cases {
        std::fs::write(dir.join(file), text).unwrap();
        let out = add(dir, name, &["--effect-file", file]);
        assert_exit(&out, 2, &says);
    }
    // the same formulas on a pump-only effect are the effect language's as before
    std::fs::write(
        dir.join("pump.toml"),
        "[effects.chamber]\nkinds = [\"pump\"]\nforce = \"c * t * P_c\"\n[effects.chamber.params]\nc = { unit = \"N/(kPa s)\", start = 0.0, min = -1.0, max = 1.0 }\n",
    )
    .unwrap();
    let out = add(dir, "chamber", &["--effect-file", "pump.toml"]);
    assert_exit(&out, 2, &["applies to pump logs, not transient"]);
    assert!(!dir.join("fits/transient/v0002.json").exists());
}
