//! Effects that are not in the catalogue, added by a library user: a [`CustomEffect`] is
//! an additive term on the measured force with its own parameters. Registered in a
//! [`Registry`], it is fitted and diagnosed beside the catalogue's effects without
//! touching any fitting code: the term's parameters are fitted on the model's residual,
//! the model is refitted on the force with the term taken off, and the two alternate
//! until they agree (block coordinate descent, a few rounds).

use super::subject::{Evaluation, Part, Subject};
use crate::dataset::Kind;
use crate::fit::{self, Problem, SolveOptions};
use crate::modelfile::{ModelFile, ParamOwned};
use crate::{Error, Result};

/// One parameter of a custom effect, in the units it is reported in.
#[derive(Debug, Clone, PartialEq)]
pub struct CustomParam {
    /// name (`F_off`)
    pub name: String,
    /// unit (`N`)
    pub unit: String,
    /// smallest physical value
    pub lower: f64,
    /// largest physical value
    pub upper: f64,
    /// where the fit starts
    pub start: f64,
}

/// A physical effect outside the catalogue: `measured force = model + term(sample, params)`.
pub trait CustomEffect: Send + Sync {
    /// Its stable name, as `diagnose` prints it.
    fn name(&self) -> &str;
    /// Whether it applies to logs of this kind.
    fn applies_to(&self, kind: Kind) -> bool;
    /// Its parameters, with units, bounds and start values.
    fn params(&self) -> Vec<CustomParam>;
    /// The term it adds to the measured force at sample `i` of `e` (N); `e`'s variables
    /// (direction, speed, d, pressure, time, ...) are what it may act through.
    fn term(&self, e: &Evaluation, i: usize, params: &[f64]) -> f64;
    /// `d term / d params` at sample `i`; `None` (the default) uses central differences.
    fn jacobian(&self, _e: &Evaluation, _i: usize, _params: &[f64]) -> Option<Vec<f64>> {
        None
    }
    /// One line of evidence for it in the residual of a model without it.
    fn evidence(&self, e: &Evaluation) -> String {
        let _ = e;
        format!("{}: a user-defined effect", self.name())
    }
}

/// The custom effects `diagnose` considers beside the catalogue.
#[derive(Default)]
pub struct Registry {
    effects: Vec<Box<dyn CustomEffect>>,
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Registry {
        Registry::default()
    }
    /// Register an effect.
    pub fn register(&mut self, e: impl CustomEffect + 'static) -> &mut Registry {
        self.effects.push(Box::new(e));
        self
    }
    /// The registered effects that apply to `kind`.
    pub fn for_kind(&self, kind: Kind) -> impl Iterator<Item = &dyn CustomEffect> {
        self.effects
            .iter()
            .map(|b| b.as_ref())
            .filter(move |e| e.applies_to(kind))
    }
}

struct TermProblem<'a> {
    effect: &'a dyn CustomEffect,
    e: &'a Evaluation,
}

impl Problem for TermProblem<'_> {
    fn n_params(&self) -> usize {
        self.effect.params().len()
    }
    fn residuals(&self, x: &[f64], out: &mut Vec<f64>) -> bool {
        out.clear();
        let s = self.e.force_noise.max(1e-12);
        out.extend(
            (0..self.e.force_residual.len())
                .map(|i| (self.e.force_residual[i] - self.effect.term(self.e, i, x)) / s),
        );
        true
    }
    fn jacobian(&self, x: &[f64]) -> Option<nalgebra::DMatrix<f64>> {
        let k = x.len();
        let n = self.e.force_residual.len();
        let s = self.e.force_noise.max(1e-12);
        let mut j = nalgebra::DMatrix::zeros(n, k);
        for i in 0..n {
            let g = self.effect.jacobian(self.e, i, x)?;
            for c in 0..k {
                j[(i, c)] = -g[c] / s;
            }
        }
        Some(j)
    }
    fn scales(&self) -> Vec<f64> {
        self.effect
            .params()
            .iter()
            .map(|p| {
                p.start
                    .abs()
                    .max((p.upper - p.lower).abs() * 1e-3)
                    .max(1e-9)
            })
            .collect()
    }
}

/// The terms of `effect` at `params` over the samples of `e`.
pub fn terms(effect: &dyn CustomEffect, e: &Evaluation, params: &[f64]) -> Vec<f64> {
    (0..e.force_residual.len())
        .map(|i| effect.term(e, i, params))
        .collect()
}

/// A custom effect fitted together with the model.
pub struct CustomFit {
    /// the model refitted on the force with the term taken off
    pub model: ModelFile,
    /// the term's parameters
    pub params: Vec<f64>,
    /// their standard errors
    pub stderr: Vec<f64>,
    /// the evaluation of model + term (residuals with the term taken off)
    pub evaluation: Evaluation,
}

/// Fit `effect` with `start`'s model on `part` of the subject's data.
pub fn fit_custom<S: Subject + ?Sized>(
    subject: &S,
    effect: &dyn CustomEffect,
    start: &ModelFile,
    part: Part,
) -> Result<CustomFit> {
    let specs = effect.params();
    let mut theta: Vec<f64> = specs.iter().map(|p| p.start).collect();
    let mut model = start.clone();
    let mut stderr = vec![f64::NAN; theta.len()];
    let mut eval = subject.evaluate(&model, part)?;
    for _round in 0..4 {
        // the term's parameters on the current model's residual ...
        let fit = fit::solve(
            &TermProblem { effect, e: &eval },
            &theta,
            &SolveOptions::default(),
        )?;
        let settled = fit
            .params
            .iter()
            .zip(&theta)
            .zip(&fit.stderr)
            .all(|((a, b), s)| (a - b).abs() <= 0.05 * s.max(1e-12));
        theta = fit
            .params
            .iter()
            .zip(&specs)
            .map(|(v, p)| v.clamp(p.lower, p.upper))
            .collect();
        stderr = fit.stderr;
        // ... then the model on the force with the term taken off
        let offsets = terms(effect, &eval, &theta);
        model = subject
            .adjusted(part, &offsets)
            .fit(&start.effects, &model, Part::All)?;
        eval = subject.evaluate(&model, part)?;
        if settled {
            break;
        }
    }
    if theta.iter().any(|v| !v.is_finite()) {
        return Err(Error::NoConvergence(format!(
            "custom effect `{}` did not converge",
            effect.name()
        )));
    }
    // The final evaluation: residual of model + term.
    let mut final_eval = eval;
    let t = terms(effect, &final_eval, &theta);
    for (r, t) in final_eval.force_residual.iter_mut().zip(&t) {
        *r -= t;
    }
    for (m, t) in final_eval.force_model.iter_mut().zip(&t) {
        *m += t;
    }
    Ok(CustomFit {
        model,
        params: theta,
        stderr,
        evaluation: final_eval,
    })
}

/// The fitted parameters as model files show them.
pub fn param_table(
    effect: &dyn CustomEffect,
    params: &[f64],
    stderr: &[f64],
) -> std::collections::BTreeMap<String, ParamOwned> {
    effect
        .params()
        .iter()
        .zip(params.iter().zip(stderr))
        .map(|(p, (v, s))| {
            (
                p.name.clone(),
                ParamOwned {
                    value: *v,
                    stderr: *s,
                    unit: p.unit.clone(),
                },
            )
        })
        .collect()
}
