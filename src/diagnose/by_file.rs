//! The subjects whose held-out halves are whole files, alternating (actuator and transient
//! logs): one [`FileSubject`] over any such kind's logs, the kind ([`FileLogs`]) giving
//! its fit and its evaluation.

use super::subject::{Evaluation, Part, Subject};
use crate::dataset::Kind;
use crate::fit::{FitOptions, Solver, Start};
use crate::model::Effect;
use crate::modelfile::{ModelFile, ParamOwned};
use crate::rig::Rig;
use crate::Result;
use std::path::Path;

/// A kind of log whose held-out halves are whole files: what [`FileSubject`] asks of it.
pub trait FileLogs: Clone + Sync {
    /// the kind of model these logs identify
    const KIND: Kind;

    /// Fit the model on `logs` with `opts` (exactly its effects and user effects, from its
    /// start); returns the model file (not written).
    fn fit(logs: &[Self], rig: &Rig, opts: &FitOptions) -> Result<ModelFile>;

    /// Evaluate `model` on `logs`, sample by sample.
    fn evaluate(model: &ModelFile, logs: &[Self]) -> Result<Evaluation>;

    /// `model` as a held-out evaluation of `logs` scores it: the per-log nuisance values of
    /// the logs it was not fitted to fitted to them with the model's parameters held, as
    /// the fit itself fits them for its own logs (a nuisance value taken from the readings
    /// instead, where the fit would have fitted it, charges the held-out score with the
    /// difference). By default the model as it is.
    fn held_out_model(model: &ModelFile, _logs: &[Self]) -> Result<ModelFile> {
        Ok(model.clone())
    }
}

/// Set `log`'s per-log nuisance value `name` in `model` to `value` (`unit`), keyed
/// `path:name` as fits key them; no standard error (a held-out value is scored, not
/// reported). What [`FileLogs::held_out_model`] writes.
pub(super) fn set_nuisance(model: &mut ModelFile, log: &Path, name: &str, value: f64, unit: &str) {
    model.nuisance.insert(
        format!("{}:{name}", log.display()),
        ParamOwned {
            value,
            stderr: f64::NAN,
            unit: unit.into(),
        },
    );
}

/// One nuisance value `g` fitted by Gauss-Newton on `chi^2(g) = |r(g)|^2`, from `g0`,
/// with the residuals `weighted(g)` (in noise floors) and a forward difference of step
/// `1e-3 max(|g|, 1)` for `dr/dg`: `g <- g - (J^T r) / (J^T J)`, at most `steps` times,
/// until the step is below `1e-9 max(|g|, 1)` or `J^T J` vanishes. What the held-out
/// models of the pump and the actuator fit each log's `P_t0` with.
pub(super) fn gauss_newton_1d(
    g0: f64,
    steps: usize,
    mut weighted: impl FnMut(f64) -> Result<Vec<f64>>,
) -> Result<f64> {
    let mut g = g0;
    for _ in 0..steps {
        let h = 1e-3 * g.abs().max(1.0);
        let (r0, r1) = (weighted(g)?, weighted(g + h)?);
        let (jr, jj) = r0.iter().zip(&r1).fold((0.0, 0.0), |(jr, jj), (a, b)| {
            let j = (b - a) / h;
            (jr + j * a, jj + j * j)
        });
        if !(jj > 0.0) {
            break;
        }
        let step = -jr / jj;
        g += step;
        if step.abs() <= 1e-9 * g.abs().max(1.0) {
            break;
        }
    }
    Ok(g)
}

/// A kind's logs, whole and split by file into two halves.
pub struct FileSubject<L> {
    rig: Rig,
    logs: Vec<L>,
    solver: Solver,
}

impl<L: FileLogs> FileSubject<L> {
    /// The subject over these logs.
    pub fn new(logs: Vec<L>, rig: Rig) -> FileSubject<L> {
        FileSubject {
            rig,
            logs,
            solver: Solver::default(),
        }
    }

    /// Fit the candidates with this least-squares solver (default [`Solver::Lm`]).
    pub fn with_solver(mut self, solver: Solver) -> Self {
        self.solver = solver;
        self
    }

    fn logs(&self, part: Part) -> Vec<L> {
        split(&self.logs, part)
    }
}

/// Whole files, alternating: even-numbered ones train, odd-numbered ones are held out.
fn split<T: Clone>(logs: &[T], part: Part) -> Vec<T> {
    match part {
        Part::All => logs.to_vec(),
        Part::Train => logs.iter().step_by(2).cloned().collect(),
        Part::Test => logs.iter().skip(1).step_by(2).cloned().collect(),
    }
}

impl<L: FileLogs> Subject for FileSubject<L> {
    fn kind(&self) -> Kind {
        L::KIND
    }

    fn fit(&self, effects: &[Effect], start: &ModelFile, part: Part) -> Result<ModelFile> {
        let opts = FitOptions {
            effects: effects.to_vec(),
            start: Some(Start::with_nuisance(start, None)),
            solver: self.solver,
            user: crate::fit::user_terms::UserTerms::of_model_file(start)?,
            ..FitOptions::default()
        };
        L::fit(&self.logs(part), &self.rig, &opts)
    }

    fn evaluate(&self, model: &ModelFile, part: Part) -> Result<Evaluation> {
        let logs = self.logs(part);
        match part {
            Part::Test => L::evaluate(&L::held_out_model(model, &logs)?, &logs),
            Part::All | Part::Train => L::evaluate(model, &logs),
        }
    }

    fn can_hold_out(&self) -> bool {
        self.logs.len() >= 4
    }
}
