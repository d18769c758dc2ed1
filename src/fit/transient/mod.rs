//! Fitting the valve-step transient ODE (PHYSICS.md section 5, eqs. 7-8) jointly to every
//! transient log.
//!
//! Each log's force is modelled as `F_ref * y(t)`, `y` the ODE's response (through the line
//! filter with `line-resonance`) to a step at its valve command. `F_ref` is
//! `F_static(d_hold)` from an actuator model when given (then `k3 = F_static / plateau`),
//! else the log's own plateau (then `k3 ~ 1`). Free: `omega_n`, `zeta`, `k3`, the
//! effects' parameters, and per log the instant of the command inside the sample interval
//! where `Valve` goes 0 -> 1 (a bounded nuisance parameter: it cannot stand in for a valve
//! delay). Scored: every force sample, divided by the force noise floor.
//!
//! With `load-cell-offset` the reading is `F_off + F_scale y(t)`: the log reads `F_off`
//! before the step, and `F_scale` is `F_ref` for a static normalisation but the plateau
//! less the offset (`F_ref - F_off`) for a plateau one, so that `y` still settles to
//! `1 / k3 ~ 1` (PHYSICS.md section 6).
//!
//! With `sensor-lag` that reading goes through the load cell's first-order lag,
//! `tau_F dF_meas/dt = F - F_meas`, started settled at each log's first sample and
//! integrated exactly for `F` linear between samples ([`crate::model::lag`]), as the
//! simulator lags its logs; the plateau is a settled reading, so `F_scale` is unchanged.
//!
//! User effects whose kinds hold `transient` add their `force` term to the reading,
//! `F_off + F_scale y(t_i) + T(x_i, u)` ([`crate::fit::user_terms`]), in the variables a
//! valve step gives ([`crate::effect_file::vars::TRANSIENT`]): `t` (the log's time, s),
//! `d` (the held displacement, mm: the median of the log's extension, 0 without one),
//! `v = 0`, `P_t` (the log's tank gauge pressure before the edge, kPa) and `A` (the
//! piston area, mm^2: the `--static` model's, else the rig's bore). A plateau holds the
//! term too, so for a plateau normalisation `F_scale = F_ref - F_off - mean_w T`, the
//! term's mean over the plateau's window `w` (the log's last 15 %). Their parameters sit
//! last in the solver's vector, after the command instants.

mod fitter;
mod held;
mod output;
mod sensitivity;
mod start;
pub use fitter::Transient;
use output::model_file;
pub use output::predict_transient;
pub use start::spectrum;

use super::{FitResult, Problem};
use crate::dataset::{Kind, TransientLog};
use crate::effect_file::formula::Vars;
use crate::effect_file::vars;
use crate::fit::user_terms::UserTerms;
use crate::fit::FitOptions;
use crate::model::actuator::ActuatorModel;
use crate::model::transient::{TransientModel, P_REF};
use crate::model::{Effect, ParamSpec};
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::segment::valve::{valve_edge, ValveEdge};
use crate::stats;
use crate::{Error, Result};
use std::path::PathBuf;

/// A fitted transient model.
#[derive(Debug, Clone)]
pub struct TransientFit {
    /// the model at the optimum
    pub model: TransientModel,
    /// the solver's result, internal parameterisation `[omega_n, zeta, k3, effects.., edges..]`
    pub result: FitResult,
    /// per log: model against data
    pub predictions: Vec<TransientPrediction>,
    /// the model file (not yet written; `write_new` it)
    pub model_file: ModelFile,
}

/// Per-sample model and data of one transient log.
#[derive(Debug, Clone)]
pub struct TransientPrediction {
    /// the log
    pub path: PathBuf,
    /// time, s
    pub t: Vec<f64>,
    /// measured force, pushing positive, N
    pub force_measured: Vec<f64>,
    /// modelled force, N
    pub force: Vec<f64>,
    /// the normalising force F_ref, N
    pub f_ref: f64,
    /// the valve command instant, s
    pub t_c: f64,
    /// tank pressure before the edge, Pa gauge (NaN when the log has none)
    pub p_t0_gauge: f64,
    /// regime of each sample: `before`, `rise` or `after`
    pub regime: Vec<&'static str>,
    /// per sample, the variables user effects act through
    /// ([`crate::effect_file::vars::transient_sample`])
    pub physical: Vec<Vars>,
}

pub(crate) struct Prepared<'a> {
    pub(crate) log: &'a TransientLog,
    pub(crate) edge: ValveEdge,
    pub(crate) p_t0: f64,
    pub(crate) plateau: f64,
    pub(crate) f_ref: f64,
    /// whether `f_ref` is the log's own plateau (a reading, so it holds the force offset)
    pub(crate) by_plateau: bool,
    /// per sample, the variables user effects act through
    pub(crate) vars: Vec<Vars>,
}

/// The rows `plateau` averages: the last 15 % of those after the valve edge.
pub(crate) fn plateau_window(n: usize, edge_index: usize) -> std::ops::Range<usize> {
    let w = (n - edge_index) * 15 / 100;
    n - w..n
}

/// The held displacement of a log, m: the median of its extension readings, 0 without any.
fn d_hold(log: &TransientLog) -> f64 {
    let d: Vec<f64> = log.d.iter().copied().filter(|v| v.is_finite()).collect();
    if d.is_empty() {
        0.0
    } else {
        stats::median(&d)
    }
}

/// The variables of each sample of `log` for user effects: `t`, the held `d`, `v = 0`,
/// the tank pressure `p_t0` (Pa gauge) and the area `area` (m^2).
pub(crate) fn log_vars(log: &TransientLog, p_t0: f64, area: f64) -> Vec<Vars> {
    let d = d_hold(log);
    log.t
        .iter()
        .map(|&t| vars::transient_sample(d, p_t0, t, area))
        .collect()
}

/// The user terms of one log at the physical values `u`: the term at each sample, N
/// (empty without user effects), and its mean over the plateau's window.
#[derive(Debug, Clone, Default)]
pub(crate) struct Terms {
    pub(crate) at: Vec<f64>,
    pub(crate) plateau: f64,
}

impl Terms {
    /// `T(x_i, u)` of `user` at each sample of `p`, and its mean over the plateau window.
    pub(crate) fn of(p: &Prepared<'_>, user: &UserTerms, u: &[f64]) -> Terms {
        if user.is_empty() {
            return Terms::default();
        }
        let at: Vec<f64> = p.vars.iter().map(|x| user.force(x, u)).collect();
        let w = plateau_window(at.len(), p.edge.index);
        let plateau = at[w.clone()].iter().sum::<f64>() / w.len().max(1) as f64;
        Terms { at, plateau }
    }
}

/// The plateau of a log: the mean of its last 15 %, which must agree with the 15 %
/// before it (to 1 % and the noise), else the force never settled.
pub fn plateau(log: &TransientLog, edge: &ValveEdge, sigma: f64) -> Result<f64> {
    let n = log.force.len() - edge.index;
    let w = n * 15 / 100;
    if w < 10 {
        return Err(Error::File {
            path: log.path.clone(),
            message: format!("only {n} rows after the valve edge: too few to find the plateau"),
        });
    }
    let end = log.force.len();
    let mean = |a: usize, b: usize| log.force[a..b].iter().sum::<f64>() / (b - a) as f64;
    let (last, prev) = (mean(end - w, end), mean(end - 2 * w, end - w));
    let tol = 0.01 * last.abs() + 5.0 * sigma * (2.0 / w as f64).sqrt();
    if (last - prev).abs() > tol || last.abs() < 20.0 * sigma {
        return Err(Error::File {
            path: log.path.clone(),
            message: format!(
                "the force never settles to a plateau: its last 15 % averages {last:.3} N, the 15 % before {prev:.3} N; \
                 record longer after the valve edge, or normalise by an actuator model with --static"
            ),
        });
    }
    Ok(last)
}

/// Each log at its valve edge, with its tank pressure, plateau, `F_ref` and the variables
/// of user effects (`A` from the `--static` model, else from `rig`'s bore).
pub(crate) fn prepare<'a>(
    logs: &'a [TransientLog],
    opts: &FitOptions,
    rig: &Rig,
    need_p: bool,
) -> Result<Vec<Prepared<'a>>> {
    if logs.is_empty() {
        return Err(Error::Data(
            "no transient logs: the data set needs transient/*.csv".into(),
        ));
    }
    let actuator = opts
        .static_model
        .as_ref()
        .map(ActuatorModel::from_model_file)
        .transpose()?;
    let area = actuator.as_ref().map_or(
        std::f64::consts::PI * 0.25 * rig.actuator_bore * rig.actuator_bore,
        |a| a.area,
    );
    let uses_p = opts
        .user
        .effects()
        .iter()
        .find(|e| e.force.as_ref().is_some_and(|f| f.uses_var("P_t")));
    logs.iter()
        .map(|log| {
            let edge = valve_edge(&log.t, &log.valve, &log.lines, &log.path)?;
            let before: Vec<f64> = log.p_tank.iter().take(edge.index).copied().filter(|p| p.is_finite()).collect();
            let p_t0 = if before.is_empty() { f64::NAN } else { stats::median(&before) };
            if (need_p || actuator.is_some()) && (p_t0.is_nan() || p_t0 <= 0.0) {
                return Err(Error::File {
                    path: log.path.clone(),
                    message: "needs a positive tank pressure before the valve edge (for --static or pressure-dependence), found none".into(),
                });
            }
            if let Some(e) = uses_p.filter(|_| p_t0.is_nan()) {
                return Err(Error::File {
                    path: log.path.clone(),
                    message: format!("the user effect `{}` uses P_t, the tank pressure before the valve edge, and this log has none: add the tank pressure channel, or write the term without P_t", e.name),
                });
            }
            let sigma = stats::noise_floor(&log.force);
            let plateau = match &actuator {
                None => plateau(log, &edge, sigma)?,
                Some(_) => plateau(log, &edge, sigma).unwrap_or_else(|_| log.force[log.force.len() - 1]),
            };
            let f_ref = match &actuator {
                None => plateau,
                Some(a) => a.force_static_at(d_hold(log), p_t0),
            };
            let vars = log_vars(log, p_t0, area);
            Ok(Prepared { log, edge, p_t0, plateau, f_ref, by_plateau: actuator.is_none(), vars })
        })
        .collect()
}

/// Internal layout: `omega_n` rad/s, `zeta`, `k3`, effects (`tau_d` ms, `beta`, `f_r` Hz,
/// `zeta_r`, `F_off` N, `tau_F` s), then per log `s` with `t_c = t_before + dt (1 + sin s) / 2`.
pub(crate) struct Layout {
    pub(crate) effects: Vec<Effect>,
}

impl Layout {
    pub(crate) fn n_model(&self) -> usize {
        3 + self
            .effects
            .iter()
            .map(|e| e.params(Kind::Transient).len())
            .sum::<usize>()
    }
    /// The model of `x`. Scales and rates enter through their magnitude (`omega_n`,
    /// `zeta`, `k3`, `f_r`, `zeta_r`), so every trial step of the solver is a valid model
    /// (the solver stops outright where residuals are undefined).
    pub(crate) fn model(&self, x: &[f64]) -> Option<TransientModel> {
        let mut m = TransientModel::baseline(x[0].abs(), x[1].abs(), x[2].abs());
        m.effects = self.effects.clone();
        let mut j = 3;
        for &e in &self.effects {
            // SI through the row's transform (`f_r`, `zeta_r` by their magnitudes)
            let specs = e.params(Kind::Transient);
            let si = |i: usize| Ok::<f64, ()>(specs[i].si(x[j + i]));
            if !m.set_effect(e, si).ok()? {
                return None;
            }
            j += specs.len();
        }
        let ok = x.iter().all(|v| v.is_finite()) && m.omega_n > 0.0 && m.zeta > 0.0 && m.k3 > 0.0;
        let line_ok = m.line.is_none_or(|(f, z)| f > 0.0 && z > 0.0);
        (ok && line_ok).then_some(m)
    }
    /// The effects' parameters in solver order: each effect's rows ([`ParamSpec`]).
    pub(crate) fn specs(&self) -> impl Iterator<Item = &'static ParamSpec> + '_ {
        self.effects
            .iter()
            .flat_map(|e| e.params(Kind::Transient).iter())
    }
    /// Where `effect`'s parameters start in the solver's vector, None without it.
    pub(crate) fn at(&self, effect: Effect) -> Option<usize> {
        let mut j = 3;
        for e in &self.effects {
            if *e == effect {
                return Some(j);
            }
            j += e.params(Kind::Transient).len();
        }
        None
    }
    /// The force offset `F_off` at `x`, N (0 without `load-cell-offset`).
    pub(crate) fn offset(&self, x: &[f64]) -> f64 {
        self.at(Effect::LoadCellOffset).map_or(0.0, |j| x[j])
    }
    /// The force reading's lag `tau_F` at `x`, s, by its magnitude (0 without
    /// `sensor-lag`).
    pub(crate) fn lag(&self, x: &[f64]) -> f64 {
        let spec = &Effect::SensorLag.params(Kind::Transient)[0];
        self.at(Effect::SensorLag).map_or(0.0, |j| spec.si(x[j]))
    }
    /// d(magnitude)/d(x) of each model parameter: the sign of those that enter as `|x|`.
    pub(crate) fn signs(&self, x: &[f64]) -> Vec<f64> {
        let mut s: Vec<f64> = x[..3].iter().map(|v| v.signum()).collect();
        s.extend(self.specs().zip(&x[3..]).map(|(p, &v)| p.file_value(v).1));
        s
    }
    /// The model parameters' values as the model file records them: `k1`, `k2`, `k3`,
    /// then the effects' by their rows' transforms; None outside the model's domain.
    pub(crate) fn file_values(&self, x: &[f64]) -> Option<Vec<f64>> {
        let m = self.model(x)?;
        let mut v = vec![m.k1(), m.k2(), m.k3];
        v.extend(self.specs().zip(&x[3..]).map(|(p, &x)| p.file_value(x).0));
        Some(v)
    }
    fn scales(&self, n_logs: usize) -> Vec<f64> {
        let mut s = vec![50.0, 0.5, 1.0];
        s.extend(self.specs().map(|p| p.scale));
        s.extend(std::iter::repeat_n(1.0, n_logs));
        s
    }
}

/// The command instant of a log for the nuisance value `s`.
pub(crate) fn t_c(edge: &ValveEdge, s: f64) -> f64 {
    edge.t_before + (edge.t_after - edge.t_before) * 0.5 * (1.0 + s.sin())
}

/// The force `F_scale y` scales the response by: `F_ref`, less the offset `f_off` (N) and
/// the user terms' plateau mean `t_plateau` (N) when `F_ref` is the log's plateau, a
/// reading that holds both.
fn scale(p: &Prepared<'_>, f_off: f64, t_plateau: f64) -> f64 {
    if p.by_plateau {
        p.f_ref - f_off - t_plateau
    } else {
        p.f_ref
    }
}

/// What the load cell adds to the force it reads: the offset `F_off`, N, and the lag
/// `tau_F`, s (`sensor-lag`; 0: none), PHYSICS.md section 6.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Reading {
    pub(crate) f_off: f64,
    pub(crate) tau_f: f64,
}

impl Reading {
    /// The reading at the solver's `x`.
    pub(crate) fn of(layout: &Layout, x: &[f64]) -> Reading {
        Reading {
            f_off: layout.offset(x),
            tau_f: layout.lag(x),
        }
    }
}

/// The force reading the model predicts for log `p`: `F_i = f_off + F_scale y(t_i) + T_i`,
/// N (`T_i` the user terms, `terms`), then, with a lag `tau_F`, read through
/// `tau_F dF_meas/dt = F - F_meas` from settled at the first sample, `F` linear between
/// samples ([`crate::model::lag::Lag`]).
pub(crate) fn simulate(
    m: &TransientModel,
    p: &Prepared<'_>,
    s: f64,
    reading: Reading,
    terms: &Terms,
) -> Vec<f64> {
    let p_t0 = if p.p_t0.is_finite() { p.p_t0 } else { P_REF };
    let f_off = reading.f_off;
    let f = scale(p, f_off, terms.plateau);
    let mut out: Vec<f64> = m
        .response(&p.log.t, t_c(&p.edge, s), p_t0)
        .into_iter()
        .map(|y| f_off + y * f)
        .collect();
    out.iter_mut().zip(&terms.at).for_each(|(f, t)| *f += t);
    if reading.tau_f != 0.0 {
        crate::model::lag::Lag::apply(reading.tau_f, &p.log.t, &mut out);
    }
    out
}

/// The transient's least-squares problem: every force sample over the force noise
/// floor, against the ODE's response of the solver's `x` (and the user terms).
pub struct TransientProblem<'a> {
    logs: &'a [Prepared<'a>],
    layout: Layout,
    /// the user effects' terms, their parameters after the command instants
    user: &'a UserTerms,
    sigma: f64,
    /// hold every command instant at the middle of its edge interval: with a valve delay
    /// free, where the command fell inside its sample interval and the delay are one
    /// direction the data cannot split (tau_d's error carries the dt^2/12 for it)
    hold_edges: bool,
}

impl Problem for TransientProblem<'_> {
    fn n_params(&self) -> usize {
        self.user_at() + self.user.n()
    }
    fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
        out.clear();
        let Some(m) = self.layout.model(x) else {
            return false;
        };
        let k = self.layout.n_model();
        let u = self.user.values(&x[self.user_at()..]);
        for (i, p) in self.logs.iter().enumerate() {
            let s = if self.hold_edges { 0.0 } else { x[k + i] };
            let terms = Terms::of(p, self.user, &u);
            let f = simulate(&m, p, s, Reading::of(&self.layout, x), &terms);
            out.extend(
                f.iter()
                    .zip(&p.log.force)
                    .map(|(a, b)| (a - b) / self.sigma),
            );
        }
        true
    }
    fn jacobian(&self, x: &[f64]) -> Option<nalgebra::DMatrix<f64>> {
        sensitivity::jacobian(self, x)
    }
    fn normal_equations(&self, x: &[f64], _fd_step: f64) -> Option<super::NormalEquations> {
        sensitivity::normal_equations(self, x)
    }
    fn scales(&self) -> Vec<f64> {
        let mut s = self.layout.scales(self.logs.len());
        s.extend(std::iter::repeat_n(1.0, self.user.n()));
        s
    }
}

impl TransientProblem<'_> {
    /// Where the user effects' parameters start in the solver's vector: after the model's
    /// and the command instants.
    pub(crate) fn user_at(&self) -> usize {
        self.layout.n_model() + self.logs.len()
    }
}

/// Fit the transient ODE to `logs` on `rig` ([`crate::fit::fitter::run`] with [`Transient`]).
pub fn fit_transient(logs: &[TransientLog], rig: &Rig, opts: &FitOptions) -> Result<TransientFit> {
    super::fitter::run::<Transient>(logs, rig, opts)
}

fn prediction(
    m: &TransientModel,
    p: &Prepared<'_>,
    s: f64,
    reading: Reading,
    terms: &Terms,
) -> TransientPrediction {
    let force = simulate(m, p, s, reading, terms);
    let f_off = reading.f_off;
    let tc = t_c(&p.edge, s);
    let t_s = tc + m.tau_d;
    let fin = f_off + scale(p, f_off, terms.plateau) / m.k3;
    // the rise ends where the model (its user terms aside) last leaves a 2 % band around
    // its final value
    let term = |i: usize| terms.at.get(i).copied().unwrap_or(0.0);
    let settle = (force.iter().enumerate())
        .zip(&p.log.t)
        .filter(|((i, f), _)| (*f - term(*i) - fin).abs() > 0.02 * fin.abs())
        .map(|(_, t)| *t)
        .fold(t_s, f64::max);
    let regime = p
        .log
        .t
        .iter()
        .map(|&t| {
            if t < t_s {
                "before"
            } else if t <= settle {
                "rise"
            } else {
                "after"
            }
        })
        .collect();
    TransientPrediction {
        path: p.log.path.clone(),
        t: p.log.t.clone(),
        force_measured: p.log.force.clone(),
        force,
        f_ref: p.f_ref,
        t_c: tc,
        p_t0_gauge: p.p_t0,
        regime,
        physical: p.vars.clone(),
    }
}
