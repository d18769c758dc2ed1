//! States in effect files (issue 25, item 5): the issue's `slow-transducer`, a
//! first-order state that lags the model's tank pressure, written in a few lines of TOML.
//! On pump logs whose pressure sensor lags by 0.15 s (clean physics otherwise) it fits
//! `tau` to the catalogue's `sensor-lag` within its standard error, at the pressure floor;
//! and the errors of a bad state name the file, line and column.

use crate::common::{assert_exit, run_in};
use std::path::Path;

const SLOW: &str = r#"
[effects.slow-transducer]
kinds = ["pump", "actuator"]
states = { p_m = { rate = "(P_t - p_m) / tau", start = "P_t" } }
pressure = "p_m - P_t"        # the logged pressure is the lagged one
[effects.slow-transducer.params]
tau = { unit = "s", start = 0.05, min = 0.0005, max = 10.0 }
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

fn setup(dir: &Path, seed: &str) {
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
            "5,12",
            "--effects",
            "sensor-lag=0:0.15",
        ],
    );
    assert_exit(&out, 0, &[]);
    std::fs::write(dir.join("set/effects.toml"), SLOW).unwrap();
    assert_exit(&run_in(dir, &["fit-pump", "set", "--out", "fits"]), 0, &[]);
}

fn add(dir: &Path, effect: &str) -> serde_json::Value {
    json(&run_in(
        dir,
        &[
            "fit-pump",
            "set",
            "--from",
            "fits/pump/v0001.json",
            "--add",
            effect,
            "--out",
            "fits",
            "--intervals",
            "covariance",
            "--json",
        ],
    ))
}

#[test]
fn a_state_lag_fits_the_catalogue_lag_s_tau() {
    for seed in ["1", "4"] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        setup(dir, seed);
        let cat = add(dir, "sensor-lag");
        let user = add(dir, "slow-transducer");
        let p = |v: &serde_json::Value, n: &str| {
            let q = &v["parameters"][n];
            (q["value"].as_f64().unwrap(), q["stderr"].as_f64().unwrap())
        };
        let (tau_c, se_c) = p(&cat, "tau_P");
        let (tau_u, se_u) = p(&user, "tau");
        let ctx = format!("seed {seed}: sensor-lag {tau_c} ± {se_c}, state {tau_u} ± {se_u}");
        assert!((tau_u - tau_c).abs() <= se_u.max(se_c), "{ctx}");
        assert!((tau_u / 0.15 - 1.0).abs() < 0.1, "{ctx}");
        let (r, f) = (
            user["rmse"]["pressure_kpa"].as_f64().unwrap(),
            user["noise_floor"]["pressure_kpa"].as_f64().unwrap(),
        );
        assert!(r <= 1.05 * f, "{ctx}: pressure {r} against {f}");
    }
}

#[test]
fn a_bad_state_is_named_with_its_place() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    setup(dir, "2");
    let cases = [
        // a rate that reads an undeclared name
        (
            SLOW.replace("(P_t - p_m) / tau", "(P_t - q_m) / tau"),
            "`q_m`",
        ),
        // no start
        (SLOW.replace(", start = \"P_t\"", ""), "start"),
        // a state no term reads
        (
            SLOW.replace("pressure = \"p_m - P_t\"", "pressure = \"0 * tau\""),
            "state `p_m`",
        ),
        // a start that reads a state
        (SLOW.replace("start = \"P_t\"", "start = \"p_m\""), "`p_m`"),
    ];
    for (text, words) in cases {
        std::fs::write(dir.join("set/effects.toml"), &text).unwrap();
        let out = run_in(
            dir,
            &[
                "fit-pump",
                "set",
                "--from",
                "fits/pump/v0001.json",
                "--add",
                "slow-transducer",
            ],
        );
        assert_exit(&out, 2, &["effects.toml:", words]);
    }
}
