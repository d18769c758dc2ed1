//! Fitting: linear least squares through faer, nonlinear least squares through a
//! Levenberg-Marquardt solver; the statistics every fit reports (covariance, standard
//! errors, BIC, noise floors) are [`crate::stats`].

pub mod fitter;
pub mod formula_problem;
pub mod joint;
pub mod linear;
pub mod lm;
pub mod nonlinear;
pub mod normal;
pub mod options;
pub mod parent;
pub mod profile;
pub mod pump;
pub mod rig;
pub mod robust;
pub mod start;
#[cfg(test)]
mod test_problems;
pub mod uncertainty;
pub mod user_start;
pub mod user_states;
pub mod user_terms;

pub use nonlinear::{solve, Problem, SolveOptions, Solver};
pub use normal::NormalEquations;
pub use options::{FitOptions, PumpModelKind};
pub use robust::Loss;
pub use start::{start_values, Start};
pub use uncertainty::{IntervalMethod, Uncertainty};

/// The result of a least-squares fit, in the problem's own parameterisation.
#[derive(Debug, Clone)]
pub struct FitResult {
    /// parameters at the optimum
    pub params: Vec<f64>,
    /// covariance of the parameters: `s^2 (J^T J)^-1`, `s^2 = chi^2 / (N - k)`
    pub covariance: Vec<Vec<f64>>,
    /// standard errors, `sqrt(diag(covariance))`
    pub stderr: Vec<f64>,
    /// the (weighted) residuals at the optimum
    pub residuals: Vec<f64>,
    /// sum of squared weighted residuals at the optimum
    pub chi2: f64,
    /// residual-function evaluations (Jacobian columns included)
    pub evaluations: usize,
    /// why the solver stopped
    pub termination: String,
    /// `J^T J`, `J^T r`, `r^T r` at the optimum of the problem solved, where the solver
    /// built them there ([`Solver::Lm`]): what the intervals' scaled Gram matrix starts
    /// from, without another pass. None from MINPACK and after IRLS (whose equations are
    /// the weighted problem's).
    pub normal_equations: Option<NormalEquations>,
}

impl FitResult {
    /// The correlation matrix `C_ij / sqrt(C_ii C_jj)`.
    pub fn correlation(&self) -> Vec<Vec<f64>> {
        crate::stats::correlation(&self.covariance)
    }
}
pub mod actuator;
pub mod transient;
