//! Which test to run next (`sysid plan`): the candidate tests the rig can run, each
//! simulated with the current model and scored by the Fisher information it adds to what
//! the current data know.
//!
//! 1. [`candidates`]: a grid of one-log tests of the model's kind, widened by the tests
//!    the data set already holds.
//! 2. [`sensitivity`]: each candidate played by the synth on the model's rig (noise off)
//!    and the Jacobian of the fit's predictions on it, divided by the model file's noise
//!    floors.
//! 3. [`information`]: the current information (the inverse of the model file's
//!    covariance) plus the candidate's (the nuisance parameters profiled out), scored
//!    D-optimally (`ln det` gain) or by the variance removed along the most confounded
//!    direction; the standard errors and correlations after the test.
//!
//! Effects still in question (`PlanOptions::effects`) join the truth at the catalogue's
//! nominal magnitudes, known beforehand only to that magnitude.

pub mod candidates;
pub mod information;
pub mod sensitivity;
pub mod test;
mod words;

pub use test::TestPlan;

use crate::dataset::Dataset;
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::{Error, Result};
use std::collections::BTreeMap;

/// How candidates are ranked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Criterion {
    /// the `ln det` gain of the information (D-optimal)
    #[default]
    DOptimal,
    /// the share of the variance removed along the most confounded direction
    Confounded,
}

impl Criterion {
    /// The name the command line uses: `d-optimal` or `confounded`.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::DOptimal => "d-optimal",
            Criterion::Confounded => "confounded",
        }
    }
}

/// What to plan.
#[derive(Debug, Clone, Default)]
pub struct PlanOptions {
    /// the ranking
    pub criterion: Criterion,
    /// catalogue effects still in question, added at their nominal magnitudes
    pub effects: Vec<Effect>,
    /// keep this many candidates (0: all)
    pub top: usize,
}

/// Two parameters the current data hardly separate (|rho| > 0.95), before and after.
#[derive(Debug, Clone, PartialEq)]
pub struct Ambiguity {
    /// the two parameters
    pub parameters: [String; 2],
    /// correlation now
    pub rho_before: f64,
    /// correlation after the test
    pub rho_after: f64,
}

/// One proposed test with what it would teach.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// the test
    pub test: TestPlan,
    /// its score under the criterion (higher is better)
    pub score: f64,
    /// `ln det` gain of the information
    pub d_gain: f64,
    /// share of the variance removed along the most confounded direction
    pub confounded_gain: f64,
    /// standard errors now, file units, by parameter
    pub stderr_before: BTreeMap<String, f64>,
    /// standard errors after the test, file units, by parameter
    pub stderr_after: BTreeMap<String, f64>,
    /// units of the parameters
    pub units: BTreeMap<String, String>,
    /// the pairs confounded now, with their correlation after
    pub ambiguities: Vec<Ambiguity>,
    /// the proposal in one sentence
    pub meaning: String,
}

/// The ranked candidates.
#[derive(Debug, Clone)]
pub struct Plan {
    /// best first
    pub candidates: Vec<Candidate>,
    /// how many tests were simulated and scored
    pub evaluated: usize,
    /// the ranking used
    pub criterion: Criterion,
    /// the effects in the truth (the model's and those added as in question)
    pub effects: Vec<Effect>,
}

/// Propose the next test for `model`, its candidates widened by `data`'s own tests.
pub fn plan(model: &ModelFile, data: Option<&Dataset>, opts: &PlanOptions) -> Result<Plan> {
    let kind = model.kind;
    if let Some(e) = opts.effects.iter().find(|e| !e.applies_to(kind)) {
        return Err(Error::Data(format!(
            "effect `{e}` does not apply to {} models; they take: {}",
            kind.name(),
            Effect::names_for(kind).join(", ")
        )));
    }
    let mut truth_model = model.clone();
    for e in &opts.effects {
        truth_model = sensitivity::with_nominal_effect(&truth_model, *e);
    }
    let prior = information::prior(&truth_model)?;
    let existing = match data {
        Some(ds) => candidates::existing(ds, kind)?,
        None => candidates::Existing::default(),
    };
    let truth = sensitivity::truth_config(&truth_model);
    let tests = candidates::candidates(kind, &existing);
    let mut scored = Vec::with_capacity(tests.len());
    for test in tests {
        let logs = sensitivity::simulate_test(&truth, &truth_model, &test)?;
        let (jac, nuisance_prior) =
            sensitivity::jacobian(&truth_model, &prior.names, &prior.se, &logs)?;
        let added = information::added_information(&jac, prior.names.len(), &nuisance_prior);
        let after = information::after(&prior, &added);
        scored.push(words::candidate(
            &truth_model,
            &prior,
            test,
            &after,
            opts.criterion,
        ));
    }
    let evaluated = scored.len();
    scored.sort_by(|a, b| b.score.total_cmp(&a.score));
    if opts.top > 0 {
        scored.truncate(opts.top);
    }
    Ok(Plan {
        candidates: scored,
        evaluated,
        criterion: opts.criterion,
        effects: truth_model.effects.clone(),
    })
}
