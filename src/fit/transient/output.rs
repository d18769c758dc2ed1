//! What a fitted transient model gives back: the model file (k1, k2, k3 with errors
//! propagated from the fit's omega_n, zeta, k3; omega_n and zeta as derived figures), its
//! metrics by regime, and per-sample predictions for any logs.

use super::{log_vars, prediction, prepare, Layout, Prepared, Reading, Terms, TransientPrediction};
use crate::dataset::{Kind, TransientLog};
use crate::fit::actuator::{data_refs, summary};
use crate::fit::user_terms::UserTerms;
use crate::fit::FitOptions;
use crate::fit::FitResult;
use crate::model::transient::TransientModel;
use crate::modelfile::extra::{Derived, Extra, Normalisation, TransientExtra};
use crate::modelfile::{Channels, Covariance, Metrics, ModelFile, ParamOwned};
use crate::rig::Rig;
use crate::segment::valve::valve_edge;
use crate::stats;
use crate::units::KPA;
use crate::Result;
use std::collections::BTreeMap;

#[allow(clippy::too_many_arguments)]
pub(super) fn model_file(
    m: &TransientModel,
    r: &FitResult,
    prepared: &[Prepared<'_>],
    preds: &[TransientPrediction],
    rig: &Rig,
    opts: &FitOptions,
    sigma: f64,
    n_params: usize,
    user: &UserTerms,
) -> Result<ModelFile> {
    let mut mf = ModelFile::new(Kind::Transient, "ode2", m.effects.clone(), rig.raw.clone());
    mf.parent = opts.start.as_ref().and_then(|s| s.parent.clone());
    mf.excluded = prepared
        .iter()
        .flat_map(|p| p.log.excluded.clone())
        .collect();
    // the user effects' parameters sit after the command instants in the solver's vector
    let user_at = r.params.len() - user.n();
    let cov = file_covariance(m, r, user, user_at);
    let names = file_parameters(m, r, user, user_at);
    for (i, (name, unit, v)) in names.iter().enumerate() {
        mf.parameters.insert(
            name.clone(),
            ParamOwned {
                value: *v,
                stderr: cov[i][i].max(0.0).sqrt(),
                unit: unit.to_string(),
            },
        );
    }
    mf.covariance = Covariance {
        names: names.iter().map(|n| n.0.clone()).collect(),
        matrix: cov,
    };
    let extra = per_log(
        &mut mf,
        m,
        r,
        prepared,
        preds,
        opts,
        user_at - prepared.len(),
    );
    mf.set_extra(&Extra::Transient(extra));
    mf.metrics = metrics(preds, sigma, n_params, r);
    mf.data = data_refs(prepared.iter().map(|p| (p.log.path.clone(), p.log.t.len())))?;
    Ok(mf)
}

/// The covariance of the file's parameters `[k1, k2, k3, effects..., user...]`,
/// `J C J^T`, from that of the solver's `[w, z, k3, effects..., user...]` (`k1 = k3 / w^2`,
/// `k2 = 2 z k3 / w`; the effects' signs as [`Layout::signs`] gives them; a user
/// parameter's `du/dx` of its sigmoid, its solver index from `user_at` on).
fn file_covariance(
    m: &TransientModel,
    r: &FitResult,
    user: &UserTerms,
    user_at: usize,
) -> Vec<Vec<f64>> {
    let k = 3 + m
        .effects
        .iter()
        .map(|e| e.params(Kind::Transient).len())
        .sum::<usize>();
    let c = user_block(&r.covariance, k, user_at);
    let du_dx = user.derivatives(&r.params[user_at..]);
    let n = k + du_dx.len();
    let (w, z, k3) = (m.omega_n, m.zeta, m.k3);
    let mut jac = vec![vec![0.0; n]; n];
    jac[0][0] = -2.0 * k3 / (w * w * w);
    jac[0][2] = 1.0 / (w * w);
    jac[1][0] = -2.0 * z * k3 / (w * w);
    jac[1][1] = 2.0 * k3 / w;
    jac[1][2] = 2.0 * z / w;
    jac[2][2] = 1.0;
    (3..k).for_each(|i| jac[i][i] = 1.0);
    let signs = Layout {
        effects: m.effects.clone(),
    }
    .signs(&r.params);
    jac.iter_mut()
        .for_each(|row| row.iter_mut().zip(&signs).for_each(|(v, s)| *v *= s));
    du_dx
        .iter()
        .enumerate()
        .for_each(|(j, d)| jac[k + j][k + j] = *d);
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    (0..n)
                        .map(|a| (0..n).map(|b| jac[i][a] * c[a][b] * jac[j][b]).sum::<f64>())
                        .sum()
                })
                .collect()
        })
        .collect()
}

/// The solver's covariance over the model's first `k` parameters and the user ones from
/// `user_at` on (the command instants between them left out).
fn user_block(c: &[Vec<f64>], k: usize, user_at: usize) -> Vec<Vec<f64>> {
    let kept: Vec<usize> = (0..k).chain(user_at..c.len()).collect();
    kept.iter()
        .map(|&i| kept.iter().map(|&j| c[i][j]).collect())
        .collect()
}

/// The file's parameters: name, unit and value, `k1`, `k2`, `k3`, then each effect's by
/// its row's transform ([`Layout::file_values`]), then the user effects' (their solver
/// values from `user_at` on, through the sigmoid onto their declared ranges).
fn file_parameters(
    m: &TransientModel,
    r: &FitResult,
    user: &UserTerms,
    user_at: usize,
) -> Vec<(String, String, f64)> {
    let layout = Layout {
        effects: m.effects.clone(),
    };
    let values = layout.file_values(&r.params).unwrap_or_default();
    let heads = [("k1", "s^2"), ("k2", "s"), ("k3", "")].into_iter();
    let mut out: Vec<(String, String, f64)> = heads
        .chain(layout.specs().map(|s| (s.name, s.unit)))
        .zip(values)
        .map(|((n, u), v)| (n.to_string(), u.to_string(), v))
        .collect();
    let u = user.values(&r.params[user_at..]);
    out.extend((user.params().iter().zip(u)).map(|(p, v)| (p.name.clone(), p.unit.clone(), v)));
    out
}

/// Each log's command instant `t_c` (a nuisance value; the solver's `s` sits at `k + i`,
/// `t_c` in the middle of the edge interval plus `dt/2 sin s`), and the figures the
/// file keeps per log and derived: `F_ref`, `P_t0`, the plateau, `omega_n`, `zeta`, the
/// normalisation.
fn per_log(
    mf: &mut ModelFile,
    m: &TransientModel,
    r: &FitResult,
    prepared: &[Prepared<'_>],
    preds: &[TransientPrediction],
    opts: &FitOptions,
    k: usize,
) -> TransientExtra {
    let finite = |v: f64| v.is_finite().then_some(v);
    let mut extra = TransientExtra::default();
    for (i, p) in prepared.iter().enumerate() {
        let key = p.log.path.display().to_string();
        let tc = preds[i].t_c;
        // stderr of t_c from that of s: dt/2 |cos s|
        let s = r.params[k + i];
        let se = 0.5 * (p.edge.t_after - p.edge.t_before) * s.cos().abs() * r.stderr[k + i];
        mf.nuisance.insert(
            format!("{key}:t_c"),
            ParamOwned {
                value: tc * 1e3,
                stderr: se * 1e3,
                unit: "ms".into(),
            },
        );
        extra.f_ref_n.insert(key.clone(), finite(p.f_ref));
        extra.p_t0_kpa.insert(key.clone(), finite(p.p_t0 / KPA));
        extra.plateau_n.insert(key, finite(p.plateau));
    }
    let derived = |value: f64, stderr: f64, unit: &str| Derived {
        value,
        stderr,
        unit: unit.into(),
    };
    extra.derived = BTreeMap::from([
        (
            "omega_n".to_string(),
            derived(m.omega_n, r.stderr[0], "rad/s"),
        ),
        ("zeta".to_string(), derived(m.zeta, r.stderr[1], "")),
    ]);
    extra.normalisation = Some(match &opts.static_path {
        Some(p) => Normalisation::Static(Some(p.display().to_string())),
        None if opts.static_model.is_some() => Normalisation::Static(None),
        None => Normalisation::Plateau,
    });
    extra
}

fn metrics(preds: &[TransientPrediction], sigma: f64, k: usize, r: &FitResult) -> Metrics {
    let mut all = Vec::new();
    let mut regimes: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let mut files = Vec::new();
    for p in preds {
        let res: Vec<f64> = p
            .force_measured
            .iter()
            .zip(&p.force)
            .map(|(y, m)| y - m)
            .collect();
        for (rv, g) in res.iter().zip(&p.regime) {
            regimes.entry(g).or_default().push(*rv);
        }
        files.push(summary(p.path.display().to_string(), &res));
        all.extend(res);
    }
    let order = ["before", "rise", "after"];
    Metrics {
        rmse: Channels {
            force_n: stats::rmse(&all),
            pressure_kpa: None,
        },
        noise_floor: Channels {
            force_n: sigma,
            pressure_kpa: None,
        },
        bic: stats::bic(r.chi2, k, all.len()),
        chi2: r.chi2,
        n_samples: all.len(),
        n_params: k,
        regimes: order
            .iter()
            .filter_map(|g| regimes.get(g).map(|v| summary(g.to_string(), v)))
            .collect(),
        files,
        solver: format!("{}, {} evaluations", r.termination, r.evaluations),
    }
}

/// The model of `model` (a transient model file) against `logs`: per-sample predictions,
/// with the terms of the user effects the file records added to the force.
/// A log the model file lists keeps its fitted command instant and `F_ref`; another log
/// takes the middle of its edge interval and its own plateau (or, for a model normalised
/// by an actuator model, that model's `F_static`, read from the path the file records).
pub fn predict_transient(
    model: &ModelFile,
    logs: &[TransientLog],
) -> Result<Vec<TransientPrediction>> {
    let m = TransientModel::from_model_file(model)?;
    let mut opts = FitOptions::default();
    let extra = model.transient_extra()?;
    if let Some(path) = extra.static_path() {
        opts.static_model = Some(ModelFile::load(std::path::Path::new(path))?);
    }
    let here = std::path::PathBuf::from(format!("model file v{:04}", model.version));
    let user = UserTerms::of_model_file(model)?;
    // the rig gives the area `A` of user terms only
    let rig = if user.is_empty() {
        Rig::default()
    } else {
        model.rig.check(&here)?
    };
    let u = (user.params().iter())
        .map(|p| {
            model.value(&p.name).ok_or_else(|| crate::Error::ModelFile {
                path: here.clone(),
                message: format!("no fitted value of the user parameter `{}`", p.name),
            })
        })
        .collect::<Result<Vec<f64>>>()?;
    let area = match &opts.static_model {
        Some(a) => crate::model::actuator::ActuatorModel::from_model_file(a)?.area,
        None => std::f64::consts::PI * 0.25 * rig.actuator_bore * rig.actuator_bore,
    };
    let f_ref = |log: &std::path::Path| crate::modelfile::per_log::by_log(&extra.f_ref_n, log);
    let known = |key: &str, p: &Prepared<'_>| {
        f_ref(std::path::Path::new(key))
            .copied()
            .flatten()
            .unwrap_or(p.f_ref)
    };
    let mut out = Vec::new();
    for log in logs {
        let key = log.path.display().to_string();
        let listed = f_ref(&log.path).is_some();
        let one = std::slice::from_ref(log);
        let mut prepared = if listed && opts.static_model.is_none() {
            // its plateau is on file: do not demand that it settles again
            let edge = valve_edge(&log.t, &log.valve, &log.lines, &log.path)?;
            let before: Vec<f64> = log
                .p_tank
                .iter()
                .take(edge.index)
                .copied()
                .filter(|p| p.is_finite())
                .collect();
            let p_t0 = if before.is_empty() {
                f64::NAN
            } else {
                stats::median(&before)
            };
            vec![Prepared {
                log,
                edge,
                p_t0,
                plateau: f64::NAN,
                f_ref: f64::NAN,
                by_plateau: true,
                vars: log_vars(log, p_t0, area),
            }]
        } else {
            prepare(one, &opts, &rig, false)?
        };
        let p = &mut prepared[0];
        p.f_ref = known(&key, p);
        let s = match crate::modelfile::per_log::per_log(&model.nuisance, &log.path, "t_c") {
            Some(v) => {
                let frac = ((v.value * 1e-3 - p.edge.t_before)
                    / (p.edge.t_after - p.edge.t_before))
                    .clamp(0.0, 1.0);
                (2.0 * frac - 1.0).asin()
            }
            None => 0.0,
        };
        let reading = Reading {
            f_off: crate::model::offset::SensorOffset::of_model_file(model).force,
            tau_f: crate::model::lag::SensorLag::of_model_file(model).force,
        };
        let terms = Terms::of(p, &user, &u);
        out.push(prediction(&m, p, s, reading, &terms));
    }
    Ok(out)
}
