//! The one shape of every kind's nonlinear fit. Each fit minimises the weighted sum of
//! squares of PHYSICS.md section 7, `chi^2(x) = sum_i ((y_i - f_i(x)) / sigma_i)^2`
//! (or a robust loss of the same residuals), over the model's parameters, its effects'
//! and one nuisance parameter per log, in the same phases:
//!
//! 1. [`Fitter::prepare`] the logs once: valve edges, motion, strokes, the noise floors
//!    `sigma` of each channel, the normalisation;
//! 2. [`Fitter::problem`]: lay out the parameters of the model and its effects (each
//!    effect's rows: units, bounds, scales, transforms) over the prepared logs, as a
//!    [`Problem`] with its residuals `r_i(x) = (f_i(x) - y_i) / sigma_i` and
//!    sensitivities `dr_i/dx`;
//! 3. [`Fitter::start`] from the parent's values ([`super::Start`]), else the rig's
//!    nominal values and the effects' baselines;
//! 4. [`Fitter::solve`] (Levenberg-Marquardt, [`super::solve`], unless the kind reweighs
//!    or restarts);
//! 5. [`Fitter::to_fit`]: the parameters in file units, the metrics and the model file,
//!    the parent recorded; then [`run`] attaches the 95 % intervals
//!    ([`super::uncertainty::attach`]) through [`Fitter::file_values`].
//!
//! The pump (Boyle's law), the actuator and the transient implement it
//! (`fit::pump::boyle::Boyle`, `fit::actuator::Actuator`, `fit::transient::Transient`);
//! the paper's stage-wise pump polynomials are linear and solved in closed form.

use super::{FitOptions, FitResult, Loss, Problem};
use crate::dataset::Kind;
use crate::effect::Effect;
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::{Error, Result};

/// One kind's fitter, in the phases of the module documentation.
pub trait Fitter {
    /// the kind of test it fits
    const KIND: Kind;
    /// the kind's logs, in SI units
    type Log;
    /// the logs made ready once
    type Prepared<'l>
    where
        Self::Log: 'l;
    /// the solver's problem over the prepared logs
    type Problem<'p>: Problem
    where
        Self: 'p;
    /// what the fit returns, its model file among it
    type Fit;

    /// Prepare `logs` on `rig` for a fit with `effects` (checked, sorted, each once).
    fn prepare<'l>(
        logs: &'l [Self::Log],
        rig: &Rig,
        opts: &FitOptions,
        effects: &[Effect],
    ) -> Result<Self::Prepared<'l>>;

    /// The parameter layout of `effects` over the prepared logs, as the solver's problem.
    fn problem<'p>(
        prepared: &'p Self::Prepared<'_>,
        rig: &Rig,
        effects: &[Effect],
    ) -> Self::Problem<'p>;

    /// The solver's start: the parent's values where `opts` has a start, else nominal.
    fn start(
        prepared: &Self::Prepared<'_>,
        problem: &Self::Problem<'_>,
        rig: &Rig,
        opts: &FitOptions,
    ) -> Result<Vec<f64>>;

    /// Solve from `x0`; `problem` may change on the way (the pump's weights), and is
    /// the one the intervals are computed on.
    fn solve(
        _prepared: &Self::Prepared<'_>,
        problem: &mut Self::Problem<'_>,
        x0: Vec<f64>,
        opts: &FitOptions,
    ) -> Result<FitResult> {
        super::solve(&*problem, &x0, &opts.solve_options())
    }

    /// The parameters as the model file records them (the covariance's order) at the
    /// solver's `x`; None outside the model's domain.
    fn file_values(problem: &Self::Problem<'_>, rig: &Rig, x: &[f64]) -> Option<Vec<f64>>;

    /// The name of solver variable `i` for messages (`F_c`, `P_t0 of log 2`); by default
    /// its index.
    fn param_name(_problem: &Self::Problem<'_>, i: usize) -> String {
        format!("parameter {i}")
    }

    /// The fit at the optimum `result`: its parameters in file units, metrics and model
    /// file (the parent recorded), without intervals yet.
    fn to_fit(
        prepared: &Self::Prepared<'_>,
        problem: &Self::Problem<'_>,
        result: FitResult,
        rig: &Rig,
        opts: &FitOptions,
    ) -> Result<Self::Fit>;

    /// Give the fit's model file and the solver's result to `attach`, which fills the
    /// file's uncertainty section.
    fn with_model_file(fit: &mut Self::Fit, attach: &mut dyn FnMut(&mut ModelFile, &FitResult));

    /// The fit's model file, whole (the pump's hashes its data files).
    fn model_file(fit: &Self::Fit) -> Result<ModelFile>;

    /// Where the model parameter `name` (as the model file names it: `V_t`, `bore`) sits
    /// in the solver's vector, and the map between its solver value and its file value:
    /// what a joint fit of kinds that share it ([`super::joint`]) maps it through. None
    /// where the kind has no such parameter (the default).
    fn slot(_problem: &Self::Problem<'_>, _name: &str) -> Option<Slot> {
        None
    }

    /// What the kind does after the intervals (the transient widens some); nothing by
    /// default.
    fn after_intervals(
        _fit: &mut Self::Fit,
        _prepared: &Self::Prepared<'_>,
        _problem: &Self::Problem<'_>,
    ) {
    }
}

/// A model parameter's place in a kind's solver vector ([`Fitter::slot`]): its index,
/// `v = to_file(x)` with `dv/dx`, and `x = from_file(v)`.
pub struct Slot {
    /// the index in the solver's vector
    pub index: usize,
    /// the file value `v(x)` and `dv/dx` at solver value `x`
    pub to_file: Box<dyn Fn(f64) -> (f64, f64) + Send + Sync>,
    /// the solver value of file value `v` (inside the parameter's range)
    pub from_file: Box<dyn Fn(f64) -> f64 + Send + Sync>,
}

impl Slot {
    /// A parameter held as its file value, `v = x`, at `index`.
    pub fn linear(index: usize) -> Slot {
        Slot {
            index,
            to_file: Box::new(|x| (x, 1.0)),
            from_file: Box::new(|v| v),
        }
    }
}

/// A kind's problem solved alone: `F`'s phases 1 to 4 of the module documentation, the
/// prepared logs and the problem left to the caller (whose locals they borrow).
///
/// Errors: those of [`run`].
pub fn start_of<F: Fitter>(
    problem: &F::Problem<'_>,
    prepared: &F::Prepared<'_>,
    rig: &Rig,
    opts: &FitOptions,
) -> Result<Vec<f64>> {
    let x0 = F::start(prepared, problem, rig, opts)?;
    super::user_terms::check_rank(problem, &x0, &opts.user, &|i| F::param_name(problem, i))?;
    Ok(x0)
}

/// Phase 5 of the module documentation: the fit at `result` with its intervals.
pub fn finish<F: Fitter>(
    prepared: &F::Prepared<'_>,
    problem: &F::Problem<'_>,
    result: FitResult,
    rig: &Rig,
    opts: &FitOptions,
) -> Result<F::Fit> {
    let mut fit = F::to_fit(prepared, problem, result, rig, opts)?;
    let file_values = |x: &[f64]| F::file_values(problem, rig, x);
    let robust = opts.loss != Loss::Squares;
    F::with_model_file(&mut fit, &mut |mf, result| {
        // the user effects' declared ranges bound their intervals
        opts.user.store(mf);
        super::uncertainty::attach(mf, problem, result, &file_values, opts.intervals, robust)
    });
    F::after_intervals(&mut fit, prepared, problem);
    Ok(fit)
}

/// Fit `logs` on `rig` with `F`, phase by phase (module documentation).
///
/// Errors: [`Error::Data`] for an effect of another kind or logs the kind cannot use;
/// [`Error::NoConvergence`] when the solver fails.
pub fn run<F: Fitter>(logs: &[F::Log], rig: &Rig, opts: &FitOptions) -> Result<F::Fit> {
    let effects = Effect::for_fit(F::KIND, &opts.effects).map_err(Error::Data)?;
    let prepared = F::prepare(logs, rig, opts, &effects)?;
    let mut problem = F::problem(&prepared, rig, &effects);
    let x0 = start_of::<F>(&problem, &prepared, rig, opts)?;
    let result = F::solve(&prepared, &mut problem, x0, opts)?;
    finish::<F>(&prepared, &problem, result, rig, opts)
}
