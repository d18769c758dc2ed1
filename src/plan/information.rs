//! Fisher information: what the current data know (the model file's covariance) and what
//! a test adds (its Jacobian), in coordinates scaled by the current standard errors.
//!
//! With `S = diag(se)` the current standard errors and `R = S^-1 C S^-1` the correlation
//! matrix, the current information is `R^-1`. A test with Jacobian `[J_theta  J_nu]`
//! (model parameters scaled by `S`, then its own nuisance parameters with prior
//! information `P`) adds the Schur complement
//! `I_new = J_theta^T J_theta - J_theta^T J_nu (J_nu^T J_nu + P)^+ J_nu^T J_theta`:
//! its information on the model with the nuisance re-optimised. After it,
//! `C' = S (R^-1 + I_new)^-1 S`, and
//!
//! - D-optimal gain: `ln det(R^-1 + I_new) - ln det(R^-1)`;
//! - confounded gain: the share of the variance removed along the most confounded
//!   direction `u` (the top eigenvector of `R`, eigenvalue `lambda`): `1 - u^T C'_s u / lambda`.

use crate::modelfile::ModelFile;
use crate::{Error, Result};
use nalgebra::{DMatrix, SymmetricEigen};

/// Eigenvalues of a correlation matrix below this are taken as this (an exact confound).
const FLOOR: f64 = 1e-12;

/// What the current data say about the model's parameters.
#[derive(Debug, Clone)]
pub struct Prior {
    /// parameter names (the covariance's order)
    pub names: Vec<String>,
    /// current standard errors, file units
    pub se: Vec<f64>,
    /// correlation matrix `R`
    pub corr: DMatrix<f64>,
    /// `R^-1`
    info: DMatrix<f64>,
    /// `ln det R` (eigenvalues floored)
    ln_det_corr: f64,
    /// the most confounded direction (top eigenvector of `R`) and its eigenvalue
    worst: (nalgebra::DVector<f64>, f64),
}

/// The inverse of a symmetric positive semi-definite `m` with its eigenvalues floored at
/// `FLOOR` times the largest, and `ln det m` of the floored eigenvalues.
fn inverse_floored(m: &DMatrix<f64>) -> (DMatrix<f64>, f64) {
    let e = SymmetricEigen::new(m.clone());
    let top = e.eigenvalues.iter().copied().fold(0.0, f64::max).max(FLOOR);
    let vals = e.eigenvalues.map(|v| v.max(FLOOR * top));
    let inv = &e.eigenvectors
        * DMatrix::from_diagonal(&vals.map(|v| 1.0 / v))
        * e.eigenvectors.transpose();
    (inv, vals.iter().map(|v| v.ln()).sum())
}

/// The current knowledge of `model`: its covariance (names and matrix), with any
/// parameter the covariance lacks (an effect added at its nominal magnitude) uncorrelated
/// at its recorded standard error.
pub fn prior(model: &ModelFile) -> Result<Prior> {
    let cov = &model.covariance;
    if cov.names.is_empty() || cov.matrix.len() != cov.names.len() {
        return Err(Error::Data(
            "the model file holds no covariance of its parameters: refit it with this sysid".into(),
        ));
    }
    let mut names = cov.names.clone();
    names.extend(
        model
            .parameters
            .keys()
            .filter(|k| !cov.names.contains(k))
            .cloned(),
    );
    let n = names.len();
    let c = |i: usize, j: usize| -> f64 {
        if i < cov.names.len() && j < cov.names.len() {
            cov.matrix[i][j]
        } else if i == j {
            model.parameters[&names[i]].stderr.powi(2)
        } else {
            0.0
        }
    };
    let se: Vec<f64> = (0..n).map(|i| c(i, i).sqrt()).collect();
    if let Some(i) = (0..n).find(|&i| !(se[i].is_finite() && se[i] > 0.0)) {
        return Err(Error::Data(format!(
            "the model file's standard error of {} is {}: plan needs a finite, positive one (refit the model)",
            names[i], se[i]
        )));
    }
    let corr = DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            1.0
        } else {
            c(i, j) / (se[i] * se[j])
        }
    });
    let (info, ln_det_corr) = inverse_floored(&corr);
    let e = SymmetricEigen::new(corr.clone());
    let k = e.eigenvalues.imax();
    let worst = (e.eigenvectors.column(k).into_owned(), e.eigenvalues[k]);
    Ok(Prior {
        names,
        se,
        corr,
        info,
        ln_det_corr,
        worst,
    })
}

/// The information on the model parameters of a test whose scaled Jacobian has the model
/// parameters in its first `n` columns and nuisance parameters after, each nuisance with
/// its prior information `nuisance_prior[k]` (0: none): the Schur complement.
pub fn added_information(jac: &DMatrix<f64>, n: usize, nuisance_prior: &[f64]) -> DMatrix<f64> {
    let full = jac.transpose() * jac;
    let m = full.ncols() - n;
    let a = full.view((0, 0), (n, n)).into_owned();
    if m == 0 {
        return a;
    }
    let b = full.view((0, n), (n, m)).into_owned();
    let mut d = full.view((n, n), (m, m)).into_owned();
    for (k, p) in nuisance_prior.iter().enumerate().take(m) {
        d[(k, k)] += p;
    }
    let dinv = d
        .pseudo_inverse(1e-12)
        .unwrap_or_else(|_| DMatrix::zeros(m, m));
    a - &b * dinv * b.transpose()
}

/// The model's parameters after a test.
#[derive(Debug, Clone)]
pub struct After {
    /// standard errors, file units (the prior's order)
    pub se: Vec<f64>,
    /// correlation matrix
    pub corr: DMatrix<f64>,
    /// `ln det` gain of the information (D-optimal score)
    pub d_gain: f64,
    /// share of the variance removed along the most confounded direction
    pub confounded_gain: f64,
}

/// The parameters after adding `added` (scaled information) to `prior`.
pub fn after(prior: &Prior, added: &DMatrix<f64>) -> After {
    let total = &prior.info + added;
    let total = (&total + total.transpose()) * 0.5;
    let (cs, ln_det_total) = inverse_floored(&total);
    let n = prior.names.len();
    let se: Vec<f64> = (0..n)
        .map(|i| prior.se[i] * cs[(i, i)].max(0.0).sqrt())
        .collect();
    let corr = DMatrix::from_fn(n, n, |i, j| cs[(i, j)] / (cs[(i, i)] * cs[(j, j)]).sqrt());
    let (u, lambda) = &prior.worst;
    let var_after = (u.transpose() * &cs * u)[(0, 0)];
    After {
        se,
        corr,
        // ln det(total) - ln det(R^-1), and ln det(R^-1) = -ln det R
        d_gain: ln_det_total + prior.ln_det_corr,
        confounded_gain: 1.0 - var_after / lambda,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prior_of(corr: DMatrix<f64>, se: Vec<f64>) -> Prior {
        let (info, ln_det_corr) = inverse_floored(&corr);
        let e = SymmetricEigen::new(corr.clone());
        let k = e.eigenvalues.imax();
        Prior {
            names: (0..se.len()).map(|i| format!("p{i}")).collect(),
            se,
            worst: (e.eigenvectors.column(k).into_owned(), e.eigenvalues[k]),
            corr,
            info,
            ln_det_corr,
        }
    }

    #[test]
    fn a_test_that_measures_one_parameter_alone_resolves_a_confound() {
        // two parameters known only in their sum: rho = -0.999
        let r = DMatrix::from_row_slice(2, 2, &[1.0, -0.999, -0.999, 1.0]);
        let p = prior_of(r, vec![1.0, 1.0]);
        // a test with 100 samples that see parameter 0 alone, unit noise: I = 100 e0 e0^T
        let jac = DMatrix::from_fn(100, 1, |_, _| 1.0).insert_column(1, 0.0);
        let a = after(&p, &added_information(&jac, 2, &[]));
        assert!(a.se[0] < 0.11 && a.se[1] < 0.11, "{:?}", a.se);
        assert!(a.corr[(0, 1)].abs() < 0.95);
        assert!(a.d_gain > 1.0 && a.confounded_gain > 0.9, "{a:?}");
    }

    #[test]
    fn a_nuisance_that_mimics_the_parameter_takes_its_information() {
        // the test sees parameter 0 and a nuisance offset through the same column
        let jac = DMatrix::from_fn(50, 2, |_, _| 1.0);
        let i = added_information(&jac, 1, &[0.0]);
        assert!(i[(0, 0)].abs() < 1e-9, "{i}");
    }
}
