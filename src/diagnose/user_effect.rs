//! A user effect as a [`CustomEffect`]: its terms on an evaluation, for the check that
//! they are defined at every sample and for its evidence (it is fitted as a term of the
//! kind's own problem, [`crate::fit::user_terms`]).

use crate::dataset::Kind;
use crate::diagnose::custom::{CustomEffect, CustomParam};
use crate::diagnose::Evaluation;
use crate::effect_file::formula::Formula;
use crate::effect_file::UserEffect;

impl CustomEffect for UserEffect {
    fn name(&self) -> &str {
        &self.name
    }
    fn applies_to(&self, kind: Kind) -> bool {
        self.kinds.contains(&kind)
    }
    fn params(&self) -> Vec<CustomParam> {
        self.params.clone()
    }
    /// `force(vars_i, params)`: 0 without a force term or where the subject gives no
    /// variables.
    fn term(&self, e: &Evaluation, i: usize, params: &[f64]) -> f64 {
        at(self.force.as_ref(), e, i, params)
    }
    fn jacobian(&self, e: &Evaluation, i: usize, params: &[f64]) -> Option<Vec<f64>> {
        gradient(self.force.as_ref(), e, i, params)
    }
    /// With states, the terms along each file of `e`, its states started at each file's
    /// first sample.
    fn along(&self, e: &Evaluation, params: &[f64], pressure: bool) -> Option<Vec<f64>> {
        if self.states.is_empty() || e.physical.is_empty() {
            return None;
        }
        let restart = |i: usize| e.file.get(i) != e.file.get(i - 1);
        let (f, p) = crate::effect_file::states::along(self, &e.physical, restart, params);
        Some(if pressure { p } else { f })
    }
    fn acts_on_pressure(&self) -> bool {
        self.pressure.is_some()
    }
    /// `pressure(vars_i, params)`, kPa: 0 without a pressure term.
    fn pressure_term(&self, e: &Evaluation, i: usize, params: &[f64]) -> f64 {
        at(self.pressure.as_ref(), e, i, params)
    }
    fn pressure_jacobian(&self, e: &Evaluation, i: usize, params: &[f64]) -> Option<Vec<f64>> {
        gradient(self.pressure.as_ref(), e, i, params)
    }
    /// The term as written, and [`Formula::explain`] at the sample.
    fn why_undefined(
        &self,
        e: &Evaluation,
        i: usize,
        params: &[f64],
        pressure: bool,
    ) -> Option<String> {
        let (key, f) = match pressure {
            false => ("force", self.force.as_ref()?),
            true => ("pressure", self.pressure.as_ref()?),
        };
        let x = e.physical.get(i)?;
        Some(format!(
            "user effect `{}`, {key} = \"{}\" {}",
            self.name,
            f.text(),
            f.explain(x, params)
        ))
    }
    fn evidence(&self, e: &Evaluation) -> String {
        let _ = e;
        format!(
            "the user effect {} (from the effect file)",
            self.terms_text()
        )
    }
}

/// A term at sample `i`: 0 without the term or without variables there.
fn at(f: Option<&Formula>, e: &Evaluation, i: usize, params: &[f64]) -> f64 {
    match (f, e.physical.get(i)) {
        (Some(f), Some(x)) => f.eval(x, params),
        _ => 0.0,
    }
}

/// A term's gradient in the parameters at sample `i`: zeros without the term.
fn gradient(f: Option<&Formula>, e: &Evaluation, i: usize, params: &[f64]) -> Option<Vec<f64>> {
    match f {
        Some(f) => f.gradient(e.physical.get(i)?, params),
        None => Some(vec![0.0; params.len()]),
    }
}

impl UserEffect {
    /// `force = "..."` and/or `pressure = "..."`, as the effect file spells them.
    pub fn terms_text(&self) -> String {
        [("force", &self.force), ("pressure", &self.pressure)]
            .iter()
            .filter_map(|(k, f)| f.as_ref().map(|f| format!("{k} = \"{}\"", f.text())))
            .collect::<Vec<_>>()
            .join(" and ")
    }
}
