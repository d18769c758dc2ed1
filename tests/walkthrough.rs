//! The README's loop on the shipped demo `data/`: fit, report, diagnose, add, history.
//! The demo set hides one effect in the pump logs and one in the transients (the command
//! in data/README.md says which); the walkthrough must find both, and nothing else.

use crate::common::sysid;
use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}

fn run_json(args: &[&str]) -> serde_json::Value {
    let out = sysid().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", String::from_utf8_lossy(&out.stdout)))
}

/// Fit the baseline, diagnose, add what is recommended, diagnose again; returns what was added.
fn walk(kind: &str, fits: &Path, reports: &Path) -> Vec<String> {
    let data = data();
    let data = data.to_str().unwrap();
    let fits_s = fits.to_str().unwrap();
    let fit = run_json(&[&format!("fit-{kind}"), data, "--out", fits_s, "--json"]);
    let mut model = fit["model_file"].as_str().unwrap().to_string();
    let mut added = vec![];
    for _round in 0..3 {
        let out = sysid()
            .args(["report", &model, "--out", reports.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "report {model}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let d = run_json(&["diagnose", &model, data, "--json"]);
        assert!(
            d["candidates"].is_array()
                && d["rmse"]["force_n"].is_number()
                && d["noise_floor"]["force_n"].is_number()
        );
        let Some(effect) = d["recommended"].as_str() else {
            break;
        };
        added.push(effect.to_string());
        let fit = run_json(&[
            &format!("fit-{kind}"),
            data,
            "--from",
            &model,
            "--add",
            effect,
            "--out",
            fits_s,
            "--json",
        ]);
        assert_eq!(fit["parent"].as_str(), Some(model.as_str()));
        // the error falls to the noise floor
        let (r, f) = (
            fit["rmse"]["force_n"].as_f64().unwrap(),
            fit["noise_floor"]["force_n"].as_f64().unwrap(),
        );
        assert!(
            r <= 1.2 * f,
            "{kind} + {effect}: RMSE {r} against noise floor {f}"
        );
        model = fit["model_file"].as_str().unwrap().to_string();
    }
    let h = run_json(&[
        "history",
        fits.join(kind).to_str().unwrap(),
        "--out",
        reports.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(h["versions"].as_array().unwrap().len(), added.len() + 1);
    added
}

#[test]
fn the_walkthrough_finds_the_two_hidden_effects_of_the_demo_data() {
    let tmp = tempfile::tempdir().unwrap();
    let (fits, reports) = (tmp.path().join("fits"), tmp.path().join("reports"));
    assert_eq!(walk("pump", &fits, &reports), vec!["seal-friction"]);
    assert_eq!(walk("transient", &fits, &reports), vec!["valve-delay"]);
    assert_eq!(walk("actuator", &fits, &reports), Vec::<String>::new());
    assert!(reports.join("index.html").is_file());
    assert!(reports.join("pump-history.svg").is_file());
}

/// The README's "One model of the whole rig" on the demo data: `fit-rig` with the effect
/// the demo hides in the pump, `diagnose` of it, whose verdict is the transient's own
/// pick (the kinds agree on the tank), the refit with it, and `validate` of both rig
/// files against the lab's limits. The README's former command, which also fitted
/// seal friction to the actuator (whose demo logs have none), exits 1 and writes nothing:
/// its `F_c` ended at -0.0004 N, outside the physical range; so does a refit adding it.
#[test]
fn the_rig_walkthrough_runs_clean_on_the_demo_data() {
    use crate::common::assert_exit;
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (data, fits) = (data(), tmp.path().join("fits"));
    let (data, fits_s) = (data.to_str().unwrap(), fits.to_str().unwrap());
    let both = "pump.seal-friction,actuator.seal-friction";
    let out = sysid()
        .args(["fit-rig", data, "--effects", both, "--out", fits_s])
        .output()
        .unwrap();
    assert_exit(&out, 1, &["actuator", "F_c", "actuator.seal-friction"]);
    assert!(!fits.join("rig").exists());
    let first = run_json(&[
        "fit-rig",
        data,
        "--effects",
        "pump.seal-friction",
        "--out",
        fits_s,
        "--json",
    ]);
    let v1 = first["model_file"].as_str().unwrap().to_string();
    let v_t = first["shared"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "V_t")
        .unwrap();
    assert_eq!(v_t["agree"], true, "{v_t}");
    // a refit adding it is refused alike, and writes nothing
    let out = sysid()
        .args([
            "fit-rig",
            data,
            "--from",
            &v1,
            "--add",
            "actuator.seal-friction",
            "--out",
            fits_s,
        ])
        .output()
        .unwrap();
    assert_exit(&out, 1, &["actuator", "F_c", "actuator.seal-friction"]);
    assert!(!fits.join("rig/v0002.json").exists());
    let d = run_json(&["diagnose", &v1, data, "--json"]);
    let effect = d["recommended"].as_str().unwrap_or_else(|| panic!("{d}"));
    assert_eq!(effect, "transient.valve-delay", "{}", d["verdict"]);
    let second = run_json(&[
        "fit-rig", data, "--from", &v1, "--add", effect, "--out", fits_s, "--json",
    ]);
    assert_eq!(second["parent"].as_str(), Some(v1.as_str()));
    let limits = root.join("fits/limits.toml");
    let out = sysid()
        .args(["validate", fits_s, "--limits", limits.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "validate {fits_s}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("2 model file(s) hold"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

/// The README's "Which test next" on the shipped fits and demo data: for every kind,
/// `plan --json` proposes tests of that kind whose standard errors can only fall (a test
/// adds information), and `synth --plan` plays the best one alone.
#[test]
fn the_readme_plans_the_next_test_of_every_kind() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = data();
    for (kind, model, criterion) in [
        ("actuator", "fits/actuator/v0001.json", "d-optimal"),
        ("transient", "fits/transient/v0002.json", "confounded"),
        ("pump", "fits/pump/v0002.json", "d-optimal"),
    ] {
        let next = tmp.path().join(format!("{kind}.json"));
        let p = run_json(&[
            "plan",
            root.join(model).to_str().unwrap(),
            data.to_str().unwrap(),
            "--criterion",
            criterion,
            "--json",
            "--plan-out",
            next.to_str().unwrap(),
        ]);
        let c = p["candidates"].as_array().unwrap();
        assert_eq!(c.len(), 3, "{kind}: {p}");
        for c in c {
            assert_eq!(c["test"]["kind"], kind, "{c}");
            assert!(c["score"].as_f64().unwrap().is_finite(), "{c}");
            assert!(c["meaning"].as_str().unwrap().starts_with("run "), "{c}");
            for (name, after) in c["stderr_after"].as_object().unwrap() {
                let before = c["stderr_before"][name].as_f64().unwrap();
                let after = after.as_f64().unwrap();
                assert!(
                    after > 0.0 && after <= before * (1.0 + 1e-9),
                    "{kind} {name}: {before} -> {after}"
                );
            }
        }
        let out = tmp.path().join(format!("{kind}-set"));
        let played = sysid()
            .args([
                "synth",
                out.to_str().unwrap(),
                "--plan",
                next.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            played.status.success(),
            "{}",
            String::from_utf8_lossy(&played.stderr)
        );
        let truth: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap())
                .unwrap();
        let logs = truth["logs"].as_array().unwrap();
        assert!(
            !logs.is_empty() && logs.iter().all(|l| l["kind"] == kind),
            "{kind}: {truth}"
        );
    }
}

/// The commands and the effect file of the README's "When the catalogue has no answer",
/// in order: `Ok(command words)` or `Err(toml text)`.
fn catalogue_has_no_answer_section() -> Vec<Result<Vec<String>, String>> {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let start = readme
        .find("## When the catalogue has no answer")
        .expect("the README section");
    let body = &readme[start..];
    let end = body[3..].find("\n## ").map_or(body.len(), |e| e + 3);
    let mut out = vec![];
    let mut toml = String::new();
    for line in body[..end].lines() {
        let Some(code) = line.strip_prefix("    ") else {
            // a block of text that is no command: the effect file when it opens with a
            // table header, else printed output, shown and not run
            if toml.starts_with('[') {
                out.push(Err(std::mem::take(&mut toml)));
            }
            toml.clear();
            continue;
        };
        if let Some(cmd) = code.strip_prefix("sysid ") {
            // a comment starts after two spaces; the words are shell words in double quotes
            let cmd = cmd.split("  #").next().unwrap();
            let mut words = vec![];
            for (i, part) in cmd.split('"').enumerate() {
                if i % 2 == 1 {
                    words.push(part.to_string());
                } else {
                    words.extend(part.split_whitespace().map(String::from));
                }
            }
            out.push(Ok(words));
        } else {
            toml.push_str(code);
            toml.push('\n');
        }
    }
    if toml.starts_with('[') {
        out.push(Err(toml));
    }
    out
}

#[test]
fn when_the_catalogue_has_no_answer_an_effect_file_brings_the_error_to_the_floor() {
    let tmp = tempfile::tempdir().unwrap();
    let at = |p: &str| p.replace("/tmp/", &format!("{}/", tmp.path().display()));
    let steps = catalogue_has_no_answer_section();
    assert!(
        steps.iter().any(|s| s.is_err()),
        "the section shows an effects.toml"
    );
    for step in steps {
        match step {
            Ok(words) => {
                let words: Vec<String> = words.iter().map(|w| at(w)).collect();
                let out = sysid().args(&words).output().unwrap();
                assert!(
                    out.status.success(),
                    "sysid {}: {}",
                    words.join(" "),
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            Err(toml) => std::fs::write(tmp.path().join("hidden/effects.toml"), toml).unwrap(),
        }
    }
    let model = |v: u32| -> serde_json::Value {
        let p = tmp.path().join(format!("hfits/pump/v{v:04}.json"));
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let ratio = |m: &serde_json::Value| {
        m["metrics"]["rmse"]["force_n"].as_f64().unwrap()
            / m["metrics"]["noise_floor"]["force_n"].as_f64().unwrap()
    };
    // what the section shows: after seal friction, the signature's top term is friction
    // that grows with pressure, k_p within 10 % of the hidden 0.01 N/kPa (the coefficient
    // is -k_p: sgn(v) is -1 while the pump compresses)
    let diag = sysid()
        .args([
            "diagnose",
            tmp.path().join("hfits/pump/v0002.json").to_str().unwrap(),
            tmp.path().join("hidden").to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    let diag: serde_json::Value = serde_json::from_slice(&diag.stdout).unwrap();
    let top = &diag["signature"]["terms"][0];
    assert_eq!(top["term"], "P_c*sgn(v)", "{}", diag["signature"]);
    let k = -top["coefficient"].as_f64().unwrap();
    assert!((k - 0.01).abs() <= 0.1 * 0.01, "k_p {k}");
    // what the section says: seal friction leaves several times the floor, the user
    // effect reaches it (white noise left: within 1.2x)
    let (seal, user) = (model(2), model(3));
    assert!(
        ratio(&seal) > 3.0,
        "v0002 at {:.2}x the floor",
        ratio(&seal)
    );
    assert!(
        ratio(&user) <= 1.2,
        "v0003 at {:.2}x the floor",
        ratio(&user)
    );
    assert_eq!(
        user["extra"]["user_effects"][0]["name"],
        "pressure-friction"
    );
}
