//! Diagnosis of valve-step transient models; held-out halves are whole files.

use super::actuator::split;
use super::evidence::var;
use super::subject::{subtract, Evaluation, Part, Subject, Variable};
use crate::dataset::{Kind, TransientLog};
use crate::fit::transient::{fit_transient, predict_transient, TransientOptions};
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::stats;
use crate::units::KPA;
use crate::Result;

/// Transient logs, whole and split by file into two halves.
pub struct TransientSubject {
    rig: Rig,
    logs: Vec<TransientLog>,
    solver: crate::fit::Solver,
}

impl TransientSubject {
    /// The subject over these logs.
    pub fn new(logs: Vec<TransientLog>, rig: Rig) -> TransientSubject {
        TransientSubject {
            rig,
            logs,
            solver: crate::fit::Solver::default(),
        }
    }

    /// Fit the candidates with this least-squares solver (default [`crate::fit::Solver::Lm`]).
    pub fn with_solver(mut self, solver: crate::fit::Solver) -> Self {
        self.solver = solver;
        self
    }
}

impl Subject for TransientSubject {
    fn kind(&self) -> Kind {
        Kind::Transient
    }

    fn fit(&self, effects: &[Effect], start: &ModelFile, part: Part) -> Result<ModelFile> {
        let opts = TransientOptions {
            effects: effects.to_vec(),
            start: Some(crate::fit::Start::with_nuisance(start, None)),
            solver: self.solver,
            ..Default::default()
        };
        Ok(fit_transient(&split(&self.logs, part), &self.rig, &opts)?.model_file)
    }

    fn evaluate(&self, model: &ModelFile, part: Part) -> Result<Evaluation> {
        let logs = split(&self.logs, part);
        let preds = predict_transient(model, &logs)?;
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
                e.force.push(pr.force_measured[i]);
                e.force_model.push(pr.force[i]);
                e.force_residual.push(pr.force_measured[i] - pr.force[i]);
                e.time.push(pr.t[i]);
                e.file.push(fi);
                e.line.push(log.lines.get(i).copied().unwrap_or(0));
                e.push_regime(pr.regime[i]);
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

    fn can_hold_out(&self) -> bool {
        self.logs.len() >= 4
    }

    fn adjusted(
        &self,
        part: Part,
        offsets: &[f64],
        _pressure_kpa: &[f64],
    ) -> Box<dyn Subject + '_> {
        // the transient scores no tank pressure: a pressure term has nothing to act on
        let logs = subtract(
            split(&self.logs, part),
            offsets,
            1.0,
            |l: &mut TransientLog| &mut l.force,
        );
        Box::new(TransientSubject {
            rig: self.rig.clone(),
            logs,
            solver: self.solver,
        })
    }
}
