//! A user effect as a [`CustomEffect`]: fitted and diagnosed beside the catalogue by the
//! joint fit of [`crate::diagnose::custom::fit_custom`].

use super::UserEffect;
use crate::dataset::Kind;
use crate::diagnose::custom::{CustomEffect, CustomParam};
use crate::diagnose::Evaluation;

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
    /// `force(vars_i, params)`, NaN-free: 0 where the subject gives no variables.
    fn term(&self, e: &Evaluation, i: usize, params: &[f64]) -> f64 {
        e.physical
            .get(i)
            .map_or(0.0, |x| self.force.eval(x, params))
    }
    fn jacobian(&self, e: &Evaluation, i: usize, params: &[f64]) -> Option<Vec<f64>> {
        self.force.gradient(e.physical.get(i)?, params)
    }
    fn evidence(&self, e: &Evaluation) -> String {
        let _ = e;
        format!(
            "the user effect force = \"{}\" (from the effect file)",
            self.force.text()
        )
    }
}

/// Several user effects as one: their terms summed, their parameters side by side (in
/// the order given), so that one joint fit takes them together.
pub struct Sum<'a> {
    name: String,
    parts: Vec<&'a UserEffect>,
}

impl<'a> Sum<'a> {
    /// The sum of `parts` (at least one).
    pub fn new(parts: Vec<&'a UserEffect>) -> Sum<'a> {
        let name = parts
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>()
            .join("+");
        Sum { name, parts }
    }

    fn split<'p>(&self, params: &'p [f64]) -> Vec<&'p [f64]> {
        let mut out = vec![];
        let mut at = 0;
        for p in &self.parts {
            let n = p.params.len().min(params.len() - at.min(params.len()));
            out.push(&params[at..at + n]);
            at += n;
        }
        out
    }
}

impl CustomEffect for Sum<'_> {
    fn name(&self) -> &str {
        &self.name
    }
    fn applies_to(&self, kind: Kind) -> bool {
        self.parts.iter().all(|p| p.applies_to(kind))
    }
    fn params(&self) -> Vec<CustomParam> {
        self.parts.iter().flat_map(|p| p.params.clone()).collect()
    }
    fn term(&self, e: &Evaluation, i: usize, params: &[f64]) -> f64 {
        self.parts
            .iter()
            .zip(self.split(params))
            .map(|(p, x)| p.term(e, i, x))
            .sum()
    }
    fn jacobian(&self, e: &Evaluation, i: usize, params: &[f64]) -> Option<Vec<f64>> {
        let mut out = vec![];
        for (p, x) in self.parts.iter().zip(self.split(params)) {
            out.extend(p.jacobian(e, i, x)?);
        }
        Some(out)
    }
}
