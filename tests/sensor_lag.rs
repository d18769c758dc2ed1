//! `sensor-lag` (issue 25, item 6): a tank-pressure transducer behind a first-order lag of
//! 0.15 s, on clean physics otherwise. `diagnose` of the baseline recommends the lag, from
//! the lag's own mark (each residual against the model's rate of change), and adding it
//! reaches the pressure floor with `tau_P` recovered; on the pump and on the actuator.

use sysid::dataset::Kind;
use sysid::diagnose::actuator::ActuatorSubject;
use sysid::diagnose::pump::PumpSubject;
use sysid::diagnose::{diagnose, Part, Subject};
use sysid::model::Effect;
use sysid::modelfile::{Metrics, ModelFile};
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, SynthConfig};

const TAU_P: f64 = 0.15;

fn config(kind: Kind, seed: u64, lag: &[f64]) -> SynthConfig {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![kind],
        ..SynthConfig::default()
    };
    cfg.pump = PumpPlan {
        sample_hz: 20.0,
        ..cfg.pump
    };
    cfg.with_kind_effect(kind, Effect::SensorLag, lag)
}

/// The diagnosis of the baseline fit, and the refit with what it recommends.
fn the_step<S: Subject>(s: &S, kind: Kind, model: &str) -> (Option<String>, String, ModelFile) {
    let start = ModelFile::new(kind, model, vec![], Rig::default().raw);
    let base = s.fit(&[], &start, Part::All).unwrap();
    let d = diagnose(s, &base).unwrap();
    let evidence = d
        .candidates
        .iter()
        .find(|c| c.effect == "sensor-lag")
        .map(|c| c.evidence.clone())
        .unwrap_or_default();
    let fitted = s.fit(&[Effect::SensorLag], &base, Part::All).unwrap();
    (d.recommended, evidence, fitted)
}

/// Both channels at their floors (the pressure within the 5 %, the force within
/// 10 %: its floor is estimated from the data's second differences), and `tau_P` within
/// 10 % of the truth, 5 standard errors at most.
fn at_the_floor(m: &Metrics, ctx: &str) {
    let (r, f) = (&m.rmse, &m.noise_floor);
    assert!(
        r.force_n <= 1.1 * f.force_n,
        "{ctx}: force {r:?} against {f:?}"
    );
    let (rp, fp) = (r.pressure_kpa.unwrap(), f.pressure_kpa.unwrap());
    assert!(rp <= 1.05 * fp, "{ctx}: pressure {rp} kPa against {fp} kPa");
}

fn recovered(m: &ModelFile, ctx: &str) {
    let tau = m.parameters["tau_P"].value;
    let se = m.parameters["tau_P"].stderr;
    assert!((tau / TAU_P - 1.0).abs() < 0.1, "{ctx}: tau_P {tau} ± {se}");
    assert!(
        (tau - TAU_P).abs() < 5.0 * se.max(1e-3),
        "{ctx}: tau_P {tau} ± {se}"
    );
    // the force channel does not lag: its tau stays within a sample's tenth of zero
    assert!(
        m.parameters["tau_F"].value < 0.005,
        "{ctx}: {:?}",
        m.parameters["tau_F"]
    );
}

#[test]
fn a_lagging_pressure_sensor_is_found_on_pump_logs() {
    for seed in [1, 2] {
        let cfg = config(Kind::Pump, seed, &[0.0, TAU_P]);
        let rig = Rig::default();
        let sim = simulate(&cfg).unwrap();
        let s = PumpSubject::new(
            sim.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect(),
            rig,
        );
        let (recommended, evidence, fitted) = the_step(&s, Kind::Pump, "boyle");
        let ctx = format!("pump seed {seed}: {recommended:?}; {evidence}");
        assert_eq!(recommended.as_deref(), Some("sensor-lag"), "{ctx}");
        assert!(
            evidence.contains("tank-pressure residual follows -0.1"),
            "{ctx}"
        );
        at_the_floor(&fitted.metrics, &ctx);
        recovered(&fitted, &ctx);
    }
}

#[test]
fn a_lagging_pressure_sensor_is_found_on_actuator_logs() {
    let cfg = config(Kind::Actuator, 3, &[0.0, TAU_P]).with_kind_effect(
        Kind::Actuator,
        Effect::SealFriction,
        &[1.5],
    );
    let rig = Rig::default();
    let sim = simulate(&cfg).unwrap();
    let s = ActuatorSubject::new(
        sim.of(Kind::Actuator)
            .map(|l| l.to_actuator_log(&rig))
            .collect(),
        rig,
    );
    let start = ModelFile::new(Kind::Actuator, "quasi-static", vec![], Rig::default().raw);
    let base = s.fit(&[Effect::SealFriction], &start, Part::All).unwrap();
    let d = diagnose(&s, &base).unwrap();
    let ctx = format!("actuator: {:?}", d.recommended);
    assert_eq!(d.recommended.as_deref(), Some("sensor-lag"), "{ctx}");
    let fitted = s
        .fit(&[Effect::SealFriction, Effect::SensorLag], &base, Part::All)
        .unwrap();
    at_the_floor(&fitted.metrics, &ctx);
    recovered(&fitted, &ctx);
}
