//! Linear least squares `min |A x - b|^2` through faer's QR decomposition.

use crate::{Error, Result};

/// The solution of a linear least-squares problem.
#[derive(Debug, Clone)]
pub struct LinearFit {
    /// coefficients x
    pub coef: Vec<f64>,
    /// covariance `s^2 (A^T A)^-1`, `s^2 = |A x - b|^2 / (N - k)`
    pub covariance: Vec<Vec<f64>>,
    /// residuals `b - A x`
    pub residuals: Vec<f64>,
}

/// Solve `min |A x - b|^2` for `A` given as rows (each of length k).
pub fn lstsq(rows: &[Vec<f64>], b: &[f64]) -> Result<LinearFit> {
    let n = rows.len();
    let k = rows.first().map(Vec::len).unwrap_or(0);
    if n < k || k == 0 || b.len() != n {
        return Err(Error::Data(format!(
            "linear fit needs at least {k} rows with {k} columns, found {n}"
        )));
    }
    let a = faer::Mat::<f64>::from_fn(n, k, |i, j| rows[i][j]);
    let rhs = faer::Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
    let qr = a.qr();
    use faer::linalg::solvers::SolveLstsq;
    let x = qr.solve_lstsq(&rhs);
    let coef: Vec<f64> = (0..k).map(|j| x[(j, 0)]).collect();
    if coef.iter().any(|c| !c.is_finite()) {
        return Err(Error::Data(
            "linear fit is singular: the data do not determine every coefficient".into(),
        ));
    }
    let residuals: Vec<f64> = (0..n)
        .map(|i| b[i] - (0..k).map(|j| rows[i][j] * coef[j]).sum::<f64>())
        .collect();
    let chi2: f64 = residuals.iter().map(|r| r * r).sum();
    let jac = nalgebra::DMatrix::from_fn(n, k, |i, j| rows[i][j]);
    let covariance = crate::stats::covariance_from_jacobian(&jac, chi2);
    Ok(LinearFit {
        coef,
        covariance,
        residuals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_line_and_its_normal_equations_hold() {
        let xs: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let b: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(i, x)| 2.0 * x - 1.0 + if i % 2 == 0 { 0.01 } else { -0.01 })
            .collect();
        let rows: Vec<Vec<f64>> = xs.iter().map(|x| vec![*x, 1.0]).collect();
        let f = lstsq(&rows, &b).unwrap();
        // A^T r = 0 at the optimum, to rounding.
        for j in 0..2 {
            let g: f64 = rows.iter().zip(&f.residuals).map(|(r, e)| r[j] * e).sum();
            assert!(g.abs() < 1e-10 * 50.0, "{g}");
        }
        assert!((f.coef[0] - 2.0).abs() < 1e-3 && (f.coef[1] + 1.0).abs() < 1e-2);
    }
}
