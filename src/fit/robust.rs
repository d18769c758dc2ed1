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

/// The loss a fit minimises.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Loss {
    /// sum of squares (the maximum-likelihood fit for Gaussian noise)
    #[default]
    Squares,
    /// Huber's loss, quadratic within 1.345 noise floors and linear beyond
    Huber,
    /// soft-L1, `2 (sqrt(1 + r^2) - 1)`: a smooth version of the absolute value
    SoftL1,
}

impl Loss {
    /// `squares`, `huber` or `soft-l1`.
    pub fn from_name(name: &str) -> Option<Loss> {
        match name.trim() {
            "squares" | "linear" => Some(Loss::Squares),
            "huber" => Some(Loss::Huber),
            "soft-l1" | "soft_l1" => Some(Loss::SoftL1),
            _ => None,
        }
    }

    /// The stable name.
    pub fn name(self) -> &'static str {
        match self {
            Loss::Squares => "squares",
            Loss::Huber => "huber",
            Loss::SoftL1 => "soft-l1",
        }
    }

    /// The IRLS weight of a residual `r` (in noise floors).
    pub fn weight(self, r: f64) -> f64 {
        match self {
            Loss::Squares => 1.0,
            Loss::Huber => {
                const K: f64 = 1.345;
                if r.abs() <= K {
                    1.0
                } else {
                    K / r.abs()
                }
            }
            Loss::SoftL1 => 1.0 / (1.0 + r * r).sqrt(),
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_follow_their_losses() {
        assert_eq!(Loss::Squares.weight(10.0), 1.0);
        assert_eq!(Loss::Huber.weight(1.0), 1.0);
        assert!((Loss::Huber.weight(13.45) - 0.1).abs() < 1e-12);
        assert!((Loss::SoftL1.weight(0.0) - 1.0).abs() < 1e-12);
        assert!((Loss::SoftL1.weight(3.0) - 1.0 / 10f64.sqrt()).abs() < 1e-12);
        for l in [Loss::Squares, Loss::Huber, Loss::SoftL1] {
            assert_eq!(Loss::from_name(l.name()), Some(l));
        }
    }
}
