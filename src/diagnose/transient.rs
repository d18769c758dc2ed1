//! Diagnosis of valve-step transient models; held-out halves are whole files.

use super::by_file::{set_nuisance, FileLogs, FileSubject};
use super::evidence::var;
use super::subject::{Evaluation, Variable};
use crate::dataset::{Kind, TransientLog};
use crate::fit::transient::{fit_transient, predict_transient};
use crate::fit::FitOptions;
use crate::modelfile::per_log::per_log;
use crate::modelfile::ModelFile;
use crate::segment::valve::valve_edge;
use crate::stats;
use crate::units::{KPA, MS};
use crate::Result;

/// Transient logs, whole and split by file into two halves.
pub type TransientSubject = FileSubject<TransientLog>;

impl FileLogs for TransientLog {
    const KIND: Kind = Kind::Transient;

    fn fit(logs: &[Self], rig: &crate::rig::Rig, opts: &FitOptions) -> Result<ModelFile> {
        Ok(fit_transient(logs, rig, opts)?.model_file)
    }

    fn evaluate(model: &ModelFile, logs: &[Self]) -> Result<Evaluation> {
        let preds = predict_transient(model, logs)?;
        let mut e = Evaluation {
            pressure_noise: f64::NAN,
            ..Default::default()
        };
        let (mut since, mut p0, mut time, mut dfdt) = (vec![], vec![], vec![], vec![]);
        let mut dts = vec![];
        for (fi, (log, pr)) in logs.iter().zip(&preds).enumerate() {
            e.files.push(pr.path.display().to_string());
            let n = pr.t.len();
            for i in 0..n {
                e.push_force(pr.force_measured[i], pr.force[i]);
                let line = log.lines.get(i).copied().unwrap_or(0);
                e.push_place(pr.t[i], fi, line, pr.regime[i]);
                since.push(pr.t[i] - pr.t_c);
                p0.push(pr.p_t0_gauge / KPA);
                time.push(pr.t[i]);
                let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                dfdt.push(if pr.t[b] > pr.t[a] {
                    (pr.force[b] - pr.force[a]) / (pr.t[b] - pr.t[a])
                } else {
                    0.0
                });
            }
            dts.extend(pr.t.windows(2).map(|w| w[1] - w[0]));
            e.physical.extend_from_slice(&pr.physical);
        }
        e.force_noise = stats::pooled_noise_floor(logs.iter().map(|l| l.force.as_slice()));
        e.dt = stats::median(&dts);
        e.single_speed = false;
        e.variables = vec![
            Variable::new(var::SINCE_EDGE, since),
            Variable::new(var::P0_LOG, p0),
            Variable::new(var::TIME, time),
            Variable::new(var::DFDT, dfdt),
        ];
        Ok(e)
    }

    /// Each held-out log's command instant fitted ([`t_c_fitted`]).
    fn held_out_model(model: &ModelFile, logs: &[Self]) -> Result<ModelFile> {
        t_c_fitted(model, logs)
    }
}

/// Golden-section steps per log in [`t_c_fitted`]: the bracket shrinks by 0.618 a step,
/// to `5e-7` of the sample interval after 30.
const T_C_STEPS: usize = 30;

/// `model` with the command instant `t_c` of each log of `logs` it does not list fitted to
/// that log, every other value held, as the fit fits it: within the sample interval in
/// which `Valve` steps ([`valve_edge`]), minimising the log's `sum r_F^2` by golden
/// section. The model's own default for an unlisted log is the middle of the interval;
/// on a 10 kHz log that is up to 0.05 ms from the instant, which on a rise of a few
/// thousand N/s is a few noise floors.
fn t_c_fitted(model: &ModelFile, logs: &[TransientLog]) -> Result<ModelFile> {
    let mut out = model.clone();
    for log in logs {
        if per_log(&model.nuisance, &log.path, "t_c").is_some() {
            continue;
        }
        let edge = valve_edge(&log.t, &log.valve, &log.lines, &log.path)?;
        let one = std::slice::from_ref(log);
        let mut m = model.clone();
        let mut cost = |t: f64| -> Result<f64> {
            set_nuisance(&mut m, &log.path, "t_c", t / MS, "ms");
            let e = TransientLog::evaluate(&m, one)?;
            Ok(e.force_residual.iter().map(|r| r * r).sum())
        };
        let golden = 0.5 * (5f64.sqrt() - 1.0);
        let (mut a, mut b) = (edge.t_before, edge.t_after);
        let (mut x1, mut x2) = (b - golden * (b - a), a + golden * (b - a));
        let (mut c1, mut c2) = (cost(x1)?, cost(x2)?);
        for _ in 0..T_C_STEPS {
            if c1 <= c2 {
                (b, x2, c2) = (x2, x1, c1);
                x1 = b - golden * (b - a);
                c1 = cost(x1)?;
            } else {
                (a, x1, c1) = (x1, x2, c2);
                x2 = a + golden * (b - a);
                c2 = cost(x2)?;
            }
        }
        let t = if c1 <= c2 { x1 } else { x2 };
        set_nuisance(&mut out, &log.path, "t_c", t / MS, "ms");
    }
    Ok(out)
}
