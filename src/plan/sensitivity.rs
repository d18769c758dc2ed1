//! A candidate test simulated with the current model, and the sensitivity of the model's
//! predictions on it to each parameter.
//!
//! The synth (noise off) plays the test on the rig the model file describes; the fitting
//! code's own predictions (`predict_actuator`, `fit::pump::predict`, `predict_transient`)
//! are differentiated by central differences in each parameter `theta_j` (file units):
//!
//! `J_ij = (y_i(theta + h_j e_j) - y_i(theta - h_j e_j)) / (2 h_j sigma_i)`,
//!
//! with `sigma_i` the model file's noise floor of sample `i`'s channel, so that `J^T J` is
//! the Fisher information of the test (PHYSICS.md section 7). Besides the model's
//! parameters, each new pump or actuator log has its own nuisance tank pressure `P_t0`, as
//! in the fit. Each new transient log has its own command instant `t_c`, which the fit
//! keeps inside the sample interval `dt` of the valve edge: its column is `-dy/dt` (the
//! response shifts with `t_c`) and its prior information the uniform interval's
//! `12 / dt^2`; the plateau `F_ref` is read from the log, as the fit reads it.

use super::test::TestPlan;
use crate::dataset::{ActuatorLog, Kind, PumpLog, TransientLog};
use crate::fit::actuator::predict_actuator;
use crate::fit::transient::predict_transient;
use crate::model::Effect;
use crate::modelfile::{ModelFile, ParamOwned};
use crate::stats;
use crate::synth::{simulate, SynthConfig};
use crate::units::KPA;
use crate::{Error, Result};
use nalgebra::DMatrix;

/// The logs of a simulated candidate test.
pub enum Logs {
    /// pump logs
    Pump(Vec<PumpLog>),
    /// actuator logs
    Actuator(Vec<ActuatorLog>),
    /// transient logs
    Transient(Vec<TransientLog>),
}

/// The synth configuration whose true rig and effects are the model file's values: every
/// parameter named like a `--rig` key (the actuator's `bore` is `bore_pa`), the transient's
/// `f_n = sqrt(k3/k1) / 2 pi` and `zeta = k2 / (2 sqrt(k1 k3))`, the ambient pressure and the
/// nominal rig of the file, and each of its effects at its fitted values (clamped to the
/// catalogue's bounds).
pub fn truth_config(model: &ModelFile) -> SynthConfig {
    let kind = model.kind;
    let mut cfg = SynthConfig {
        kinds: vec![kind],
        nominal: model.rig.clone(),
        ..SynthConfig::default()
    };
    cfg.noise = cfg.noise.scaled(0.0);
    cfg.truth.p0_kpa = model.rig.ambient.pressure_kpa;
    cfg.truth.pump_d_max_mm = model.rig.pump.initial_length_mm;
    for (name, p) in &model.parameters {
        let key = match (kind, name.as_str()) {
            (Kind::Actuator, "bore") => "bore_pa",
            (_, n) => n,
        };
        let _ = cfg.truth.set(key, p.value);
    }
    if let (Some(k1), Some(k2), Some(k3)) =
        (model.value("k1"), model.value("k2"), model.value("k3"))
    {
        if k1 > 0.0 && k3 > 0.0 && k2 > 0.0 {
            cfg.truth.transient_f_n_hz = (k3 / k1).sqrt() / (2.0 * std::f64::consts::PI);
            cfg.truth.transient_zeta = k2 / (2.0 * (k1 * k3).sqrt());
        }
    }
    for e in &model.effects {
        let values: Vec<f64> = e
            .params(kind)
            .iter()
            .map(|s| {
                model
                    .value(s.name)
                    .unwrap_or(s.nominal)
                    .clamp(s.lower, s.upper)
            })
            .collect();
        cfg = cfg.with_kind_effect(kind, *e, &values);
    }
    cfg
}

/// `model` with `effect` added at the catalogue's nominal magnitude, its standard error
/// that magnitude (known only to its order).
pub fn with_nominal_effect(model: &ModelFile, effect: Effect) -> ModelFile {
    let mut m = model.clone();
    if !m.effects.contains(&effect) {
        m.effects.push(effect);
        m.effects.sort();
    }
    for s in effect.params(model.kind) {
        m.parameters
            .entry(s.name.to_string())
            .or_insert(ParamOwned {
                value: s.nominal,
                stderr: s.nominal.abs().max(1e-12),
                unit: s.unit.to_string(),
            });
    }
    m
}

/// Simulate `test` noise-free on the rig of `truth`, the logs read through the model
/// file's rig; their paths start with `plan/` so they never share a name with the model
/// file's own logs.
pub fn simulate_test(truth: &SynthConfig, model: &ModelFile, test: &TestPlan) -> Result<Logs> {
    let mut cfg = truth.clone();
    test.apply(&mut cfg);
    let rig = model
        .rig
        .check(std::path::Path::new("rig.toml (in the model file)"))?;
    let mut sim = simulate(&cfg)?;
    for l in &mut sim.logs {
        l.path = format!("plan/{}", l.path);
    }
    let of = sim.of(test.kind());
    Ok(match test.kind() {
        Kind::Pump => Logs::Pump(of.map(|l| l.to_pump_log(&rig)).collect()),
        Kind::Actuator => Logs::Actuator(of.map(|l| l.to_actuator_log(&rig)).collect()),
        Kind::Transient => Logs::Transient(of.map(|l| l.to_transient_log(&rig)).collect()),
    })
}

/// The model's predictions on `logs`, each divided by its channel's noise floor: the
/// channels and samples the fit scores (actuator force from the valve edge on and tank
/// pressure throughout; pump force and tank pressure; transient force).
fn predictions(model: &ModelFile, logs: &Logs) -> Result<Vec<f64>> {
    let sf = model.metrics.noise_floor.force_n;
    let sp = model.metrics.noise_floor.pressure_kpa.map(|p| p * KPA);
    let mut y = Vec::new();
    match logs {
        Logs::Actuator(l) => {
            for p in predict_actuator(model, l)? {
                y.extend(p.force[p.edge..].iter().map(|f| f / sf));
                if let Some(sp) = sp {
                    y.extend(p.pressure.iter().map(|v| v / sp));
                }
            }
        }
        Logs::Pump(l) => {
            for p in crate::fit::pump::predict(model, l)? {
                y.extend(p.force.iter().map(|f| f / sf));
                if let Some(sp) = sp {
                    y.extend(p.p_tank.iter().map(|v| v / sp));
                }
            }
        }
        Logs::Transient(l) => {
            for p in predict_transient(model, l)? {
                y.extend(p.force.iter().map(|f| f / sf));
            }
        }
    }
    Ok(y)
}

/// `model` with a nuisance tank pressure `P_t0` (kPa) for each new pump or actuator log,
/// read from its readings before the test starts (the valve edge for the actuator), as the
/// fit starts it; and the names of these nuisance entries.
fn with_nuisance(model: &ModelFile, logs: &Logs) -> Result<(ModelFile, Vec<String>)> {
    let mut m = model.clone();
    let mut keys = Vec::new();
    let mut add = |path: &std::path::Path, kpa: f64| {
        let key = format!("{}:P_t0", path.display());
        m.nuisance.insert(
            key.clone(),
            ParamOwned {
                value: kpa,
                stderr: 0.0,
                unit: "kPa".into(),
            },
        );
        keys.push(key);
    };
    match logs {
        Logs::Actuator(l) => {
            for p in predict_actuator(model, l)? {
                add(&p.path, p.p_t0_gauge / KPA);
            }
        }
        Logs::Pump(l) => {
            for log in l {
                let first: Vec<f64> = log
                    .p_tank
                    .iter()
                    .copied()
                    .filter(|v| v.is_finite())
                    .take(5)
                    .collect();
                if !first.is_empty() {
                    add(&log.path, stats::median(&first) / KPA);
                }
            }
        }
        Logs::Transient(_) => {}
    }
    Ok((m, keys))
}

/// The scaled Jacobian of the predictions on `logs`: one column per entry of `names`
/// (model parameters, multiplied by `scale[j]` so a column is the change per `scale[j]`),
/// then one per nuisance parameter (a tank pressure per kPa, a command instant per s).
/// Also returns each nuisance parameter's prior information (0: none).
pub fn jacobian(
    model: &ModelFile,
    names: &[String],
    scale: &[f64],
    logs: &Logs,
) -> Result<(DMatrix<f64>, Vec<f64>)> {
    let (base, nuisance) = with_nuisance(model, logs)?;
    let y0 = predictions(&base, logs)?;
    let n = names.len();
    let shifts = command_instants(logs, &y0);
    let q = nuisance.len() + shifts.len();
    let mut jac = DMatrix::zeros(y0.len(), n + q);
    // the value a column moves: a model parameter (by name) or a nuisance entry (by key)
    fn slot<'m>(m: &'m mut ModelFile, name: &str, nuisance: bool) -> &'m mut f64 {
        let map = if nuisance {
            &mut m.nuisance
        } else {
            &mut m.parameters
        };
        &mut map.get_mut(name).expect("listed or added above").value
    }
    let column = |j: usize| -> Result<Vec<f64>> {
        let (name, is_nuisance, unit_scale) = if j < n {
            (&names[j], false, scale[j])
        } else {
            (&nuisance[j - n], true, 1.0)
        };
        let mut probe = base.clone();
        let v = *slot(&mut probe, name, is_nuisance);
        let h = (1e-6 * v.abs()).max(1e-3 * unit_scale).max(1e-12);
        let mut at = |x: f64| -> Option<Vec<f64>> {
            *slot(&mut probe, name, is_nuisance) = x;
            predictions(&probe, logs)
                .ok()
                .filter(|y| y.len() == y0.len())
        };
        let (plus, minus) = (at(v + h), at(v - h));
        let d: Vec<f64> = match (plus, minus) {
            (Some(p), Some(m)) => p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * h)).collect(),
            (Some(p), None) => p.iter().zip(&y0).map(|(a, b)| (a - b) / h).collect(),
            (None, Some(m)) => y0.iter().zip(&m).map(|(a, b)| (a - b) / h).collect(),
            (None, None) => {
                return Err(Error::Data(format!(
                    "plan: the model cannot be evaluated near its value of {name}"
                )))
            }
        };
        // a sample the model leaves undefined (NaN) carries no information
        Ok(d.into_iter()
            .map(|x| if x.is_finite() { x * unit_scale } else { 0.0 })
            .collect())
    };
    for j in 0..n + nuisance.len() {
        let c = column(j)?;
        jac.set_column(j, &nalgebra::DVector::from_vec(c));
    }
    let mut prior = vec![0.0; nuisance.len()];
    for (k, (c, info)) in shifts.into_iter().enumerate() {
        jac.set_column(n + nuisance.len() + k, &nalgebra::DVector::from_vec(c));
        prior.push(info);
    }
    Ok((jac, prior))
}

/// Per transient log, the column of its command instant `t_c` (`dy/dt_c = -dy/dt` on the
/// log's samples, zero elsewhere) and the prior information `12 / dt^2` of `t_c` uniform in
/// one sample interval.
fn command_instants(logs: &Logs, y: &[f64]) -> Vec<(Vec<f64>, f64)> {
    let Logs::Transient(logs) = logs else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut offset = 0;
    for log in logs {
        let (t, m) = (&log.t, log.t.len());
        if m < 3 || offset + m > y.len() {
            break;
        }
        let mut c = vec![0.0; y.len()];
        for i in 0..m {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(m - 1));
            let d = -(y[offset + b] - y[offset + a]) / (t[b] - t[a]);
            c[offset + i] = if d.is_finite() { d } else { 0.0 };
        }
        let dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        out.push((c, 12.0 / stats::median(&dt).powi(2)));
        offset += m;
    }
    out
}
