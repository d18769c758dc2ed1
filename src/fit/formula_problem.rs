//! A formula of the effect language fitted to a table of samples: the [`Problem`] that
//! every term written as text (an effect file's force, a reference problem's model)
//! hands to the one solver ([`super::solve`]).
//!
//! For samples `i` with variables `v_i` ([`Vars`]), responses `y_i` and weights `w_i`
//! (1 / the reading's noise; 1 unless set), the residuals and their Jacobian are
//!
//! `r_i(b) = w_i (y_i - f(v_i; b))`,   `dr_i / db_j = -w_i df/db_j (v_i; b)`,
//!
//! with `df/db_j` the formula's partial derivatives ([`Formula::gradient`], exmex's
//! symbolic ones); where a partial is missing or not finite at a sample, that sample's
//! row is central differences of `f` of relative step `fd_step`
//! ([`super::nonlinear::relative_step`]). The normal equations are streamed sample by
//! sample with the residuals in the same pass, as a kind's fit streams its logs: no
//! m x k matrix is stored for [`super::Solver::Lm`].

use super::nonlinear::{relative_step, Problem};
use super::normal::NormalEquations;
use crate::effect_file::formula::{Formula, Vars};
use crate::{Error, Result};
use nalgebra::DMatrix;

/// `r_i = w_i (y_i - f(v_i; b))` over a table of samples, `b` the formula's parameters in
/// the order it was compiled with.
#[derive(Debug, Clone)]
pub struct FormulaProblem<'a> {
    formula: &'a Formula,
    vars: &'a [Vars],
    y: &'a [f64],
    k: usize,
    weights: Option<Vec<f64>>,
    scales: Vec<f64>,
}

impl<'a> FormulaProblem<'a> {
    /// The problem of `formula` (compiled with `k` parameters) against the responses `y`
    /// at the samples `vars`, unweighted. Fails when the two tables differ in length.
    pub fn new(
        formula: &'a Formula,
        k: usize,
        vars: &'a [Vars],
        y: &'a [f64],
    ) -> Result<FormulaProblem<'a>> {
        if vars.len() != y.len() {
            return Err(Error::Data(format!(
                "{} samples of the variables but {} responses",
                vars.len(),
                y.len()
            )));
        }
        Ok(FormulaProblem {
            formula,
            vars,
            y,
            k,
            weights: None,
            scales: vec![1.0; k],
        })
    }

    /// Weigh sample `i` by `w[i]` (1 / its noise, so that `r^T r` is chi^2). Fails when
    /// `w` is not one weight per sample.
    pub fn with_weights(mut self, w: Vec<f64>) -> Result<FormulaProblem<'a>> {
        if w.len() != self.y.len() {
            return Err(Error::Data(format!(
                "{} weights for {} samples",
                w.len(),
                self.y.len()
            )));
        }
        self.weights = Some(w);
        Ok(self)
    }

    /// The typical magnitude of each parameter ([`Problem::scales`]), for the
    /// finite-difference rows where a partial is missing.
    pub fn with_scales(mut self, scales: Vec<f64>) -> FormulaProblem<'a> {
        self.scales = scales;
        self
    }

    fn weight(&self, i: usize) -> f64 {
        self.weights.as_ref().map_or(1.0, |w| w[i])
    }

    /// `f(v_i; b)` and, into `row`, `dr_i / db` at sample `i`; false where the formula or
    /// its differences are not finite there.
    fn sample(&self, i: usize, b: &[f64], fd_step: f64, row: &mut [f64]) -> Option<f64> {
        let v = &self.vars[i];
        let f = self.formula.eval(v, b);
        if !f.is_finite() {
            return None;
        }
        let w = self.weight(i);
        match self.formula.gradient(v, b) {
            Some(g) if g.len() == self.k && g.iter().all(|d| d.is_finite()) => {
                row.iter_mut().zip(&g).for_each(|(r, d)| *r = -w * d);
            }
            _ => {
                let mut bh = b.to_vec();
                for (j, r) in row.iter_mut().enumerate() {
                    let h = relative_step(fd_step, b, &self.scales, j);
                    bh[j] = b[j] + h;
                    let fp = self.formula.eval(v, &bh);
                    bh[j] = b[j] - h;
                    let fm = self.formula.eval(v, &bh);
                    bh[j] = b[j];
                    *r = -w * (fp - fm) / (2.0 * h);
                    if !r.is_finite() {
                        return None;
                    }
                }
            }
        }
        Some(f)
    }
}

impl Problem for FormulaProblem<'_> {
    fn n_params(&self) -> usize {
        self.k
    }

    fn residuals(&self, b: &[f64], out: &mut Vec<f64>) -> bool {
        out.clear();
        out.extend(
            self.vars
                .iter()
                .zip(self.y)
                .enumerate()
                .map(|(i, (v, y))| self.weight(i) * (y - self.formula.eval(v, b))),
        );
        out.iter().all(|r| r.is_finite())
    }

    fn jacobian(&self, b: &[f64]) -> Option<DMatrix<f64>> {
        let mut jac = DMatrix::zeros(self.y.len(), self.k);
        let mut row = vec![0.0; self.k];
        for i in 0..self.y.len() {
            self.sample(i, b, 1e-6, &mut row)?;
            for (j, d) in row.iter().enumerate() {
                jac[(i, j)] = *d;
            }
        }
        Some(jac)
    }

    fn normal_equations(&self, b: &[f64], fd_step: f64) -> Option<NormalEquations> {
        let mut out = Vec::new();
        self.residuals_and_normal_equations(b, fd_step, &mut out)
    }

    fn streams_normal_equations(&self) -> bool {
        true
    }

    fn residuals_and_normal_equations(
        &self,
        b: &[f64],
        fd_step: f64,
        out: &mut Vec<f64>,
    ) -> Option<NormalEquations> {
        out.clear();
        let mut ne = NormalEquations::new(self.k);
        let mut row = vec![0.0; self.k];
        for i in 0..self.y.len() {
            let f = self.sample(i, b, fd_step, &mut row)?;
            let r = self.weight(i) * (self.y[i] - f);
            out.push(r);
            ne.add_row(r, &row);
        }
        ne.symmetrise();
        ne.evaluations = 1;
        Some(ne)
    }

    fn fuses_residuals(&self) -> bool {
        true
    }

    fn scales(&self) -> Vec<f64> {
        self.scales.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::nonlinear::{dense_normal_equations, numeric_jacobian, SolveOptions};

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(|s| s.to_string()).collect()
    }

    /// `t` at sample `i` (the variable [`crate::effect_file::formula::VARIABLES`] calls `t`).
    fn at_t(t: f64) -> Vars {
        let mut v = [0.0; 7];
        v[4] = t;
        v
    }

    #[test]
    fn the_streamed_equations_are_the_dense_ones_of_central_differences() {
        // `min` has no exmex partial: every row falls back on differences there
        for text in ["a * exp(-b * t) + c", "a * exp(-b * t) + min(c, 2)"] {
            let f = Formula::compile(text, &names(&["a", "b", "c"])).unwrap();
            let vars: Vec<Vars> = (0..20).map(|i| at_t(i as f64 * 0.1)).collect();
            let y: Vec<f64> = vars.iter().map(|v| (v[4] * 3.0).sin()).collect();
            let w = (0..20).map(|i| 1.0 + i as f64 * 0.05).collect();
            let p = FormulaProblem::new(&f, 3, &vars, &y)
                .unwrap()
                .with_weights(w)
                .unwrap();
            let b = [1.5, 0.7, 0.3];
            let ours = p.normal_equations(&b, 1e-6).unwrap();
            let jac = numeric_jacobian(&p, &b, 1e-6).unwrap();
            let mut r = Vec::new();
            assert!(p.residuals(&b, &mut r));
            let dense = NormalEquations::from_jacobian(&r, &jac);
            assert_eq!(ours.rtr, dense.rtr, "{text}");
            let top = dense.jtj.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for (a, b) in ours.jtj.iter().zip(&dense.jtj) {
                // central differences of relative step 1e-6 are good to about 1e-9
                assert!((a - b).abs() <= 1e-8 * top, "{text}: {a} vs {b}");
            }
            assert!(dense_normal_equations(&p, &b, 1e-6).is_some());
        }
    }

    #[test]
    fn fits_a_decay_to_its_exact_optimum() {
        let f = Formula::compile("a * exp(-b * t)", &names(&["a", "b"])).unwrap();
        let vars: Vec<Vars> = (0..50).map(|i| at_t(i as f64 * 0.1)).collect();
        let y: Vec<f64> = vars.iter().map(|v| 3.0 * (-0.7 * v[4]).exp()).collect();
        let p = FormulaProblem::new(&f, 2, &vars, &y).unwrap();
        let fit = crate::fit::solve(&p, &[1.0, 0.1], &SolveOptions::default()).unwrap();
        // noise-free data: the optimum is the truth to the solver's tolerance
        assert!((fit.params[0] - 3.0).abs() < 1e-8, "{:?}", fit.params);
        assert!((fit.params[1] - 0.7).abs() < 1e-8, "{:?}", fit.params);
        assert!(FormulaProblem::new(&f, 2, &vars, &y[1..]).is_err());
    }
}
