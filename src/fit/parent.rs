//! Whether a refit is worse than its parent ([`worse_than_parent`]): the check every
//! refit passes before its model file is written (issue 25 item 4), for the `fit-*`
//! commands (`identify`) and for each kind of a rig refit ([`super::rig`]).

use crate::modelfile::ModelFile;

/// The relative margin by which the rig's start must end below the parent's for a refit
/// (`identify::fit`, `fit::rig`) to keep it: two starts in one basin end within the
/// solver's tolerance of each other (1e-8 relative in the cost), so a margin far above it
/// never trades one for the other.
pub const CLEARLY_LOWER: f64 = 1e-3;

/// A parameter's range, as [`worse_than_parent`] checks it.
#[derive(Debug, Clone, PartialEq)]
pub struct Range {
    /// the parameter's name in the model file
    pub name: String,
    /// its lower bound (may be -inf)
    pub lower: f64,
    /// its upper bound (may be +inf)
    pub upper: f64,
    /// how near a finite end counts as on it (a user effect's: `1e-4 (upper - lower)`)
    pub near: f64,
}

impl Range {
    /// Whether `v` lies on a bound of the range or beyond it: `v - lower <= near` or
    /// `upper - v <= near`, at a finite end.
    pub fn on_bound(&self, v: f64) -> bool {
        (self.lower.is_finite() && v - self.lower <= self.near)
            || (self.upper.is_finite() && self.upper - v <= self.near)
    }
}

/// How a refit is worse than its parent ([`worse_than_parent`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Worse {
    /// the solver stopped without meeting its convergence test (its line)
    NotConverged(String),
    /// a parameter ended on a bound of its range, or beyond it
    OnBound {
        /// the parameter
        name: String,
        /// its value
        value: f64,
        /// the range it ended on a bound of
        range: Range,
    },
    /// `chi^2` above the parent's on as many samples, by more than [`CLEARLY_LOWER`]
    Costlier {
        /// the refit's `chi^2`
        new: f64,
        /// the parent's
        old: f64,
    },
}

/// The check every refit passes before its model file is written (issue 25 item 4;
/// the `fit-*` commands with user effects, `fit-rig --from` for each kind): the first of
/// - the solver's line does not say `Converged` (its convergence test did not pass);
/// - a parameter of `ranges` ends on a bound of its range or beyond ([`Range::on_bound`]);
/// - with a parent fitted to as many samples, `chi^2 > (1 + CLEARLY_LOWER) chi^2_parent`
///   (two starts in one basin end within the solver's tolerance of each other, and the
///   pump's weights move a little with the model).
///
/// None when the refit is no worse.
pub fn worse_than_parent(
    file: &ModelFile,
    parent: Option<&ModelFile>,
    ranges: &[Range],
) -> Option<Worse> {
    let solver = &file.metrics.solver;
    if !solver.starts_with("Converged") {
        return Some(Worse::NotConverged(solver.clone()));
    }
    for r in ranges {
        let Some(v) = file.parameters.get(&r.name) else {
            continue;
        };
        if r.on_bound(v.value) {
            return Some(Worse::OnBound {
                name: r.name.clone(),
                value: v.value,
                range: r.clone(),
            });
        }
    }
    if let Some(m) = parent {
        let (new, old) = (file.metrics.chi2, m.metrics.chi2);
        if m.metrics.n_samples == file.metrics.n_samples && new > old * (1.0 + CLEARLY_LOWER) {
            return Some(Worse::Costlier { new, old });
        }
    }
    None
}
