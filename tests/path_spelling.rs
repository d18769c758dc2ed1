//! A model file keeps per-log values (the logs' start pressures, command instants) under
//! the paths the fit was given. Named otherwise later (`./d`, an absolute path), the logs
//! are the same logs: `compare` and `diagnose` must give the same figures.

use crate::common::{assert_ok, sysid};
use std::path::Path;

fn json(args: &[&str], cwd: &Path) -> serde_json::Value {
    let out = sysid().args(args).current_dir(cwd).output().unwrap();
    assert_ok(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn compare_and_diagnose_do_not_depend_on_how_the_data_path_is_spelled() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let synth = [
        "synth",
        "d",
        "--kinds",
        "actuator",
        "--seed",
        "7",
        "--effects",
        "seal-friction",
    ];
    assert_ok(&sysid().args(synth).current_dir(dir).output().unwrap());
    let fit = json(&["fit-actuator", "d", "--out", "f", "--json"], dir);
    let model = fit["model_file"].as_str().unwrap().to_string();
    let absolute = dir.join("d").display().to_string();
    let spellings = ["d", "./d", absolute.as_str()];
    let rmse: Vec<f64> = spellings
        .iter()
        .map(|d| {
            json(&["compare", &model, d, "--json"], dir)["overall"]["rmse_force_n"]
                .as_f64()
                .unwrap()
        })
        .collect();
    // before, `./d` fell back to each log's measured start pressure: 5 % more error
    for (s, r) in spellings.iter().zip(&rmse) {
        assert!(
            (r - rmse[0]).abs() <= 1e-12 * rmse[0],
            "compare on {s}: {r} against {}",
            rmse[0]
        );
    }
    let bic = |d: &str| {
        let v = json(&["diagnose", &model, d, "--json"], dir);
        let c = &v["candidates"][0];
        (
            c["effect"].as_str().unwrap().to_string(),
            c["delta_bic"].as_f64().unwrap(),
        )
    };
    let (a, b) = (bic("d"), bic(&absolute));
    assert_eq!(a.0, b.0);
    assert!(
        (a.1 - b.1).abs() <= 1e-6 * a.1.abs(),
        "diagnose: {a:?} against {b:?}"
    );
}
