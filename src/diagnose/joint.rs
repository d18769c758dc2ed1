//! The joint fit of a custom effect's parameters `u` and a model's parameters `theta`,
//! as [`super::custom::fit_custom`] runs it for every [`CustomEffect`] (a library one or
//! a user effect of an effect file), in `diagnose` and in `fit-* --add` alike.
//!
//! A custom term can be nearly collinear with the model (pressure-dependent friction while
//! compressing is a larger bore: `P_c (A + k_p)`), and then plain block coordinate
//! descent (term on the residual, model on the rest, in turn) crawls. Each round here
//! takes a Gauss-Newton step on `u` with the model's parameters free in the
//! linearisation, minimising over `(du, dtheta)`
//!
//! ```text
//! sum_i ((r_f,i - term_i(u) - J_u,i du + dR_f,i/dtheta dtheta) / sigma_f)^2
//!   + sum_i ((r_p,i - pterm_i(u) - K_u,i du + dR_p,i/dtheta dtheta) / sigma_p)^2,
//! ```
//!
//! with `dR/dtheta` by forward differences of the model's residuals (`pterm` and its
//! gradient `K` are zero for an effect on the force alone), and then refits the model
//! exactly on the force and pressure with the terms taken off. The standard errors of `u` come
//! from the same normal matrix, so they carry the correlation with the model.

use super::custom::{apply, pressure_terms, terms, CustomEffect};
use super::defined::check_terms;
use super::{Evaluation, Part, Subject};
use crate::modelfile::ModelFile;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// A joint fit: the refitted model, the term's parameters and their standard errors,
/// and the evaluation of model + term.
pub struct Joint {
    /// the model refitted on the force with the term taken off
    pub model: ModelFile,
    /// the term's parameters
    pub params: Vec<f64>,
    /// their standard errors
    pub stderr: Vec<f64>,
    /// residuals of model + term
    pub evaluation: Evaluation,
}

/// A term's Jacobian at sample `i`: the effect's own (`analytic`), else central
/// differences of `term` with steps `h`.
fn term_gradient(
    analytic: Option<Vec<f64>>,
    term: impl Fn(&[f64]) -> f64,
    u: &[f64],
    h: &[f64],
) -> Vec<f64> {
    analytic.unwrap_or_else(|| {
        (0..u.len())
            .map(|k| {
                let (mut a, mut b) = (u.to_vec(), u.to_vec());
                a[k] += h[k];
                b[k] -= h[k];
                (term(&a) - term(&b)) / (2.0 * h[k])
            })
            .collect()
    })
}

/// The weighted residuals of model + term (force rows, then pressure rows) and their
/// derivatives in the term's parameters `u` (the first `u.len()` columns of `d`).
struct Design {
    d: DMatrix<f64>,
    r: DVector<f64>,
    nf: usize,
    np: usize,
    sf: f64,
    sp: f64,
}

impl Design {
    /// Rows for the term at `u`; `k_model` further columns are left for the model.
    fn new(
        effect: &dyn CustomEffect,
        e: &Evaluation,
        u: &[f64],
        h: &[f64],
        np: usize,
        k_model: usize,
    ) -> Design {
        let nf = e.force_residual.len();
        let (sf, sp) = (e.force_noise.max(1e-12), e.pressure_noise.max(1e-12));
        let mut d = DMatrix::<f64>::zeros(nf + np, u.len() + k_model);
        let mut r = DVector::<f64>::zeros(nf + np);
        let t = terms(effect, e, u);
        for i in 0..nf {
            r[i] = (e.force_residual[i] - t[i]) / sf;
            let g = term_gradient(effect.jacobian(e, i, u), |x| effect.term(e, i, x), u, h);
            for (c, g) in g.into_iter().enumerate() {
                d[(i, c)] = -g / sf;
            }
        }
        let tp = pressure_terms(effect, e, u);
        for i in 0..np {
            r[nf + i] = (e.pressure_residual[i] - tp.get(i).copied().unwrap_or(0.0)) / sp;
            if tp.is_empty() {
                continue;
            }
            let g = term_gradient(
                effect.pressure_jacobian(e, i, u),
                |x| effect.pressure_term(e, i, x),
                u,
                h,
            );
            for (c, g) in g.into_iter().enumerate() {
                d[(nf + i, c)] = -g / sp;
            }
        }
        Design {
            d,
            r,
            nf,
            np,
            sf,
            sp,
        }
    }

    /// Column `c`: the model's residuals' forward difference in one of its values, `ep`
    /// the evaluation with that value moved by `dv`.
    fn model_column(&mut self, c: usize, e: &Evaluation, ep: &Evaluation, dv: f64) {
        for i in 0..self.nf {
            self.d[(i, c)] = (ep.force_residual[i] - e.force_residual[i]) / (dv * self.sf);
        }
        for i in 0..self.np {
            self.d[(self.nf + i, c)] =
                (ep.pressure_residual[i] - e.pressure_residual[i]) / (dv * self.sp);
        }
    }
}

/// One Gauss-Newton step on `u` with the model's parameters free: `(du, stderr of u)`,
/// on `part` of the data (`e` is the model's evaluation there).
fn step<S: Subject + ?Sized>(
    subject: &S,
    part: Part,
    effect: &dyn CustomEffect,
    model: &ModelFile,
    e: &Evaluation,
    u: &[f64],
    h: &[f64],
) -> Result<(Vec<f64>, Vec<f64>)> {
    // the model's parameters and its per-log nuisance values (a log's start pressure, ...)
    // are all free in the linearisation: a term that a nuisance value partly absorbs
    // (a pressure drift and the logs' start pressures) otherwise converges only linearly
    let names: Vec<(bool, String)> = (model.parameters.keys().map(|k| (false, k.clone())))
        .chain(model.nuisance.keys().map(|k| (true, k.clone())))
        .collect();
    let use_p =
        e.pressure_noise.is_finite() && e.pressure_noise > 0.0 && !e.pressure_residual.is_empty();
    if effect.acts_on_pressure() && !use_p {
        return Err(Error::Data(format!(
            "user effect `{}` adds a pressure term, but these {} logs score no tank pressure (no pressure channel or no noise on it): give it a force term only",
            effect.name(),
            subject.kind().name()
        )));
    }
    let np = if use_p { e.pressure_residual.len() } else { 0 };
    let mut design = Design::new(effect, e, u, h, np, names.len());
    for (j, (nuisance, name)) in names.iter().enumerate() {
        let mut m = model.clone();
        let p = if *nuisance {
            &mut m.nuisance
        } else {
            &mut m.parameters
        };
        let p = p.get_mut(name).expect("a model parameter");
        // a thousandth of its standard error at least: nuisance values sit near 0
        let se = if p.stderr.is_finite() { p.stderr } else { 0.0 };
        let dv = (p.value.abs() * 1e-5).max(se * 1e-3).max(1e-9);
        p.value += dv;
        let ep = subject.evaluate(&m, part)?;
        design.model_column(u.len() + j, e, &ep, dv);
    }
    solve(&design, effect, u.len(), &names)
}

/// The Gauss-Newton step of a design and the standard errors of the term's parameters,
/// from the column-scaled normal matrix `N = D^T D`: `delta = -N^-1 D^T r`,
/// `se_a = sqrt((N^-1)_aa s^2)` with `s^2 = max(1, r^T r / (n - k))`.
fn solve(
    design: &Design,
    effect: &dyn CustomEffect,
    n_u: usize,
    names: &[(bool, String)],
) -> Result<(Vec<f64>, Vec<f64>)> {
    let (d, r) = (&design.d, &design.r);
    let k = d.ncols();
    let n = d.transpose() * d;
    let g = d.transpose() * r;
    // scale columns so that the normal matrix is well conditioned before inverting
    let s = DVector::from_iterator(k, (0..k).map(|c| n[(c, c)].sqrt().max(1e-300)));
    let ns = DMatrix::from_fn(k, k, |a, b| n[(a, b)] / (s[a] * s[b]));
    // a user parameter that moves the residuals as one of the model's does cannot be fitted
    for a in 0..n_u {
        if let Some(b) = (n_u..k).find(|&b| ns[(a, b)].abs() > 0.9999) {
            return Err(Error::Data(format!(
                "user effect `{}`: its parameter `{}` changes the residuals exactly as the model's `{}` does, so the two cannot be fitted together: add it to a model without the effect that owns `{}` (e.g. the model's parent)",
                effect.name(),
                effect.params()[a].name,
                names[b - n_u].1,
                names[b - n_u].1
            )));
        }
    }
    let inv = ns.try_inverse().ok_or_else(|| {
        Error::NoConvergence(format!(
            "user effect `{}` cannot be told apart from the model's own parameters on this data",
            effect.name()
        ))
    })?;
    let delta: Vec<f64> = (0..k)
        .map(|a| -(0..k).map(|b| inv[(a, b)] * g[b] / s[b]).sum::<f64>() / s[a])
        .collect();
    let dof = d.nrows().saturating_sub(k).max(1) as f64;
    let var = (r.norm_squared() / dof).max(1.0);
    let se = (0..n_u)
        .map(|a| (inv[(a, a)] * var).sqrt() / s[a])
        .collect();
    Ok((delta[..n_u].to_vec(), se))
}

/// Fit `effect` jointly with `start`'s model on `part` of the subject's data.
pub fn fit_joint<S: Subject + ?Sized>(
    subject: &S,
    effect: &dyn CustomEffect,
    start: &ModelFile,
    part: Part,
) -> Result<Joint> {
    let specs = effect.params();
    let mut u: Vec<f64> = specs.iter().map(|p| p.start).collect();
    let h: Vec<f64> = specs
        .iter()
        .map(|p| ((p.upper - p.lower).abs() * 1e-6).max(1e-9))
        .collect();
    let mut model = start.clone();
    let mut e = subject.evaluate(&model, part)?;
    let (force, pressure) = (terms(effect, &e, &u), pressure_terms(effect, &e, &u));
    check_terms(effect, &e, &u, &force, &pressure)?;
    let mut stderr = vec![f64::NAN; u.len()];
    for _round in 0..8 {
        let (du, se) = step(subject, part, effect, &model, &e, &u, &h)?;
        let settled = du.iter().zip(&se).all(|(d, s)| d.abs() <= 0.05 * s);
        u = u
            .iter()
            .zip(&du)
            .zip(&specs)
            .map(|((v, d), p)| (v + d).clamp(p.lower, p.upper))
            .collect();
        stderr = se;
        if u.iter().any(|v| !v.is_finite()) {
            break;
        }
        let (offsets, pressure) = (terms(effect, &e, &u), pressure_terms(effect, &e, &u));
        check_terms(effect, &e, &u, &offsets, &pressure)?;
        model =
            subject
                .adjusted(part, &offsets, &pressure)
                .fit(&start.effects, &model, Part::All)?;
        e = subject.evaluate(&model, part)?;
        if settled {
            break;
        }
    }
    if u.iter().any(|v| !v.is_finite()) {
        return Err(Error::NoConvergence(format!(
            "custom effect `{}` did not converge",
            effect.name()
        )));
    }
    apply(effect, &mut e, &u);
    Ok(Joint {
        model,
        params: u,
        stderr,
        evaluation: e,
    })
}
