//! `sysid plan` (issue 12): for actuator logs at one speed with seal and viscous friction,
//! which the fit cannot tell apart, plan proposes a test at a second speed; simulating that
//! test and refitting on the old and new logs separates F_c and c_v with the standard
//! errors plan predicted.

use crate::common::{assert_ok, sysid};
use std::path::Path;

/// The true friction: F_c = 1.5 N, c_v = 0.08 N*s/mm (0.4 N at the logs' 5 mm/s).
const EFFECTS: &str = "seal-friction=1.5,viscous-friction=0.08";
const F_C: f64 = 1.5;
const C_V: f64 = 0.08;

fn run(dir: &Path, args: &[&str]) -> String {
    let out = sysid().args(args).current_dir(dir).output().unwrap();
    assert_ok(&out);
    String::from_utf8(out.stdout).unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn param(model: &serde_json::Value, name: &str, field: &str) -> f64 {
    model["parameters"][name][field].as_f64().unwrap()
}

#[test]
fn one_speed_friction_gets_a_second_speed_that_separates_seal_from_viscous() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let synth = |out: &str, seed: &str, extra: &[&str]| {
        let mut a = vec!["synth", out, "--kinds", "actuator", "--effects", EFFECTS, "--seed", seed];
        a.extend_from_slice(extra);
        run(dir, &a);
    };
    // four logs at the default 5 mm/s
    synth("data", "41", &[]);
    let both = "seal-friction,viscous-friction";
    run(dir, &["fit-actuator", "data", "--effects", both, "--out", "fits"]);
    let before = json(&dir.join("fits/actuator/v0001.json"));
    let p = run(
        dir,
        &[
            "plan",
            "fits/actuator/v0001.json",
            "data",
            "--json",
            "--plan-out",
            "next.json",
        ],
    );
    let p: serde_json::Value = serde_json::from_str(&p).unwrap();
    let best = &p["candidates"][0];
    assert_eq!(best["test"]["kind"], "actuator", "{best}");
    let speed = best["test"]["speed_mm_s"].as_f64().unwrap();
    assert!((speed - 5.0).abs() > 1.0, "plan proposes the same speed: {best}");
    assert!(
        best["meaning"].as_str().unwrap().contains("F_c/c_v ambiguity is resolved"),
        "{best}"
    );

    // play the proposed test on the same rig, with new noise, and refit on old + new
    synth("next", "42", &["--plan", "next.json"]);
    for f in std::fs::read_dir(dir.join("next/instron/actuator")).unwrap() {
        let f = f.unwrap().path();
        let name = format!("next_{}", f.file_name().unwrap().to_string_lossy());
        std::fs::copy(&f, dir.join("data/instron/actuator").join(name)).unwrap();
    }
    run(dir, &["fit-actuator", "data", "--effects", both, "--out", "fits"]);
    let after = json(&dir.join("fits/actuator/v0002.json"));
    for (name, truth) in [("F_c", F_C), ("c_v", C_V)] {
        let predicted = best["stderr_after"][name].as_f64().unwrap();
        let got = param(&after, name, "stderr");
        let was = param(&before, name, "stderr");
        // the prediction is linear (Fisher information at the current model, whose values
        // are off by their one-speed errors) and the noise floors are estimates: +-30 %
        assert!(
            (got / predicted - 1.0).abs() < 0.3,
            "{name}: stderr {got} after the test, plan predicted {predicted} (was {was})"
        );
        assert!(got < 0.5 * was, "{name}: {was} -> {got} is no separation");
        let value = param(&after, name, "value");
        // the truth within 4 standard errors (a 1-in-15000 miss for a Gaussian estimate)
        assert!(
            (value - truth).abs() < 4.0 * got,
            "{name} = {value} +- {got}, truth {truth}"
        );
    }
}
