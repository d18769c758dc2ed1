//! What a fitted actuator model gives back: per-sample predictions with regime labels,
//! the metrics of the model file, data references, and the start values of a refit.

use super::{prepare, pressure_regime, ActuatorPrediction, Prepared};
use crate::dataset::ActuatorLog;
use crate::effect_file::{record, vars};
use crate::fit::FitResult;
use crate::model::actuator::ActuatorModel;
use crate::model::lag::SensorLag;
use crate::model::offset::SensorOffset;
use crate::modelfile::{Channels, DataRef, Metrics, ModelFile, RegimeSummary};
use crate::stats;
use crate::units::KPA;
use crate::Result;
use std::collections::BTreeMap;
use std::path::PathBuf;

pub(super) fn prediction(
    log: &ActuatorLog,
    edge: usize,
    p_t0_gauge: f64,
    force: Vec<f64>,
    pressure: Vec<f64>,
) -> ActuatorPrediction {
    let name = pressure_regime(p_t0_gauge);
    let regime = (0..log.t.len())
        .map(|i| {
            if i < edge {
                super::CLOSED.to_string()
            } else {
                name.clone()
            }
        })
        .collect();
    ActuatorPrediction {
        path: log.path.clone(),
        t: log.t.clone(),
        d: log.d.clone(),
        force_measured: log.force.clone(),
        force,
        pressure_measured: log.p_tank.clone(),
        pressure,
        edge,
        p_t0_gauge,
        regime,
        physical: vec![],
    }
}

/// The variables user effects act through at each sample of `p`, with the modelled tank
/// gauge pressure `pressure` (Pa) and piston area `area` (m^2): one stroke per log, the
/// chamber at ambient (gauge 0) until the valve opens and one volume with the tank after
/// (PHYSICS.md section 4), `v` = dd/dt of the fit's own motion (0 at rest and on a corner).
pub(super) fn physical(p: &Prepared, pressure: &[f64], area: f64) -> Vec<[f64; 7]> {
    // `pressure` is the model's (gauge, Pa): after the valve opens the chamber's and the tank's
    let log = p.log;
    (0..log.t.len())
        .map(|i| {
            let chamber = if i < p.edge.index { 0.0 } else { pressure[i] };
            let v = if p.motion.dir[i] == 0 {
                0.0
            } else {
                p.motion.extension_speed(i)
            };
            // the model's tank pressure, as the pump's terms see it
            vars::sample(log.d[i], v, chamber, pressure[i], log.t[i], 0.0, area)
        })
        .collect()
}

/// Data references of logs: sha256 of each file that exists (empty for logs built in memory).
pub(crate) fn data_refs(logs: impl IntoIterator<Item = (PathBuf, usize)>) -> Result<Vec<DataRef>> {
    DataRef::of_all(&logs.into_iter().collect::<Vec<_>>(), true)
}

pub(super) fn metrics(
    preds: &[ActuatorPrediction],
    sigma_f: f64,
    sigma_p: f64,
    k: usize,
    result: &FitResult,
) -> Metrics {
    let mut rf = Vec::new();
    let mut rp = Vec::new();
    let mut regimes: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut files = Vec::new();
    for p in preds {
        let r: Vec<f64> = (p.edge..p.t.len())
            .map(|i| p.force_measured[i] - p.force[i])
            .collect();
        regimes
            .entry(p.regime[p.edge].clone())
            .or_default()
            .extend(&r);
        files.push(summary(p.path.display().to_string(), &r));
        rf.extend(r);
        rp.extend(
            p.pressure_measured
                .iter()
                .zip(&p.pressure)
                .map(|(y, m)| y - m),
        );
    }
    let n = rf.len() + rp.len();
    Metrics {
        rmse: Channels {
            force_n: stats::rmse(&rf),
            pressure_kpa: Some(stats::rmse(&rp) / KPA),
        },
        noise_floor: Channels {
            force_n: sigma_f,
            pressure_kpa: Some(sigma_p / KPA),
        },
        bic: stats::bic(result.chi2, k, n),
        chi2: result.chi2,
        n_samples: n,
        n_params: k,
        regimes: regimes
            .into_iter()
            .map(|(name, r)| summary(name, &r))
            .collect(),
        files,
        solver: format!("{}, {} evaluations", result.termination, result.evaluations),
    }
}

pub(crate) fn summary(name: String, r: &[f64]) -> RegimeSummary {
    let mean = if r.is_empty() {
        0.0
    } else {
        r.iter().sum::<f64>() / r.len() as f64
    };
    RegimeSummary {
        name,
        n: r.len(),
        rmse_force_n: stats::rmse(r),
        mean_force_n: mean,
    }
}

/// The model of `model` (an actuator model file) against `logs`: per-sample predictions,
/// with the terms of the user effects the file records added to the force. Each log's
/// tank pressure is the model file's fitted one when the file lists the log, else the
/// median of its readings before the valve opens.
pub fn predict_actuator(
    model: &ModelFile,
    logs: &[ActuatorLog],
) -> Result<Vec<ActuatorPrediction>> {
    let a = ActuatorModel::from_model_file(model)?;
    let offset = SensorOffset::of_model_file(model);
    let prepared = prepare(logs)?;
    prepared
        .iter()
        .map(|p| {
            let g = crate::modelfile::per_log::per_log(&model.nuisance, &p.log.path, "P_t0")
                .map(|v| v.value * KPA)
                // the readings hold the pressure sensor's offset, the tank does not
                .unwrap_or(p.p_start - offset.pressure);
            let (force, pressure) = super::readings(
                a.simulate(&p.log.t, &p.log.d, p.edge.index, g, &p.motion),
                offset,
            );
            let mut pr = prediction(p.log, p.edge.index, g, force, pressure);
            pr.physical = physical(p, &pr.pressure, a.area);
            record::add_terms(model, &pr.physical, &mut pr.force, &mut pr.pressure)?;
            // the readings' lags act on everything the model predicts, the user terms too
            SensorLag::of_model_file(model).apply(&p.log.t, &mut pr.force, &mut pr.pressure);
            Ok(pr)
        })
        .collect()
}

/// The noise floor of a channel over a set of logs (exposed for reports).
pub fn force_noise_floor(logs: &[ActuatorLog]) -> f64 {
    stats::pooled_noise_floor(logs.iter().map(|l| l.force.as_slice()))
}
