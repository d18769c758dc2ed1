//! Profile-likelihood intervals for any [`Problem`] (Venzon and Moolgavkar 1988; Bates
//! and Watts, *Nonlinear Regression Analysis*, ch. 6).
//!
//! For a scalar function `g(x)` of the parameters (a file-unit parameter), the profile is
//! `chi2_p(c) = min { chi2(x) : g(x) = c }`, every other parameter re-optimised. With the
//! residuals in noise floors and `s^2 = chi2_min / (N - k)` (1 when the model fits to its
//! noise floor, the same scaling as the covariance), the 95 % interval is
//! `{ c : chi2_p(c) - chi2_min <= 3.84 s^2 }` (3.84 the 95 % point of chi^2 with one
//! degree of freedom).
//!
//! The constraint `g(x) = c` enters as one stiff extra residual `w (g(x) - c)`. The
//! penalised optimum `x_w` is the exact constrained optimum for the value it reached,
//! `g(x_w)` (any point with that value and a lower chi^2 would also lower the penalised
//! cost), so every solve is an exact point of the profile even where the penalty is not
//! quite met. Each side is walked on the signed root `z = sqrt(delta chi2 / s^2)`, which
//! is linear in `c` for a linear model: the first step is the covariance end, the next
//! ones extrapolate or interpolate `z = 1.96`, and each solve starts from the nearest
//! solved point moved along the covariance's conditional direction, so it costs a few
//! iterations.

use super::nonlinear::{
    dense_normal_equations, jacobian_by_columns, numeric_jacobian, relative_step,
};
use super::{FitResult, NormalEquations, Problem, SolveOptions};
use nalgebra::DMatrix;
use std::sync::atomic::{AtomicUsize, Ordering};

/// `sqrt(3.84)`: the signed root of the profile at a 95 % end.
pub const Z95: f64 = 1.959_963_985;

/// One end of a profile interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// the profile crosses the 95 % level here
    Crossed(f64),
    /// the profile stays below the level up to the parameter's physical bound
    Bound(f64),
    /// the profile stays below the level as far as it was followed (100 standard errors)
    Unbounded,
}

impl End {
    /// The end as a number, `None` when unbounded.
    pub fn value(self) -> Option<f64> {
        match self {
            End::Crossed(v) | End::Bound(v) => Some(v),
            End::Unbounded => None,
        }
    }
}

/// Evaluations spent on profiles, against an optional budget.
///
/// The budget is decided once: the first quantity's two sides are walked, the cost of
/// all is projected from them (`spent sides / 2`), and the profiles go on only if that
/// is within the limit. From then on they are finished, unless they cost twice the
/// limit (a later quantity far dearer than the first): work done is not thrown away
/// over a projection's error, and a budget that cannot hold is known after one
/// quantity, not after most of them.
#[derive(Debug, Clone, Default)]
pub struct Budget {
    /// residual evaluations spent so far
    pub spent: usize,
    /// stop when more than this would be spent (`None`: no limit)
    pub limit: Option<usize>,
    /// the sides the budget is to pay for, two per profiled quantity (0: no projection)
    pub sides: usize,
    /// the sides walked so far
    pub sides_done: usize,
    /// the projection held: finish, up to twice the limit
    committed: bool,
}

/// The sides walked before the cost of all is projected: one quantity's two.
const PROJECT_AFTER: usize = 2;

impl Budget {
    /// A budget of `limit` evaluations for `sides` profile sides.
    pub fn new(limit: Option<usize>, sides: usize) -> Budget {
        Budget {
            limit,
            sides,
            ..Budget::default()
        }
    }

    /// Whether the profiles must stop for the budget (the type's docs): before the
    /// projection, when more than the limit is spent; at it, when the projected cost of
    /// every side is over the limit; after it, past twice the limit.
    pub fn exceeded(&mut self) -> bool {
        let Some(l) = self.limit else {
            return false;
        };
        if self.committed {
            return self.spent > 2 * l;
        }
        if self.sides_done >= PROJECT_AFTER {
            let projected = self.spent * self.sides.max(self.sides_done) / self.sides_done;
            self.committed = projected <= l;
            return !self.committed;
        }
        self.spent > l
    }
}

/// What a profile needs of the fit: the problem, its optimum, and the quantity profiled.
pub struct Profile<'a, P: Problem + ?Sized> {
    /// the least-squares problem (residuals in noise floors)
    pub problem: &'a P,
    /// its optimum
    pub fit: &'a FitResult,
    /// the quantity profiled, a function of the solver's parameters (`None` outside the
    /// model's domain)
    pub g: &'a (dyn Fn(&[f64]) -> Option<f64> + Sync),
    /// its covariance standard error (the first step's length)
    pub stderr: f64,
    /// its physical bounds
    pub bounds: (f64, f64),
}

/// `problem` with the extra residual `weight (g(x) - target)`.
struct Pinned<'a, P: Problem + ?Sized> {
    problem: &'a P,
    g: &'a (dyn Fn(&[f64]) -> Option<f64> + Sync),
    target: f64,
    weight: f64,
    /// evaluations of `problem`, counted as the fit counts its own: a residual vector is
    /// one, a dense Jacobian `2 k` (what central differences cost), streamed normal
    /// equations what the problem says they cost (one pass over the data for the pump
    /// and the transient)
    evaluations: AtomicUsize,
}

impl<P: Problem + ?Sized> Problem for Pinned<'_, P> {
    fn n_params(&self) -> usize {
        self.problem.n_params()
    }
    fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
        let Some(g) = (self.g)(x) else {
            return false;
        };
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let ok = self.problem.residuals(x, out);
        // room for the pin alone: a full vector would otherwise double its capacity
        out.reserve_exact(1);
        out.push(self.weight * (g - self.target));
        ok && g.is_finite()
    }
    fn jacobian(&self, x: &[f64]) -> Option<DMatrix<f64>> {
        let grad = gradient(self.g, x, &self.problem.scales())?;
        let j = match self.problem.jacobian(x) {
            Some(j) => {
                self.evaluations.fetch_add(2 * x.len(), Ordering::Relaxed);
                j
            }
            // forward differences: half the cost of central ones, and near the optimum
            // the Jacobian only steers the steps (the residuals decide where they end)
            None => self.forward_jacobian(x)?,
        };
        let (m, k) = j.shape();
        Some(DMatrix::from_fn(m + 1, k, |i, c| {
            if i < m {
                j[(i, c)]
            } else {
                self.weight * grad[c]
            }
        }))
    }
    /// The problem's own streamed equations plus the pin's row, where it streams them;
    /// else from [`Pinned::jacobian`]. Counted as the problem counts them
    /// ([`NormalEquations::evaluations`]), as the fit's solver did: the budget of
    /// `--intervals auto` compares the two counts.
    fn normal_equations(&self, x: &[f64], fd_step: f64) -> Option<NormalEquations> {
        if !self.problem.streams_normal_equations() {
            return dense_normal_equations(self, x, fd_step);
        }
        let (pin, row) = self.pin_row(x)?;
        let mut ne = self.problem.normal_equations(x, fd_step)?;
        self.evaluations
            .fetch_add(ne.evaluations.max(1), Ordering::Relaxed);
        ne.add_symmetric_row(pin, &row);
        Some(ne)
    }
    /// The problem's own fused pass plus the pin's residual and row, counted as a
    /// residual vector and the equations.
    fn residuals_and_normal_equations(
        &self,
        x: &[f64],
        fd_step: f64,
        out: &mut Vec<f64>,
    ) -> Option<NormalEquations> {
        if !self.problem.fuses_residuals() {
            return super::nonlinear::residuals_then_normal_equations(self, x, fd_step, out);
        }
        let (pin, row) = self.pin_row(x)?;
        let mut ne = self
            .problem
            .residuals_and_normal_equations(x, fd_step, out)?;
        self.evaluations
            .fetch_add(1 + ne.evaluations.max(1), Ordering::Relaxed);
        out.reserve_exact(1);
        out.push(pin);
        ne.add_symmetric_row(pin, &row);
        Some(ne)
    }
    fn fuses_residuals(&self) -> bool {
        self.problem.fuses_residuals()
    }
    fn scales(&self) -> Vec<f64> {
        self.problem.scales()
    }
}

impl<P: Problem + ?Sized> Pinned<'_, P> {
    /// The pin's residual `weight (g(x) - target)` and its row `weight dg/dx` (central
    /// differences), None where `g` is undefined or not finite.
    fn pin_row(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
        let g = (self.g)(x).filter(|g| g.is_finite())?;
        let grad = gradient(self.g, x, &self.problem.scales())?;
        let row = grad.iter().map(|v| self.weight * v).collect();
        Some((self.weight * (g - self.target), row))
    }

    /// Forward-difference Jacobian of the problem's residuals, columns over the cores.
    fn forward_jacobian(&self, x: &[f64]) -> Option<DMatrix<f64>> {
        let scales = self.problem.scales();
        let mut r0 = Vec::new();
        if !self.problem.residuals(x, &mut r0) {
            return None;
        }
        let m = r0.len();
        let k = x.len();
        self.evaluations.fetch_add(k + 1, Ordering::Relaxed);
        let column = |c: usize| -> Option<Vec<f64>> {
            let h = relative_step(1e-6, x, &scales, c);
            let mut xp = x.to_vec();
            xp[c] += h;
            let mut rp = Vec::with_capacity(m);
            (self.problem.residuals(&xp, &mut rp) && rp.len() == m)
                .then(|| rp.iter().zip(&r0).map(|(a, b)| (a - b) / h).collect())
        };
        jacobian_by_columns(m, k, column)
    }
}

/// Central-difference gradient of `g` at `x`, steps relative to `scales`.
fn gradient(
    g: &(dyn Fn(&[f64]) -> Option<f64> + Sync),
    x: &[f64],
    scales: &[f64],
) -> Option<Vec<f64>> {
    let mut out = Vec::with_capacity(x.len());
    for j in 0..x.len() {
        let h = relative_step(1e-6, x, &scales, j);
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        out.push((g(&xp)? - g(&xm)?) / (2.0 * h));
    }
    Some(out)
}

/// A solved point of the profile: the value reached, its signed root, the parameters.
#[derive(Clone)]
struct Point {
    g: f64,
    z: f64,
    x: Vec<f64>,
}

impl<P: Problem + ?Sized> Profile<'_, P> {
    /// `s^2 = chi2_min / (N - k)`: the residual variance in noise floors.
    fn s2(&self) -> f64 {
        let n = self.fit.residuals.len();
        let k = self.problem.n_params();
        (self.fit.chi2 / n.saturating_sub(k).max(1) as f64).max(1e-300)
    }

    /// The direction the other parameters move per unit of `g` to first order:
    /// `C grad g / (grad g^T C grad g)`, zero where the covariance is not usable.
    fn conditional_direction(&self) -> Vec<f64> {
        let x = &self.fit.params;
        let k = x.len();
        let zero = vec![0.0; k];
        let Some(grad) = gradient(self.g, x, &self.problem.scales()) else {
            return zero;
        };
        let c = &self.fit.covariance;
        let cg: Vec<f64> = (0..k)
            .map(|i| (0..k).map(|j| c[i][j] * grad[j]).sum())
            .collect();
        let var: f64 = (0..k).map(|i| grad[i] * cg[i]).sum();
        if var > 0.0 && cg.iter().all(|v| v.is_finite()) {
            cg.iter().map(|v| v / var).collect()
        } else {
            zero
        }
    }

    /// Solve with `g` pinned to `c`, from `from` moved by `dir * (c - g(from))`.
    fn solve_at(&self, c: f64, from: &Point, dir: &[f64], budget: &mut Budget) -> Option<Point> {
        let g0 = (self.g)(&self.fit.params)?;
        let x0: Vec<f64> = from
            .x
            .iter()
            .zip(dir)
            .map(|(x, d)| x + d * (c - from.g))
            .collect();
        let pinned = Pinned {
            problem: self.problem,
            g: self.g,
            target: c,
            // a miss of 1e-3 standard errors costs 0.01 in chi^2: the point is exact
            // anyway (module docs), this only keeps it near the step asked for
            weight: 100.0 / self.stderr.max(1e-300),
            evaluations: AtomicUsize::new(0),
        };
        let opts = SolveOptions {
            tol: 1e-8,
            patience: 50,
            ..SolveOptions::default()
        };
        let start = if pinned.residuals(&x0, &mut Vec::new()) {
            x0
        } else {
            from.x.clone()
        };
        let fit = super::nonlinear::solve(&pinned, &start, &opts).ok()?;
        budget.spent += pinned.evaluations.load(Ordering::Relaxed);
        let g = (self.g)(&fit.params)?;
        // the solver's residuals at its optimum are the problem's, then the pin's
        let r = match fit.residuals.split_last() {
            Some((_, r)) if r.len() == self.fit.residuals.len() => r,
            _ => return None,
        };
        let chi2: f64 = r.iter().map(|v| v * v).sum();
        let x = fit.params;
        let dz = ((chi2 - self.fit.chi2).max(0.0) / self.s2()).sqrt();
        Some(Point {
            g,
            z: dz * (g - g0).signum(),
            x,
        })
    }

    /// Both ends of the 95 % interval, `None` when a solve failed or the budget ran out.
    pub fn ends(&self, budget: &mut Budget) -> Option<(End, End)> {
        let dir = self.conditional_direction();
        let lo = self.side(-1.0, &dir, budget)?;
        budget.sides_done += 1;
        let hi = self.side(1.0, &dir, budget)?;
        budget.sides_done += 1;
        Some((lo, hi))
    }

    /// One end: `side` -1 below the optimum, +1 above.
    fn side(&self, side: f64, dir: &[f64], budget: &mut Budget) -> Option<End> {
        let g0 = (self.g)(&self.fit.params)?;
        let se = self.stderr;
        if !(se.is_finite() && se > 0.0) {
            return None;
        }
        let bound = if side < 0.0 {
            self.bounds.0
        } else {
            self.bounds.1
        };
        let clamp = |c: f64| {
            if side < 0.0 {
                c.max(bound)
            } else {
                c.min(bound)
            }
        };
        let mut inner = Point {
            g: g0,
            z: 0.0,
            x: self.fit.params.clone(),
        };
        let mut outer: Option<Point> = None;
        let mut c = clamp(g0 + side * Z95 * se);
        // consecutive steps that moved the same end of a bracket: past two, bisect
        let mut same_end: i32 = 0;
        for _ in 0..16 {
            if budget.exceeded() {
                return None;
            }
            if (c - inner.g).abs() <= 1e-3 * se {
                // the bound itself, still inside the level
                return Some(End::Bound(bound));
            }
            let from = match &outer {
                Some(o) if (o.g - c).abs() < (inner.g - c).abs() => o.clone(),
                _ => inner.clone(),
            };
            let p = self.solve_at(c, &from, dir, budget)?;
            let z = p.z * side;
            if (z - Z95).abs() < 0.02 * Z95 {
                return Some(End::Crossed(p.g));
            }
            if z < Z95 {
                if (p.g - g0) * side <= (inner.g - g0) * side {
                    // the pin did not move g outward: the profile is flat here
                    return Some(End::Unbounded);
                }
                same_end = if outer.is_some() {
                    same_end.max(0) + 1
                } else {
                    0
                };
                inner = Point { z, ..p };
            } else {
                same_end = if outer.is_some() {
                    same_end.min(0) - 1
                } else {
                    0
                };
                outer = Some(Point { z, ..p });
            }
            c = match &outer {
                Some(o) if same_end.abs() >= 2 => 0.5 * (inner.g + o.g),
                // bracketed: interpolate z = 1.96 linearly between the two
                Some(o) => inner.g + (Z95 - inner.z) * (o.g - inner.g) / (o.z - inner.z),
                None => {
                    if (inner.g - g0).abs() > 100.0 * se {
                        return Some(End::Unbounded);
                    }
                    let grow = if inner.z > 0.0 {
                        (Z95 / inner.z).min(4.0)
                    } else {
                        4.0
                    };
                    clamp(g0 + (inner.g - g0) * grow * 1.02)
                }
            };
        }
        // not settled within the steps: the bracket's outer end (the interval errs wide),
        // or unbounded
        Some(match outer {
            Some(o) => End::Crossed(o.g),
            None => End::Unbounded,
        })
    }
}

/// Numeric Jacobian at the fit's optimum (the problem's analytic one when it has one).
pub fn jacobian_at<P: Problem + ?Sized>(problem: &P, x: &[f64]) -> Option<DMatrix<f64>> {
    problem
        .jacobian(x)
        .or_else(|| numeric_jacobian(problem, x, 1e-6))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    // y = a exp(-b t), here + noise of unit variance (residuals already in noise floors).
    use crate::fit::test_problems::Decay;

    fn decay(seed: u64) -> (Decay, FitResult) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = Normal::new(0.0, 1.0).unwrap();
        let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.1).collect();
        let y = t
            .iter()
            .map(|t| 10.0 * (-0.8 * t).exp() + n.sample(&mut rng))
            .collect();
        let p = Decay { t, y };
        let f = super::super::solve(&p, &[5.0, 0.5], &SolveOptions::default()).unwrap();
        (p, f)
    }

    /// The decay rate `b`, the quantity the tests profile.
    fn b_of(x: &[f64]) -> Option<f64> {
        Some(x[1])
    }

    /// The profile of `b` at the fit `f` of `p`, within `bounds`.
    fn profile_of_b<'a>(p: &'a Decay, f: &'a FitResult, bounds: (f64, f64)) -> Profile<'a, Decay> {
        Profile {
            problem: p,
            fit: f,
            g: &b_of,
            stderr: f.stderr[1],
            bounds,
        }
    }

    /// The budget's one decision (the type's docs): the absolute limit before the first
    /// quantity's two sides, the projection at them, twice the limit once it held; no
    /// limit, no stop.
    #[test]
    fn the_budget_decides_once_from_the_first_quantity() {
        let spend = |b: &mut Budget, n: usize, side_done: bool| {
            b.spent += n;
            b.sides_done += usize::from(side_done);
            b.exceeded()
        };
        // 10 sides, 100 evaluations: the first quantity's 2 sides cost 18, projected 90
        let mut b = Budget::new(Some(100), 10);
        assert!(!spend(&mut b, 9, true));
        assert!(!spend(&mut b, 9, true));
        // committed: on past the limit, not past twice it
        assert!(!spend(&mut b, 150, false));
        assert!(spend(&mut b, 40, false), "{b:?}");
        // projected 110 > 100 at the first quantity: stop there, 22 spent, not 100
        let mut b = Budget::new(Some(100), 10);
        assert!(!spend(&mut b, 11, true));
        assert!(spend(&mut b, 11, true));
        // before the projection only the limit itself stops a walk
        let mut b = Budget::new(Some(100), 10);
        assert!(!spend(&mut b, 100, false));
        assert!(spend(&mut b, 1, false));
        let mut b = Budget::new(None, 10);
        assert!(!spend(&mut b, usize::MAX / 2, true));
    }

    #[test]
    fn each_end_lies_on_the_95_percent_level() {
        let (p, f) = decay(3);
        let prof = profile_of_b(&p, &f, (0.0, f64::INFINITY));
        let (lo, hi) = prof.ends(&mut Budget::default()).unwrap();
        let (lo, hi) = (lo.value().unwrap(), hi.value().unwrap());
        assert!(lo < f.params[1] && f.params[1] < hi, "{lo} {hi}");
        // re-optimise a with b held at each end: chi^2 rises by 3.84 s^2, to the 2 % on
        // z = sqrt(rise) the walk settles for (4 % on the rise)
        let s2 = f.chi2 / 38.0;
        for b in [lo, hi] {
            let a_only = FixB { d: &p, b };
            let fa =
                super::super::solve(&a_only, &[f.params[0]], &SolveOptions::default()).unwrap();
            let rise = (fa.chi2 - f.chi2) / s2;
            assert!(
                (rise - 3.84).abs() < 0.04 * 3.84 + 1e-3,
                "b = {b}: rise {rise}"
            );
        }
    }

    struct FixB<'a> {
        d: &'a Decay,
        b: f64,
    }
    impl Problem for FixB<'_> {
        fn n_params(&self) -> usize {
            1
        }
        fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
            self.d.residuals(&[x[0], self.b], out)
        }
    }

    #[test]
    fn a_bound_inside_the_level_ends_the_interval() {
        let (p, f) = decay(4);
        let prof = profile_of_b(&p, &f, (f.params[1] - 0.5 * f.stderr[1], f64::INFINITY));
        let (lo, _) = prof.ends(&mut Budget::default()).unwrap();
        assert_eq!(lo, End::Bound(f.params[1] - 0.5 * f.stderr[1]));
    }
}
