//! Robust losses by iteratively reweighted least squares (IRLS): `min sum rho(r_i)` for
//! residuals already divided by their channel's noise floor, solved as a sequence of
//! weighted least-squares problems `min sum w_i r_i^2` with `w_i = rho'(r_i) / r_i` taken
//! from the previous solution (Holland and Welsch 1977).
//!
//! - Huber, `k = 1.345` noise floors: `w = 1` for `|r| <= k`, `k / |r|` beyond (95 %
//!   efficiency on Gaussian noise).
//! - soft-L1, `f = 1`: `rho = 2 f^2 (sqrt(1 + (r/f)^2) - 1)`, `w = 1 / sqrt(1 + (r/f)^2)`.
//!
//! The standard errors are the weighted fit's: `(J^T W J)^-1 sum(w r^2) / (m - k)`, the
//! IRLS covariance (a spike no longer inflates them, as it would the plain fit's).

use super::nonlinear::Problem;
use nalgebra::DMatrix;

pub use crate::stats::Loss;

/// A problem whose residuals are multiplied by fixed `sqrt(w_i)`.
pub(crate) struct Weighted<'a, P: Problem + ?Sized> {
    /// the problem
    pub problem: &'a P,
    /// `sqrt(w_i)` per residual
    pub root_w: Vec<f64>,
}

impl<P: Problem + ?Sized> Problem for Weighted<'_, P> {
    fn n_params(&self) -> usize {
        self.problem.n_params()
    }
    fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
        let ok = self.problem.residuals(x, out);
        out.iter_mut().zip(&self.root_w).for_each(|(r, w)| *r *= w);
        ok
    }
    fn jacobian(&self, x: &[f64]) -> Option<DMatrix<f64>> {
        let mut j = self.problem.jacobian(x)?;
        for (i, w) in self.root_w.iter().enumerate().take(j.nrows()) {
            j.row_mut(i).scale_mut(*w);
        }
        Some(j)
    }
    fn scales(&self) -> Vec<f64> {
        self.problem.scales()
    }
}
