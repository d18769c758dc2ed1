//! `sensor-lag` (issue 25, item 6): a tank-pressure transducer behind a first-order lag of
//! 0.15 s, on clean physics otherwise. `diagnose` of the baseline recommends the lag, from
//! the lag's own mark (each residual against the model's rate of change), and adding it
//! reaches the pressure floor with `tau_P` recovered; on the pump and on the actuator.
//! On the transient, a load cell behind a lag of 8 ms (the step's 10-90 % rise is 34 ms):
//! the look-alikes that also delay and smooth a step (`valve-delay`, `line-resonance`)
//! stay well above the floor, the lag is recommended and reaches it with `tau_F`.

use sysid::dataset::Kind;
use sysid::diagnose::actuator::ActuatorSubject;
use sysid::diagnose::pump::PumpSubject;
use sysid::diagnose::transient::TransientSubject;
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

/// The load cell's lag hidden in the transient logs, s.
const TAU_F: f64 = 0.008;

/// The simulator lags a transient's force reading and nothing else: its clean load is the
/// lag's exact step (`model::lag`) of the same log without the lag, sample for sample, and
/// its tank pressure is untouched (the transient's row has no `tau_P`).
#[test]
fn synth_lags_the_transient_force_reading() {
    let plain = SynthConfig {
        seed: 4,
        kinds: vec![Kind::Transient],
        ..SynthConfig::default()
    };
    let lagged = config(Kind::Transient, 4, &[TAU_F]);
    let (a, b) = (simulate(&plain).unwrap(), simulate(&lagged).unwrap());
    for (a, b) in a.of(Kind::Transient).zip(b.of(Kind::Transient)) {
        let mut want = a.clean.load.clone();
        sysid::model::lag::Lag::apply(TAU_F, &a.t, &mut want);
        let peak = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, (w, got)) in want.iter().zip(&b.clean.load).enumerate() {
            assert!(
                (w - got).abs() <= 1e-12 * peak,
                "{} row {i}: {got} vs {w}",
                b.path
            );
        }
        // the reading trails: a lag of 8 ms moves the rise by many noise floors
        let moved = (a.clean.load.iter().zip(&b.clean.load))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(moved > 0.05 * peak, "{}: moved {moved} of {peak}", b.path);
        assert_eq!(a.clean.p_tank, b.clean.p_tank, "{}", b.path);
    }
}

/// The candidates' fits on transient logs with a load-cell lag of 8 ms (two seeds): a
/// valve delay and a line filter each delay and smooth the step as the lag does, yet
/// neither reaches 1.5x the noise floor (they leave 2.6x and 5.5x or more: the lag's
/// rise starts later and rounder than a delayed second-order step, and no damped line
/// filter keeps the plateau's approach); `sensor-lag` is recommended, and the fit with it
/// reaches the floor within the 5 % with `tau_F` within 10 % of the truth, five
/// of its standard errors at most. The evidence is the lag's own: the parent's rate, or,
/// where the parent's dynamics took the lag up, the candidate's own fit.
#[test]
fn a_lagging_load_cell_is_found_on_transient_logs_not_a_valve_delay() {
    for seed in [5, 6] {
        let cfg = config(Kind::Transient, seed, &[TAU_F]);
        let rig = Rig::default();
        let sim = simulate(&cfg).unwrap();
        let s = TransientSubject::new(
            sim.of(Kind::Transient)
                .map(|l| l.to_transient_log(&rig))
                .collect(),
            rig,
        );
        let start = ModelFile::new(Kind::Transient, "ode2", vec![], Rig::default().raw);
        let base = s.fit(&[], &start, Part::All).unwrap();
        let d = diagnose(&s, &base).unwrap();
        let floor = d.noise_floor.force_n;
        let rmse = |name: &str| {
            (d.candidates.iter())
                .find(|c| c.effect == name)
                .unwrap_or_else(|| panic!("seed {seed}: no candidate {name}"))
                .rmse
                .force_n
        };
        let ctx = format!(
            "transient seed {seed}: floor {floor}, sensor-lag {}, valve-delay {}, line-resonance {}; {}",
            rmse("sensor-lag"),
            rmse("valve-delay"),
            rmse("line-resonance"),
            d.verdict
        );
        assert!(rmse("valve-delay") > 1.5 * floor, "{ctx}");
        assert!(rmse("line-resonance") > 1.5 * floor, "{ctx}");
        assert_eq!(d.recommended.as_deref(), Some("sensor-lag"), "{ctx}");
        assert!(d.verdict.contains("tau_F"), "{ctx}");
        let fitted = s.fit(&[Effect::SensorLag], &base, Part::All).unwrap();
        let (r, f) = (
            fitted.metrics.rmse.force_n,
            fitted.metrics.noise_floor.force_n,
        );
        assert!(r <= 1.05 * f, "{ctx}: with the lag {r} N against {f} N");
        let p = &fitted.parameters["tau_F"];
        assert!((p.value / TAU_F - 1.0).abs() < 0.1, "{ctx}: tau_F {p:?}");
        assert!(
            (p.value - TAU_F).abs() < 5.0 * p.stderr,
            "{ctx}: tau_F {p:?}"
        );
    }
}
