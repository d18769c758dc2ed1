//! `load-cell-offset`, the catalogue's tare error (issue 9, part 3): hidden with a pressure
//! offset beside the force one, `diagnose` names it and the model with it recovers both;
//! `synth --offset` is the same effect, and `fit-pump --add load-cell-offset` takes the
//! error to the noise floor end to end; clean data never earns it; exports leave it out.
//! (Force offsets alone, per kind and sign, are in `diagnose.rs`'s hidden-effect tables.)

use crate::common::{assert_ok, sysid};
use serde_json::Value;
use sysid::dataset::Kind;
use sysid::diagnose::actuator::ActuatorSubject;
use sysid::diagnose::pump::PumpSubject;
use sysid::diagnose::transient::TransientSubject;
use sysid::diagnose::{diagnose, Part, Subject};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, SynthConfig};

fn subject(kind: Kind, seed: u64, offset: Option<&[f64]>) -> Box<dyn Subject> {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![kind],
        ..SynthConfig::default()
    };
    // small pump logs: 20 Hz is plenty for strokes of several seconds
    cfg.pump = PumpPlan {
        sample_hz: 20.0,
        ..cfg.pump
    };
    if let Some(v) = offset {
        cfg = cfg.with_kind_effect(kind, Effect::LoadCellOffset, v);
    }
    let sim = simulate(&cfg).unwrap();
    let rig = Rig::default();
    match kind {
        Kind::Pump => Box::new(PumpSubject::new(
            sim.of(kind).map(|l| l.to_pump_log(&rig)).collect(),
            rig,
        )),
        Kind::Actuator => Box::new(ActuatorSubject::new(
            sim.of(kind).map(|l| l.to_actuator_log(&rig)).collect(),
            rig,
        )),
        Kind::Transient => Box::new(TransientSubject::new(
            sim.of(kind).map(|l| l.to_transient_log(&rig)).collect(),
            rig,
        )),
    }
}

fn baseline(s: &dyn Subject, kind: Kind) -> ModelFile {
    let model = match kind {
        Kind::Pump => "boyle",
        Kind::Actuator => "quasi-static",
        Kind::Transient => "ode2",
    };
    let start = ModelFile::new(kind, model, vec![], Rig::default().raw);
    s.fit(&[], &start, Part::All).unwrap()
}

#[test]
fn a_pressure_offset_beside_the_force_offset_is_named_and_recovered() {
    for (kind, seed, f_off, p_off) in [
        (Kind::Pump, 81, 0.6, 2.0),
        (Kind::Pump, 181, -0.8, -1.5),
        (Kind::Actuator, 82, 0.5, 1.8),
        (Kind::Actuator, 182, -0.7, -2.5),
    ] {
        let s = subject(kind, seed, Some(&[f_off, p_off]));
        let base = baseline(s.as_ref(), kind);
        let d = diagnose(s.as_ref(), &base).unwrap();
        let ctx = format!("{} seed {seed} F_off {f_off} P_off {p_off}", kind.name());
        assert_eq!(
            d.recommended.as_deref(),
            Some("load-cell-offset"),
            "{ctx}: {}",
            d.verdict
        );
        // refit as `--add load-cell-offset` does: from the baseline, with the effect
        let m = s.fit(&[Effect::LoadCellOffset], &base, Part::All).unwrap();
        let e = s.evaluate(&m, Part::All).unwrap();
        let rmse = |r: &[f64]| (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt();
        let (rf, rp) = (rmse(&e.force_residual), rmse(&e.pressure_residual));
        assert!(
            rf <= 1.2 * e.force_noise,
            "{ctx}: force RMSE {rf} against the floor {}",
            e.force_noise
        );
        assert!(
            rp <= 1.2 * e.pressure_noise,
            "{ctx}: pressure RMSE {rp} kPa against the floor {}",
            e.pressure_noise
        );
        // the 5 % on both offsets
        let (f, p) = (m.value("F_off").unwrap(), m.value("P_off").unwrap());
        assert!((f - f_off).abs() <= 0.05 * f_off.abs(), "{ctx}: F_off {f}");
        assert!((p - p_off).abs() <= 0.05 * p_off.abs(), "{ctx}: P_off {p}");
    }
}

#[test]
fn clean_data_never_earns_an_offset() {
    for (kind, seed) in [
        (Kind::Pump, 91),
        (Kind::Actuator, 92),
        (Kind::Transient, 93),
    ] {
        let s = subject(kind, seed, None);
        let d = diagnose(s.as_ref(), &baseline(s.as_ref(), kind)).unwrap();
        assert_eq!(
            d.recommended,
            None,
            "{} seed {seed}: {}",
            kind.name(),
            d.verdict
        );
        let c = d
            .candidates
            .iter()
            .find(|c| c.effect == "load-cell-offset")
            .expect("the offset is a candidate for every kind");
        assert!(!c.earns, "{} seed {seed}: {}", kind.name(), c.evidence);
    }
}

fn json(args: &[&str], dir: &std::path::Path) -> Value {
    let out = sysid()
        .args(args)
        .arg("--json")
        .current_dir(dir)
        .output()
        .unwrap();
    assert_ok(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn synth_offset_is_the_effect_and_adding_it_reaches_the_floor() {
    let tmp = tempfile::tempdir().unwrap();
    let out = sysid()
        .args(["synth", "set", "--kinds", "pump", "--seed", "17"])
        .args(["--instron-hz", "20", "--offset", "-0.7"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert_ok(&out);
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("set/truth.json")).unwrap())
            .unwrap();
    let hidden = &truth["effects"]["pump"]["load-cell-offset"];
    assert_eq!(hidden[0]["value"], -0.7, "{truth}");
    // the pressure sensor reads true unless told otherwise
    assert_eq!(hidden[1]["value"], 0.0, "{truth}");
    json(&["fit-pump", "set", "--out", "fits"], tmp.path());
    let d = json(&["diagnose", "fits/pump/v0001.json", "set"], tmp.path());
    assert_eq!(d["recommended"], "load-cell-offset", "{d}");
    let f = json(
        &[
            "fit-pump",
            "set",
            "--out",
            "fits",
            "--from",
            "fits/pump/v0001.json",
            "--add",
            "load-cell-offset",
        ],
        tmp.path(),
    );
    let m = ModelFile::load(&tmp.path().join("fits/pump/v0002.json")).unwrap();
    assert_eq!(m.effects, vec![Effect::LoadCellOffset], "{f}");
    let (rmse, floor) = (m.metrics.rmse.force_n, m.metrics.noise_floor.force_n);
    assert!(rmse <= 1.2 * floor, "RMSE {rmse} against the floor {floor}");
    let got = m.value("F_off").unwrap();
    assert!((got + 0.7).abs() <= 0.05 * 0.7, "F_off {got}");
    // both at once is refused, naming the two flags
    let out = sysid()
        .args(["synth", "other", "--kinds", "pump", "--offset", "0.5"])
        .args(["--effects", "load-cell-offset=0.5:1"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--offset") && err.contains("load-cell-offset"),
        "{err}"
    );
}
