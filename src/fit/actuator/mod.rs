//! Fitting the quasi-static actuator (PHYSICS.md section 4) to every actuator log at once.
//!
//! Free: `V_t` (mL) and `bore` (mm), the parameters of the chosen effects, and one
//! nuisance parameter per log, its tank pressure `P_t0` (kPa gauge) at the valve edge,
//! started from the readings before the valve opens. With `load-cell-offset` the readings
//! are the model plus `F_off` (force) and `P_off` (tank pressure), and the force is scored
//! before the edge too, where it reads `F_off` alone. Scored: the force from the valve
//! edge on and the tank pressure over the whole log, each divided by its noise floor
//! estimated from the data (section 7).

mod fitter;
mod output;
pub use crate::fit::start::start_values;
pub use fitter::Actuator;
pub(crate) use output::{data_refs, summary};
pub use output::{force_noise_floor, predict_actuator};

use super::{FitResult, Problem};
use crate::dataset::{ActuatorLog, Kind};
use crate::fit::FitOptions;
use crate::model::actuator::ActuatorModel;
use crate::model::offset::SensorOffset;
use crate::model::{Effect, ParamSpec};
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::segment::motion::{self, Motion};
use crate::segment::valve::{valve_edge, ValveEdge};
use crate::stats;
use crate::units::{KPA, ML, MM};
use crate::{Error, Result};
use std::path::PathBuf;

/// A fitted actuator model.
#[derive(Debug, Clone)]
pub struct ActuatorFit {
    /// the model at the optimum (its `p_t0_gauge` the mean of the logs')
    pub model: ActuatorModel,
    /// the solver's result, in the fit's internal parameterisation
    pub result: FitResult,
    /// per log: the fitted tank pressure at the edge, Pa gauge
    pub p_t0_gauge: Vec<f64>,
    /// per log: model against data
    pub predictions: Vec<ActuatorPrediction>,
    /// the model file (not yet written; `write_new` it)
    pub model_file: ModelFile,
}

/// Per-sample model and data of one actuator log.
#[derive(Debug, Clone)]
pub struct ActuatorPrediction {
    /// the log
    pub path: PathBuf,
    /// time, s
    pub t: Vec<f64>,
    /// actuator extension, m
    pub d: Vec<f64>,
    /// measured force, pushing positive, N
    pub force_measured: Vec<f64>,
    /// modelled force, N
    pub force: Vec<f64>,
    /// measured tank pressure, Pa gauge
    pub pressure_measured: Vec<f64>,
    /// modelled tank pressure, Pa gauge
    pub pressure: Vec<f64>,
    /// index of the first sample with the valve open (force is scored from here on)
    pub edge: usize,
    /// tank pressure at the edge, Pa gauge
    pub p_t0_gauge: f64,
    /// regime of each sample: `closed` before the edge, else `P_t0 NNN kPa`
    pub regime: Vec<String>,
    /// per sample, the variables user effects act through
    /// ([`crate::effect_file::formula::VARIABLES`]); empty from the fit itself
    pub physical: Vec<[f64; 7]>,
}

/// One log prepared for fitting.
struct Prepared<'a> {
    log: &'a ActuatorLog,
    edge: ValveEdge,
    motion: Motion,
    p_start: f64,
}

fn prepare(logs: &[ActuatorLog]) -> Result<Vec<Prepared<'_>>> {
    if logs.is_empty() {
        return Err(Error::Data(
            "no actuator logs: the data set needs instron/actuator/*.csv".into(),
        ));
    }
    logs.iter()
        .map(|log| {
            let edge = valve_edge(&log.t, &log.valve, &log.lines, &log.path)?;
            let before: Vec<f64> = log.p_tank[..edge.index]
                .iter()
                .copied()
                .filter(|p| p.is_finite())
                .collect();
            if before.is_empty() {
                return Err(Error::File {
                    path: log.path.clone(),
                    message: "no tank-pressure reading before the valve opens".into(),
                });
            }
            let p_start = stats::median(&before);
            Ok(Prepared {
                log,
                edge,
                motion: motion::motion(&log.t, &log.d),
                p_start,
            })
        })
        .collect()
}

/// Internal parameter layout: V_t mL, bore mm, effect parameters (each leak as a rate,
/// 1/tau or 1/tau_a in 1/s, `F_off` N and `P_off` kPa for the offset), then P_t0 kPa gauge per log.
struct Layout {
    effects: Vec<Effect>,
    n_logs: usize,
}

impl Layout {
    fn n_model(&self) -> usize {
        2 + self
            .effects
            .iter()
            .map(|e| e.params(Kind::Actuator).len())
            .sum::<usize>()
    }
    /// Each effect with the index of its first parameter in the solver vector.
    fn slots(&self) -> impl Iterator<Item = (Effect, usize)> + '_ {
        self.effects.iter().scan(2, |at, e| {
            let k = *at;
            *at += e.params(Kind::Actuator).len();
            Some((*e, k))
        })
    }
    /// The sensor offsets at `x` (`F_off` N, `P_off` kPa), zero without `load-cell-offset`.
    fn offset(&self, x: &[f64]) -> SensorOffset {
        self.slots()
            .find(|(e, _)| *e == Effect::LoadCellOffset)
            .map(|(_, k)| SensorOffset {
                force: x[k],
                pressure: x[k + 1] * KPA,
            })
            .unwrap_or(SensorOffset::NONE)
    }
    /// The readings' lags at `x` (`tau_F`, `tau_P` s by their magnitudes), zero without
    /// `sensor-lag`.
    fn lag(&self, x: &[f64]) -> crate::model::lag::SensorLag {
        self.slots()
            .find(|(e, _)| *e == Effect::SensorLag)
            .map(|(e, k)| {
                let si = |i: usize| e.params(Kind::Actuator)[i].si(x[k + i]);
                crate::model::lag::SensorLag {
                    force: si(0),
                    pressure: si(1),
                }
            })
            .unwrap_or_default()
    }
    /// The model of `x`. The tank volume and the index enter through their magnitude
    /// and the leak as a rate of either sign, so every trial step of the solver is a
    /// model it can evaluate (the solver stops outright where residuals are undefined).
    fn model(&self, x: &[f64], p0: f64) -> Option<ActuatorModel> {
        let mut a = ActuatorModel::baseline(x[0].abs() * ML, x[1] * MM, p0, 0.0);
        a.effects = self.effects.clone();
        for (e, k) in self.slots() {
            // SI through the row's transform (`n` by its magnitude, the leak `tau = 1 / x`)
            let specs = e.params(Kind::Actuator);
            let si = |i: usize| Ok::<f64, ()>(specs[i].si(x[k + i]));
            if !a.set_effect(e, si).ok()? {
                return None;
            }
        }
        let ok = x.iter().all(|v| v.is_finite())
            && a.v_t > 0.0
            && a.area > 0.0
            && a.v_t + a.v_d > 0.0
            && a.n > 0.0;
        ok.then_some(a)
    }
    /// The model's parameters in solver order: each effect's rows ([`ParamSpec`]).
    fn specs(&self) -> impl Iterator<Item = &'static ParamSpec> + '_ {
        self.effects
            .iter()
            .flat_map(|e| e.params(Kind::Actuator).iter())
    }
    fn scales(&self) -> Vec<f64> {
        let mut s = vec![200.0, 30.0];
        s.extend(self.specs().map(|p| p.scale));
        s.extend(std::iter::repeat_n(100.0, self.n_logs));
        s
    }
    /// names and units (file units) of the model parameters, and the value in file units
    /// and d(file value)/d(internal value) of each
    fn to_file(&self, x: &[f64]) -> Vec<(&'static str, &'static str, f64, f64)> {
        // V_t and bore enter through their magnitude (see `model`)
        let mut out = vec![
            ("V_t", "mL", x[0].abs(), x[0].signum()),
            ("bore", "mm", x[1].abs(), x[1].signum()),
        ];
        out.extend(self.specs().zip(&x[2..]).map(|(s, &v)| {
            let (value, dv) = s.file_value(v);
            (s.name, s.unit, value, dv)
        }));
        out
    }
}

/// The actuator's least-squares problem: the force from each valve edge on and the
/// tank pressure, each over its noise floor, against the model of the solver's `x`.
pub struct ActuatorProblem<'a> {
    logs: &'a [Prepared<'a>],
    layout: Layout,
    /// the user effects' terms, their parameters after the per-log values
    user: &'a crate::fit::user_terms::UserTerms,
    p0: f64,
    sigma_f: f64,
    sigma_p: f64,
}

impl ActuatorProblem<'_> {
    fn simulate(&self, x: &[f64]) -> Option<Vec<(Vec<f64>, Vec<f64>)>> {
        let a = self.layout.model(x, self.p0)?;
        let off = self.layout.offset(x);
        let lag = self.layout.lag(x);
        let k = self.layout.n_model();
        Some(
            self.logs
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let sim =
                        a.simulate(&p.log.t, &p.log.d, p.edge.index, x[k + i] * KPA, &p.motion);
                    let (mut f, mut pr) = readings(sim, off);
                    if !self.user.is_empty() {
                        let u = self.user.values(&x[k + self.logs.len()..]);
                        let vars = output::physical(p, &pr, a.area);
                        let mut walk =
                            crate::fit::user_states::StateWalk::new(&self.user.layout(), 0);
                        for (i, v) in vars.iter().enumerate() {
                            let (tf, tp) = self.user.terms_at(&mut walk, (v[4], v, &u));
                            f[i] += tf;
                            pr[i] += tp * KPA;
                        }
                    }
                    lag.apply(&p.log.t, &mut f, &mut pr);
                    (f, pr)
                })
                .collect(),
        )
    }
}

impl Problem for ActuatorProblem<'_> {
    fn n_params(&self) -> usize {
        self.layout.n_model() + self.logs.len() + self.user.n()
    }
    fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
        out.clear();
        let Some(sims) = self.simulate(x) else {
            return false;
        };
        // with a load-cell offset the force at rest before the edge reads F_off bare, the
        // one place it is not tied to P_off through A_pa: score it there too
        let all = self.layout.effects.contains(&Effect::LoadCellOffset);
        for (p, (f, pr)) in self.logs.iter().zip(&sims) {
            let e = if all { 0 } else { p.edge.index };
            out.extend(
                f[e..]
                    .iter()
                    .zip(&p.log.force[e..])
                    .map(|(m, y)| (m - y) / self.sigma_f),
            );
            out.extend(
                pr.iter()
                    .zip(&p.log.p_tank)
                    .map(|(m, y)| (m - y) / self.sigma_p),
            );
        }
        true
    }
    fn scales(&self) -> Vec<f64> {
        let mut s = self.layout.scales();
        s.resize(self.n_params(), 1.0);
        s
    }
}

/// The readings of a simulated (force, tank pressure): each plus its sensor offset.
fn readings((mut f, mut p): (Vec<f64>, Vec<f64>), off: SensorOffset) -> (Vec<f64>, Vec<f64>) {
    f.iter_mut().for_each(|v| *v = off.force_reading(*v));
    p.iter_mut().for_each(|v| *v = off.pressure_reading(*v));
    (f, p)
}

/// The regime of the samples before the valve opens: the tank holds `P_t0`, the
/// actuator `P0` (PHYSICS.md section 4).
pub const CLOSED: &str = "closed";

/// The regime name of a tank pressure (Pa gauge): `P_t0 NNN kPa`, to 10 kPa.
pub fn pressure_regime(p_t0_gauge: f64) -> String {
    format!("P_t0 {:.0} kPa", (p_t0_gauge / KPA / 10.0).round() * 10.0)
}

/// Fit the quasi-static actuator to `logs` on `rig` ([`crate::fit::fitter::run`] with [`Actuator`]).
pub fn fit_actuator(logs: &[ActuatorLog], rig: &Rig, opts: &FitOptions) -> Result<ActuatorFit> {
    super::fitter::run::<Actuator>(logs, rig, opts)
}

#[cfg(test)]
mod tests;
