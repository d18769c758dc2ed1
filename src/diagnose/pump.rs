//! Diagnosis of pump models: refit with candidate effects and evaluate, the held-out
//! halves made of whole blocks of strokes (each block its own log, its tank pressure
//! started from its first readings).

use super::signature::terms::extra;
use super::subject::{subtract, Evaluation, Part, QuasiStatic, Subject, Variable};
use crate::dataset::{Kind, PumpLog};
use crate::fit::pump::{fit_pump, predict_segmented, PumpFitOptions, PumpModelKind, Start};
use crate::model::pump::evaluate::{boyle_params, stagewise_params};
use crate::model::pump::{BoyleParams, Geometry, Regime};
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::segment::strokes;
use crate::stats;
use crate::units::{KPA, MM};
use crate::{Error, Result};

/// Pump logs, whole and cut into alternating blocks of strokes.
pub struct PumpSubject {
    rig: Rig,
    logs: Vec<PumpLog>,
    train: Vec<PumpLog>,
    test: Vec<PumpLog>,
    solver: crate::fit::Solver,
}

fn slice(log: &PumpLog, a: usize, b: usize, tag: &str) -> PumpLog {
    let mut path = log.path.clone().into_os_string();
    path.push(format!("#{tag}"));
    PumpLog {
        path: path.into(),
        t: log.t[a..b].to_vec(),
        d: log.d[a..b].to_vec(),
        force: log.force[a..b].to_vec(),
        p_tank: log.p_tank[a..b].to_vec(),
        lines: log
            .lines
            .get(a..b)
            .map(<[usize]>::to_vec)
            .unwrap_or_default(),
        excluded: log.excluded.clone(),
    }
}

impl PumpSubject {
    /// Prepare the logs: find their strokes and cut them into blocks for the held-out check.
    pub fn new(logs: Vec<PumpLog>, rig: Rig) -> PumpSubject {
        let (mut train, mut test) = (vec![], vec![]);
        for log in &logs {
            let m = strokes::motion(&log.t, &log.d);
            let travel = 0.2 * (rig.pump_initial_length - rig.pump_l2).max(5.0 * MM);
            let st = strokes::strokes(&log.d, &m, travel);
            if st.len() < 4 {
                continue;
            }
            // Blocks of whole strokes, cut in the rest between strokes, at least four per log.
            let per = (st.len() / 6).max(1);
            let mut cuts = vec![0usize];
            for (k, s) in st.iter().enumerate().skip(per).step_by(per) {
                let prev_end = st[k - 1].end.min(s.start);
                cuts.push((prev_end + s.start) / 2);
            }
            cuts.push(log.t.len());
            cuts.dedup();
            for (j, w) in cuts.windows(2).enumerate() {
                if w[1] - w[0] < 20 {
                    continue;
                }
                let part = slice(log, w[0], w[1], &format!("block{j}"));
                if j % 2 == 0 {
                    train.push(part);
                } else {
                    test.push(part);
                }
            }
        }
        PumpSubject {
            rig,
            logs,
            train,
            test,
            solver: crate::fit::Solver::default_for(Kind::Pump),
        }
    }

    /// Fit the candidates with this least-squares solver (default [`crate::fit::Solver::Lm`]).
    pub fn with_solver(mut self, solver: crate::fit::Solver) -> Self {
        self.solver = solver;
        self
    }

    fn logs(&self, part: Part) -> &[PumpLog] {
        match part {
            Part::All => &self.logs,
            Part::Train => &self.train,
            Part::Test => &self.test,
        }
    }
}

impl Subject for PumpSubject {
    fn kind(&self) -> Kind {
        Kind::Pump
    }

    fn fit(&self, effects: &[Effect], start: &ModelFile, part: Part) -> Result<ModelFile> {
        let model = PumpModelKind::from_name(&start.model).ok_or_else(|| {
            Error::Data(format!(
                "pump model `{}` is not one this sysid fits",
                start.model
            ))
        })?;
        let opts = PumpFitOptions {
            model,
            effects: effects.to_vec(),
            start: Some(Start::from_model_file(start, None)),
            solver: self.solver,
            ..Default::default()
        };
        Ok(fit_pump(self.logs(part), &self.rig, &opts)?.to_model_file_unhashed())
    }

    fn evaluate(&self, model: &ModelFile, part: Part) -> Result<Evaluation> {
        let logs = self.logs(part);
        let (segmented, preds) = predict_segmented(model, logs)?;
        let mut e = Evaluation {
            dt: f64::NAN,
            pressure_noise: f64::NAN,
            ..Default::default()
        };
        let mut q = QuasiStatic::default();
        let mut dts = vec![];
        let chamber = Chamber::of(model)?;
        let (mut p_c, mut area) = (vec![], vec![]);
        for (fi, ((log, pr), seg)) in logs.iter().zip(&preds).zip(&segmented).enumerate() {
            let m = &seg.motion;
            e.files.push(log.path.display().to_string());
            for i in 0..log.t.len() {
                let (pc, a) = chamber.at(log.d[i], pr.force[i], m.dir[i], m.speed[i], pr.regime[i]);
                p_c.push(pc / KPA);
                area.push(a / (MM * MM));
            }
            for i in 0..log.t.len() {
                e.push_force(log.force[i], pr.force[i]);
                e.pressure_residual
                    .push((log.p_tank[i] - pr.p_tank[i]) / KPA);
                let line = log.lines.get(i).copied().unwrap_or(0);
                e.push_place(log.t[i], fi, line, pr.regime[i].name());
                q.push(
                    f64::from(m.dir[i]),
                    m.speed[i] / MM,
                    log.d[i] / MM,
                    log.p_tank[i] / KPA,
                    log.t[i],
                );
            }
            e.physical.extend_from_slice(&pr.physical);
            dts.extend(log.t.windows(2).map(|w| w[1] - w[0]));
        }
        e.force_noise = stats::pooled_noise_floor(logs.iter().map(|l| l.force.as_slice()));
        e.pressure_noise =
            stats::pooled_noise_floor(logs.iter().map(|l| l.p_tank.as_slice())) / KPA;
        e.dt = stats::median(&dts);
        e.single_speed = single_speed(logs);
        e.variables = q.variables([
            Variable::new(extra::P_C, p_c),
            Variable::new(extra::AREA, area),
        ]);
        Ok(e)
    }

    fn can_hold_out(&self) -> bool {
        self.train.len() >= 2 && self.test.len() >= 2
    }

    fn adjusted(&self, part: Part, offsets: &[f64], pressure_kpa: &[f64]) -> Box<dyn Subject + '_> {
        let logs = subtract(self.logs(part).to_vec(), offsets, 1.0, |l: &mut PumpLog| {
            &mut l.force
        });
        let logs = subtract(logs, pressure_kpa, KPA, |l: &mut PumpLog| &mut l.p_tank);
        Box::new(PumpSubject {
            rig: self.rig.clone(),
            logs,
            train: vec![],
            test: vec![],
            solver: self.solver,
        })
    }
}

/// How the modelled chamber gauge pressure is read back from a pump model's force.
enum Chamber {
    /// PHYSICS.md section 3: `F = (P - P0) A(d) + F_c sgn + c_v v`, solved for `P - P0`
    Boyle(BoyleParams),
    /// the stagewise fit has no gas state: its compression force over the area, an
    /// approximation that includes the friction it absorbed; 0 while extending
    Stagewise(Geometry),
}

impl Chamber {
    fn of(model: &ModelFile) -> Result<Chamber> {
        Ok(match PumpModelKind::from_name(&model.model) {
            Some(PumpModelKind::Stagewise) => Chamber::Stagewise(stagewise_params(model)?.geometry),
            _ => Chamber::Boyle(boyle_params(model)?),
        })
    }

    /// Chamber gauge pressure (Pa) and piston area (m^2) at one sample: length `d` m,
    /// modelled force N, direction and speed (m/s, compressing positive) of the motion.
    fn at(&self, d: f64, force: f64, dir: i8, speed: f64, regime: Regime) -> (f64, f64) {
        match self {
            Chamber::Boyle(b) => {
                let a = b.geometry.area(d);
                let fr = b.f_c * f64::from(dir) + b.c_v * speed;
                ((force - fr) / a, a)
            }
            Chamber::Stagewise(g) => {
                let a = g.area(d);
                let p = if regime == Regime::Extension {
                    0.0
                } else {
                    force / a
                };
                (p, a)
            }
        }
    }
}

/// Whether every stroke of every log runs at about one speed (within 15 %).
fn single_speed(logs: &[PumpLog]) -> bool {
    let mut v = vec![];
    for log in logs {
        let m = strokes::motion(&log.t, &log.d);
        let st = strokes::strokes(&log.d, &m, 5.0 * MM);
        v.extend(st.iter().map(|s| s.speed.abs()).filter(|s| *s > 0.0));
    }
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    v.is_empty() || hi <= 1.15 * lo
}
