//! One model of the whole rig (issue 27): `fit-rig` fits the pump, the actuator and the
//! transient of one data set jointly, the tank volume `V_t` once; `diagnose` of a rig
//! model compares the kinds and names the effect only one of them sees. Every data set is
//! `sysid synth` (V_t = 205 mL, bore 32.5 mm), several seeds.

use crate::common::{assert_exit, ok_in, run_in};
use serde_json::Value;
use std::path::Path;

const V_T: f64 = 205.0;

fn synth(dir: &Path, name: &str, effects: &str, seed: u64) {
    let seed = seed.to_string();
    let args = [
        "synth",
        name,
        "--effects",
        effects,
        "--seed",
        &seed,
        "--rig",
        "V_t=205",
    ];
    ok_in(&args, dir);
}

fn json(args: &[&str], dir: &Path) -> Value {
    serde_json::from_str(&ok_in(args, dir)).unwrap()
}

/// Every kind's force (and pressure, where it has one) at most `x` times its floor, all
/// three kinds fitted.
fn at_floor(fit: &Value, x: f64, ctx: &str) {
    let rmse = fit["rmse"].as_object().unwrap();
    assert_eq!(rmse.len(), 3, "{ctx}: {rmse:?}");
    at_floor_of(fit, x, ctx);
}

fn shared<'a>(fit: &'a Value, name: &str) -> &'a Value {
    fit["shared"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == name)
        .unwrap_or_else(|| panic!("no shared {name} in {}", fit["shared"]))
}

/// A clean rig with seal friction in the pump and in the actuator: the joint `V_t` lies
/// within 3 of its standard errors of the truth (measured: -0.5, -1.7 and -1.6 standard
/// errors over seeds 1-3), every kind is at its floor, the kinds agree, and the joint
/// standard error is no larger than the best single kind's (the two kinds' information
/// adds).
#[test]
fn a_clean_rig_gives_one_tank_volume_at_every_floor() {
    let dir = tempfile::tempdir().unwrap();
    for seed in 1..=3 {
        let name = format!("clean{seed}");
        synth(dir.path(), &name, "seal-friction", seed);
        let fit = json(
            &[
                "fit-rig",
                &name,
                "--effects",
                "pump.seal-friction,actuator.seal-friction",
                "--json",
            ],
            dir.path(),
        );
        let ctx = format!("seed {seed}");
        let v = &fit["parameters"]["V_t"];
        let (value, se) = (v["value"].as_f64().unwrap(), v["stderr"].as_f64().unwrap());
        assert!((value - V_T).abs() <= 3.0 * se, "{ctx}: V_t {value} ± {se}");
        at_floor(&fit, 1.1, &ctx);
        let s = shared(&fit, "V_t");
        assert_eq!(s["agree"], true, "{ctx}: {s}");
        let best = ["pump", "actuator"]
            .iter()
            .map(|k| s["alone"][k]["stderr"].as_f64().unwrap())
            .fold(f64::INFINITY, f64::min);
        assert!(
            se <= best * (1.0 + 1e-9),
            "{ctx}: joint {se} against the best alone {best}"
        );
        assert!(
            fit["parameters"]["pump.F_c"]["value"].as_f64().is_some(),
            "{ctx}: {}",
            fit["parameters"]
        );
        assert!(fit["model_file"]
            .as_str()
            .unwrap()
            .ends_with(&format!("rig/v{seed:04}.json")));
    }
}

/// An 8 mL dead volume between the valve and the actuator, which only the actuator logs
/// see: the kinds disagree on `V_t`, `diagnose` says so in words and recommends
/// `actuator.dead-volume`, and with it added `V_t` is within 0.1 % and `V_d` within 5 %,
/// every kind at its floor.
#[test]
fn a_volume_only_the_actuator_sees_is_found_by_comparing_the_kinds() {
    let dir = tempfile::tempdir().unwrap();
    for seed in [2, 3] {
        let name = format!("hose{seed}");
        let out = format!("fits{seed}");
        synth(
            dir.path(),
            &name,
            "seal-friction,actuator.dead-volume=8",
            seed,
        );
        let base = json(
            &[
                "fit-rig",
                &name,
                "--effects",
                "pump.seal-friction,actuator.seal-friction",
                "--out",
                &out,
                "--json",
            ],
            dir.path(),
        );
        let ctx = format!("seed {seed}");
        assert_eq!(
            shared(&base, "V_t")["agree"],
            false,
            "{ctx}: {}",
            base["shared"]
        );
        let model = base["model_file"].as_str().unwrap().to_string();
        let d = json(&["diagnose", &model, &name, "--json"], dir.path());
        assert_eq!(
            d["recommended"], "actuator.dead-volume",
            "{ctx}: {}",
            d["verdict"]
        );
        let said = d["disagreements"][0]["sentence"].as_str().unwrap();
        assert!(
            said.contains("the actuator's logs see") && said.contains("more gas than the pump's"),
            "{ctx}: {said}"
        );
        let after = json(
            &[
                "fit-rig",
                &name,
                "--from",
                &model,
                "--add",
                "actuator.dead-volume",
                "--out",
                &out,
                "--json",
            ],
            dir.path(),
        );
        let p = &after["parameters"];
        let (v, vd) = (
            p["V_t"]["value"].as_f64().unwrap(),
            p["actuator.V_d"]["value"].as_f64().unwrap(),
        );
        assert!((v - V_T).abs() <= 1e-3 * V_T, "{ctx}: V_t {v}");
        assert!((vd - 8.0).abs() <= 0.05 * 8.0, "{ctx}: V_d {vd}");
        at_floor(&after, 1.1, &ctx);
        assert_eq!(
            shared(&after, "V_t")["agree"],
            true,
            "{ctx}: {}",
            after["shared"]
        );
        assert_eq!(after["parent"], model, "{ctx}");
        let v = run_in(dir.path(), &["validate", &out]);
        assert_exit(&v, 1, &["the kinds disagree on V_t"]);
    }
}

/// A rig's effects are `KIND.NAME`: a bare name, an unknown kind or an effect of another
/// kind is refused with exit 2 and what to write instead.
#[test]
fn rig_effects_are_named_by_kind() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), "set", "seal-friction", 1);
    let cases: [(&str, &[&str]); 3] = [
        ("seal-friction", &["KIND.NAME", "pump.seal-friction"]),
        ("tank.leak", &["unknown kind `tank`"]),
        (
            "transient.seal-friction",
            &["does not apply to transient logs"],
        ),
    ];
    for (effects, says) in cases {
        let out = run_in(dir.path(), &["fit-rig", "set", "--effects", effects]);
        assert_exit(&out, 2, says);
    }
    assert!(
        !dir.path().join("fits/rig").exists(),
        "nothing written on a refusal"
    );
}

/// One tank-pressure transducer for every kind (`[sensors] pressure = "shared"`), 2 kPa
/// off: its offset is one parameter of the joint fit, the same in both kinds' models,
/// within 3 standard errors of the truth; without the line each kind keeps its own.
#[test]
fn a_shared_transducer_has_one_offset() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), "set", "seal-friction,load-cell-offset=0.5:2", 4);
    let effects =
        "pump.seal-friction,actuator.seal-friction,pump.load-cell-offset,actuator.load-cell-offset";
    let apart = json(
        &["fit-rig", "set", "--effects", effects, "--json"],
        dir.path(),
    );
    assert!(
        apart["parameters"]["pump.P_off"].is_object(),
        "{}",
        apart["parameters"]
    );
    let rig = dir.path().join("set/rig.toml");
    let text = std::fs::read_to_string(&rig).unwrap();
    std::fs::write(&rig, format!("{text}\n[sensors]\npressure = \"shared\"\n")).unwrap();
    let fit = json(
        &["fit-rig", "set", "--effects", effects, "--json"],
        dir.path(),
    );
    let p = &fit["parameters"]["P_off"];
    let (v, se) = (p["value"].as_f64().unwrap(), p["stderr"].as_f64().unwrap());
    assert!((v - 2.0).abs() <= 3.0 * se, "P_off {v} ± {se}");
    assert!(
        fit["parameters"]["pump.P_off"].is_null(),
        "{}",
        fit["parameters"]
    );
    let s = shared(&fit, "P_off");
    assert_eq!(s["alone"].as_object().unwrap().len(), 2, "{s}");
    let file: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join(fit["model_file"].as_str().unwrap())).unwrap(),
    )
    .unwrap();
    let (a, b) = (
        file["models"]["pump"]["parameters"]["P_off"]["value"]
            .as_f64()
            .unwrap(),
        file["models"]["actuator"]["parameters"]["P_off"]["value"]
            .as_f64()
            .unwrap(),
    );
    assert!(
        (a - b).abs() <= 1e-9 * a.abs().max(1e-9),
        "pump {a}, actuator {b}"
    );
    std::fs::write(&rig, format!("{text}\n[sensors]\npressure = \"one\"\n")).unwrap();
    let bad = run_in(dir.path(), &["fit-rig", "set", "--effects", effects]);
    assert_exit(&bad, 2, &["sensors.pressure", "\"separate\" or \"shared\""]);
}

const DRIFT: &str = r#"
[effects.zero-drift]
kinds = ["pump", "actuator"]
force = "r * t"
[effects.zero-drift.params]
r = { unit = "N/s", start = 0.0, min = -1.0, max = 1.0 }
"#;

/// A load-cell zero drift of +0.002 N/s hidden in every kind's logs, written in the
/// effect file: `KIND.zero-drift` joins the rig fit as a catalogue effect does, each
/// kind's `r` recovered (within 10 % and 3 standard errors) and the pump and the actuator
/// at their floors; an unknown name lists the user effects too.
#[test]
fn user_effects_join_the_rig_by_kind() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "synth",
        "set",
        "--effects",
        "seal-friction",
        "--seed",
        "5",
        "--rig",
        "V_t=205",
        "--force-term",
        "0.002*t",
    ];
    ok_in(&args, dir.path());
    std::fs::write(dir.path().join("set/effects.toml"), DRIFT).unwrap();
    let effects = "pump.seal-friction,actuator.seal-friction,pump.zero-drift,actuator.zero-drift";
    let fit = json(
        &["fit-rig", "set", "--effects", effects, "--json"],
        dir.path(),
    );
    for kind in ["pump", "actuator"] {
        let r = &fit["parameters"][format!("{kind}.r")];
        let (v, se) = (r["value"].as_f64().unwrap(), r["stderr"].as_f64().unwrap());
        assert!(
            (v - 0.002).abs() <= (0.1 * 0.002f64).max(3.0 * se),
            "{kind}: r {v} ± {se}"
        );
        let (a, b) = (
            fit["rmse"][kind]["force_n"].as_f64().unwrap(),
            fit["noise_floor"][kind]["force_n"].as_f64().unwrap(),
        );
        assert!(a <= 1.1 * b, "{kind}: force {a} against {b}");
    }
    let bad = run_in(
        dir.path(),
        &["fit-rig", "set", "--effects", "pump.zero-drfit"],
    );
    assert_exit(
        &bad,
        2,
        &[
            "unknown effect `zero-drfit`",
            "user effects are: zero-drift",
        ],
    );
}

/// A data set of one kind, or of the actuator and the transient only, fits as a rig too:
/// each kind alone, nothing shared where no two kinds measure the same parameter.
#[test]
fn a_rig_of_fewer_kinds_fits_what_it_holds() {
    let dir = tempfile::tempdir().unwrap();
    for (name, kinds, effects, models, shared) in [
        ("p", "pump", "pump.seal-friction", vec!["pump"], vec![]),
        (
            "at",
            "actuator,transient",
            "actuator.seal-friction",
            vec!["actuator", "transient"],
            vec!["bore"],
        ),
    ] {
        ok_in(
            &[
                "synth",
                name,
                "--kinds",
                kinds,
                "--effects",
                "seal-friction",
                "--seed",
                "6",
            ],
            dir.path(),
        );
        let fit = json(
            &[
                "fit-rig",
                name,
                "--effects",
                effects,
                "--out",
                name,
                "--json",
            ],
            dir.path(),
        );
        let got: Vec<&String> = fit["rmse"].as_object().unwrap().keys().collect();
        assert_eq!(got, models, "{name}");
        let names: Vec<&str> = fit["shared"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, shared, "{name}");
        at_floor_of(&fit, 1.1, name);
    }
}

/// Each kind the fit holds at most `x` times its floor, force and pressure.
fn at_floor_of(fit: &Value, x: f64, ctx: &str) {
    for (kind, r) in fit["rmse"].as_object().unwrap() {
        let f = &fit["noise_floor"][kind];
        for ch in ["force_n", "pressure_kpa"] {
            if let (Some(a), Some(b)) = (r[ch].as_f64(), f[ch].as_f64()) {
                assert!(a <= x * b, "{ctx}: {kind} {ch} {a} against a floor of {b}");
            }
        }
    }
}

/// The rig model files written in `dir/OUT/rig`, by name.
fn rig_versions(dir: &Path, out: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir.join(out).join("rig"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Nothing worse than its parent is written (issue 25 item 4, for rig refits), and the
/// refusal exits 1 saying what happened and what to try. The pump's logs hold a force
/// of +0.5 N along the motion (`+0.5 sgn(v)` in the pump's convention, the opposite of
/// friction, 10x the force noise):
/// - `--add pump.seal-friction` fits `F_c` to about -0.5 N, beyond its lower bound of 0,
///   where the parent had no `F_c`;
/// - a parent whose recorded `chi^2` is 1 % below the optimum of its own model on its own
///   data cannot be matched by a refit of that model (the refit starts at that optimum
///   and the solver stops within 1e-8 of it), so the refit ends worse than it.
///
/// A refit of the same model from the true parent reaches its cost and is written.
#[test]
fn a_rig_refit_worse_than_its_parent_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(
        &[
            "synth",
            "set",
            "--kinds",
            "pump",
            "--seed",
            "7",
            "--pump-speeds",
            "10",
            "--pump-start",
            "0",
            "--force-term",
            "0.5*sgn(v)",
        ],
        d,
    );
    ok_in(&["fit-rig", "set"], d);
    let parent = "fits/rig/v0001.json";
    let on_bound = run_in(
        d,
        &[
            "fit-rig",
            "set",
            "--from",
            parent,
            "--add",
            "pump.seal-friction",
        ],
    );
    assert_exit(
        &on_bound,
        1,
        &[
            "the pump's parameter `F_c` (of pump.seal-friction) ended on a bound",
            "no model file was written",
            "sysid diagnose fits/rig/v0001.json",
        ],
    );
    assert_eq!(rig_versions(d, "fits"), ["v0001.json"]);

    // the parent's pump said to reach 1 % less than its optimum
    let text = std::fs::read_to_string(d.join(parent)).unwrap();
    let mut low: Value = serde_json::from_str(&text).unwrap();
    let chi2 = &mut low["models"]["pump"]["metrics"]["chi2"];
    *chi2 = serde_json::json!(chi2.as_f64().unwrap() * 0.99);
    std::fs::write(d.join("low.json"), low.to_string()).unwrap();
    let costlier = run_in(d, &["fit-rig", "set", "--from", "low.json"]);
    assert_exit(
        &costlier,
        1,
        &[
            "the pump's fit of the rig refit ends worse than in its parent low.json",
            "no model file was written",
            "`sysid fit-rig DATA` (no --from)",
        ],
    );
    assert_eq!(rig_versions(d, "fits"), ["v0001.json"]);

    let good = json(&["fit-rig", "set", "--from", parent, "--json"], d);
    assert_eq!(good["parent"], parent);
    assert_eq!(rig_versions(d, "fits"), ["v0001.json", "v0002.json"]);
}

/// A small data set of every kind: one pump log, two actuator logs, the transient's
/// default steps.
fn small_set(dir: &Path, name: &str, effects: &str, seed: u64) {
    let seed = seed.to_string();
    ok_in(
        &[
            "synth",
            name,
            "--effects",
            effects,
            "--seed",
            &seed,
            "--pump-speeds",
            "10",
            "--pump-start",
            "0",
            "--actuator-pressures",
            "100,200",
        ],
        dir,
    );
}

/// `plan` of a rig model whole: each kind's plan as `plan RIG#KIND` gives it (which still
/// works), under `kinds`; for `V_t` the kind named under `shared` is the one with the
/// smallest `se_after / se_before` over every candidate of the pump's and the actuator's
/// own plans, each kind's `se_before` being the joint fit's standard error the rig file
/// records, and a test only adds information (`se_after < se_before`). `bore` has only
/// the actuator to tighten it: the transient's model does not hold it.
#[test]
fn a_rig_is_planned_kind_by_kind_and_for_what_the_kinds_share() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_set(d, "set", "seal-friction", 8);
    let fit = json(
        &[
            "fit-rig",
            "set",
            "--effects",
            "pump.seal-friction,actuator.seal-friction",
            "--json",
        ],
        d,
    );
    let rig = fit["model_file"].as_str().unwrap();
    let all = ["--top", "1000", "--json"];
    let whole = json(&[&["plan", rig][..], &all].concat(), d);
    let mut best = (f64::INFINITY, String::new());
    for kind in ["pump", "actuator", "transient"] {
        let one = json(&[&["plan", &format!("{rig}#{kind}")][..], &all].concat(), d);
        let mine = &whole["kinds"][kind];
        assert_eq!(mine["candidates"], one["candidates"], "{kind}");
        assert_eq!(mine["model_file"], format!("{rig}#{kind}"));
        for c in one["candidates"].as_array().unwrap() {
            let Some(after) = c["stderr_after"]["V_t"].as_f64() else {
                continue;
            };
            let before = c["stderr_before"]["V_t"].as_f64().unwrap();
            let joint = fit["parameters"]["V_t"]["stderr"].as_f64().unwrap();
            assert!(
                (before - joint).abs() <= 1e-9 * joint,
                "{kind}: {before} {joint}"
            );
            assert!(after < before, "{kind}: {after} against {before}");
            if after / before < best.0 {
                best = (after / before, kind.to_string());
            }
        }
    }
    let shared = |name: &str| {
        whole["shared"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == name)
            .unwrap_or_else(|| panic!("{}", whole["shared"]))
            .clone()
    };
    let v = shared("V_t");
    assert_eq!(v["tightened_by"], best.1.as_str(), "{v}");
    let t = &v["by_kind"][best.1.as_str()];
    let ratio = t["stderr_after"].as_f64().unwrap() / t["stderr_before"].as_f64().unwrap();
    assert!(
        (ratio - best.0).abs() <= 1e-12,
        "{ratio} against {}",
        best.0
    );
    let bore = shared("bore");
    assert_eq!(bore["tightened_by"], "actuator", "{bore}");
    assert!(bore["by_kind"]["transient"].is_null(), "{bore}");
    let text = ok_in(&["plan", rig, "--top", "1"], d);
    assert!(
        text.contains(&format!(
            "V_t (mL): the {}'s next test tightens it most",
            best.1
        )) && text.contains("the transient's model does not hold it"),
        "{text}"
    );
}

/// `history fits/rig --data D` evaluates every version's kinds on `D`, as a kind's
/// history does: on the data set fitted, each kind's RMSE there is its recorded one
/// (within 1e-9 relative: the same model on the same samples). The actuator's recorded
/// RMSE is over the samples its fit scores, the force from each valve edge on, while
/// its evaluation holds the `closed` samples before the edge too: so `compare`'s
/// regimes less `closed`, pooled, give the recorded figure, and with `closed` the
/// history's (both within 1e-9; the two differ by about 0.1 %); on
/// another seed with an 8 mL hose before the actuator, the pump stays within 1.1x its
/// floor and the actuator, whose logs see the hose, is over 10x its floor (measured:
/// 1.01x and 65x); on a data set holding the transient's logs alone, only the transient
/// is evaluated.
#[test]
fn a_rig_history_evaluates_every_version_on_data() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    small_set(d, "set", "seal-friction", 9);
    small_set(d, "hose", "seal-friction,actuator.dead-volume=8", 10);
    ok_in(
        &["synth", "steps", "--kinds", "transient", "--seed", "11"],
        d,
    );
    let effects = "pump.seal-friction,actuator.seal-friction";
    ok_in(&["fit-rig", "set", "--effects", effects], d);
    ok_in(&["fit-rig", "set", "--from", "fits/rig/v0001.json"], d);
    let history = |data: &str| {
        json(
            &[
                "history", "fits/rig", "--data", data, "--out", "rep", "--json",
            ],
            d,
        )
    };
    let heldout = |row: &Value, kind: &str| row["kinds"][kind]["heldout_rmse_force_n"].as_f64();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
    for row in history("set")["versions"].as_array().unwrap() {
        for kind in ["pump", "actuator", "transient"] {
            let m = &row["kinds"][kind];
            let got = heldout(row, kind).unwrap_or_else(|| panic!("{kind}: {m}"));
            let rmse = m["rmse"]["force_n"].as_f64().unwrap();
            assert_eq!(m["unmatched"], serde_json::json!([]), "{kind}");
            if kind != "actuator" {
                assert!(close(got, rmse), "{kind}: {got} against {rmse}");
                continue;
            }
            // the actuator: pooled over compare's regimes, with and without `closed`
            let at = format!("{}#actuator", row["model_file"].as_str().unwrap());
            let c = json(&["compare", &at, "set", "--json"], d);
            let pooled = |closed: bool| {
                let (mut n, mut ss) = (0.0, 0.0);
                for r in c["regimes"].as_array().unwrap() {
                    if r["name"] == "closed" && !closed {
                        continue;
                    }
                    let k = r["n"].as_f64().unwrap();
                    n += k;
                    ss += k * r["rmse_force_n"].as_f64().unwrap().powi(2);
                }
                (ss / n).sqrt()
            };
            assert!(
                close(pooled(false), rmse),
                "actuator: {} against {rmse}",
                pooled(false)
            );
            assert!(
                close(pooled(true), got),
                "actuator: {} against {got}",
                pooled(true)
            );
        }
    }
    let h = history("hose");
    let versions = h["versions"].as_array().unwrap();
    assert_eq!(versions.len(), 2);
    for row in versions {
        let times = |kind: &str| {
            heldout(row, kind).unwrap()
                / row["kinds"][kind]["noise_floor"]["force_n"]
                    .as_f64()
                    .unwrap()
        };
        assert!(times("pump") <= 1.1, "pump: {}x", times("pump"));
        assert!(times("actuator") > 10.0, "actuator: {}x", times("actuator"));
        assert!(heldout(row, "transient").is_some());
    }
    let h = history("steps");
    let row = &h["versions"][0];
    assert!(heldout(row, "transient").is_some(), "{row}");
    assert!(heldout(row, "pump").is_none() && heldout(row, "actuator").is_none());
    let text = ok_in(&["history", "fits/rig", "--data", "set", "--out", "rep"], d);
    // each kind of each version, in the table too
    assert_eq!(text.matches(", data ").count(), 6, "{text}");
}

/// The kinds' diagnoses inside a rig diagnosis list the effect file's user effects as
/// candidates, as a kind's own `diagnose` does: with a load-cell drift of +0.002 N/s in
/// every log and `zero-drift` in the data set's effects.toml, the pump's and the
/// actuator's candidates hold it (the effect's kinds), and in the pump, whose logs
/// it dominates, it earns, with `r` within 10 % (or 3 standard errors) of the truth.
/// The drift the pump's model lacks bends its `V_t` (measured: 9.07 mL, 194 standard
/// errors from the actuator's), no catalogue effect brings the kinds together, and the
/// rig's verdict follows the pump's own pick, `pump.zero-drift`; refitted with it, the
/// kinds' gap falls more than tenfold in standard errors (measured: 194 -> 4; the
/// actuator's logs drift too).
#[test]
fn a_rig_diagnosis_lists_the_user_effects() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok_in(
        &[
            "synth",
            "set",
            "--kinds",
            "pump,actuator",
            "--effects",
            "seal-friction",
            "--seed",
            "5",
            "--pump-speeds",
            "10",
            "--pump-start",
            "0",
            "--actuator-pressures",
            "100,200",
            "--force-term",
            "0.002*t",
        ],
        d,
    );
    std::fs::write(d.join("set/effects.toml"), DRIFT).unwrap();
    let effects = "pump.seal-friction,actuator.seal-friction";
    ok_in(&["fit-rig", "set", "--effects", effects], d);
    let diag = json(&["diagnose", "fits/rig/v0001.json", "set", "--json"], d);
    let drift = |kind: &str| {
        diag["kinds"][kind]["candidates"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["effect"] == "zero-drift")
            .unwrap_or_else(|| panic!("{kind}: {}", diag["kinds"][kind]["candidates"]))
            .clone()
    };
    let _ = drift("actuator");
    let p = drift("pump");
    assert_eq!(p["earns"], true, "{p}");
    let r = &p["parameters"]["r"];
    let (v, se) = (r["value"].as_f64().unwrap(), r["stderr"].as_f64().unwrap());
    assert!(
        (v - 0.002).abs() <= (0.1 * 0.002f64).max(3.0 * se),
        "r {v} ± {se}"
    );
    // the verdict follows the kinds' own pick, user effects included
    assert_eq!(
        diag["recommended"], "pump.zero-drift",
        "{}",
        diag["verdict"]
    );
    let verdict = diag["verdict"].as_str().unwrap();
    assert!(
        verdict.contains("recommends zero-drift") && !verdict.contains("effect file)"),
        "{verdict}"
    );
    let gap = |fit: &Value| shared(fit, "V_t")["sigmas"].as_f64().unwrap();
    let before = gap(&diag);
    let after = json(
        &[
            "fit-rig",
            "set",
            "--from",
            "fits/rig/v0001.json",
            "--add",
            "pump.zero-drift",
            "--json",
        ],
        d,
    );
    assert!(
        before > 10.0 && gap(&after) < before / 10.0,
        "V_t {before} -> {} standard errors apart",
        gap(&after)
    );
}
