//! `fit-* --effects NAME,...` takes the effect file's user effects beside the catalogue's
//! (issue 25 item 7), and `fit-* --json` lists every effect of the model it wrote in
//! `all_effects`, each marked `catalogue` or `user`, as the model file does.

use crate::common::{assert_exit, run_in};
use std::path::Path;

const DRIFT: &str = r#"
[effects.zero-drift]
kinds = ["pump"]
force = "r * t"
[effects.zero-drift.params]
r = { unit = "N/s", start = 0.0, min = -1.0, max = 1.0 }
"#;

/// The hidden drift of the load cell's zero, N/s (0.4 N by the end of a 200 s log).
const RATE: f64 = 0.002;

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn fit(dir: &Path, effects: &str) -> std::process::Output {
    let args = ["fit-pump", "set", "--effects", effects, "--out", "fits"];
    run_in(dir, &[&args[..], &["--json"]].concat())
}

/// The model file a `--json` result names, as written.
fn model_file(dir: &Path, fit: &serde_json::Value) -> serde_json::Value {
    let path = dir.join(fit["model_file"].as_str().unwrap());
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Pump logs with seal friction and a zero drift hidden, the drift declared in the data
/// set's effect file: `--effects seal-friction,zero-drift` fits both in one go, to the
/// noise floor with the drift's rate recovered; the model file holds the one in `effects`
/// and the other in `extra.user_effects`, and `all_effects` in the file and in `--json`
/// lists both, each with its source. `--effects zero-drift` alone gives a model of the
/// user effect only. A name in neither list is refused (exit 2) with both lists.
#[test]
fn effects_takes_user_names_and_json_lists_all_effects() {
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
            &format!("{RATE}*t"),
        ],
    );
    assert_exit(&out, 0, &[]);
    std::fs::write(dir.join("set/effects.toml"), DRIFT).unwrap();

    let both = json(&fit(dir, "seal-friction,zero-drift"));
    let m = model_file(dir, &both);
    assert_eq!(m["effects"], serde_json::json!(["seal-friction"]));
    let users: Vec<&str> = m["extra"]["user_effects"]
        .as_array()
        .expect("the user effect's record")
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(users, ["zero-drift"]);
    let listed = serde_json::json!([
        { "name": "seal-friction", "source": "catalogue" },
        { "name": "zero-drift", "source": "user", "file": "effects.toml" },
    ]);
    assert_eq!(m["all_effects"], listed);
    assert_eq!(both["all_effects"], listed, "--json's is the file's");
    assert_eq!(
        both["effects"],
        serde_json::json!(["seal-friction", "zero-drift"])
    );
    // both fitted, not only listed: the floor (as the two-step loop reaches it) and the rate
    let (r, f) = (
        both["rmse"]["force_n"].as_f64().unwrap(),
        both["noise_floor"]["force_n"].as_f64().unwrap(),
    );
    assert!(r <= 1.1 * f, "force {r} against the floor {f}");
    let rate = both["parameters"]["r"]["value"].as_f64().unwrap();
    assert!((rate - RATE).abs() < 0.1 * RATE, "r {rate}");
    assert!(both["parameters"]["F_c"]["value"].as_f64().unwrap() > 0.0);

    let user_only = json(&fit(dir, "zero-drift"));
    let m = model_file(dir, &user_only);
    assert_eq!(m["effects"], serde_json::json!([]));
    let listed = serde_json::json!([
        { "name": "zero-drift", "source": "user", "file": "effects.toml" },
    ]);
    assert_eq!(m["all_effects"], listed);
    assert_eq!(user_only["all_effects"], listed);
    assert!(user_only["parameters"].get("F_c").is_none());

    let out = fit(dir, "seal-friction,no-such-effect");
    assert_exit(
        &out,
        2,
        &[
            "--effects no-such-effect",
            "leak",
            "seal-friction",
            "effects.toml",
            "zero-drift",
        ],
    );
}
