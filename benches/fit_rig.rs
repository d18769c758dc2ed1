//! The cost of a rig fit against the sum of its kinds' fits (issue 27: at most 1.3x), on
//! a `sysid synth` data set of all three kinds (the demo's size: 2 pump logs at 50 Hz, 4
//! actuator logs, 4 transient logs at 5 kHz) with seal friction in the pump and the
//! actuator, V_t = 205 mL.
//!
//! - `rig`: `fit_rig`, the pump and the actuator alone and then jointly, the transient
//!   normalised by the joint actuator;
//! - `kinds`: `fit_pump`, `fit_actuator`, then `fit_transient` normalised by that
//!   actuator model: what `fit-pump`, `fit-actuator` and `fit-transient --static` do.
//!
//! Both ask for covariance intervals (the rig's are covariance intervals).
//!
//! Run: `cargo bench --bench fit_rig`

use sysid::dataset::{ActuatorLog, Kind, PumpLog, TransientLog};
use sysid::fit::rig::{fit_rig, RigLogs, RigOptions};
use sysid::fit::{FitOptions, IntervalMethod};
use sysid::model::Effect;
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

fn main() {
    divan::main();
}

fn logs() -> (Vec<PumpLog>, Vec<ActuatorLog>, Vec<TransientLog>) {
    let mut cfg = SynthConfig::default();
    cfg.truth.tank_volume_ml = 205.0;
    let cfg = cfg
        .with_kind_effect(Kind::Pump, Effect::SealFriction, &[1.5])
        .with_kind_effect(Kind::Actuator, Effect::SealFriction, &[1.5]);
    let sim = simulate(&cfg).unwrap();
    let rig = Rig::default();
    (
        sim.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect(),
        sim.of(Kind::Actuator)
            .map(|l| l.to_actuator_log(&rig))
            .collect(),
        sim.of(Kind::Transient)
            .map(|l| l.to_transient_log(&rig))
            .collect(),
    )
}

fn options() -> (FitOptions, FitOptions, FitOptions) {
    let with = |effects: Vec<Effect>| FitOptions {
        effects,
        intervals: IntervalMethod::Covariance,
        ..FitOptions::default()
    };
    (
        with(vec![Effect::SealFriction]),
        with(vec![Effect::SealFriction]),
        with(vec![]),
    )
}

#[divan::bench(sample_count = 10)]
fn rig(bencher: divan::Bencher) {
    let (p, a, t) = logs();
    let (pump, actuator, transient) = options();
    let opts = RigOptions {
        pump,
        actuator,
        transient,
    };
    let logs = RigLogs {
        pump: &p,
        actuator: &a,
        transient: &t,
    };
    bencher.bench(|| fit_rig(logs, &Rig::default(), &opts).unwrap());
}

#[divan::bench(sample_count = 10)]
fn kinds(bencher: divan::Bencher) {
    let (p, a, t) = logs();
    let (po, ao, to) = options();
    let rig = Rig::default();
    bencher.bench(|| {
        let pump = sysid::fit::pump::fit_pump(&p, &rig, &po).unwrap();
        let actuator = sysid::fit::actuator::fit_actuator(&a, &rig, &ao).unwrap();
        let to = FitOptions {
            static_model: Some(actuator.model_file.clone()),
            ..to.clone()
        };
        let transient = sysid::fit::transient::fit_transient(&t, &rig, &to).unwrap();
        (pump.parameters.len(), transient.model_file.version)
    });
}
