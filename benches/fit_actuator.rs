//! Fit times of `fit_actuator` and `fit_transient` on data the size of the demo set
//! (`sysid synth` defaults: 4 actuator logs of 1176 rows at 50 Hz, 4 transient logs of
//! 2001 rows at 5 kHz) and on 10x as many rows (10x the sampling rate).
//!
//! Run: `cargo bench --bench fit_actuator` (`transient_line_resonance_by_solver` compares
//! `--solver lm` with `--solver minpack`)

use sysid::dataset::{ActuatorLog, Kind, TransientLog};
use sysid::fit::actuator::fit_actuator;
use sysid::fit::transient::fit_transient;
use sysid::fit::FitOptions;
use sysid::model::Effect;
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

fn main() {
    divan::main();
}

fn actuator_logs(rows_x: f64) -> Vec<ActuatorLog> {
    let mut cfg = SynthConfig {
        kinds: vec![Kind::Actuator],
        ..SynthConfig::default()
    };
    cfg.actuator.sample_hz *= rows_x;
    cfg.truth.tank_volume_ml = 215.0;
    let rig = Rig::default();
    simulate(&cfg)
        .unwrap()
        .of(Kind::Actuator)
        .map(|l| l.to_actuator_log(&rig))
        .collect()
}

fn transient_logs(rows_x: f64) -> Vec<TransientLog> {
    let mut cfg = SynthConfig {
        kinds: vec![Kind::Transient],
        ..SynthConfig::default()
    };
    cfg.transient.sample_hz *= rows_x;
    cfg.truth.transient_f_n_hz = 11.0;
    let rig = Rig::default();
    simulate(&cfg)
        .unwrap()
        .of(Kind::Transient)
        .map(|l| l.to_transient_log(&rig))
        .collect()
}

#[divan::bench(args = [1.0, 10.0], sample_count = 10)]
fn actuator_baseline(bencher: divan::Bencher, rows_x: f64) {
    let logs = actuator_logs(rows_x);
    bencher.bench(|| fit_actuator(&logs, &Rig::default(), &FitOptions::default()).unwrap());
}

#[divan::bench(args = [1.0, 10.0], sample_count = 10)]
fn actuator_with_leak(bencher: divan::Bencher, rows_x: f64) {
    let logs = actuator_logs(rows_x);
    let opts = FitOptions {
        effects: vec![Effect::Leak],
        start: None,
        ..Default::default()
    };
    bencher.bench(|| fit_actuator(&logs, &Rig::default(), &opts).unwrap());
}

#[divan::bench(args = [1.0, 10.0], sample_count = 10)]
fn transient_baseline(bencher: divan::Bencher, rows_x: f64) {
    let logs = transient_logs(rows_x);
    bencher.bench(|| fit_transient(&logs, &Rig::default(), &FitOptions::default()).unwrap());
}

#[divan::bench(args = [1.0, 10.0], sample_count = 5)]
fn transient_line_resonance(bencher: divan::Bencher, rows_x: f64) {
    let logs = transient_logs(rows_x);
    let opts = FitOptions {
        effects: vec![Effect::LineResonance],
        ..Default::default()
    };
    bencher.bench(|| fit_transient(&logs, &Rig::default(), &opts).unwrap());
}

/// The line-resonance transient fit at the demo size by each solver (`--solver`).
#[divan::bench(args = ["lm", "minpack"], sample_count = 5)]
fn transient_line_resonance_by_solver(bencher: divan::Bencher, solver: &str) {
    let logs = transient_logs(1.0);
    let opts = FitOptions {
        effects: vec![Effect::LineResonance],
        solver: sysid::fit::Solver::from_name(solver).unwrap(),
        ..Default::default()
    };
    bencher.bench(|| fit_transient(&logs, &Rig::default(), &opts).unwrap());
}
