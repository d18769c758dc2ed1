//! The rig simulator (`sysid synth`): PHYSICS.md sections 2-6 with every effect, and the
//! writer of Bluehill-style logs.
//!
//! [`simulate`] runs the pump, actuator and transient tests of a [`SynthConfig`] in memory
//! and returns noisy and noise-free channels with their [`Truth`]; [`write()`] puts the same
//! logs into a data-set folder (`rig.toml`, `instron/pump/`, `instron/actuator/`,
//! `transient/`, `truth.json`). The true rig ([`RigTruth`]) may differ from the nominal
//! `rig.toml` ([`SynthConfig::nominal`]): fitters start from `rig.toml`, never from truth.
//!
//! ```
//! use sysid::synth::{simulate, SynthConfig};
//! use sysid::model::effects::Effect;
//! let cfg = SynthConfig::default().with_effect(Effect::SealFriction, &[1.2]);
//! let data = simulate(&cfg).unwrap();
//! assert!(data.logs.iter().any(|l| l.kind == sysid::dataset::Kind::Pump));
//! ```

mod actuator;
pub mod config;
pub mod defects;
mod files;
pub mod force_terms;
mod integrate;
pub mod plan;
mod pump;
mod transient;
pub mod truth;
pub mod writer;

pub use config::{parse_effects, spec_list, Physics, SynthConfig};
pub use files::{log_bytes, write, write_with, WriteOptions};
pub use plan::{ActuatorPlan, Noise, PumpPlan, PumpRun, RigTruth, TransientPlan, RIG_KEYS};
pub use truth::{
    ActuatorTruth, LogTruth, ParamValue, PumpTruth, StrokeTruth, TransientTruth, Truth,
};
pub use writer::{write_table, Column, Delimiter, TextEncoding, WriterStyle};

use crate::dataset::{ActuatorLog, Kind, PumpLog, TransientLog};
use crate::rig::Rig;
use crate::units::{KPA, MM};
use crate::Result;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// A log's channels as logged, SI: Extension (m, tension-positive: `d - d_max` for the
/// pump, `d - d0` for the actuator), Load (N, tension-positive: `-F`), Tank pressure
/// (Pa, gauge), Valve (0 or 1). A channel the log does not have is empty.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Channels {
    /// Extension, m (empty for transients)
    pub extension: Vec<f64>,
    /// Load = -F, N
    pub load: Vec<f64>,
    /// tank pressure, gauge, Pa
    pub p_tank: Vec<f64>,
    /// valve command (empty for pump logs)
    pub valve: Vec<f64>,
}

/// One simulated log.
#[derive(Debug, Clone)]
pub struct SimLog {
    /// which test
    pub kind: Kind,
    /// file stem (`pump_01`)
    pub name: String,
    /// path inside the data set (`instron/pump/pump_01.csv`)
    pub path: String,
    /// sample times, s
    pub t: Vec<f64>,
    /// the channels with noise, as written
    pub measured: Channels,
    /// the same channels without noise
    pub clean: Channels,
    /// line number (1-based) of the first data row in the written file
    pub first_data_line: usize,
    /// the log's truth
    pub truth: LogTruth,
}

/// Everything a simulation produced.
#[derive(Debug, Clone)]
pub struct SimData {
    /// the logs in the order written: pump, actuator, transient
    pub logs: Vec<SimLog>,
    /// the truth (what `truth.json` holds)
    pub truth: Truth,
}

impl SimData {
    /// The logs of one kind.
    pub fn of(&self, kind: Kind) -> impl Iterator<Item = &SimLog> {
        self.logs.iter().filter(move |l| l.kind == kind)
    }
}

impl SimLog {
    fn lines(&self) -> Vec<usize> {
        (0..self.t.len())
            .map(|i| self.first_data_line + i)
            .collect()
    }

    /// The length channel, d = `initial` length + Extension, m (dataset.rs conventions).
    fn length(&self, initial: f64) -> Vec<f64> {
        self.measured
            .extension
            .iter()
            .map(|e| initial + e)
            .collect()
    }

    /// The force channel, -Load (compression-positive on the pump, pushing-positive on the
    /// actuator), N (dataset.rs conventions).
    fn force(&self) -> Vec<f64> {
        self.measured.load.iter().map(|l| -l).collect()
    }

    /// The typed pump log the data set would give (dataset.rs conventions: d = initial
    /// length + Extension, force compression-positive = -Load, gauge Pa). `rig` is the rig
    /// the reader would use (normally the nominal `rig.toml`).
    pub fn to_pump_log(&self, rig: &Rig) -> PumpLog {
        self.log_from(rig.pump_initial_length)
    }

    /// The pump log's channels with the length measured from `initial`, m.
    fn log_from(&self, initial: f64) -> PumpLog {
        PumpLog {
            path: PathBuf::from(&self.path),
            t: self.t.clone(),
            d: self.length(initial),
            force: self.force(),
            p_tank: self.measured.p_tank.clone(),
            lines: self.lines(),
            excluded: vec![],
        }
    }

    /// The typed actuator log (dataset.rs conventions: d = initial length + Extension,
    /// force pushing-positive = -Load, gauge Pa): the pump log's channels, the actuator's
    /// initial length, and the valve.
    pub fn to_actuator_log(&self, rig: &Rig) -> ActuatorLog {
        let p = self.log_from(rig.actuator_initial_length);
        ActuatorLog {
            valve: self.measured.valve.clone(),
            path: p.path,
            t: p.t,
            d: p.d,
            force: p.force,
            p_tank: p.p_tank,
            lines: p.lines,
            excluded: p.excluded,
        }
    }

    /// The typed transient log (dataset.rs conventions: force pushing-positive = -Load):
    /// the actuator log's channels.
    pub fn to_transient_log(&self, rig: &Rig) -> TransientLog {
        let a = self.to_actuator_log(rig);
        TransientLog {
            path: a.path,
            t: a.t,
            force: a.force,
            valve: a.valve,
            p_tank: a.p_tank,
            d: a.d,
            lines: a.lines,
            excluded: a.excluded,
        }
    }
}

/// Simulate every log of `cfg` in memory, with noise (no files).
pub fn simulate(cfg: &SynthConfig) -> Result<SimData> {
    cfg.check()?;
    cfg.style.check()?;
    let mut logs = Vec::new();
    if cfg.kinds.contains(&Kind::Pump) {
        for (i, run) in cfg.pump.runs.iter().enumerate() {
            let (mut t, mut ch, mut tr) =
                pump::simulate(cfg, run).map_err(|u| u.error(&log_path(Kind::Pump, i)))?;
            let mut p_t0_kpa = run.p_start_kpa;
            if let Some(x) = cfg.pump.start_in_motion_mm {
                let t_log = x / run.speed_mm_s;
                p_t0_kpa = begin_in_motion(&mut t, &mut ch, &mut tr, t_log, cfg.pump.sample_hz);
                tr.start_in_motion_mm = Some(x);
            }
            let what = (p_t0_kpa, run.speed_mm_s, cfg.pump.sample_hz);
            let mut log = sim_log(cfg, (Kind::Pump, i), t, ch, what);
            log.truth.pump = Some(tr);
            logs.push(log);
        }
    }
    if cfg.kinds.contains(&Kind::Actuator) {
        for (i, p) in cfg.actuator.p_t0_kpa.iter().enumerate() {
            let speed = cfg.actuator.speed_of(i);
            let (t, ch, tr) = actuator::simulate(cfg, *p, speed)
                .map_err(|u| u.error(&log_path(Kind::Actuator, i)))?;
            let what = (*p, speed, cfg.actuator.sample_hz);
            let mut log = sim_log(cfg, (Kind::Actuator, i), t, ch, what);
            log.truth.actuator = Some(tr);
            logs.push(log);
        }
    }
    if cfg.kinds.contains(&Kind::Transient) {
        for (i, p) in cfg.transient.p_t0_kpa.iter().enumerate() {
            let (t, ch, tr) =
                transient::simulate(cfg, *p).map_err(|u| u.error(&log_path(Kind::Transient, i)))?;
            let what = (*p, 0.0, cfg.transient.sample_hz);
            let mut log = sim_log(cfg, (Kind::Transient, i), t, ch, what);
            log.truth.transient = Some(tr);
            logs.push(log);
        }
    }
    let truth = truth(cfg, &logs);
    Ok(SimData { logs, truth })
}

/// The file stem of log `i` of `kind` (`pump_01`).
fn log_name(kind: Kind, i: usize) -> String {
    format!("{}_{:02}", kind.name(), i + 1)
}

/// The path of log `i` of `kind` inside the data set (`instron/pump/pump_01.csv`).
fn log_path(kind: Kind, i: usize) -> String {
    format!("{}/{}.csv", kind.subdir(), log_name(kind, i))
}

/// A pump log as a tensile tester that logs from when its crosshead moves writes it: it
/// begins `t_log` s into the first compression (0: at the first sample that moves; the
/// sample on the corner where the compression starts is at rest and left out too), the
/// rest before and the compression up to there dropped, its clock from 0 at the first
/// sample kept and the strokes' times with it. Returns the tank gauge pressure there,
/// kPa (as the clean channel holds it: the log's `P_t0`).
fn begin_in_motion(
    t: &mut Vec<f64>,
    ch: &mut Channels,
    truth: &mut PumpTruth,
    t_log: f64,
    rate: f64,
) -> f64 {
    let Some(first) = truth.strokes.first() else {
        return ch.p_tank.first().map_or(0.0, |p| p / KPA);
    };
    let (tc, eps) = (first.t_start_s, 1e-9 / rate);
    let k = t
        .iter()
        .position(|&ts| ts > tc + eps && ts >= tc + t_log - eps)
        .unwrap_or(t.len().saturating_sub(1));
    let t0 = t[k];
    t.drain(..k);
    // on the recorder's grid, from 0
    t.iter_mut()
        .enumerate()
        .for_each(|(i, ts)| *ts = i as f64 / rate);
    for c in [&mut ch.extension, &mut ch.load, &mut ch.p_tank] {
        c.drain(..k.min(c.len()));
    }
    for s in &mut truth.strokes {
        (s.t_start_s, s.t_bottom_s, s.t_end_s) =
            (s.t_start_s - t0, s.t_bottom_s - t0, s.t_end_s - t0);
        s.knee_t_s = s.knee_t_s.map(|x| x - t0);
    }
    ch.p_tank.first().map_or(0.0, |p| p / KPA)
}

/// Log `i` of `kind` from its clean channels: read by the sensors (their offsets),
/// noise added, the configured defects hidden, and its truth begun. `(p_t0_kpa,
/// speed_mm_s, sample_hz)` describe its test.
fn sim_log(
    cfg: &SynthConfig,
    (kind, i): (Kind, usize),
    t: Vec<f64>,
    clean: Channels,
    (p_t0_kpa, speed, rate): (f64, f64, f64),
) -> SimLog {
    let name = log_name(kind, i);
    let path = log_path(kind, i);
    let clean = read_off(&cfg.physics(kind), lagged(&cfg.physics(kind), &t, clean));
    let mut measured = add_noise(cfg, kind, i, &clean);
    let first_data_line = files::header_lines(&cfg.style) + 1;
    cfg.defects
        .apply((cfg.seed, kind, i), &name, first_data_line, &mut measured);
    let truth = LogTruth {
        kind,
        path: path.clone(),
        rows: t.len(),
        sample_hz: rate,
        p_t0_kpa,
        speed_mm_s: speed,
        pump: None,
        actuator: None,
        transient: None,
    };
    SimLog {
        kind,
        name,
        path,
        t,
        measured,
        clean,
        first_data_line,
        truth,
    }
}

/// What `truth.json` records of a simulation: the seed, each kind's effects with their
/// values, the true and nominal rigs, the noise, the defects and hidden terms, the logs.
fn truth(cfg: &SynthConfig, logs: &[SimLog]) -> Truth {
    let mut effects = BTreeMap::new();
    for kind in Kind::ALL.into_iter().filter(|k| cfg.kinds.contains(k)) {
        let on = cfg
            .effects_for(kind)
            .into_iter()
            .map(|(e, v)| {
                let params = e
                    .params(kind)
                    .iter()
                    .zip(v)
                    .map(|(s, value)| ParamValue {
                        name: s.name.into(),
                        unit: s.unit.into(),
                        value,
                    })
                    .collect();
                (e, params)
            })
            .collect();
        effects.insert(kind, on);
    }
    Truth {
        seed: cfg.seed,
        effects,
        rig: cfg.truth.clone(),
        nominal_rig: cfg.nominal.clone(),
        noise: cfg.noise.clone(),
        defects: cfg.defects.any().then(|| cfg.defects.clone()),
        force_terms: cfg.force_terms.clone(),
        pressure_terms: cfg.pressure_terms.clone(),
        logs: logs.iter().map(|l| l.truth.clone()).collect(),
    }
}

/// The transducers' lags (`sensor-lag`, PHYSICS.md section 6): the force and the tank
/// pressure each follow the true channel through `tau dy/dt = u - y`, started settled,
/// the channel taken as linear between samples ([`crate::model::lag`]).
fn lagged(physics: &Physics, t: &[f64], mut ch: Channels) -> Channels {
    let (tau_f, tau_p) = physics.lag;
    let lag = crate::model::lag::SensorLag {
        force: tau_f,
        pressure: tau_p,
    };
    if lag.any() {
        lag.apply(t, &mut ch.load, &mut ch.p_tank);
    }
    ch
}

/// The sensors' readings of the rig's true channels: `load-cell-offset` adds `F_off` to
/// the force (`Load = -(F + F_off)`, Load being `-F` in every kind's convention) and
/// `P_off` to the tank pressure (PHYSICS.md section 6).
fn read_off(physics: &Physics, mut ch: Channels) -> Channels {
    // without an offset the channels stay bit for bit what they were (no -0 + 0 = +0)
    if physics.f_off != 0.0 {
        ch.load.iter_mut().for_each(|l| *l -= physics.f_off);
    }
    if physics.p_off != 0.0 {
        ch.p_tank.iter_mut().for_each(|p| *p += physics.p_off);
    }
    ch
}

/// Gaussian noise, one ChaCha8 stream per log, so each log's noise depends only on the
/// seed, its kind and its index.
fn add_noise(cfg: &SynthConfig, kind: Kind, index: usize, clean: &Channels) -> Channels {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let kind_no = Kind::ALL.iter().position(|k| *k == kind).unwrap_or(0) as u64;
    rng.set_stream((kind_no << 32) | index as u64);
    let n = &cfg.noise;
    let load_sd = if kind == Kind::Transient {
        n.transient_load_n
    } else {
        n.load_n
    };
    let mut noisy = |x: &[f64], sd: f64| -> Vec<f64> {
        match Normal::new(0.0, sd) {
            Ok(dist) if sd > 0.0 => x.iter().map(|v| v + dist.sample(&mut rng)).collect(),
            _ => x.to_vec(),
        }
    };
    Channels {
        extension: noisy(&clean.extension, n.extension_mm * MM),
        load: noisy(&clean.load, load_sd),
        p_tank: noisy(&clean.p_tank, n.pressure_kpa * KPA),
        valve: clean.valve.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::effects::Effect;

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    /// Halving the integration step changes no output by more than 1e-3 of its noise
    /// (0.05 N, 0.2 N transient, 0.15 kPa), with every effect that shapes the dynamics on.
    #[test]
    fn halving_the_step_changes_outputs_far_below_the_noise() {
        let cfg = SynthConfig::default()
            .with_effect(Effect::Polytropic, &[1.3])
            .with_effect(Effect::Leak, &[60.0])
            .with_effect(Effect::DeadVolume, &[3.0])
            .with_effect(Effect::ValveCracking, &[15.0])
            .with_effect(Effect::LineResonance, &[40.0, 0.06])
            .with_effect(Effect::PressureDependence, &[0.4]);
        for run in &cfg.pump.runs {
            let (_, a, _) = pump::simulate_stepped(&cfg, run, 1.0).unwrap();
            let (_, b, _) = pump::simulate_stepped(&cfg, run, 0.5).unwrap();
            assert!(
                max_diff(&a.load, &b.load) < 5e-5,
                "pump load {}",
                max_diff(&a.load, &b.load)
            );
            assert!(
                max_diff(&a.p_tank, &b.p_tank) < 0.15,
                "pump p {}",
                max_diff(&a.p_tank, &b.p_tank)
            );
        }
        let speed = cfg.actuator.speed_mm_s;
        let (_, a, _) = actuator::simulate_stepped(&cfg, 250.0, speed, 1.0).unwrap();
        let (_, b, _) = actuator::simulate_stepped(&cfg, 250.0, speed, 0.5).unwrap();
        assert!(max_diff(&a.load, &b.load) < 5e-5 && max_diff(&a.p_tank, &b.p_tank) < 0.15);
        let none = force_terms::ForceTerms::default();
        let (_, a, _) = transient::simulate_stepped(&cfg, 250.0, 1.0, &none);
        let (_, b, _) = transient::simulate_stepped(&cfg, 250.0, 0.5, &none);
        assert!(
            max_diff(&a.load, &b.load) < 2e-4,
            "transient {}",
            max_diff(&a.load, &b.load)
        );
    }
}
