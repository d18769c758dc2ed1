//! What every fit takes, for every kind: one [`FitOptions`]. The common part (the effects,
//! the start, the loss, the solver, the intervals and the user effects) is what the
//! one fitter shape ([`super::fitter`]) reads; a kind reads its own few fields beside it
//! (the pump's [`PumpModelKind`], the transient's `--static` normalisation) and ignores
//! the other kinds'.

use super::user_terms::UserTerms;
use super::{IntervalMethod, Loss, SolveOptions, Solver, Start};
use crate::model::Effect;
use crate::modelfile::ModelFile;
use std::path::PathBuf;

/// Which pump model to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PumpModelKind {
    /// the Boyle-law check-valve model of PHYSICS.md section 3
    #[default]
    Boyle,
    /// the paper's stage-wise polynomials (eq. 4 and the lumped pump force)
    Stagewise,
}

impl PumpModelKind {
    /// `boyle` or `stagewise`, as model files and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            PumpModelKind::Boyle => "boyle",
            PumpModelKind::Stagewise => "stagewise",
        }
    }
    /// Parse `boyle` or `stagewise`.
    pub fn from_name(s: &str) -> Option<PumpModelKind> {
        match s.trim() {
            "boyle" => Some(PumpModelKind::Boyle),
            "stagewise" => Some(PumpModelKind::Stagewise),
            _ => None,
        }
    }
}

/// What to fit, for any kind. The default fits the kind's baseline from the rig's nominal
/// values by squares with [`Solver::Lm`] and covariance intervals.
#[derive(Debug, Clone, Default)]
pub struct FitOptions {
    /// the catalogue effects beyond the baseline (of the fitted kind only)
    pub effects: Vec<Effect>,
    /// start from these parameter values (file units, by name: a parent model's), else
    /// from the rig's nominal values, the effects' baselines and the kind's data-derived
    /// guesses
    pub start: Option<Start>,
    /// the loss minimised (`--loss`; the stage-wise pump fit is linear and always squares)
    pub loss: Loss,
    /// the least-squares solver (`--solver`)
    pub solver: Solver,
    /// how the parameters' intervals are found (`--intervals`)
    pub intervals: IntervalMethod,
    /// user effects fitted beside the model, by the same solver ([`super::user_terms`]),
    /// their parameters last in the solver's vector
    pub user: UserTerms,
    /// pump only: boyle or stagewise
    pub pump_model: PumpModelKind,
    /// transient only: normalise by this actuator model's `F_static(d_hold)` instead of
    /// each log's plateau
    pub static_model: Option<ModelFile>,
    /// transient only: where `static_model` was read from (recorded in the model file)
    pub static_path: Option<PathBuf>,
}

impl FitOptions {
    /// The solver's options: the defaults with this loss and solver.
    pub fn solve_options(&self) -> SolveOptions {
        SolveOptions {
            loss: self.loss,
            solver: self.solver,
            ..SolveOptions::default()
        }
    }
}
