//! The Boyle-law pump's phases of the one fitter shape ([`crate::fit::fitter`]): the logs
//! segmented into strokes with the noise floors of force, tank pressure and extension,
//! the layout of [`BoyleLayout`], the start from the parent or the rig, the solve
//! reweighted for the noise in `d` ([`weights`]), and the pump fit with its model file.

use super::super::prepare::{noise_floors, prepare, Prepared};
use super::super::{summarise, FittedParam, PumpFit, PumpModelKind};
use super::{file_covariance, predictions, weights, BoyleLayout, BoyleProblem};
use crate::dataset::{Kind, PumpLog};
use crate::fit::fitter::Fitter;
use crate::fit::FitOptions;
use crate::fit::{FitResult, Problem};
use crate::model::Effect;
use crate::modelfile::{Channels, Metrics, ModelFile};
use crate::rig::Rig;
use crate::stats;
use crate::units::KPA;
use crate::{Error, Result};

/// The Boyle-law pump (PHYSICS.md section 3) as a [`Fitter`].
pub struct Boyle;

/// The pump logs segmented into strokes, with the noise floors of force (N), tank
/// pressure (Pa) and extension (m).
pub struct PreparedLogs<'l> {
    logs: Vec<Prepared<'l>>,
    floors: (f64, f64, f64),
    /// the user effects fitted beside the model
    user: crate::fit::user_terms::UserTerms,
}

impl Fitter for Boyle {
    const KIND: Kind = Kind::Pump;
    type Log = PumpLog;
    type Prepared<'l> = PreparedLogs<'l>;
    type Problem<'p> = BoyleProblem<'p>;
    type Fit = PumpFit;

    fn prepare<'l>(
        logs: &'l [PumpLog],
        rig: &Rig,
        opts: &FitOptions,
        _effects: &[Effect],
    ) -> Result<PreparedLogs<'l>> {
        let logs = prepare(logs, rig)?;
        let (sigma_f, sigma_p) = noise_floors(&logs);
        let sigma_d = weights::extension_noise_floor(&logs);
        Ok(PreparedLogs {
            logs,
            floors: (sigma_f, sigma_p, sigma_d),
            user: opts.user.clone(),
        })
    }

    fn problem<'p>(prepared: &'p PreparedLogs, rig: &Rig, effects: &[Effect]) -> BoyleProblem<'p> {
        let (sigma_f, sigma_p, _) = prepared.floors;
        BoyleProblem::new(
            &prepared.logs,
            BoyleLayout::new(effects.to_vec(), prepared.logs.len(), rig),
            weights::uniform(&prepared.logs, sigma_f, sigma_p),
            &prepared.user,
        )
    }

    fn start(
        prepared: &PreparedLogs,
        problem: &BoyleProblem<'_>,
        rig: &Rig,
        opts: &FitOptions,
    ) -> Result<Vec<f64>> {
        let p_t0: Vec<f64> = prepared.logs.iter().map(|p| p.p_t0).collect();
        let given = opts.start.as_ref().map(|s| &s.parameters);
        let mut x = problem.layout.start(rig, given, &p_t0);
        x.extend(
            problem
                .user
                .start(|n| given.and_then(|g| g.get(n).copied())),
        );
        Ok(x)
    }

    /// Reweighted for the noise in `d` until the weights settle ([`weights`]).
    fn solve(
        prepared: &PreparedLogs,
        problem: &mut BoyleProblem<'_>,
        x0: Vec<f64>,
        opts: &FitOptions,
    ) -> Result<FitResult> {
        weights::solve_reweighted(problem, x0, prepared.floors, opts)
    }

    fn file_values(problem: &BoyleProblem<'_>, _rig: &Rig, x: &[f64]) -> Option<Vec<f64>> {
        problem.layout.params(x)?;
        let mut v: Vec<f64> = (problem.layout.file_values(x).0.iter())
            .map(|v| v.2)
            .collect();
        v.extend(problem.user_values(x));
        Some(v)
    }

    fn param_name(problem: &BoyleProblem<'_>, i: usize) -> String {
        let layout = &problem.layout;
        match i.checked_sub(layout.n_model()) {
            None => layout.file_values(&vec![0.0; layout.n_params()]).0[i]
                .0
                .to_string(),
            Some(j) => match problem.logs.get(j) {
                Some(p) => format!("P_t0 of {}", p.path.display()),
                None => problem
                    .user
                    .params()
                    .get(j - layout.logs)
                    .map_or_else(|| format!("parameter {i}"), |p| p.name.clone()),
            },
        }
    }

    fn to_fit(
        prepared: &PreparedLogs,
        problem: &BoyleProblem<'_>,
        res: FitResult,
        rig: &Rig,
        opts: &FitOptions,
    ) -> Result<PumpFit> {
        let (layout, logs) = (&problem.layout, &prepared.logs);
        let x = &res.params;
        let params = layout.params(x).ok_or_else(|| {
            Error::NoConvergence("the solver ended outside the model's domain".into())
        })?;
        let (parameters, covariance) = file_parameters(layout, problem.user, &res);
        let k = layout.n_model();
        let nuisance: Vec<FittedParam> = logs
            .iter()
            .enumerate()
            .map(|(j, p)| FittedParam {
                name: format!("{}:P_t0", p.path.display()),
                unit: "kPa".into(),
                value: x[k + j],
                stderr: res.stderr[k + j],
            })
            .collect();
        let p_t0_fit: Vec<f64> = (0..logs.len()).map(|j| x[k + j] * KPA).collect();
        // the variables of user effects are for diagnosis, not for the fit's summary
        let with_terms = !problem.user.is_empty();
        let mut preds = predictions(&params, layout.offset(x), logs, &p_t0_fit, with_terms);
        if with_terms {
            let u = problem.user_values(x);
            use crate::fit::user_states::StateWalk;
            for pr in &mut preds {
                let mut walk = StateWalk::new(&problem.user.layout(), 0);
                for (i, v) in pr.physical.iter().enumerate() {
                    let (tf, tp) = problem.user.terms_at(&mut walk, (v[4], v, &u));
                    pr.force[i] += tf;
                    pr.p_tank[i] += tp * KPA;
                }
            }
        }
        let lag = layout.lag(x);
        for (pr, p) in preds.iter_mut().zip(logs.iter()) {
            lag.apply(&p.t, &mut pr.force, &mut pr.p_tank);
        }
        let (regimes, files, rmse_f, rmse_p) = summarise(logs, &preds);
        let (sigma_f, sigma_p, _) = prepared.floors;
        // a missing tank pressure (weight 0, its force kept) is no sample
        let missing: usize = logs
            .iter()
            .map(|p| p.p_tank.iter().filter(|v| v.is_nan()).count())
            .sum();
        let n_samples = res.residuals.len() - missing;
        let metrics = Metrics {
            rmse: Channels {
                force_n: rmse_f,
                pressure_kpa: Some(rmse_p / KPA),
            },
            noise_floor: Channels {
                force_n: sigma_f,
                pressure_kpa: Some(sigma_p / KPA),
            },
            bic: stats::bic(res.chi2, problem.n_params(), n_samples),
            chi2: res.chi2,
            n_samples,
            n_params: problem.n_params(),
            regimes,
            files,
            solver: format!("{} after {} evaluations", res.termination, res.evaluations),
        };
        Ok(PumpFit {
            model: PumpModelKind::Boyle,
            effects: layout.effects.clone(),
            parameters,
            nuisance,
            covariance,
            metrics,
            strokes: preds.into_iter().flat_map(|p| p.strokes).collect(),
            solver: Some(res),
            files: logs.iter().map(|p| (p.path.clone(), p.t.len())).collect(),
            rig: rig.clone(),
            parent: opts.start.as_ref().and_then(|s| s.parent.clone()),
            d_min: problem.d_min.iter().copied().fold(f64::INFINITY, f64::min),
            excluded: vec![],
            uncertainty: None,
        })
    }

    /// The pump fit builds its model file when asked; the intervals are kept on the fit.
    /// The data files hashed where they exist (logs built in memory are named bare, as
    /// the actuator's and the transient's are).
    fn model_file(fit: &PumpFit) -> Result<ModelFile> {
        let mut m = fit.to_model_file_unhashed();
        m.data = crate::modelfile::DataRef::of_all(&fit.files, true)?;
        Ok(m)
    }

    /// `V_t` (mL): index 0, through the layout's log-sigmoid over its range; `P_off`
    /// (kPa, with `load-cell-offset`): as it is.
    fn slot(problem: &BoyleProblem<'_>, name: &str) -> Option<crate::fit::fitter::Slot> {
        match name {
            "V_t" => {
                let (a, b) = (problem.layout.clone(), problem.layout.clone());
                Some(crate::fit::fitter::Slot {
                    index: 0,
                    to_file: Box::new(move |x| a.geo(0, x)),
                    from_file: Box::new(move |v| b.geo_inv(0, v)),
                })
            }
            "P_off" => problem
                .layout
                .slot(Effect::LoadCellOffset)
                .map(|k| crate::fit::fitter::Slot::linear(k + 1)),
            _ => None,
        }
    }

    fn with_model_file(fit: &mut PumpFit, attach: &mut dyn FnMut(&mut ModelFile, &FitResult)) {
        let mut mf = fit.to_model_file_unhashed();
        attach(
            &mut mf,
            fit.solver
                .as_ref()
                .expect("a Boyle fit keeps its solver's result"),
        );
        fit.uncertainty = mf.uncertainty;
    }
}

/// The model's parameters in file units with their standard errors, then the user
/// terms' (by their declared names and units), and their covariance `G C G^T`
/// ([`file_covariance`]) over both.
fn file_parameters(
    layout: &BoyleLayout,
    user: &crate::fit::user_terms::UserTerms,
    res: &FitResult,
) -> (Vec<FittedParam>, Vec<Vec<f64>>) {
    let (mut values, g) = layout.file_values(&res.params);
    let (k, at) = (layout.n_model(), layout.n_params());
    // the solver's model block and its user block side by side, then G over both
    let idx: Vec<usize> = (0..k).chain(at..at + user.n()).collect();
    let sub: Vec<Vec<f64>> = (idx.iter())
        .map(|&a| idx.iter().map(|&b| res.covariance[a][b]).collect())
        .collect();
    let mut g2 = vec![vec![0.0; idx.len()]; idx.len()];
    for (a, row) in g.iter().enumerate() {
        g2[a][..k].copy_from_slice(row);
    }
    let xu = &res.params[at..at + user.n()];
    for (i, d) in user.derivatives(xu).into_iter().enumerate() {
        g2[k + i][k + i] = d;
    }
    let cov = file_covariance(&sub, &g2, idx.len());
    let named: Vec<(String, String, f64)> = (values.drain(..))
        .map(|(n, u, v)| (n.to_string(), u.to_string(), v))
        .chain(
            (user.params().iter().zip(user.values(xu)))
                .map(|(p, v)| (p.name.clone(), p.unit.clone(), v)),
        )
        .collect();
    let parameters = named
        .into_iter()
        .enumerate()
        .map(|(i, (name, unit, v))| FittedParam {
            name,
            unit,
            value: v,
            stderr: cov[i][i].max(0.0).sqrt(),
        })
        .collect();
    (parameters, cov)
}
