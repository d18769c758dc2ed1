//! The actuator's phases of the one fitter shape ([`crate::fit::fitter`]): the logs
//! prepared at their valve edges with the noise floors of force and tank pressure, the
//! layout `[V_t, bore, effects.., P_t0 per log]`, the start from the parent or the rig,
//! and the model file with each log's `P_t0` as a nuisance parameter.

use super::output::{data_refs, metrics, prediction};
use super::{prepare, ActuatorFit, ActuatorPrediction, ActuatorProblem, Layout, Prepared};
use crate::dataset::{ActuatorLog, Kind};
use crate::fit::fitter::Fitter;
use crate::fit::FitOptions;
use crate::fit::{FitResult, Problem};
use crate::model::Effect;
use crate::modelfile::{Covariance, ModelFile, ParamOwned};
use crate::rig::Rig;
use crate::stats;
use crate::units::{KPA, ML, MM};
use crate::{Error, Result};

/// The quasi-static actuator (PHYSICS.md section 4) as a [`Fitter`].
pub struct Actuator;

/// The actuator logs prepared, with the pooled noise floors `sigma_F` (N, from the edge
/// on) and `sigma_P` (Pa).
pub struct PreparedLogs<'l> {
    logs: Vec<Prepared<'l>>,
    sigma_f: f64,
    sigma_p: f64,
    user: crate::fit::user_terms::UserTerms,
}

impl Fitter for Actuator {
    const KIND: Kind = Kind::Actuator;
    type Log = ActuatorLog;
    type Prepared<'l> = PreparedLogs<'l>;
    type Problem<'p> = ActuatorProblem<'p>;
    type Fit = ActuatorFit;

    fn prepare<'l>(
        logs: &'l [ActuatorLog],
        _rig: &Rig,
        opts: &FitOptions,
        _effects: &[Effect],
    ) -> Result<PreparedLogs<'l>> {
        let logs = prepare(logs)?;
        let sigma_f = stats::pooled_noise_floor(logs.iter().map(|p| &p.log.force[p.edge.index..]));
        let sigma_p = stats::pooled_noise_floor(logs.iter().map(|p| p.log.p_tank.as_slice()));
        if !(sigma_f > 0.0 && sigma_p > 0.0) {
            return Err(Error::Data("cannot estimate the noise floors of force and tank pressure (constant or too short logs)".into()));
        }
        Ok(PreparedLogs {
            logs,
            sigma_f,
            sigma_p,
            user: opts.user.clone(),
        })
    }

    fn problem<'p>(
        prepared: &'p PreparedLogs<'_>,
        rig: &Rig,
        effects: &[Effect],
    ) -> ActuatorProblem<'p> {
        ActuatorProblem {
            logs: &prepared.logs,
            layout: Layout {
                effects: effects.to_vec(),
                n_logs: prepared.logs.len(),
            },
            user: &prepared.user,
            p0: rig.p0,
            sigma_f: prepared.sigma_f,
            sigma_p: prepared.sigma_p,
        }
    }

    /// `V_t` and `bore` from the parent or the rig, each effect's parameters from the
    /// parent or at their rows' start (the baseline), each log's `P_t0` from the parent
    /// or its readings before the edge.
    fn start(
        prepared: &PreparedLogs<'_>,
        problem: &ActuatorProblem<'_>,
        rig: &Rig,
        opts: &FitOptions,
    ) -> Result<Vec<f64>> {
        let parent = opts.start.as_ref().map(|s| &s.parameters);
        let start = |name: &str| parent.and_then(|s| s.get(name).copied());
        let mut x0 = vec![
            start("V_t").unwrap_or(rig.tank_volume / ML),
            start("bore").unwrap_or(rig.actuator_bore / MM),
        ];
        x0.extend(problem.layout.specs().map(|s| {
            s.solver_start(start(s.name))
                .expect("actuator parameters start at their baseline")
        }));
        x0.extend(prepared.logs.iter().map(|p| {
            parent
                .and_then(|s| crate::modelfile::per_log::per_log(s, &p.log.path, "P_t0").copied())
                .unwrap_or(p.p_start / KPA)
        }));
        x0.extend(problem.user.start(start));
        Ok(x0)
    }

    fn file_values(problem: &ActuatorProblem<'_>, rig: &Rig, x: &[f64]) -> Option<Vec<f64>> {
        problem.layout.model(x, rig.p0)?;
        let mut v: Vec<f64> = problem.layout.to_file(x).iter().map(|f| f.2).collect();
        v.extend(
            problem
                .user
                .values(&x[problem.layout.n_model() + problem.logs.len()..]),
        );
        Some(v)
    }

    fn param_name(problem: &ActuatorProblem<'_>, i: usize) -> String {
        let k = problem.layout.n_model();
        match i.checked_sub(k) {
            None => problem.layout.to_file(&vec![1.0; problem.n_params()])[i]
                .0
                .to_string(),
            Some(j) => match problem.logs.get(j) {
                Some(p) => format!("P_t0 of {}", p.log.path.display()),
                None => problem
                    .user
                    .params()
                    .get(j - problem.logs.len())
                    .map_or_else(|| format!("parameter {i}"), |p| p.name.clone()),
            },
        }
    }

    fn to_fit(
        prepared: &PreparedLogs<'_>,
        problem: &ActuatorProblem<'_>,
        result: FitResult,
        rig: &Rig,
        opts: &FitOptions,
    ) -> Result<ActuatorFit> {
        let x = &result.params;
        let k = problem.layout.n_model();
        let sims = problem.simulate(x).ok_or_else(|| {
            Error::NoConvergence("the optimum is outside the model's domain".into())
        })?;
        let p_t0_gauge: Vec<f64> = x[k..k + prepared.logs.len()]
            .iter()
            .map(|g| g * KPA)
            .collect();
        let model = problem
            .layout
            .model(x, rig.p0)
            .expect("checked above")
            .at_pressure(p_t0_gauge.iter().sum::<f64>() / p_t0_gauge.len() as f64);
        let predictions: Vec<ActuatorPrediction> = prepared
            .logs
            .iter()
            .zip(sims)
            .zip(&p_t0_gauge)
            .map(|((p, (force, pressure)), &g)| prediction(p.log, p.edge.index, g, force, pressure))
            .collect();
        let mut mf = ModelFile::new(
            Kind::Actuator,
            "quasi-static",
            problem.layout.effects.clone(),
            rig.raw.clone(),
        );
        mf.parent = opts.start.as_ref().and_then(|s| s.parent.clone());
        mf.excluded = prepared
            .logs
            .iter()
            .flat_map(|p| p.log.excluded.clone())
            .collect();
        record_parameters(
            &mut mf,
            &problem.layout,
            problem.user,
            &result,
            &prepared.logs,
        );
        mf.metrics = metrics(
            &predictions,
            prepared.sigma_f,
            prepared.sigma_p,
            problem.n_params(),
            &result,
        );
        mf.data = data_refs(
            prepared
                .logs
                .iter()
                .map(|p| (p.log.path.clone(), p.log.t.len())),
        )?;
        Ok(ActuatorFit {
            model,
            result,
            p_t0_gauge,
            predictions,
            model_file: mf,
        })
    }

    fn model_file(fit: &ActuatorFit) -> Result<ModelFile> {
        Ok(fit.model_file.clone())
    }

    /// `V_t` (mL, index 0) and `bore` (mm, index 1), each by its magnitude ([`Layout`]);
    /// `P_off` (kPa, with `load-cell-offset`): as it is.
    fn slot(problem: &ActuatorProblem<'_>, name: &str) -> Option<crate::fit::fitter::Slot> {
        if name == "P_off" {
            return problem
                .layout
                .slots()
                .find(|(e, _)| *e == Effect::LoadCellOffset)
                .map(|(_, k)| crate::fit::fitter::Slot::linear(k + 1));
        }
        let index = ["V_t", "bore"].iter().position(|n| *n == name)?;
        Some(crate::fit::fitter::Slot {
            index,
            to_file: Box::new(|x| (x.abs(), if x < 0.0 { -1.0 } else { 1.0 })),
            from_file: Box::new(|v| v),
        })
    }

    fn with_model_file(fit: &mut ActuatorFit, attach: &mut dyn FnMut(&mut ModelFile, &FitResult)) {
        attach(&mut fit.model_file, &fit.result)
    }
}

/// The model file's parameters (file units, with their standard errors), their
/// covariance, and each log's `P_t0` (kPa gauge), from the solver's `result`.
fn record_parameters(
    mf: &mut ModelFile,
    layout: &Layout,
    user: &crate::fit::user_terms::UserTerms,
    result: &FitResult,
    prepared: &[Prepared<'_>],
) {
    let x = &result.params;
    let k = layout.n_model();
    // the model's, then the user terms' (their solver index after the per-log values)
    let at = k + prepared.len();
    let xu = &x[at..];
    let mut file: Vec<(String, String, f64, f64)> = (layout.to_file(x).into_iter())
        .map(|(n, u, v, d)| (n.to_string(), u.to_string(), v, d))
        .collect();
    file.extend(
        (user
            .params()
            .iter()
            .zip(user.values(xu))
            .zip(user.derivatives(xu)))
        .map(|((p, v), d)| (p.name.clone(), p.unit.clone(), v, d)),
    );
    let solver_index = |j: usize| if j < k { j } else { at + j - k };
    for (j, (name, unit, v, dv)) in file.iter().enumerate() {
        let se = result.stderr[solver_index(j)] * dv.abs();
        mf.parameters.insert(
            name.to_string(),
            ParamOwned {
                value: *v,
                stderr: se,
                unit: unit.to_string(),
            },
        );
    }
    mf.covariance = Covariance {
        names: file.iter().map(|f| f.0.to_string()).collect(),
        matrix: (0..file.len())
            .map(|i| {
                (0..file.len())
                    .map(|j| {
                        result.covariance[solver_index(i)][solver_index(j)] * file[i].3 * file[j].3
                    })
                    .collect()
            })
            .collect(),
    };
    for (i, p) in prepared.iter().enumerate() {
        mf.nuisance.insert(
            format!("{}:P_t0", p.log.path.display()),
            ParamOwned {
                value: x[k + i],
                stderr: result.stderr[k + i],
                unit: "kPa".into(),
            },
        );
    }
}
