//! The Boyle-law pump fit: every log simulated from its first tank-pressure reading,
//! force and tank pressure scored together, each divided by its noise floor (widened
//! where the noise in the measured `d` moves the prediction: [`weights`]).
//!
//! Solver parameterisation: the rig's five geometric parameters each mapped through a
//! sigmoid into a physical range around the rig's nominal value, so that a model that
//! lacks an effect cannot explain it away with a vanishing bore or a huge tank (a
//! baseline fit of leaky data does exactly that without bounds): `V_t` in [0.2, 5] x
//! nominal, bores in [0.75, 1.33] x nominal (both on a log scale), `l2` in
//! [0.3 l2_nom, d_max - 2 mm], `l1` in [l2 + 0.05 mm, d_max]; then each effect's
//! parameters in file units (`F_c` N, `c_v` N*s/mm, `V_c` mL, `dP_c` kPa, `n`, the leak
//! as the rate `1/tau` in 1/s, the sensor offsets `F_off` N and `P_off` kPa), then one
//! initial tank pressure (kPa gauge) per log.

use super::prepare::{stroke_infos, Prepared};
use super::PumpPrediction;
use crate::effect_file::formula::Vars;
use crate::fit::user_terms::UserTerms;
use crate::fit::{self, Problem};
use crate::model::lag::Lag;
use crate::model::offset::SensorOffset;
use crate::model::pump::BoyleParams;
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::units::KPA;
use crate::Result;

pub use fitter::Boyle;
pub use layout::BoyleLayout;

/// The Boyle-law pump's least-squares problem: every log simulated from its first tank
/// pressure, force and tank pressure over their effective noise floors ([`weights`]).
pub struct BoyleProblem<'a> {
    logs: &'a [Prepared<'a>],
    layout: BoyleLayout,
    /// the user effects' terms, their parameters after the layout's ([`crate::fit::user_terms`])
    user: &'a UserTerms,
    /// per log, each sample's stroke index (empty without user terms)
    stroke_of: Vec<Vec<f64>>,
    /// every reading's inverse noise floor ([`weights`])
    inv_sigma: weights::InvSigma,
    /// each log's shortest pump length, m (the model's domain: [`Self::params_in_domain`])
    d_min: Vec<f64>,
}

impl<'a> BoyleProblem<'a> {
    /// The problem over `logs` in `layout`, each reading over its `inv_sigma`.
    fn new(
        logs: &'a [Prepared<'a>],
        layout: BoyleLayout,
        inv_sigma: weights::InvSigma,
        user: &'a UserTerms,
    ) -> Self {
        let d_min = logs
            .iter()
            .map(|p| p.d.iter().copied().fold(f64::INFINITY, f64::min))
            .collect();
        let stroke_of = match user.is_empty() {
            true => vec![],
            false => (logs.iter())
                .map(|p| crate::effect_file::vars::stroke_index(&p.strokes, p.t.len()))
                .collect(),
        };
        BoyleProblem {
            logs,
            layout,
            user,
            stroke_of,
            inv_sigma,
            d_min,
        }
    }
}

impl BoyleProblem<'_> {
    /// Residuals of log `j`: forces first, then tank pressures, each over its noise floor,
    /// the user terms added to the readings.
    fn log_residuals(&self, params: &BoyleParams, x: &[f64], j: usize, out: &mut [f64]) {
        let p = &self.logs[j];
        let n = p.t.len();
        let (rf, rp) = out.split_at_mut(n);
        let (sf, sp) = self.inv_sigma[j].split_at(n);
        let off = self.layout.offset(x);
        let lag = self.layout.lag(x);
        let (mut lag_f, mut lag_p) = (Lag::new(lag.force), Lag::new(lag.pressure));
        let u = self.user_values(x);
        let mut walk = crate::fit::user_states::StateWalk::new(&self.user.layout(), 0);
        params.run_from(
            &p.t,
            &p.d,
            &p.motion,
            x[self.layout.n_model() + j] * KPA,
            p.chamber,
            |i, f, pt, _, _, _| {
                let (mut fr, mut pr) = (off.force_reading(f), off.pressure_reading(pt));
                if !self.user.is_empty() {
                    let area = params.geometry.area(p.d[i]);
                    let vars =
                        self.vars(j, i, params.chamber_gauge(f, &p.motion, i, area), pt, area);
                    let (tf, tp) = self.user.terms_at(&mut walk, (p.t[i], &vars, &u));
                    fr += tf;
                    pr += tp * KPA;
                }
                if lag.any() {
                    (fr, pr) = (lag_f.step(p.t[i], fr), lag_p.step(p.t[i], pr));
                }
                rf[i] = (fr - p.force[i]) * sf[i];
                rp[i] = weights::weighed(pr, p.p_tank[i], sp[i]);
            },
        );
    }

    /// The user terms' parameters at solver vector `x` (after the layout's).
    fn user_values(&self, x: &[f64]) -> Vec<f64> {
        self.user.values(&x[self.layout.n_params()..])
    }

    /// The variables of the user terms at sample `i` of log `j` (SI in: the chamber's
    /// gauge pressure `p_c` and the model's tank pressure `p_t`, Pa, the active area m^2):
    /// `P_t` is the model's tank pressure, so that a term may say what the reading of it
    /// is (a lagging transducer's state follows the model's pressure, not its own reading).
    fn vars(&self, j: usize, i: usize, p_c: f64, p_t: f64, area: f64) -> Vars {
        let p = &self.logs[j];
        crate::effect_file::vars::sample(
            p.d[i],
            -p.motion.speed.get(i).copied().unwrap_or(0.0),
            p_c,
            p_t,
            p.t[i],
            self.stroke_of[j][i],
            area,
        )
    }
}

impl BoyleProblem<'_> {
    /// The physical parameters at `x`, None outside the model's domain (a chamber with
    /// no volume at some log's shortest length).
    fn params_in_domain(&self, x: &[f64]) -> Option<BoyleParams> {
        let params = self.layout.params(x)?;
        let g = &params.geometry;
        let ok = self.d_min.iter().all(|&d| g.volume(d) > 0.0);
        ok.then_some(params)
    }
}

/// `f(j)` for `j < n`, one thread per log (the logs are simulated independently).
fn per_log<R: Send>(n: usize, f: impl Fn(usize) -> R + Sync) -> Vec<R> {
    if n <= 1 {
        return (0..n).map(f).collect();
    }
    std::thread::scope(|sc| {
        let handles: Vec<_> = (0..n)
            .map(|j| {
                let f = &f;
                sc.spawn(move || f(j))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("log thread"))
            .collect()
    })
}

impl Problem for BoyleProblem<'_> {
    fn n_params(&self) -> usize {
        self.layout.n_params() + self.user.n()
    }
    fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
        out.clear();
        let Some(params) = self.params_in_domain(x) else {
            return false;
        };
        let parts = log_parts(self.logs, out);
        per_log(self.logs.len(), |j| {
            let mut part = parts[j].lock().expect("one thread per log");
            self.log_residuals(&params, x, j, &mut **part);
        });
        out.iter().all(|r| r.is_finite())
    }
    fn scales(&self) -> Vec<f64> {
        let mut s = self.layout.scales();
        s.resize(self.n_params(), 1.0);
        s
    }
    /// Analytic, along the simulation ([`sensitivity`]); checked against central
    /// differences in its tests.
    fn jacobian(&self, x: &[f64]) -> Option<nalgebra::DMatrix<f64>> {
        let params = self.params_in_domain(x)?;
        Some(sensitivity::jacobian(self, &params, x))
    }
    /// Streamed from the analytic sensitivities, one log per thread ([`sensitivity`]).
    fn normal_equations(&self, x: &[f64], _fd_step: f64) -> Option<fit::NormalEquations> {
        let params = self.params_in_domain(x)?;
        Some(sensitivity::normal_equations(self, &params, x, None))
    }
    fn streams_normal_equations(&self) -> bool {
        true
    }
    /// The residuals are the real parts of the same pass ([`sensitivity`]).
    fn residuals_and_normal_equations(
        &self,
        x: &[f64],
        _fd_step: f64,
        out: &mut Vec<f64>,
    ) -> Option<fit::NormalEquations> {
        out.clear();
        let params = self.params_in_domain(x)?;
        let ne = sensitivity::normal_equations(self, &params, x, Some(out));
        out.iter().all(|r| r.is_finite()).then_some(ne)
    }
    fn fuses_residuals(&self) -> bool {
        true
    }
}

/// `out` sized for every log's residuals (its forces, then its tank pressures, log after
/// log), cut into one part per log, each behind a lock for the log's thread.
fn log_parts<'o>(logs: &[Prepared], out: &'o mut Vec<f64>) -> Vec<std::sync::Mutex<&'o mut [f64]>> {
    let total: usize = logs.iter().map(|p| 2 * p.t.len()).sum();
    out.resize(total, 0.0);
    let mut parts = vec![];
    let mut rest = out.as_mut_slice();
    for p in logs {
        let (a, b) = rest.split_at_mut(2 * p.t.len());
        parts.push(std::sync::Mutex::new(a));
        rest = b;
    }
    parts
}

/// The covariance of the file values, `G C G^T` over the first `k` (model) solver
/// variables, `G = d file / d x` ([`BoyleLayout::file_values`]).
fn file_covariance(covariance: &[Vec<f64>], g: &[Vec<f64>], k: usize) -> Vec<Vec<f64>> {
    let mut cov = vec![vec![0.0; k]; k];
    for a in 0..k {
        for b in 0..k {
            let mut s = 0.0;
            for i in 0..k {
                for j in 0..k {
                    if g[a][i] != 0.0 && g[b][j] != 0.0 {
                        s += g[a][i] * covariance[i][j] * g[b][j];
                    }
                }
            }
            cov[a][b] = s;
        }
    }
    cov
}

/// The readings the model predicts: the simulation plus the sensor offsets (with
/// `with_physical`, also each sample's variables that user effects act through), one
/// log per thread.
fn predictions(
    params: &BoyleParams,
    offset: SensorOffset,
    prepared: &[Prepared],
    p_t0: &[f64],
    with_physical: bool,
) -> Vec<PumpPrediction> {
    per_log(prepared.len(), |j| {
        let (p, pt0) = (&prepared[j], p_t0[j]);
        let mut sim = crate::model::pump::Simulation::default();
        params.simulate_into(&p.t, &p.d, &p.motion, pt0, p.chamber, &mut sim);
        // the chamber's gauge pressure is the model's force less friction, over the area,
        // before the readings' offsets (a tare of the load cell is not in the chamber)
        let g = params.geometry;
        let physical = if !with_physical {
            vec![]
        } else {
            super::physical(
                p,
                |i| params.chamber_gauge(sim.force[i], &p.motion, i, g.area(p.d[i])),
                |i| sim.p_tank[i],
                |d| g.area(d),
            )
        };
        sim.force
            .iter_mut()
            .for_each(|f| *f = offset.force_reading(*f));
        sim.p_tank
            .iter_mut()
            .for_each(|q| *q = offset.pressure_reading(*q));
        // the predicted knee of each stroke: the first valve opening inside it
        let knees: Vec<Option<f64>> = p
            .strokes
            .iter()
            .map(|s| {
                sim.knees
                    .iter()
                    .find(|k| k.0 > s.start && k.0 <= s.turn)
                    .map(|k| k.1)
            })
            .collect();
        let strokes = stroke_infos(p, &sim.force, &knees, |d| params.geometry.area(d));
        PumpPrediction {
            physical,
            path: p.path.clone(),
            force: sim.force,
            p_tank: sim.p_tank,
            regime: sim.regime,
            strokes,
        }
    })
}

/// Evaluate a boyle model file over prepared logs.
pub fn predict(
    model: &ModelFile,
    prepared: &[Prepared],
    _rig: &Rig,
) -> Result<Vec<PumpPrediction>> {
    let params = crate::model::pump::evaluate::boyle_params(model)?;
    let offset = SensorOffset::of_model_file(model);
    let p_t0: Vec<f64> = prepared
        .iter()
        .map(|p| {
            crate::modelfile::per_log::per_log(&model.nuisance, &p.path, "P_t0")
                .map(|v| v.value * KPA)
                // the readings hold the pressure sensor's offset, the tank does not
                .unwrap_or(p.p_t0 - offset.pressure)
        })
        .collect();
    Ok(predictions(&params, offset, prepared, &p_t0, true))
}

mod fitter;
mod layout;
mod sensitivity;
mod weights;

#[cfg(test)]
mod tests;
