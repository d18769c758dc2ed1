//! A custom effect's terms must be finite at every sample they are fitted on: a term that
//! is NaN or infinite there (`sqrt(P_c)` where the modelled `P_c` dips to -0.004 kPa)
//! would otherwise reach the model's refit as a NaN force and be reported as "the model
//! is undefined at the starting point". The joint fit ([`super::joint`]) checks the terms
//! at its start and after each step, and refuses with [`Error::Undefined`]: the log and
//! line of the first such sample, the effect, the values there and a guard.

use super::custom::CustomEffect;
use super::Evaluation;
use crate::effect_file::formula::VARIABLES;
use crate::{Error, Result};

/// The first sample where `force` (the effect's force terms over `e`) or `pressure` (its
/// pressure terms) is not finite, as an error naming it; `Ok` where all are finite.
pub fn check_terms(
    effect: &dyn CustomEffect,
    e: &Evaluation,
    params: &[f64],
    force: &[f64],
    pressure: &[f64],
) -> Result<()> {
    let first = |terms: &[f64]| terms.iter().position(|t| !t.is_finite());
    match (first(force), first(pressure)) {
        (Some(i), _) => Err(undefined(effect, e, params, i, false, force[i])),
        (None, Some(i)) => Err(undefined(effect, e, params, i, true, pressure[i])),
        (None, None) => Ok(()),
    }
}

/// The error for sample `i`, where the term (`pressure`: the pressure term) is `value`.
fn undefined(
    effect: &dyn CustomEffect,
    e: &Evaluation,
    params: &[f64],
    i: usize,
    pressure: bool,
    value: f64,
) -> Error {
    let which = if pressure {
        "pressure term"
    } else {
        "force term"
    };
    let place = e.file.get(i).and_then(|&f| e.files.get(f));
    let time = e
        .time
        .get(i)
        .map_or(String::new(), |t| format!(" (t = {t:.4} s)"));
    let why = effect
        .why_undefined(e, i, params, pressure)
        .unwrap_or_else(|| {
            let vars = e.physical.get(i).map_or(String::new(), |x| {
                let v: Vec<String> = VARIABLES
                    .iter()
                    .zip(x)
                    .map(|(n, v)| format!("{n} = {v}"))
                    .collect();
                format!(" where {}", v.join(", "))
            });
            format!(
                "effect `{}`{vars}: guard the arguments that leave their domain, e.g. with max(x, 0)",
                effect.name()
            )
        });
    let value = if value.is_nan() { "NaN" } else { "infinite" };
    Error::Undefined {
        path: place.map_or_else(|| "(the data)".into(), Into::into),
        line: e.line.get(i).copied().unwrap_or(0),
        message: format!(
            "the {which} is {value} at this sample{time}: {why}; a term must be finite on every sample it is fitted on"
        ),
    }
}
