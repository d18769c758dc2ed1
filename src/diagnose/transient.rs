//! Diagnosis of valve-step transient models; held-out halves are whole files.

use super::by_file::{fit_by, FileLogs, FileSubject};
use super::evidence::var;
use super::subject::{subtract, Evaluation, Variable};
use crate::dataset::{Kind, TransientLog};
use crate::fit::transient::{fit_transient, predict_transient, TransientOptions};
use crate::modelfile::ModelFile;
use crate::stats;
use crate::units::KPA;
use crate::Result;

/// Transient logs, whole and split by file into two halves.
pub type TransientSubject = FileSubject<TransientLog>;

impl FileLogs for TransientLog {
    fit_by!(Kind::Transient, TransientOptions, fit_transient);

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

    fn adjusted(logs: Vec<Self>, offsets: &[f64], _pressure_kpa: &[f64]) -> Vec<Self> {
        // the transient scores no tank pressure: a pressure term has nothing to act on
        subtract(logs, offsets, 1.0, |l: &mut TransientLog| &mut l.force)
    }
}
