//! What a fitted transient model gives back: the model file (k1, k2, k3 with errors
//! propagated from the fit's omega_n, zeta, k3; omega_n and zeta as derived figures), its
//! metrics by regime, and per-sample predictions for any logs.

use super::{prediction, prepare, Layout, Prepared, TransientOptions, TransientPrediction};
use crate::dataset::{Kind, TransientLog};
use crate::fit::actuator::{data_refs, summary};
use crate::fit::FitResult;
use crate::model::transient::TransientModel;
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
    opts: &TransientOptions,
    sigma: f64,
    n_params: usize,
) -> Result<ModelFile> {
    let mut mf = ModelFile::new(Kind::Transient, "ode2", m.effects.clone(), rig.raw.clone());
    mf.excluded = prepared
        .iter()
        .flat_map(|p| p.log.excluded.clone())
        .collect();
    let k = record_parameters(&mut mf, m, r);
    let (w, z) = (m.omega_n, m.zeta);
    let mut f_ref = serde_json::Map::new();
    let mut p_t0 = serde_json::Map::new();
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
        f_ref.insert(key.clone(), serde_json::json!(p.f_ref));
        p_t0.insert(
            key,
            if p.p_t0.is_finite() {
                serde_json::json!(p.p_t0 / KPA)
            } else {
                serde_json::Value::Null
            },
        );
    }
    let derived = serde_json::json!({
        "omega_n": {"value": w, "stderr": r.stderr[0], "unit": "rad/s"},
        "zeta": {"value": z, "stderr": r.stderr[1], "unit": ""},
    });
    let normalisation = match &opts.static_path {
        Some(p) => format!("static:{}", p.display()),
        None if opts.static_model.is_some() => "static".to_string(),
        None => "plateau".to_string(),
    };
    mf.extra = serde_json::json!({
        "derived": derived,
        "normalisation": normalisation,
        "f_ref_n": f_ref,
        "p_t0_kpa": p_t0,
        "plateau_n": prepared.iter().map(|p| (p.log.path.display().to_string(), serde_json::json!(p.plateau))).collect::<serde_json::Map<_, _>>(),
    });
    mf.metrics = metrics(preds, sigma, n_params, r);
    mf.data = data_refs(prepared.iter().map(|p| (p.log.path.clone(), p.log.t.len())))?;
    Ok(mf)
}

/// The model file's parameters `k1`, `k2`, `k3` and the effects' (file units), with the
/// covariance propagated from the fit's `omega_n`, `zeta`, `k3` and the effects' solver
/// variables; the number of model parameters.
fn record_parameters(mf: &mut ModelFile, m: &TransientModel, r: &FitResult) -> usize {
    let layout = Layout {
        effects: m.effects.clone(),
    };
    let k = layout.n_model();
    // file parameters [k1, k2, k3, effects...] from internal [w, z, k3, effects...]
    let (w, z, k3) = (m.omega_n, m.zeta, m.k3);
    let mut jac = vec![vec![0.0; k]; k];
    jac[0][0] = -2.0 * k3 / (w * w * w);
    jac[0][2] = 1.0 / (w * w);
    jac[1][0] = -2.0 * z * k3 / (w * w);
    jac[1][1] = 2.0 * k3 / w;
    jac[1][2] = 2.0 * z / w;
    jac[2][2] = 1.0;
    (3..k).for_each(|i| jac[i][i] = 1.0);
    let signs = layout.signs(&r.params);
    jac.iter_mut()
        .for_each(|row| row.iter_mut().zip(&signs).for_each(|(v, s)| *v *= s));
    let c = &r.covariance;
    let cov: Vec<Vec<f64>> = (0..k)
        .map(|i| {
            (0..k)
                .map(|j| {
                    (0..k)
                        .map(|a| (0..k).map(|b| jac[i][a] * c[a][b] * jac[j][b]).sum::<f64>())
                        .sum()
                })
                .collect()
        })
        .collect();
    let mut names: Vec<(String, &str, f64)> = vec![
        ("k1".into(), "s^2", m.k1()),
        ("k2".into(), "s", m.k2()),
        ("k3".into(), "", m.k3),
    ];
    // the effects' values by their rows' transforms (`f_r`, `zeta_r` by their magnitudes)
    names.extend(
        layout
            .specs()
            .zip(&r.params[3..])
            .map(|(s, &x)| (s.name.into(), s.unit, s.file_value(x).0)),
    );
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
    k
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

/// The model of `model` (a transient model file) against `logs`: per-sample predictions.
/// A log the model file lists keeps its fitted command instant and `F_ref`; another log
/// takes the middle of its edge interval and its own plateau (or, for a model normalised
/// by an actuator model, that model's `F_static`, read from the path the file records).
pub fn predict_transient(
    model: &ModelFile,
    logs: &[TransientLog],
) -> Result<Vec<TransientPrediction>> {
    let m = TransientModel::from_model_file(model)?;
    let mut opts = TransientOptions::default();
    if let Some(path) = model
        .extra
        .get("normalisation")
        .and_then(|v| v.as_str())
        .and_then(|s| s.strip_prefix("static:"))
    {
        opts.static_model = Some(ModelFile::load(std::path::Path::new(path))?);
    }
    let known = |key: &str, p: &Prepared<'_>| {
        model
            .extra
            .get("f_ref_n")
            .and_then(|f| f.as_object())
            .and_then(|f| crate::modelfile::per_log::by_log(f, std::path::Path::new(key)))
            .and_then(|v| v.as_f64())
            .unwrap_or(p.f_ref)
    };
    let mut out = Vec::new();
    for log in logs {
        let key = log.path.display().to_string();
        let listed = model
            .extra
            .get("f_ref_n")
            .and_then(|f| f.as_object())
            .and_then(|f| crate::modelfile::per_log::by_log(f, &log.path))
            .is_some();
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
            }]
        } else {
            prepare(one, &opts, false)?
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
        let f_off = crate::model::offset::SensorOffset::of_model_file(model).force;
        out.push(prediction(&m, p, s, f_off));
    }
    Ok(out)
}
