//! A data-driven start for a user effect's parameters, from the parent model's residuals
//! `r_i = y_i - f_i` and the variables at each sample: the parameters the terms are
//! linear in are solved by weighted least squares,
//!
//! ```text
//! min_c  sum_i w_i (r_i - T_i(u_nl, 0) - sum_k c_k (T_i(u_nl, e_k) - T_i(u_nl, 0)))^2,
//! ```
//!
//! at each point of a small grid of the others (nine values each over its declared
//! range, log-spaced where the range spans more than two decades above zero), and the
//! lowest cost is kept unless the declared start (or a parent's value) costs less. The
//! model is held at the parent's values: this is a start, the fit moves everything.

use crate::effect_file::formula::Vars;
use crate::effect_file::{CustomParam, UserEffect};
use nalgebra::{DMatrix, DVector};

/// At most this many samples are used, spread evenly over the data.
const SAMPLES: usize = 4000;
/// Grid points per nonlinear parameter.
const GRID: usize = 9;
/// At most this many nonlinear parameters are gridded (the rest stay at their start).
const GRIDDED: usize = 2;

/// The parent's residuals and the variables, sample by sample: force (N) over
/// `sigma_f`, and the tank pressure (kPa) over `sigma_p` where there is one (empty
/// otherwise).
pub struct Residuals<'a> {
    /// per sample, the variables of the effect language
    pub vars: &'a [Vars],
    /// measured minus modelled force, N
    pub force: &'a [f64],
    /// the force's noise floor, N
    pub sigma_f: f64,
    /// measured minus modelled tank pressure, kPa (empty: not scored)
    pub pressure: &'a [f64],
    /// its noise floor, kPa
    pub sigma_p: f64,
}

impl Residuals<'_> {
    /// The samples used: every `step`-th.
    fn picked(&self) -> Vec<usize> {
        let n = self.vars.len().min(self.force.len());
        let step = n.div_ceil(SAMPLES).max(1);
        (0..n).step_by(step).collect()
    }

    /// `sum w (r - T(u))^2` over the picked samples, NaN where a term is not finite.
    fn cost(&self, e: &UserEffect, u: &[f64], at: &[usize]) -> f64 {
        let mut s = 0.0;
        for &i in at {
            let (tf, tp) = terms(e, &self.vars[i], u);
            s += ((self.force[i] - tf) / self.sigma_f).powi(2);
            if let Some(r) = self.pressure.get(i).filter(|r| r.is_finite()) {
                s += ((r - tp) / self.sigma_p).powi(2);
            }
        }
        s
    }
}

fn terms(e: &UserEffect, x: &Vars, u: &[f64]) -> (f64, f64) {
    let f = e.force.as_ref().map_or(0.0, |f| f.eval(x, u));
    let p = e.pressure.as_ref().map_or(0.0, |f| f.eval(x, u));
    (f, p)
}

/// Whether every term of `e` is affine in parameter `k` on the samples `at`: the second
/// difference over a quarter of its range vanishes (to rounding) at two base points.
fn affine_in(e: &UserEffect, k: usize, r: &Residuals, at: &[usize], bases: &[Vec<f64>]) -> bool {
    let p = &e.params[k];
    let h = 0.25 * (p.upper - p.lower);
    bases.iter().all(|u| {
        at.iter().step_by(at.len().div_ceil(50).max(1)).all(|&i| {
            let shifted = |d: f64| {
                let mut v = u.clone();
                v[k] += d;
                terms(e, &r.vars[i], &v)
            };
            let (a, b, c) = (shifted(-h), shifted(0.0), shifted(h));
            let close = |x: f64, y: f64, z: f64| {
                let d2 = x - 2.0 * y + z;
                d2.is_finite() && d2.abs() <= 1e-9 * (x.abs() + y.abs() + z.abs()).max(1e-12)
            };
            close(a.0, b.0, c.0) && close(a.1, b.1, c.1)
        })
    })
}

/// The grid of one parameter over its declared range.
fn grid(p: &CustomParam) -> Vec<f64> {
    let (lo, hi) = (p.lower, p.upper);
    (0..GRID)
        .map(|g| {
            let s = (g as f64 + 0.5) / GRID as f64;
            if lo > 0.0 && hi / lo > 100.0 {
                (lo.ln() + s * (hi.ln() - lo.ln())).exp()
            } else {
                lo + s * (hi - lo)
            }
        })
        .collect()
}

/// The start of `e`'s parameters: `given` (the declared start or a parent's values, in
/// the order of `e.params`), or the best point of the linear solve over the grid when it
/// costs less on the parent's residuals `r`.
pub fn data_driven(e: &UserEffect, r: &Residuals, given: &[f64]) -> Vec<f64> {
    let at = r.picked();
    // a state's value at a sample needs every sample before it: the declared start
    if at.is_empty() || e.params.is_empty() || !e.states.is_empty() {
        return given.to_vec();
    }
    let mid: Vec<f64> = e.params.iter().map(|p| 0.5 * (p.lower + p.upper)).collect();
    let bases = [given.to_vec(), mid];
    let linear: Vec<usize> = (0..e.params.len())
        .filter(|&k| affine_in(e, k, r, &at, &bases))
        .collect();
    let nonlinear: Vec<usize> = (0..e.params.len())
        .filter(|k| !linear.contains(k))
        .take(GRIDDED)
        .collect();
    // every point of the grid of the nonlinear parameters (the given values elsewhere)
    let mut points = vec![given.to_vec()];
    for &k in &nonlinear {
        points = points
            .iter()
            .flat_map(|u| {
                grid(&e.params[k]).into_iter().map(move |v| {
                    let mut w = u.clone();
                    w[k] = v;
                    w
                })
            })
            .collect();
    }
    let mut best = (r.cost(e, given, &at), given.to_vec());
    for mut u in points {
        solve_linear(e, r, &at, &linear, &mut u);
        let c = r.cost(e, &u, &at);
        if c.is_finite() && !(c >= best.0) {
            best = (c, u);
        }
    }
    best.1
}

/// The linear parameters `linear` of `u` by weighted least squares at the others' values,
/// each held inside its declared range.
fn solve_linear(e: &UserEffect, r: &Residuals, at: &[usize], linear: &[usize], u: &mut [f64]) {
    let m = linear.len();
    if m == 0 {
        return;
    }
    let mut zero = u.to_vec();
    linear.iter().for_each(|&k| zero[k] = 0.0);
    let (mut a, mut b) = (DMatrix::<f64>::zeros(m, m), DVector::<f64>::zeros(m));
    let mut add = |row: &[f64], y: f64, w: f64| {
        for p in 0..m {
            b[p] += w * row[p] * y;
            for q in 0..m {
                a[(p, q)] += w * row[p] * row[q];
            }
        }
    };
    let mut cols = vec![(0.0, 0.0); m];
    for &i in at {
        let x = &r.vars[i];
        let t0 = terms(e, x, &zero);
        for (c, &k) in cols.iter_mut().zip(linear) {
            let mut one = zero.clone();
            one[k] = 1.0;
            let t1 = terms(e, x, &one);
            *c = (t1.0 - t0.0, t1.1 - t0.1);
        }
        let f: Vec<f64> = cols.iter().map(|c| c.0).collect();
        if f.iter().chain([&t0.0]).all(|v| v.is_finite()) {
            add(&f, r.force[i] - t0.0, 1.0 / (r.sigma_f * r.sigma_f));
        }
        if let Some(y) = r.pressure.get(i).filter(|y| y.is_finite()) {
            let p: Vec<f64> = cols.iter().map(|c| c.1).collect();
            if p.iter().chain([&t0.1]).all(|v| v.is_finite()) && p.iter().any(|v| *v != 0.0) {
                add(&p, y - t0.1, 1.0 / (r.sigma_p * r.sigma_p));
            }
        }
    }
    if let Some(c) = a.clone().cholesky().map(|ch| ch.solve(&b)) {
        for (j, &k) in linear.iter().enumerate() {
            let p = &e.params[k];
            if c[j].is_finite() {
                u[k] = c[j].clamp(p.lower, p.upper);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effect_file::EffectFile;

    #[test]
    fn stribeck_starts_near_its_truth_from_noise_free_residuals() {
        let file = EffectFile::parse(
            "[effects.s]\nkinds = [\"pump\"]\nforce = \"-(Fc + (Fs - Fc) * exp(-(v / vs)^2)) * sgn(v)\"\n[effects.s.params]\nFc = { unit = \"N\", start = 0.5, min = 0.0, max = 20.0 }\nFs = { unit = \"N\", start = 1.0, min = 0.0, max = 20.0 }\nvs = { unit = \"mm/s\", start = 1.0, min = 0.01, max = 100.0 }\n",
            std::path::Path::new("effects.toml"),
        )
        .unwrap();
        let e = &file.effects[0];
        let vars: Vec<Vars> = (0..3000)
            .map(|i| {
                let v = [-2.0, -5.0, -12.0, 2.0, 5.0, 12.0][i % 6];
                [0.0, v, 0.0, 0.0, 0.0, 0.0, 0.0]
            })
            .collect();
        let truth = [0.4, 1.6, 4.0];
        let force: Vec<f64> = vars
            .iter()
            .map(|x| e.force.as_ref().unwrap().eval(x, &truth))
            .collect();
        let r = Residuals {
            vars: &vars,
            force: &force,
            sigma_f: 0.05,
            pressure: &[],
            sigma_p: 1.0,
        };
        let u = data_driven(e, &r, &[0.5, 1.0, 1.0]);
        // a grid point of v_s within a factor of two of the truth (log-spaced over
        // [0.01, 100] mm/s), F_c and F_s solved there: far below the declared start's cost
        assert!(u[2] > 2.0 && u[2] < 8.0, "{u:?}");
        let at = r.picked();
        assert!(
            r.cost(e, &u, &at) < 0.1 * r.cost(e, &[0.5, 1.0, 1.0], &at),
            "{u:?}"
        );
    }
}
