//! Nonlinear least squares: `min sum_i r_i(x)^2` by Levenberg-Marquardt: by default our
//! own on streamed normal equations ([`super::lm`], [`Solver::Lm`]), or the MINPACK
//! algorithm of the `levenberg-marquardt` crate on nalgebra ([`Solver::Minpack`], kept
//! for one release), with a central-difference Jacobian computed on every core unless
//! the problem supplies an analytic one.
//!
//! argmin 0.11 offers Gauss-Newton with a line search but no trust-region
//! Levenberg-Marquardt for residual vectors; the stiff, badly scaled pump and transient
//! problems need the trust region, so this adapter uses the MINPACK port instead.

use super::FitResult;
use crate::progress::FitMeter;
use crate::{Error, Result};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};

pub use super::normal::NormalEquations;

/// The least-squares solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solver {
    /// our Levenberg-Marquardt on streamed normal equations ([`super::lm`])
    #[default]
    Lm,
    /// the MINPACK port of the `levenberg-marquardt` crate on the dense m x k Jacobian
    /// (kept for one release)
    Minpack,
}

impl Solver {
    /// `lm` or `minpack`.
    pub fn name(self) -> &'static str {
        match self {
            Solver::Lm => "lm",
            Solver::Minpack => "minpack",
        }
    }
    /// The default for a kind's fit: [`Solver::Lm`] for every kind (the pump's on its
    /// analytic sensitivities, src/fit/pump/boyle/sensitivity.rs).
    pub fn default_for(_kind: crate::dataset::Kind) -> Solver {
        Solver::Lm
    }
    /// From [`Solver::name`].
    pub fn from_name(s: &str) -> Option<Solver> {
        [Solver::Lm, Solver::Minpack]
            .into_iter()
            .find(|v| v.name() == s)
    }
}

/// A least-squares problem: weighted residuals of a parameter vector.
///
/// Residuals should already be divided by each channel's noise, so that their sum of
/// squares is the chi^2 of PHYSICS.md section 7.
pub trait Problem: Sync {
    /// number of free parameters
    fn n_params(&self) -> usize;
    /// Write the residuals at `x` into `out` (cleared first). Return false when `x` is
    /// outside the model's domain: the solver sees a huge residual there, rejects the step
    /// and shrinks its trust region.
    fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool;
    /// The Jacobian `d r_i / d x_j` at `x`, when the problem has an analytic one.
    fn jacobian(&self, _x: &[f64]) -> Option<DMatrix<f64>> {
        None
    }
    /// The normal equations `J^T J`, `J^T r`, `r^T r` at `x` ([`NormalEquations`]), for
    /// [`Solver::Lm`]. The default builds them from [`Problem::residuals`] and
    /// [`Problem::jacobian`] (central differences of relative step `fd_step` when there
    /// is none); a problem that can stream its Jacobian rows overrides it and never
    /// stores the m x k matrix. None where the model is undefined.
    fn normal_equations(&self, x: &[f64], fd_step: f64) -> Option<NormalEquations> {
        dense_normal_equations(self, x, fd_step)
    }
    /// Whether [`Problem::normal_equations`] streams analytic derivatives (no m x k
    /// matrix, one pass over the data): wrappers that add residuals then build on it
    /// rather than on [`Problem::jacobian`].
    fn streams_normal_equations(&self) -> bool {
        false
    }
    /// [`Problem::residuals`] and [`Problem::normal_equations`] at `x` in one call: the
    /// residuals into `out` (cleared first), the values `residuals` writes, and the
    /// equations (None where the residuals are undefined; `out` is then unspecified).
    /// The default makes the two calls; a problem whose streamed pass yields the
    /// residuals as well overrides it and [`Problem::fuses_residuals`], and
    /// [`Solver::Lm`] then evaluates a trial step and its equations in one pass.
    fn residuals_and_normal_equations(
        &self,
        x: &[f64],
        fd_step: f64,
        out: &mut Vec<f64>,
    ) -> Option<NormalEquations> {
        residuals_then_normal_equations(self, x, fd_step, out)
    }
    /// Whether [`Problem::residuals_and_normal_equations`] costs one pass over the data
    /// (little more than [`Problem::normal_equations`]).
    fn fuses_residuals(&self) -> bool {
        false
    }
    /// Typical magnitude of each parameter, for finite-difference steps (default: 1).
    fn scales(&self) -> Vec<f64> {
        vec![1.0; self.n_params()]
    }
}

/// The default [`Problem::residuals_and_normal_equations`]: the two calls, one after the
/// other.
pub fn residuals_then_normal_equations<P: Problem + ?Sized>(
    p: &P,
    x: &[f64],
    fd_step: f64,
    out: &mut Vec<f64>,
) -> Option<NormalEquations> {
    if !p.residuals(x, out) {
        return None;
    }
    p.normal_equations(x, fd_step)
}

/// The default [`Problem::normal_equations`]: from the residuals and the dense Jacobian
/// ([`Problem::jacobian`], else central differences of relative step `fd_step`).
pub fn dense_normal_equations<P: Problem + ?Sized>(
    p: &P,
    x: &[f64],
    fd_step: f64,
) -> Option<NormalEquations> {
    let mut r = Vec::new();
    if !p.residuals(x, &mut r) {
        return None;
    }
    let (jac, evaluations) = match p.jacobian(x) {
        Some(j) => (j, 1),
        None => (numeric_jacobian(p, x, fd_step)?, 1 + 2 * x.len()),
    };
    let mut ne = NormalEquations::from_jacobian(&r, &jac);
    ne.evaluations = evaluations;
    Some(ne)
}

/// Solver settings.
#[derive(Debug, Clone)]
pub struct SolveOptions {
    /// relative tolerance on the cost and the step
    pub tol: f64,
    /// at most this many evaluations per parameter (MINPACK's `patience`)
    pub patience: usize,
    /// relative finite-difference step
    pub fd_step: f64,
    /// the loss: squares, or a robust one solved by reweighting ([`super::robust`])
    pub loss: super::Loss,
    /// which solver minimises the sum of squares
    pub solver: Solver,
    /// [`Solver::Lm`] only: after converging, Gauss-Newton steps to the optimum to
    /// rounding ([`super::lm`]), for digits beyond the tolerance's (a reference suite's).
    /// Off by default: the tolerance leaves a parameter a small fraction of its standard
    /// error from the optimum already, and the polish costs a few more evaluations.
    pub polish: bool,
    /// [`Solver::Lm`] only: also stop once Bates and Watts' relative offset of the current
    /// point ([`NormalEquations::relative_offset`], the root-mean-square distance in
    /// standard errors to the optimum of the cost's quadratic model) is at most this. 0
    /// (the default) leaves the stopping rules MINPACK's. The joint fit of a rig sets it
    /// ([`super::rig::JOINT_OFFSET`]).
    pub offset_tol: f64,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tol: 1e-10,
            patience: 200,
            fd_step: 1e-6,
            loss: super::Loss::Squares,
            solver: Solver::Lm,
            polish: false,
            offset_tol: 0.0,
        }
    }
}

/// The finite-difference step of parameter `j` at `x`: `step` relative to the larger of
/// `|x_j|` and its scale (1 where `scales` has none), at least `step * 1e-12`.
pub(crate) fn relative_step(step: f64, x: &[f64], scales: &[f64], j: usize) -> f64 {
    step * x[j]
        .abs()
        .max(scales.get(j).copied().unwrap_or(1.0).abs())
        .max(1e-12)
}

/// Central-difference Jacobian of `p` at `x`, columns spread over the available cores.
pub fn numeric_jacobian<P: Problem + ?Sized>(p: &P, x: &[f64], step: f64) -> Option<DMatrix<f64>> {
    let k = x.len();
    let scales = p.scales();
    let mut r0 = Vec::new();
    if !p.residuals(x, &mut r0) {
        return None;
    }
    let m = r0.len();
    let column = |j: usize| -> Option<Vec<f64>> {
        let h = relative_step(step, x, &scales, j);
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let (mut rp, mut rm) = (Vec::with_capacity(m), Vec::with_capacity(m));
        if p.residuals(&xp, &mut rp) && p.residuals(&xm, &mut rm) && rp.len() == m && rm.len() == m
        {
            Some(
                rp.iter()
                    .zip(&rm)
                    .map(|(a, b)| (a - b) / (2.0 * h))
                    .collect(),
            )
        } else if p.residuals(&xp, &mut rp) && rp.len() == m {
            Some(rp.iter().zip(&r0).map(|(a, b)| (a - b) / h).collect())
        } else {
            xm[j] = x[j] - h;
            if p.residuals(&xm, &mut rm) && rm.len() == m {
                Some(r0.iter().zip(&rm).map(|(a, b)| (a - b) / h).collect())
            } else {
                None
            }
        }
    };
    jacobian_by_columns(m, k, column)
}

/// The `m` x `k` Jacobian whose column `j` is `column(j)` (of `m` values; `None` where it
/// cannot be computed, and then no Jacobian), the columns computed on the available cores
/// at once: thread `t` of `threads` takes the columns `t`, `t + threads`, ...
pub(crate) fn jacobian_by_columns(
    m: usize,
    k: usize,
    column: impl Fn(usize) -> Option<Vec<f64>> + Sync,
) -> Option<DMatrix<f64>> {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(k.max(1));
    let cols: Vec<Option<Vec<f64>>> = if threads <= 1 {
        (0..k).map(column).collect()
    } else {
        let mut out: Vec<Option<Vec<f64>>> = vec![None; k];
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|t| {
                    let column = &column;
                    s.spawn(move || {
                        (t..k)
                            .step_by(threads)
                            .map(|j| (j, column(j)))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            for h in handles {
                for (j, c) in h.join().expect("jacobian thread") {
                    out[j] = c;
                }
            }
        });
        out
    };
    let mut jac = DMatrix::zeros(m, k);
    for (j, c) in cols.into_iter().enumerate() {
        let c = c?;
        for i in 0..m {
            jac[(i, j)] = c[i];
        }
    }
    Some(jac)
}

struct Adapter<'a, P: Problem + ?Sized> {
    problem: &'a P,
    /// residual count at the start; an undefined point reports this many huge residuals
    m: usize,
    x: DVector<f64>,
    step: f64,
    evaluations: std::cell::Cell<usize>,
    /// progress reports, when a sink listens
    meter: Option<FitMeter>,
}

impl<P: Problem + ?Sized> LeastSquaresProblem<f64, Dyn, Dyn> for Adapter<'_, P> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }
    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        self.evaluations.set(self.evaluations.get() + 1);
        let mut r = Vec::new();
        if self.problem.residuals(self.x.as_slice(), &mut r)
            && r.len() == self.m
            && r.iter().all(|v| v.is_finite())
        {
            if let Some(m) = &self.meter {
                m.tick(self.evaluations.get(), r.iter().map(|v| v * v).sum());
            }
            Some(DVector::from_vec(r))
        } else {
            // Outside the domain: a cost far above any real one, so the step is rejected.
            Some(DVector::from_element(self.m, 1e100))
        }
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.evaluations
            .set(self.evaluations.get() + 2 * self.x.len());
        if let Some(m) = &self.meter {
            m.iteration();
        }
        self.problem
            .jacobian(self.x.as_slice())
            .or_else(|| numeric_jacobian(self.problem, self.x.as_slice(), self.step))
            .filter(|j| j.iter().all(|v| v.is_finite()))
    }
}

/// Minimise `sum r_i(x)^2` from `x0`. Fails with [`Error::NoConvergence`] when the solver
/// stops without a usable optimum (residuals undefined at the start, or a usage error).
pub fn solve<P: Problem + ?Sized>(
    problem: &P,
    x0: &[f64],
    opts: &SolveOptions,
) -> Result<FitResult> {
    if opts.loss == super::Loss::Squares {
        return solve_squares(problem, x0, opts);
    }
    // IRLS: weights from the last solution's residuals until they settle
    let mut x = x0.to_vec();
    let mut r = Vec::new();
    if !problem.residuals(&x, &mut r) || r.iter().any(|v| !v.is_finite()) {
        return solve_squares(problem, x0, opts);
    }
    let mut root_w: Vec<f64> = vec![1.0; r.len()];
    let mut last = None;
    for _ in 0..30 {
        let weighted = super::robust::Weighted {
            problem,
            root_w: root_w.clone(),
        };
        let fit = solve_squares(&weighted, &x, opts)?;
        x = fit.params.clone();
        if !problem.residuals(&x, &mut r) {
            return Err(Error::NoConvergence(
                "the robust fit ended where the model is undefined".into(),
            ));
        }
        let next: Vec<f64> = r.iter().map(|v| opts.loss.weight(*v).sqrt()).collect();
        let change = next
            .iter()
            .zip(&root_w)
            .map(|(a, b)| (a * a - b * b).abs())
            .fold(0.0, f64::max);
        root_w = next;
        last = Some(fit);
        if change < 1e-3 {
            break;
        }
    }
    let mut fit = last.expect("at least one pass");
    // the residuals and chi^2 of the data as they are, the covariance of the weighted fit
    fit.chi2 = r.iter().map(|v| v * v).sum();
    fit.residuals = r;
    fit.termination = format!("{} (IRLS, {} loss)", fit.termination, opts.loss.name());
    fit.normal_equations = None;
    Ok(fit)
}

/// Check the start `x0` of `problem`: its length, residuals defined there and more of
/// them than parameters. Returns the residual count and `r^T r`; `r` holds the residuals.
pub(crate) fn check_start<P: Problem + ?Sized>(
    problem: &P,
    x0: &[f64],
    r: &mut Vec<f64>,
) -> Result<(usize, f64)> {
    check_start_by(problem.n_params(), x0, r, |r| problem.residuals(x0, r))
}

/// [`check_start`] of a problem of `k` parameters whose residuals at `x0` `evaluate`
/// writes into `r`, saying whether they are defined (evaluated only when `x0` has `k`
/// entries).
pub(crate) fn check_start_by(
    k: usize,
    x0: &[f64],
    r: &mut Vec<f64>,
    evaluate: impl FnOnce(&mut Vec<f64>) -> bool,
) -> Result<(usize, f64)> {
    if x0.len() != k {
        return Err(Error::Data(format!(
            "start vector has {} entries, the problem {k} parameters",
            x0.len()
        )));
    }
    if !evaluate(r) || r.iter().any(|v| !v.is_finite()) {
        return Err(Error::NoConvergence(
            "the model is undefined at the starting point".into(),
        ));
    }
    if r.len() <= k {
        return Err(Error::Data(format!(
            "{} residuals cannot determine {k} parameters",
            r.len()
        )));
    }
    Ok((r.len(), r.iter().map(|v| v * v).sum()))
}

/// [`solve`] for the sum of squares.
fn solve_squares<P: Problem + ?Sized>(
    problem: &P,
    x0: &[f64],
    opts: &SolveOptions,
) -> Result<FitResult> {
    if opts.solver == Solver::Lm {
        return super::lm::solve_lm(problem, x0, opts);
    }
    let k = problem.n_params();
    let mut r0 = Vec::new();
    check_start(problem, x0, &mut r0)?;
    let adapter = Adapter {
        problem,
        m: r0.len(),
        x: DVector::from_column_slice(x0),
        step: opts.fd_step,
        evaluations: std::cell::Cell::new(0),
        meter: FitMeter::start(k, r0.len(), r0.iter().map(|v| v * v).sum()),
    };
    let lm = LevenbergMarquardt::new()
        .with_tol(opts.tol)
        .with_patience(opts.patience);
    let (adapter, report) = lm.minimize(adapter);
    if report.termination.was_usage_issue() {
        return Err(Error::NoConvergence(format!("{:?}", report.termination)));
    }
    let x: Vec<f64> = adapter.x.iter().copied().collect();
    let mut r = Vec::new();
    if !problem.residuals(&x, &mut r) || r.iter().any(|v| !v.is_finite()) {
        return Err(Error::NoConvergence(format!(
            "the solver ended where the model is undefined ({:?})",
            report.termination
        )));
    }
    if !report.termination.was_successful()
        && !matches!(
            report.termination,
            levenberg_marquardt::TerminationReason::LostPatience
        )
    {
        // Stalled: still report what it reached if it improved on the start; the caller's
        // metrics show the quality.
        let c0: f64 = r0.iter().map(|v| v * v).sum();
        let c: f64 = r.iter().map(|v| v * v).sum();
        if c > c0 {
            return Err(Error::NoConvergence(format!("{:?}", report.termination)));
        }
    }
    let chi2: f64 = r.iter().map(|v| v * v).sum();
    let jac = problem
        .jacobian(&x)
        .or_else(|| numeric_jacobian(problem, &x, opts.fd_step));
    let covariance = match &jac {
        Some(j) => crate::stats::covariance_from_jacobian(j, chi2),
        None => vec![vec![f64::NAN; k]; k],
    };
    let stderr = (0..k).map(|i| covariance[i][i].max(0.0).sqrt()).collect();
    let evaluations = adapter.evaluations.get() + 2 * k;
    if let Some(m) = &adapter.meter {
        m.finish(evaluations, chi2, true);
    }
    Ok(FitResult {
        params: x,
        covariance,
        stderr,
        residuals: r,
        chi2,
        evaluations,
        termination: format!("{:?}", report.termination),
        normal_equations: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    // y = a exp(-b t), here with noise-free data: the optimum is exact.
    use crate::fit::test_problems::Decay;

    #[test]
    fn finds_an_exponential_decay() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.05).collect();
        let y = t.iter().map(|t| 3.0 * (-0.7 * t).exp()).collect();
        let p = Decay { t, y };
        let f = solve(&p, &[1.0, 0.1], &SolveOptions::default()).unwrap();
        assert!(
            (f.params[0] - 3.0).abs() < 1e-8 && (f.params[1] - 0.7).abs() < 1e-8,
            "{:?}",
            f.params
        );
    }

    #[test]
    fn numeric_jacobian_matches_the_analytic_one() {
        let t: Vec<f64> = (0..10).map(|i| i as f64 * 0.3).collect();
        let p = Decay {
            y: vec![0.0; 10],
            t: t.clone(),
        };
        let j = numeric_jacobian(&p, &[2.0, 0.5], 1e-6).unwrap();
        for (i, t) in t.iter().enumerate() {
            let da = (-0.5 * t).exp();
            let db = -2.0 * t * (-0.5 * t).exp();
            assert!((j[(i, 0)] - da).abs() < 1e-7 && (j[(i, 1)] - db).abs() < 1e-7);
        }
    }
}
