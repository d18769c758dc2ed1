//! Normal equations of a least-squares problem, accumulated row by row: `A = J^T J`
//! (k x k), `g = J^T r` and `c = r^T r`, for residuals `r` (m) and their Jacobian `J`
//! (m x k) that are never stored whole. A fit over many logs sums one set per log
//! ([`NormalEquations::merge`]); the Levenberg-Marquardt step and the covariance come
//! from `A` alone.

mod block;
pub use block::RowBlock;

/// `A = J^T J`, `g = J^T r`, `c = r^T r` over `m` residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalEquations {
    /// parameters k
    pub k: usize,
    /// `J^T J`, row-major k x k (symmetric)
    pub jtj: Vec<f64>,
    /// `J^T r`
    pub jtr: Vec<f64>,
    /// `r^T r`
    pub rtr: f64,
    /// residuals accumulated, m
    pub m: usize,
    /// residual evaluations it took to build (1 for a streamed analytic Jacobian, `2k + 1`
    /// for central differences)
    pub evaluations: usize,
}

impl NormalEquations {
    /// Empty equations for `k` parameters.
    pub fn new(k: usize) -> NormalEquations {
        NormalEquations {
            k,
            jtj: vec![0.0; k * k],
            jtr: vec![0.0; k],
            rtr: 0.0,
            m: 0,
            evaluations: 0,
        }
    }

    /// Add one residual `r_i` with its Jacobian row `J_i` (length k):
    /// `A += J_i^T J_i`, `g += r_i J_i`, `c += r_i^2`. Only the upper triangle of `A` is
    /// written here; [`NormalEquations::symmetrise`] fills the lower one.
    pub fn add_row(&mut self, r: f64, row: &[f64]) {
        let k = self.k;
        for (a, &ja) in row.iter().enumerate() {
            if ja == 0.0 {
                continue;
            }
            self.jtr[a] += r * ja;
            let dst = &mut self.jtj[a * k + a..(a + 1) * k];
            for (d, &jb) in dst.iter_mut().zip(&row[a..]) {
                *d += ja * jb;
            }
        }
        self.rtr += r * r;
        self.m += 1;
    }

    /// [`NormalEquations::add_row`] to equations already symmetrised: both triangles.
    pub fn add_symmetric_row(&mut self, r: f64, row: &[f64]) {
        let k = self.k;
        for (a, &ja) in row.iter().enumerate() {
            for (b, &jb) in row.iter().enumerate() {
                self.jtj[a * k + b] += ja * jb;
            }
            self.jtr[a] += r * ja;
        }
        self.rtr += r * r;
        self.m += 1;
    }

    /// Copy the upper triangle of `A` into the lower one.
    pub fn symmetrise(&mut self) {
        let k = self.k;
        for a in 0..k {
            for b in 0..a {
                self.jtj[a * k + b] = self.jtj[b * k + a];
            }
        }
    }

    /// Add another set (another log's rows), both symmetrised or both not.
    pub fn merge(&mut self, o: &NormalEquations) {
        self.jtj.iter_mut().zip(&o.jtj).for_each(|(a, b)| *a += b);
        self.jtr.iter_mut().zip(&o.jtr).for_each(|(a, b)| *a += b);
        self.rtr += o.rtr;
        self.m += o.m;
        self.evaluations += o.evaluations;
    }

    /// From residuals and a dense Jacobian (the default for problems that do not stream).
    pub fn from_jacobian(r: &[f64], jac: &nalgebra::DMatrix<f64>) -> NormalEquations {
        let k = jac.ncols();
        let mut ne = NormalEquations::new(k);
        let mut row = vec![0.0; k];
        for (i, &ri) in r.iter().enumerate() {
            row.iter_mut()
                .enumerate()
                .for_each(|(j, v)| *v = jac[(i, j)]);
            ne.add_row(ri, &row);
        }
        ne.symmetrise();
        ne
    }

    /// `A_ab`.
    pub fn at(&self, a: usize, b: usize) -> f64 {
        self.jtj[a * self.k + b]
    }

    /// The equations of the first `n` parameters only (the leading block of `A` and `g`):
    /// those of a fit that holds the others.
    pub fn leading(&self, n: usize) -> NormalEquations {
        let mut ne = NormalEquations::new(n);
        for a in 0..n {
            for b in 0..n {
                ne.jtj[a * n + b] = self.at(a, b);
            }
            ne.jtr[a] = self.jtr[a];
        }
        ne.rtr = self.rtr;
        ne.m = self.m;
        ne.evaluations = self.evaluations;
        ne
    }

    /// Solve `(A + mu diag(d2)) delta = -g` for the Levenberg-Marquardt step. The system is
    /// scaled to a unit diagonal and factored by Cholesky; when that fails or its pivots
    /// span more than 1e14, by the eigen-decomposition, dropping eigenvalues below
    /// `1e-14` of the largest (a pseudo-inverse). Parameters with a zero diagonal (no
    /// sensitivity, no damping) do not move.
    pub fn damped_step(&self, mu: f64, d2: &[f64]) -> Vec<f64> {
        let minus_g: Vec<f64> = self.jtr.iter().map(|g| -g).collect();
        self.damped_solve(mu, d2, &minus_g)
    }

    /// Solve `(A + mu diag(d2)) y = rhs` as [`NormalEquations::damped_step`] does (which
    /// is this with `rhs = -g`); an entry of `y` with a zero diagonal is 0. The trust region's
    /// Levenberg-Marquardt parameter takes `w^T (A + mu D)^-1 w` from it
    /// ([`crate::fit::lm`]).
    pub fn damped_solve(&self, mu: f64, d2: &[f64], rhs: &[f64]) -> Vec<f64> {
        let k = self.k;
        let diag: Vec<f64> = (0..k).map(|a| self.at(a, a) + mu * d2[a]).collect();
        let live: Vec<usize> = (0..k).filter(|&a| diag[a] > 0.0).collect();
        let s: Vec<f64> = live.iter().map(|&a| diag[a].sqrt()).collect();
        let n = live.len();
        let m = faer::Mat::<f64>::from_fn(n, n, |i, j| {
            let (a, b) = (live[i], live[j]);
            let damp = if a == b { mu * d2[a] } else { 0.0 };
            (self.at(a, b) + damp) / (s[i] * s[j])
        });
        let scaled = faer::Mat::<f64>::from_fn(n, 1, |i, _| rhs[live[i]] / s[i]);
        let y = solve_spd(&m, &scaled, 1e-14);
        let mut out = vec![0.0; k];
        for (i, &a) in live.iter().enumerate() {
            out[a] = y[i] / s[i];
        }
        out
    }

    /// Bates and Watts' relative offset of the point these equations were built at: the
    /// Gauss-Newton step's predicted reduction of the cost per parameter, against the
    /// residual variance,
    ///
    /// `offset = sqrt( (g^T A^-1 g / k) / (r^T r / (m - k)) )`
    ///
    /// (Bates and Watts, *Nonlinear regression analysis and its applications*, 1988,
    /// section 2.2.3): the root-mean-square distance, in standard errors, from this point
    /// to the optimum of the cost's quadratic model. None where `m <= k` or the cost is 0.
    pub fn relative_offset(&self) -> Option<f64> {
        let k = self.k;
        if self.m <= k || self.rtr <= 0.0 || k == 0 {
            return None;
        }
        let step = self.damped_step(0.0, &vec![1.0; k]);
        let pred: f64 = -step.iter().zip(&self.jtr).map(|(d, g)| d * g).sum::<f64>();
        let s2 = self.rtr / (self.m - k) as f64;
        Some((pred.max(0.0) / k as f64 / s2).sqrt())
    }

    /// Covariance `s^2 A^-1`, `s^2 = chi2 / (m - k)`, inverted at a unit diagonal as
    /// [`crate::stats::covariance_from_jacobian`] does (Cholesky, else a pseudo-inverse
    /// dropping eigenvalues below 1e-12). A parameter the residuals do not depend on
    /// (zero diagonal) gets infinite variance.
    pub fn covariance(&self, chi2: f64) -> Vec<Vec<f64>> {
        let k = self.k;
        let s2 = if self.m > k {
            chi2 / (self.m - k) as f64
        } else {
            f64::NAN
        };
        let live: Vec<usize> = (0..k).filter(|&a| self.at(a, a) > 0.0).collect();
        let d: Vec<f64> = live.iter().map(|&a| self.at(a, a).sqrt()).collect();
        let n = live.len();
        let m = faer::Mat::<f64>::from_fn(n, n, |i, j| self.at(live[i], live[j]) / (d[i] * d[j]));
        let inv = inverse_spd(&m, 1e-12);
        let mut cov = vec![vec![0.0; k]; k];
        for a in 0..k {
            if self.at(a, a) <= 0.0 {
                cov[a][a] = f64::INFINITY;
            }
        }
        for (i, &a) in live.iter().enumerate() {
            for (j, &b) in live.iter().enumerate() {
                cov[a][b] = s2 * inv[(i, j)] / (d[i] * d[j]);
            }
        }
        cov
    }
}

/// Whether a Cholesky factor's pivots span less than `1 / rcond`.
fn well_conditioned(l: faer::MatRef<'_, f64>, rcond: f64) -> bool {
    let p: Vec<f64> = (0..l.nrows()).map(|i| l[(i, i)] * l[(i, i)]).collect();
    let hi = p.iter().copied().fold(0.0, f64::max);
    let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
    p.iter().all(|v| v.is_finite()) && lo > rcond * hi
}

/// `M^-1 b` for a symmetric positive (semi-)definite `M`.
fn solve_spd(m: &faer::Mat<f64>, b: &faer::Mat<f64>, rcond: f64) -> Vec<f64> {
    use faer::linalg::solvers::Solve;
    let n = m.nrows();
    if let Ok(llt) = m.llt(faer::Side::Lower) {
        if well_conditioned(llt.L(), rcond) {
            let x = llt.solve(b);
            return (0..n).map(|i| x[(i, 0)]).collect();
        }
    }
    let inv = pseudo_inverse(m, rcond);
    (0..n)
        .map(|i| (0..n).map(|j| inv[(i, j)] * b[(j, 0)]).sum())
        .collect()
}

/// `M^-1` for a symmetric positive (semi-)definite `M`.
fn inverse_spd(m: &faer::Mat<f64>, rcond: f64) -> faer::Mat<f64> {
    use faer::linalg::solvers::Solve;
    let n = m.nrows();
    if let Ok(llt) = m.llt(faer::Side::Lower) {
        if well_conditioned(llt.L(), rcond) {
            return llt.solve(faer::Mat::<f64>::identity(n, n));
        }
    }
    pseudo_inverse(m, rcond)
}

/// `U diag(1/s) U^T` over the eigenvalues `s > rcond max(s)`.
fn pseudo_inverse(m: &faer::Mat<f64>, rcond: f64) -> faer::Mat<f64> {
    let n = m.nrows();
    let Ok(evd) = m.self_adjoint_eigen(faer::Side::Lower) else {
        return faer::Mat::<f64>::from_fn(n, n, |_, _| f64::INFINITY);
    };
    let (u, s) = (evd.U(), evd.S());
    let top = (0..n).map(|i| s[i].abs()).fold(0.0, f64::max);
    let inv_s: Vec<f64> = (0..n)
        .map(|i| if s[i] > rcond * top { 1.0 / s[i] } else { 0.0 })
        .collect();
    faer::Mat::<f64>::from_fn(n, n, |i, j| {
        (0..n).map(|l| u[(i, l)] * inv_s[l] * u[(j, l)]).sum()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// J = [[1, 2], [0, 1], [1, 0]], r = [1, -1, 2].
    fn small() -> (Vec<f64>, nalgebra::DMatrix<f64>) {
        let j = nalgebra::DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 0.0, 1.0, 1.0, 0.0]);
        (vec![1.0, -1.0, 2.0], j)
    }

    /// A linear model's residuals `r* + J delta`, `r*` orthogonal to `J`'s columns: the
    /// relative offset is `sqrt((delta^T A delta / k) / (r^T r / (m - k)))`, 0 at the
    /// optimum.
    #[test]
    fn the_relative_offset_is_the_distance_to_the_optimum_in_standard_errors() {
        let (_, j) = small();
        // orthogonal to (1, 0, 1) and (2, 1, 0)
        let r_star = nalgebra::DVector::from_vec(vec![-1.0, 2.0, 1.0]);
        let at = |delta: [f64; 2]| {
            let r = &r_star + &j * nalgebra::DVector::from_vec(delta.to_vec());
            NormalEquations::from_jacobian(r.as_slice(), &j)
        };
        assert!(at([0.0, 0.0]).relative_offset().unwrap() < 1e-14);
        let delta = [0.1, -0.2];
        let ne = at(delta);
        let quad: f64 = (0..2)
            .flat_map(|a| (0..2).map(move |b| (a, b)))
            .map(|(a, b)| delta[a] * ne.at(a, b) * delta[b])
            .sum();
        let want = ((quad / 2.0) / (ne.rtr / 1.0)).sqrt();
        let got = ne.relative_offset().unwrap();
        assert!((got - want).abs() < 1e-12 * want, "{got} against {want}");
        assert!(got > 0.1, "{got}");
    }

    #[test]
    fn rows_sum_to_j_transpose_j() {
        let (r, j) = small();
        let ne = NormalEquations::from_jacobian(&r, &j);
        let jtj = j.transpose() * &j;
        for a in 0..2 {
            for b in 0..2 {
                assert_eq!(ne.at(a, b), jtj[(a, b)]);
            }
        }
        assert_eq!(ne.jtr, vec![3.0, 1.0]);
        assert_eq!(ne.rtr, 6.0);
    }

    #[test]
    fn the_undamped_step_is_the_gauss_newton_one_and_the_covariance_the_dense_one() {
        let (r, j) = small();
        let ne = NormalEquations::from_jacobian(&r, &j);
        let d = ne.damped_step(0.0, &[1.0, 1.0]);
        // A d = -g, to rounding (A's entries are O(1))
        for a in 0..2 {
            let lhs: f64 = (0..2).map(|b| ne.at(a, b) * d[b]).sum();
            assert!((lhs + ne.jtr[a]).abs() < 1e-12);
        }
        let dense = crate::stats::covariance_from_jacobian(&j, 1.5);
        let ours = ne.covariance(1.5);
        for a in 0..2 {
            for b in 0..2 {
                assert!((dense[a][b] - ours[a][b]).abs() < 1e-12 * dense[a][a].abs());
            }
        }
    }

    #[test]
    fn a_singular_system_moves_only_the_determined_combination() {
        // two identical columns: only x0 + x1 is determined; the minimum-norm step splits it
        let j = nalgebra::DMatrix::from_row_slice(3, 2, &[1.0, 1.0, 2.0, 2.0, 1.0, 1.0]);
        let ne = NormalEquations::from_jacobian(&[1.0, 2.0, 1.0], &j);
        let d = ne.damped_step(0.0, &[1.0, 1.0]);
        assert!(
            (d[0] + d[1] + 1.0).abs() < 1e-10 && (d[0] - d[1]).abs() < 1e-10,
            "{d:?}"
        );
    }
}
