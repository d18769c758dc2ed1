//! The transient's phases of the one fitter shape ([`crate::fit::fitter`]): the logs
//! prepared at their valve edges and normalised (plateau or `F_static`), the layout
//! `[omega_n, zeta, k3, effects.., s per log, user parameters..]`, the start from the step
//! responses' shape (or the parent, with a second start from the data when it has one),
//! and the model file whose intervals the held command instants and the plateau widen.

use super::{
    held, model_file, prediction, prepare, start, Layout, Prepared, Reading, Terms, TransientFit,
    TransientPrediction, TransientProblem,
};
use crate::dataset::{Kind, TransientLog};
use crate::fit::fitter::Fitter;
use crate::fit::FitOptions;
use crate::fit::{FitResult, Problem};
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::stats;
use crate::{Error, Result};

/// The valve-step transient ODE (PHYSICS.md section 5) as a [`Fitter`].
pub struct Transient;

/// The transient logs prepared, with the pooled force noise floor `sigma_F` (N) and the
/// user effects' terms.
pub struct PreparedLogs<'l> {
    logs: Vec<Prepared<'l>>,
    sigma: f64,
    user: crate::fit::user_terms::UserTerms,
}

impl Fitter for Transient {
    const KIND: Kind = Kind::Transient;
    type Log = TransientLog;
    type Prepared<'l> = PreparedLogs<'l>;
    type Problem<'p> = TransientProblem<'p>;
    type Fit = TransientFit;

    fn prepare<'l>(
        logs: &'l [TransientLog],
        rig: &Rig,
        opts: &FitOptions,
        effects: &[Effect],
    ) -> Result<PreparedLogs<'l>> {
        let need_p = effects.contains(&Effect::PressureDependence);
        let logs = prepare(logs, opts, rig, need_p)?;
        let sigma = stats::pooled_noise_floor(logs.iter().map(|p| p.log.force.as_slice()));
        if sigma.is_nan() || sigma <= 0.0 {
            return Err(Error::Data(
                "cannot estimate the force noise floor of the transient logs".into(),
            ));
        }
        Ok(PreparedLogs {
            logs,
            sigma,
            user: opts.user.clone(),
        })
    }

    /// With a valve delay free, every command instant is held at the middle of its edge
    /// interval (the two are one direction the data cannot split).
    fn problem<'p>(
        prepared: &'p PreparedLogs<'_>,
        _rig: &Rig,
        effects: &[Effect],
    ) -> TransientProblem<'p> {
        TransientProblem {
            logs: &prepared.logs,
            layout: Layout {
                effects: effects.to_vec(),
            },
            user: &prepared.user,
            sigma: prepared.sigma,
            hold_edges: effects.contains(&Effect::ValveDelay),
        }
    }

    fn start(
        prepared: &PreparedLogs<'_>,
        problem: &TransientProblem<'_>,
        _rig: &Rig,
        opts: &FitOptions,
    ) -> Result<Vec<f64>> {
        let mut x0 = start::start(
            &prepared.logs,
            &problem.layout.effects,
            opts,
            prepared.sigma,
        )?;
        if problem.hold_edges {
            let k = problem.layout.n_model();
            x0[k..].iter_mut().for_each(|s| *s = 0.0);
        }
        // the user effects' parameters last: the parent's values, else the declared starts
        let parent = opts.start.as_ref().map(|s| &s.parameters);
        x0.extend(
            problem
                .user
                .start(|name| parent.and_then(|s| s.get(name).copied())),
        );
        Ok(x0)
    }

    /// From `x0`, and from a second start when the parent gives one (the better of the
    /// two); then the covariance conditional on the held command instants.
    fn solve(
        prepared: &PreparedLogs<'_>,
        problem: &mut TransientProblem<'_>,
        x0: Vec<f64>,
        opts: &FitOptions,
    ) -> Result<FitResult> {
        let solve_opts = opts.solve_options();
        let mut result = crate::fit::solve(&*problem, &x0, &solve_opts)?;
        let (effects, hold) = (&problem.layout.effects, problem.hold_edges);
        if let Some(mut x1) =
            start::second_start(&prepared.logs, effects, opts, prepared.sigma, &x0, hold)?
        {
            x1.extend_from_slice(&x0[problem.user_at()..]);
            if let Ok(r) = crate::fit::solve(&*problem, &x1, &solve_opts) {
                if r.chi2 < result.chi2 {
                    result = r;
                }
            }
        }
        held::conditional_covariance(problem, &mut result, &prepared.logs);
        Ok(result)
    }

    fn file_values(problem: &TransientProblem<'_>, _rig: &Rig, x: &[f64]) -> Option<Vec<f64>> {
        let mut v = problem.layout.file_values(x)?;
        v.extend(problem.user.values(&x[problem.user_at()..]));
        Some(v)
    }

    /// `omega_n`, `zeta`, `k3`, the effects' rows, `t_c of LOG`, the user parameters.
    fn param_name(problem: &TransientProblem<'_>, i: usize) -> String {
        let k = problem.layout.n_model();
        let heads = ["omega_n", "zeta", "k3"].into_iter();
        let model: Vec<&str> = heads
            .chain(problem.layout.specs().map(|s| s.name))
            .collect();
        match (
            model.get(i),
            i.checked_sub(k).and_then(|j| problem.logs.get(j)),
        ) {
            (Some(n), _) => n.to_string(),
            (None, Some(p)) => format!("t_c of {}", p.log.path.display()),
            (None, None) => (problem.user.params())
                .get(i - problem.user_at())
                .map_or_else(|| format!("parameter {i}"), |p| p.name.clone()),
        }
    }

    fn to_fit(
        prepared: &PreparedLogs<'_>,
        problem: &TransientProblem<'_>,
        result: FitResult,
        rig: &Rig,
        opts: &FitOptions,
    ) -> Result<TransientFit> {
        let x = &result.params;
        let model = problem.layout.model(x).ok_or_else(|| {
            Error::NoConvergence("the optimum is outside the model's domain".into())
        })?;
        let k = problem.layout.n_model();
        let u = problem.user.values(&x[problem.user_at()..]);
        let predictions: Vec<TransientPrediction> = prepared
            .logs
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let terms = Terms::of(p, problem.user, &u);
                prediction(&model, p, x[k + i], Reading::of(&problem.layout, x), &terms)
            })
            .collect();
        let model_file = model_file(
            &model,
            &result,
            &prepared.logs,
            &predictions,
            rig,
            opts,
            prepared.sigma,
            problem.n_params(),
            problem.user,
        )?;
        Ok(TransientFit {
            model,
            result,
            predictions,
            model_file,
        })
    }

    fn model_file(fit: &TransientFit) -> Result<ModelFile> {
        Ok(fit.model_file.clone())
    }

    fn with_model_file(fit: &mut TransientFit, attach: &mut dyn FnMut(&mut ModelFile, &FitResult)) {
        attach(&mut fit.model_file, &fit.result)
    }

    /// The delay's interval widened for the held command instants, `k3`'s for the
    /// plateau's own noise.
    fn after_intervals(
        fit: &mut TransientFit,
        prepared: &PreparedLogs<'_>,
        problem: &TransientProblem<'_>,
    ) {
        held::widen_for_held_instants(&mut fit.model_file, &prepared.logs, problem.hold_edges);
        held::widen_for_the_plateau(&mut fit.model_file, &prepared.logs, prepared.sigma);
    }
}
