//! Diagnosis of quasi-static actuator models; held-out halves are whole files.

use super::evidence::var;
use super::signature::terms::extra;
use super::subject::{subtract, Evaluation, Part, Subject, Variable};
use crate::dataset::{ActuatorLog, Kind};
use crate::fit::actuator::{fit_actuator, predict_actuator, ActuatorOptions};
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::stats;
use crate::units::{KPA, MM};
use crate::Result;

/// Actuator logs, whole and split by file into two halves.
pub struct ActuatorSubject {
    rig: Rig,
    logs: Vec<ActuatorLog>,
    solver: crate::fit::Solver,
}

impl ActuatorSubject {
    /// The subject over these logs.
    pub fn new(logs: Vec<ActuatorLog>, rig: Rig) -> ActuatorSubject {
        ActuatorSubject {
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

    fn logs(&self, part: Part) -> Vec<ActuatorLog> {
        split(&self.logs, part)
    }
}

/// Whole files, alternating: even-numbered ones train, odd-numbered ones are held out.
pub(super) fn split<T: Clone>(logs: &[T], part: Part) -> Vec<T> {
    match part {
        Part::All => logs.to_vec(),
        Part::Train => logs.iter().step_by(2).cloned().collect(),
        Part::Test => logs.iter().skip(1).step_by(2).cloned().collect(),
    }
}

impl Subject for ActuatorSubject {
    fn kind(&self) -> Kind {
        Kind::Actuator
    }

    fn fit(&self, effects: &[Effect], start: &ModelFile, part: Part) -> Result<ModelFile> {
        let opts = ActuatorOptions {
            effects: effects.to_vec(),
            start: Some(crate::fit::Start::with_nuisance(start, None)),
            solver: self.solver,
            ..Default::default()
        };
        Ok(fit_actuator(&self.logs(part), &self.rig, &opts)?.model_file)
    }

    fn evaluate(&self, model: &ModelFile, part: Part) -> Result<Evaluation> {
        let logs = self.logs(part);
        let preds = predict_actuator(model, &logs)?;
        let mut e = Evaluation::default();
        let (mut dir, mut speed, mut d, mut p, mut time, mut p0) =
            (vec![], vec![], vec![], vec![], vec![], vec![]);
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
                e.force.push(pr.force_measured[i]);
                e.force_model.push(pr.force[i]);
                e.force_residual.push(pr.force_measured[i] - pr.force[i]);
                e.pressure_residual
                    .push((pr.pressure_measured[i] - pr.pressure[i]) / KPA);
                e.time.push(log.t[i]);
                e.file.push(fi);
                e.line.push(log.lines.get(i).copied().unwrap_or(0));
                e.push_regime(if i < pr.edge { "closed" } else { &pr.regime[i] });
                dir.push(if moving { v.signum() } else { 0.0 });
                speed.push(if moving { v / MM } else { 0.0 });
                if moving {
                    speeds.push(v.abs());
                }
                d.push(log.d[i] / MM);
                p.push(pr.pressure_measured[i] / KPA);
                time.push(log.t[i]);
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
        e.variables = vec![
            Variable::new(var::DIRECTION, dir),
            Variable::new(var::SPEED, speed),
            Variable::new(var::D, d),
            Variable::new(var::PRESSURE, p),
            Variable::new(var::TIME, time),
            Variable::new(var::P0_LOG, p0),
            Variable::new(extra::P_C, p_c),
        ];
        Ok(e)
    }

    fn can_hold_out(&self) -> bool {
        self.logs.len() >= 4
    }

    fn adjusted(&self, part: Part, offsets: &[f64], pressure_kpa: &[f64]) -> Box<dyn Subject + '_> {
        let logs = subtract(self.logs(part), offsets, 1.0, |l: &mut ActuatorLog| {
            &mut l.force
        });
        let logs = subtract(logs, pressure_kpa, KPA, |l: &mut ActuatorLog| &mut l.p_tank);
        Box::new(ActuatorSubject {
            rig: self.rig.clone(),
            logs,
            solver: self.solver,
        })
    }
}
