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
