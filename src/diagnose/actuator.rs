//! Diagnosis of quasi-static actuator models; held-out halves are whole files.

use super::by_file::{fit_by, FileLogs, FileSubject};
use super::evidence::var;
use super::signature::terms::extra;
use super::subject::{subtract, Evaluation, QuasiStatic, Variable};
use crate::dataset::{ActuatorLog, Kind};
use crate::fit::actuator::{fit_actuator, predict_actuator, ActuatorOptions};
use crate::modelfile::ModelFile;
use crate::stats;
use crate::units::{KPA, MM};
use crate::Result;

/// Actuator logs, whole and split by file into two halves.
pub type ActuatorSubject = FileSubject<ActuatorLog>;

impl FileLogs for ActuatorLog {
    fit_by!(Kind::Actuator, ActuatorOptions, fit_actuator);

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

    fn adjusted(logs: Vec<Self>, offsets: &[f64], pressure_kpa: &[f64]) -> Vec<Self> {
        let logs = subtract(logs, offsets, 1.0, |l: &mut ActuatorLog| &mut l.force);
        subtract(logs, pressure_kpa, KPA, |l: &mut ActuatorLog| &mut l.p_tank)
    }
}
