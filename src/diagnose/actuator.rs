//! Diagnosis of quasi-static actuator models; held-out halves are whole files.

use super::by_file::{gauss_newton_1d, set_nuisance, FileLogs, FileSubject};
use super::evidence::var;
use super::signature::terms::extra;
use super::subject::{Evaluation, QuasiStatic, Variable};
use crate::dataset::{ActuatorLog, Kind};
use crate::fit::actuator::{fit_actuator, predict_actuator};
use crate::fit::FitOptions;
use crate::modelfile::per_log::per_log;
use crate::modelfile::ModelFile;
use crate::stats;
use crate::units::{KPA, MM};
use crate::Result;

/// Actuator logs, whole and split by file into two halves.
pub type ActuatorSubject = FileSubject<ActuatorLog>;

impl FileLogs for ActuatorLog {
    const KIND: Kind = Kind::Actuator;

    fn fit(logs: &[Self], rig: &crate::rig::Rig, opts: &FitOptions) -> Result<ModelFile> {
        Ok(fit_actuator(logs, rig, opts)?.model_file)
    }

    fn evaluate(model: &ModelFile, logs: &[Self]) -> Result<Evaluation> {
        let preds = predict_actuator(model, logs)?;
        let mut e = Evaluation::default();
        let mut q = QuasiStatic::default();
        let mut p0 = vec![];
        // tank and actuator are one volume once the valve opens (PHYSICS.md section 4)
        let mut p_c = vec![];
        let mut dts = vec![];
        let mut speeds = vec![];
        for (fi, (log, pr)) in logs.iter().zip(&preds).enumerate() {
            e.files.push(log.path.display().to_string());
            let n = log.t.len();
            for i in 0..n {
                let (a, b) = (i.saturating_sub(3), (i + 4).min(n));
                let v = if log.t[b - 1] > log.t[a] {
                    (log.d[b - 1] - log.d[a]) / (log.t[b - 1] - log.t[a])
                } else {
                    0.0
                };
                let moving = v.abs() > 0.2 * MM;
                e.push_force(pr.force_measured[i], pr.force[i]);
                e.pressure_residual
                    .push((pr.pressure_measured[i] - pr.pressure[i]) / KPA);
                let line = log.lines.get(i).copied().unwrap_or(0);
                e.push_place(log.t[i], fi, line, &pr.regime[i]);
                q.push(
                    if moving { v.signum() } else { 0.0 },
                    if moving { v / MM } else { 0.0 },
                    log.d[i] / MM,
                    pr.pressure_measured[i] / KPA,
                    log.t[i],
                );
                if moving {
                    speeds.push(v.abs());
                }
                p0.push(pr.p_t0_gauge / KPA);
                p_c.push(pr.pressure[i] / KPA);
            }
            dts.extend(log.t.windows(2).map(|w| w[1] - w[0]));
            e.physical.extend_from_slice(&pr.physical);
        }
        e.force_noise = stats::pooled_noise_floor(logs.iter().map(|l| l.force.as_slice()));
        e.pressure_noise =
            stats::pooled_noise_floor(logs.iter().map(|l| l.p_tank.as_slice())) / KPA;
        e.dt = stats::median(&dts);
        // One speed when nearly every moving sample (all but the ramps at start and stop)
        // runs within 15 % of the median speed.
        let (lo, hi) = (stats::median(&speeds) * 0.85, stats::median(&speeds) * 1.15);
        let within = speeds.iter().filter(|s| **s >= lo && **s <= hi).count();
        e.single_speed = within as f64 >= 0.95 * speeds.len() as f64;
        e.variables = q.variables([
            Variable::new(var::P0_LOG, p0),
            Variable::new(extra::P_C, p_c),
        ]);
        Ok(e)
    }

    /// Each held-out log's initial tank pressure fitted ([`p_t0_fitted`]).
    fn held_out_model(model: &ModelFile, logs: &[Self]) -> Result<ModelFile> {
        p_t0_fitted(model, logs)
    }
}

/// Gauss-Newton steps at most per log in [`p_t0_fitted`] (the readings are affine in
/// `P_t0` for the catalogue's effects, so one step lands; user terms may bend them).
const P_T0_STEPS: usize = 8;

/// `model` with the initial tank pressure `P_t0` (kPa gauge) of each log of `logs` it does
/// not list fitted to that log, every other value held: Gauss-Newton on
/// `chi^2(P_t0) = sum (r_F / sigma_F)^2 + sum (r_P / sigma_P)^2` with the noise floors of
/// the whole of `logs` ([`FileLogs::evaluate`]) and a forward-difference derivative,
/// started from the model's own default for an unlisted log (the median of the readings
/// before the valve opens, [`predict_actuator`]). With a leak that median sits above the
/// pressure at the opening; without the effects a fit would need, the fit's own `P_t0`
/// is a compromise between the readings before and after; either way the readings'
/// value is not what the fit finds.
fn p_t0_fitted(model: &ModelFile, logs: &[ActuatorLog]) -> Result<ModelFile> {
    let set = ActuatorLog::evaluate(model, logs)?;
    let (sf, sp) = (set.force_noise, set.pressure_noise);
    let scored_p = sp.is_finite() && sp > 0.0;
    let mut out = model.clone();
    for log in logs {
        if per_log(&model.nuisance, &log.path, "P_t0").is_some() {
            continue;
        }
        let one = std::slice::from_ref(log);
        let mut m = model.clone();
        let weighted = |g: f64| -> Result<Vec<f64>> {
            set_nuisance(&mut m, &log.path, "P_t0", g, "kPa");
            let e = ActuatorLog::evaluate(&m, one)?;
            let mut r: Vec<f64> = e.force_residual.iter().map(|x| x / sf).collect();
            if scored_p {
                r.extend(e.pressure_residual.iter().map(|x| x / sp));
            }
            Ok(r)
        };
        let g0 = predict_actuator(model, one)?[0].p_t0_gauge / KPA;
        let g = gauss_newton_1d(g0, P_T0_STEPS, weighted)?;
        set_nuisance(&mut out, &log.path, "P_t0", g, "kPa");
    }
    Ok(out)
}
