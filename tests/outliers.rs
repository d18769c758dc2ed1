//! Isolated glitches are named, not read as structure (issue 9, "Outliers named"): with
//! single-sample load glitches hidden in clean physics (`synth --spikes`), `diagnose`
//! recommends nothing, lists at least 90 % of the glitch lines as outliers, and says what
//! share of the excess they carry; on clean data it lists none.

use crate::common::sysid;
use serde_json::Value;
use std::path::Path;
use sysid::dataset::Kind;
use sysid::synth::defects::Defects;

fn run(dir: &Path, args: &[&str]) -> Value {
    let out = sysid().args(args).current_dir(dir).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or(Value::Null)
}

#[test]
fn glitches_hidden_in_clean_pump_logs_are_outliers_not_an_effect() {
    let tmp = tempfile::tempdir().unwrap();
    let (count, amplitude, seed) = (40, 2.5, 51u64);
    let spikes = format!("{count}:{amplitude}");
    run(
        tmp.path(),
        &[
            "synth",
            "set",
            "--kinds",
            "pump",
            "--seed",
            "51",
            "--pump-target",
            "150",
            "--spikes",
            &spikes,
        ],
    );
    run(tmp.path(), &["fit-pump", "set", "--out", "f", "--json"]);
    let d = run(
        tmp.path(),
        &["diagnose", "f/pump/v0001.json", "set", "--json"],
    );
    assert!(d["recommended"].is_null(), "{}", d["verdict"]);
    // the glitch rows, from the simulator's own seeded placement
    let defects = Defects {
        spikes: count,
        spike_n: amplitude,
        ..Default::default()
    };
    let listed: Vec<(String, u64)> = d["outliers"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|o| o["channel"] == "force")
        .map(|o| {
            (
                o["path"].as_str().unwrap().to_string(),
                o["line"].as_u64().unwrap(),
            )
        })
        .collect();
    let mut hidden = 0;
    let mut found = 0;
    for (index, name) in ["pump_01", "pump_02"].iter().enumerate() {
        let path = tmp.path().join(format!("set/instron/pump/{name}.csv"));
        let text = std::fs::read_to_string(&path).unwrap();
        let rows = text.lines().count();
        // Bluehill layout: 4 metadata lines, names, units; data from line 7
        let first_data_line = 7;
        for row in defects.spike_rows(seed, Kind::Pump, index, rows - (first_data_line - 1)) {
            hidden += 1;
            let line = (first_data_line + row) as u64;
            found += listed
                .iter()
                .any(|(p, l)| p.ends_with(&format!("{name}.csv")) && *l == line)
                as usize;
        }
    }
    assert_eq!(hidden, 2 * count);
    assert!(
        found * 10 >= hidden * 9,
        "{found} of {hidden} glitch lines listed"
    );
    // nothing else is: at most a few false ones
    assert!(
        listed.len() <= found + 3,
        "{} listed, {found} true",
        listed.len()
    );
    let share = d["outliers_share_of_excess"].as_f64().unwrap();
    assert!(
        share > 0.5,
        "the glitches carry most of the excess: {share}"
    );
    let verdict = d["verdict"].as_str().unwrap();
    assert!(
        verdict.contains("isolated outliers") && verdict.contains("of the excess"),
        "{verdict}"
    );
}

#[test]
fn clean_logs_have_no_outliers() {
    let tmp = tempfile::tempdir().unwrap();
    run(
        tmp.path(),
        &[
            "synth",
            "set",
            "--kinds",
            "pump,actuator",
            "--seed",
            "52",
            "--pump-target",
            "150",
        ],
    );
    for (cmd, kind) in [("fit-pump", "pump"), ("fit-actuator", "actuator")] {
        run(tmp.path(), &[cmd, "set", "--out", "f", "--json"]);
        let c = run(
            tmp.path(),
            &["compare", &format!("f/{kind}/v0001.json"), "set", "--json"],
        );
        let n = c["outliers"].as_array().unwrap().len();
        assert!(
            n <= 1,
            "{kind}: {n} outliers on clean data: {}",
            c["outliers"]
        );
    }
}

#[test]
fn a_huber_fit_sees_through_glitches() {
    let tmp = tempfile::tempdir().unwrap();
    let base = ["--kinds", "pump", "--seed", "53", "--pump-target", "150"];
    let mut clean = vec!["synth", "clean"];
    clean.extend(base);
    run(tmp.path(), &clean);
    let mut spiky = vec!["synth", "spiky", "--spikes", "40:4.0"];
    spiky.extend(base);
    run(tmp.path(), &spiky);
    let fit = |set: &str, loss: &str| {
        run(
            tmp.path(),
            &[
                "fit-pump",
                set,
                "--loss",
                loss,
                "--out",
                &format!("f-{set}-{loss}"),
                "--json",
            ],
        )
    };
    let (c, s, h) = (
        fit("clean", "squares"),
        fit("spiky", "squares"),
        fit("spiky", "huber"),
    );
    let p = |v: &Value, n: &str| {
        let q = &v["parameters"][n];
        (q["value"].as_f64().unwrap(), q["stderr"].as_f64().unwrap())
    };
    for name in ["V_t", "bore1", "bore2", "l1", "l2"] {
        let ((vc, sc), (vs, ss), (vh, sh)) = (p(&c, name), p(&s, name), p(&h, name));
        // the robust fit lands where the clean one does, within the clean fit's own errors
        assert!(
            (vh - vc).abs() < 3.0 * sc,
            "{name}: huber {vh} vs clean {vc} ± {sc} (squares {vs})"
        );
        // and its standard errors are the clean fit's, not inflated by the glitches
        assert!(
            sh < 0.8 * ss && sh < 1.5 * sc,
            "{name}: stderr huber {sh}, squares {ss}, clean {sc}"
        );
    }
    let mf: Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("f-spiky-huber/pump/v0001.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(mf["loss"], "huber");
    // validate refits with the recorded loss and finds the same optimum
    let out = sysid()
        .args(["validate", "f-spiky-huber", "--data", "spiky"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // an unknown loss is bad input
    let out = sysid()
        .args(["fit-pump", "clean", "--loss", "l3"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("huber"));
}
