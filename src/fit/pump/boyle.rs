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

use super::prepare::{noise_floors, stroke_infos, Prepared};
use super::{summarise, FittedParam, PumpFit, PumpFitOptions, PumpModelKind, PumpPrediction};
use crate::dataset::Kind;
use crate::fit::{self, Problem};
use crate::model::offset::SensorOffset;
use crate::model::pump::{BoyleParams, Geometry};
use crate::model::Effect;
use crate::modelfile::{Metrics, ModelFile};
use crate::rig::Rig;
use crate::stats;
use crate::units::{KPA, ML, MM, NS_PER_MM};
use crate::{Error, Result};

/// Where each parameter sits in the solver's vector for a set of effects.
#[derive(Debug, Clone, PartialEq)]
pub struct BoyleLayout {
    /// effects, in catalogue order
    pub effects: Vec<Effect>,
    /// number of logs (one initial tank pressure each)
    pub logs: usize,
    /// ambient pressure, Pa
    pub p0: f64,
    /// the ranges of `V_t`, `bore1`, `bore2`, `l2` (file units), and whether each is
    /// mapped on a log scale; `l1` lies between `l2 + 0.05 mm` and `d_max`
    pub bounds: [(f64, f64, bool); BASE - 1],
    /// pump length at the top of a stroke, mm
    pub d_max: f64,
}

const BASE: usize = 5;

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl BoyleLayout {
    /// The layout for these effects and logs, with ranges around the rig's nominal values.
    pub fn new(effects: Vec<Effect>, logs: usize, rig: &Rig) -> BoyleLayout {
        let (v, b1, b2) = (
            rig.tank_volume / ML,
            rig.pump_bore1 / MM,
            rig.pump_bore2 / MM,
        );
        let (l2, dmax) = (rig.pump_l2 / MM, rig.pump_initial_length / MM);
        BoyleLayout {
            effects,
            logs,
            p0: rig.p0,
            bounds: [
                (0.2 * v, 5.0 * v, true),
                (0.75 * b1, 1.33 * b1, true),
                (0.75 * b2, 1.33 * b2, true),
                (0.3 * l2, (dmax - 2.0).max(0.3 * l2 + 1.0), false),
            ],
            d_max: dmax,
        }
    }

    /// `l1` (mm) from `l2` (mm) and its solver value, and `d l1 / d x4`.
    fn l1_of(&self, l2: f64, x: f64) -> (f64, f64) {
        let lo = l2 + 0.05;
        let s = sigmoid(x);
        (
            lo + (self.d_max - lo) * s,
            (self.d_max - lo) * s * (1.0 - s),
        )
    }

    /// Geometric parameter `i` (file units) at solver value `x`, and its derivative.
    fn geo(&self, i: usize, x: f64) -> (f64, f64) {
        let (lo, hi, log) = self.bounds[i];
        let s = sigmoid(x);
        if log {
            let (a, b) = (lo.ln(), hi.ln());
            let v = (a + (b - a) * s).exp();
            (v, v * (b - a) * s * (1.0 - s))
        } else {
            (lo + (hi - lo) * s, (hi - lo) * s * (1.0 - s))
        }
    }

    /// The solver value of geometric parameter `i` at file value `v` (clamped inside its range).
    fn geo_inv(&self, i: usize, v: f64) -> f64 {
        let (lo, hi, log) = self.bounds[i];
        let u = if log {
            (v.max(1e-300).ln() - lo.ln()) / (hi.ln() - lo.ln())
        } else {
            (v - lo) / (hi - lo)
        };
        Self::logit(u)
    }

    /// A start inside the sigmoid's live range: a parent at a bound must still be able to move.
    fn logit(u: f64) -> f64 {
        let u = u.clamp(0.02, 0.98);
        (u / (1.0 - u)).ln()
    }

    /// Model parameters (without nuisance).
    pub fn n_model(&self) -> usize {
        BASE + self
            .effects
            .iter()
            .map(|e| e.params(Kind::Pump).len())
            .sum::<usize>()
    }
    /// All parameters.
    pub fn n_params(&self) -> usize {
        self.n_model() + self.logs
    }
    /// Where the first parameter of `e` sits in the solver vector.
    fn slot(&self, e: Effect) -> Option<usize> {
        let k = self.effects.iter().position(|x| *x == e)?;
        Some(
            BASE + self.effects[..k]
                .iter()
                .map(|x| x.params(Kind::Pump).len())
                .sum::<usize>(),
        )
    }
    /// The sensor offsets at solver vector `x` (`load-cell-offset`: `F_off` N, `P_off` kPa).
    pub fn offset(&self, x: &[f64]) -> SensorOffset {
        self.slot(Effect::LoadCellOffset)
            .map(|k| SensorOffset {
                force: x[k],
                pressure: x[k + 1] * KPA,
            })
            .unwrap_or(SensorOffset::NONE)
    }
    /// The physical parameters at solver vector `x`, or None outside the domain.
    pub fn params(&self, x: &[f64]) -> Option<BoyleParams> {
        let v_t = self.geo(0, x[0]).0 * ML;
        let (b1, b2) = (self.geo(1, x[1]).0 * MM, self.geo(2, x[2]).0 * MM);
        let l2 = self.geo(3, x[3]).0;
        let l1 = self.l1_of(l2, x[4]).0 * MM;
        let l2 = l2 * MM;
        let get = |e: Effect, default: f64| self.slot(e).map(|k| x[k]).unwrap_or(default);
        let v_c = get(Effect::DeadVolume, 0.0) * ML;
        let n = get(Effect::Polytropic, 1.0);
        if !(l2 > 0.0) || !(0.5..=2.0).contains(&n) || !v_t.is_finite() {
            return None;
        }
        Some(BoyleParams {
            p0: self.p0,
            v_t,
            geometry: Geometry::new(b1, b2, l2, l1, v_c),
            f_c: get(Effect::SealFriction, 0.0),
            c_v: get(Effect::ViscousFriction, 0.0) * NS_PER_MM,
            dp_c: get(Effect::ValveCracking, 0.0) * KPA,
            n,
            leak_rate: get(Effect::Leak, 0.0),
        })
    }
    /// File-unit values and names of the model parameters, and the Jacobian of the map
    /// from solver vector to them (for the covariance).
    fn file_values(&self, x: &[f64]) -> (Vec<(&'static str, &'static str, f64)>, Vec<Vec<f64>>) {
        let k = self.n_model();
        let mut g = vec![vec![0.0; k]; k];
        let gv: Vec<(f64, f64)> = (0..BASE - 1).map(|i| self.geo(i, x[i])).collect();
        let (l1, dl1) = self.l1_of(gv[3].0, x[4]);
        let s4 = sigmoid(x[4]);
        let mut v = vec![
            ("V_t", "mL", gv[0].0),
            ("bore1", "mm", gv[1].0),
            ("bore2", "mm", gv[2].0),
            ("l2", "mm", gv[3].0),
            ("l1", "mm", l1),
        ];
        g[0][0] = gv[0].1;
        g[1][1] = gv[1].1;
        g[2][2] = gv[2].1;
        g[3][3] = gv[3].1;
        g[4][3] = gv[3].1 * (1.0 - s4);
        g[4][4] = dl1;
        let mut i = BASE;
        for e in &self.effects {
            for spec in e.params(Kind::Pump) {
                if *e == Effect::Leak {
                    v.push((spec.name, spec.unit, 1.0 / x[i]));
                    g[i][i] = -1.0 / (x[i] * x[i]);
                } else {
                    v.push((spec.name, spec.unit, x[i]));
                    g[i][i] = 1.0;
                }
                i += 1;
            }
        }
        (v, g)
    }
    /// The solver start: from `start` (file units by name) where given, else the rig's
    /// nominal values and the effects' nominal magnitudes; tank pressures from the readings.
    pub fn start(
        &self,
        rig: &Rig,
        start: Option<&std::collections::BTreeMap<String, f64>>,
        p_t0: &[f64],
    ) -> Vec<f64> {
        let get = |name: &str, nominal: f64| {
            start
                .and_then(|s| s.get(name).copied())
                .filter(|v| v.is_finite())
                .unwrap_or(nominal)
        };
        let l2 = get("l2", rig.pump_l2 / MM);
        let l1 = get("l1", rig.pump_l1 / MM).max(l2 + 0.1);
        let mut x = vec![
            self.geo_inv(0, get("V_t", rig.tank_volume / ML)),
            self.geo_inv(1, get("bore1", rig.pump_bore1 / MM)),
            self.geo_inv(2, get("bore2", rig.pump_bore2 / MM)),
            self.geo_inv(3, l2),
            {
                let lo = self.geo(3, self.geo_inv(3, l2)).0 + 0.05;
                Self::logit((l1 - lo) / (self.d_max - lo))
            },
        ];
        for e in &self.effects {
            for spec in e.params(Kind::Pump) {
                x.push(match e {
                    Effect::Leak => 1.0 / get(spec.name, spec.nominal).max(1.0),
                    // offsets start at the baseline's zero: they enter linearly
                    Effect::LoadCellOffset => get(spec.name, 0.0),
                    _ => get(spec.name, spec.nominal),
                });
            }
        }
        x.extend(p_t0.iter().map(|p| p / KPA));
        x
    }
    fn scales(&self) -> Vec<f64> {
        let mut s = vec![1.0; BASE];
        for e in &self.effects {
            match e {
                Effect::SealFriction => s.push(1.0),
                Effect::ViscousFriction => s.push(0.05),
                Effect::DeadVolume => s.push(1.0),
                Effect::ValveCracking => s.push(10.0),
                Effect::Polytropic => s.push(1.0),
                Effect::Leak => s.push(1e-3),
                Effect::LoadCellOffset => s.extend([1.0, 1.0]),
                Effect::ValveDelay | Effect::PressureDependence | Effect::LineResonance => {
                    s.push(1.0)
                }
            }
        }
        s.extend(std::iter::repeat_n(100.0, self.logs));
        s
    }
}

struct BoyleProblem<'a> {
    logs: &'a [Prepared],
    layout: BoyleLayout,
    /// every reading's inverse noise floor ([`weights`])
    inv_sigma: weights::InvSigma,
}

impl BoyleProblem<'_> {
    /// Residuals of log `j`: forces first, then tank pressures, each over its noise floor.
    fn log_residuals(&self, params: &BoyleParams, x: &[f64], j: usize, out: &mut [f64]) {
        let p = &self.logs[j];
        let n = p.t.len();
        let (rf, rp) = out.split_at_mut(n);
        let (sf, sp) = self.inv_sigma[j].split_at(n);
        let off = self.layout.offset(x);
        params.run_from(
            &p.t,
            &p.d,
            &p.motion,
            x[self.layout.n_model() + j] * KPA,
            p.p_ch0,
            |i, f, pt, _, _, _| {
                rf[i] = (off.force_reading(f) - p.force[i]) * sf[i];
                rp[i] = (off.pressure_reading(pt) - p.p_tank[i]) * sp[i];
            },
        );
    }
}

impl Problem for BoyleProblem<'_> {
    fn n_params(&self) -> usize {
        self.layout.n_params()
    }
    fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
        out.clear();
        let Some(params) = self.layout.params(x) else {
            return false;
        };
        let g = &params.geometry;
        let total: usize = self.logs.iter().map(|p| 2 * p.t.len()).sum();
        out.resize(total, 0.0);
        let mut at = 0;
        for j in 0..self.logs.len() {
            let p = &self.logs[j];
            let d_min = p.d.iter().copied().fold(f64::INFINITY, f64::min);
            if g.volume(d_min) <= 0.0 {
                return false;
            }
            let m = 2 * p.t.len();
            self.log_residuals(&params, x, j, &mut out[at..at + m]);
            at += m;
        }
        out.iter().all(|r| r.is_finite())
    }
    fn scales(&self) -> Vec<f64> {
        self.layout.scales()
    }
    /// Forward differences, columns spread over the cores; a log's initial tank pressure
    /// moves only that log's rows, so its column simulates that log alone. Checked
    /// against central differences in the tests.
    fn jacobian(&self, x: &[f64]) -> Option<nalgebra::DMatrix<f64>> {
        let mut r0 = Vec::new();
        if !self.residuals(x, &mut r0) {
            return None;
        }
        let m = r0.len();
        let k = x.len();
        let km = self.layout.n_model();
        let scales = self.scales();
        let offsets: Vec<usize> = self
            .logs
            .iter()
            .scan(0, |at, p| {
                let o = *at;
                *at += 2 * p.t.len();
                Some(o)
            })
            .collect();
        let column = |j: usize| -> Option<Vec<f64>> {
            let h = FD_STEP * x[j].abs().max(scales[j]);
            let mut xp = x.to_vec();
            xp[j] += h;
            let h = xp[j] - x[j];
            let mut col = vec![0.0; m];
            if j < km {
                let mut r = Vec::new();
                if !self.residuals(&xp, &mut r) {
                    return None;
                }
                for i in 0..m {
                    col[i] = (r[i] - r0[i]) / h;
                }
            } else {
                let log = j - km;
                let params = self.layout.params(&xp)?;
                let (o, n) = (offsets[log], 2 * self.logs[log].t.len());
                self.log_residuals(&params, &xp, log, &mut col[o..o + n]);
                for i in o..o + n {
                    col[i] = (col[i] - r0[i]) / h;
                }
            }
            Some(col)
        };
        let threads = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            .min(k.max(1));
        let cols: Vec<Option<Vec<f64>>> = if threads <= 1 {
            (0..k).map(column).collect()
        } else {
            let mut out = vec![None; k];
            std::thread::scope(|sc| {
                let hs: Vec<_> = (0..threads)
                    .map(|t| {
                        let column = &column;
                        sc.spawn(move || {
                            (t..k)
                                .step_by(threads)
                                .map(|j| (j, column(j)))
                                .collect::<Vec<_>>()
                        })
                    })
                    .collect();
                for h in hs {
                    for (j, c) in h.join().ok()? {
                        out[j] = c;
                    }
                }
                Some(())
            })?;
            out
        };
        let mut jac = nalgebra::DMatrix::zeros(m, k);
        for (j, c) in cols.into_iter().enumerate() {
            jac.set_column(j, &nalgebra::DVector::from_vec(c?));
        }
        Some(jac)
    }
}

/// Relative forward-difference step: about the square root of the machine epsilon.
const FD_STEP: f64 = 1.5e-8;

/// Fit the Boyle model.
pub fn fit(prepared: &[Prepared], rig: &Rig, opts: &PumpFitOptions) -> Result<PumpFit> {
    let (sigma_f, sigma_p) = noise_floors(prepared);
    let mut effects = opts.effects.clone();
    effects.sort();
    effects.dedup();
    let layout = BoyleLayout::new(effects.clone(), prepared.len(), rig);
    let p_t0: Vec<f64> = prepared.iter().map(|p| p.p_t0).collect();
    let x0 = layout.start(rig, opts.start.as_ref().map(|s| &s.parameters), &p_t0);
    let sigma_d = weights::extension_noise_floor(prepared);
    let (problem, res) =
        weights::solve_reweighted(prepared, &layout, x0, (sigma_f, sigma_p, sigma_d), opts)?;
    let x = &res.params;
    let params = layout.params(x).ok_or_else(|| {
        Error::NoConvergence("the solver ended outside the model's domain".into())
    })?;

    // parameters and covariance in file units
    let k = layout.n_model();
    let (values, g) = layout.file_values(x);
    let cov_x: Vec<Vec<f64>> = (0..k).map(|i| res.covariance[i][..k].to_vec()).collect();
    let mut cov = vec![vec![0.0; k]; k];
    for a in 0..k {
        for b in 0..k {
            let mut s = 0.0;
            for i in 0..k {
                for j in 0..k {
                    if g[a][i] != 0.0 && g[b][j] != 0.0 {
                        s += g[a][i] * cov_x[i][j] * g[b][j];
                    }
                }
            }
            cov[a][b] = s;
        }
    }
    let parameters: Vec<FittedParam> = values
        .iter()
        .enumerate()
        .map(|(i, (name, unit, v))| FittedParam {
            name: (*name).into(),
            unit: (*unit).into(),
            value: *v,
            stderr: cov[i][i].max(0.0).sqrt(),
        })
        .collect();
    let nuisance: Vec<FittedParam> = prepared
        .iter()
        .enumerate()
        .map(|(j, p)| FittedParam {
            name: format!("{}:P_t0", p.path.display()),
            unit: "kPa".into(),
            value: x[k + j],
            stderr: res.stderr[k + j],
        })
        .collect();
    let p_t0_fit: Vec<f64> = (0..prepared.len()).map(|j| x[k + j] * KPA).collect();
    let preds = predictions(&params, layout.offset(x), prepared, &p_t0_fit);
    let (regimes, files, rmse_f, rmse_p) = summarise(prepared, &preds);
    let n_samples = res.residuals.len();
    let metrics = Metrics {
        rmse: crate::modelfile::Channels {
            force_n: rmse_f,
            pressure_kpa: Some(rmse_p / KPA),
        },
        noise_floor: crate::modelfile::Channels {
            force_n: sigma_f,
            pressure_kpa: Some(sigma_p / KPA),
        },
        bic: stats::bic(res.chi2, layout.n_params(), n_samples),
        chi2: res.chi2,
        n_samples,
        n_params: layout.n_params(),
        regimes,
        files,
        solver: format!("{} after {} evaluations", res.termination, res.evaluations),
    };
    let mut fit = PumpFit {
        model: PumpModelKind::Boyle,
        effects,
        parameters,
        nuisance,
        covariance: cov,
        metrics,
        strokes: preds.into_iter().flat_map(|p| p.strokes).collect(),
        solver: Some(res),
        files: prepared
            .iter()
            .map(|p| (p.path.clone(), p.t.len()))
            .collect(),
        rig: rig.clone(),
        parent: opts.start.as_ref().and_then(|s| s.parent.clone()),
        d_min: prepared
            .iter()
            .flat_map(|p| p.d.iter().copied())
            .fold(f64::INFINITY, f64::min),
        excluded: vec![],
        uncertainty: None,
    };
    let mut mf = fit.to_model_file_unhashed();
    let file_values = |x: &[f64]| -> Option<Vec<f64>> {
        layout.params(x)?;
        Some(layout.file_values(x).0.iter().map(|v| v.2).collect())
    };
    let robust = opts.loss != fit::Loss::Squares;
    let res = fit.solver.as_ref().expect("set above");
    fit::uncertainty::attach(&mut mf, &problem, res, &file_values, opts.intervals, robust);
    fit.uncertainty = mf.uncertainty;
    Ok(fit)
}

/// The readings the model predicts: the simulation plus the sensor offsets.
fn predictions(
    params: &BoyleParams,
    offset: SensorOffset,
    prepared: &[Prepared],
    p_t0: &[f64],
) -> Vec<PumpPrediction> {
    prepared
        .iter()
        .zip(p_t0)
        .map(|(p, &pt0)| {
            let mut sim = crate::model::pump::Simulation::default();
            params.simulate_into(&p.t, &p.d, &p.motion, pt0, p.p_ch0, &mut sim);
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
            // the chamber gauge pressure is the force less friction, over the area
            let g = params.geometry;
            let physical = super::physical(
                p,
                |i| {
                    let dir = f64::from(p.motion.dir.get(i).copied().unwrap_or(0));
                    let speed = p.motion.speed.get(i).copied().unwrap_or(0.0);
                    (sim.force[i] - params.f_c * dir - params.c_v * speed) / g.area(p.d[i])
                },
                |d| g.area(d),
            );
            PumpPrediction {
                physical,
                path: p.path.clone(),
                force: sim.force,
                p_tank: sim.p_tank,
                regime: sim.regime,
                strokes,
            }
        })
        .collect()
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
    Ok(predictions(&params, offset, prepared, &p_t0))
}

mod weights;

#[cfg(test)]
mod tests;
