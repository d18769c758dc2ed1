//! Absolute-pressure logs end to end (issue 13): `synth --pressure-reference absolute`
//! writes them with an ambient other than 101.325 kPa, every fit lands on the same
//! parameters as on the gauge twin, and a `rig.toml` whose reference does not match its
//! logs is an error that names the key and the first logged value.

use crate::common::sysid;
use serde_json::Value;
use std::path::Path;

/// The same simulated rig written twice, gauge and absolute, in a high lab (94.2 kPa).
fn twins(dir: &Path) {
    for (name, reference) in [("gauge", "gauge"), ("absolute", "absolute")] {
        let out = sysid()
            .arg("synth")
            .arg(dir.join(name))
            .args(["--seed", "41", "--ambient", "94.2"])
            .args(["--pressure-reference", reference])
            .args(["--pump-target", "150", "--transient-pressures", "120,220"])
            .args(["--effects", "pump.seal-friction=1.1,actuator.dead-volume=7"])
            .output()
            .unwrap();
        crate::common::assert_ok(&out);
    }
}

fn fit(dir: &Path, cmd: &str, set: &str, effects: &str) -> std::process::Output {
    sysid()
        .args([cmd, set, "--json", "--effects", effects, "--out"])
        .arg(format!("fits-{set}"))
        .current_dir(dir)
        .output()
        .unwrap()
}

fn set_reference(rig: &Path, reference: &str) {
    let text = std::fs::read_to_string(rig).unwrap();
    let (from, to) = match reference {
        "gauge" => ("reference = \"absolute\"", "reference = \"gauge\""),
        _ => ("reference = \"gauge\"", "reference = \"absolute\""),
    };
    assert!(text.contains(from), "{text}");
    std::fs::write(rig, text.replace(from, to)).unwrap();
}

#[test]
fn absolute_logs_fit_like_their_gauge_twin_and_a_wrong_reference_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    twins(tmp.path());
    let rig = std::fs::read_to_string(tmp.path().join("absolute/rig.toml")).unwrap();
    assert!(
        rig.contains("reference = \"absolute\"") && rig.contains("94.2"),
        "{rig}"
    );
    // the logged tank pressure sits above the ambient, not near 0
    let (inspect, _) = {
        let out = sysid()
            .args(["inspect", "absolute/instron/pump", "--json"])
            .current_dir(tmp.path())
            .output()
            .unwrap();
        (serde_json::from_slice::<Value>(&out.stdout).unwrap(), out)
    };
    let first = inspect["files"][0]["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["quantity"] == "pressure")
        .unwrap()["first"]
        .as_f64()
        .unwrap();
    assert!((first - 94.2).abs() < 1.0, "first absolute reading {first}");

    for (cmd, effects) in [
        ("fit-pump", "seal-friction"),
        ("fit-actuator", "dead-volume"),
        ("fit-transient", ""),
    ] {
        let (g, a) = (
            fit(tmp.path(), cmd, "gauge", effects),
            fit(tmp.path(), cmd, "absolute", effects),
        );
        crate::common::assert_ok(&g);
        crate::common::assert_ok(&a);
        let (g, a): (Value, Value) = (
            serde_json::from_slice(&g.stdout).unwrap(),
            serde_json::from_slice(&a.stdout).unwrap(),
        );
        // the files differ only by P0 added to a channel written to 0.1 Pa: the same optimum
        for (name, p) in g["parameters"].as_object().unwrap() {
            let (vg, se) = (p["value"].as_f64().unwrap(), p["stderr"].as_f64().unwrap());
            let va = a["parameters"][name]["value"].as_f64().unwrap();
            assert!(
                (va - vg).abs() <= 0.01 * se + 1e-9 * vg.abs(),
                "{cmd} {name}: absolute {va} vs gauge {vg} (stderr {se})"
            );
        }
    }

    // each set read in the other reference is refused, naming the key and the reading
    for (set, wrong, is) in [
        ("absolute", "gauge", "absolute"),
        ("gauge", "absolute", "gauge"),
    ] {
        set_reference(&tmp.path().join(set).join("rig.toml"), wrong);
        for cmd in ["fit-pump", "fit-actuator", "fit-transient"] {
            let out = fit(tmp.path(), cmd, set, "");
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{cmd} on {set} read as {wrong}: {err}"
            );
            assert!(
                err.contains("rig.toml")
                    && err.contains(&format!("[pressure] reference = \"{wrong}\""))
                    && err.contains(&format!("the log is {is}"))
                    && err.contains("starts at"),
                "{cmd}: {err}"
            );
        }
    }
}
