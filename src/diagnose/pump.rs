//! Diagnosis of pump models: refit with candidate effects and evaluate, the held-out
//! halves made of whole blocks of strokes (each block its own log: its chamber started
//! from the physics as a log's is, its initial tank pressure fitted with the model held).

use super::signature::terms::extra;
use super::subject::{Evaluation, Part, QuasiStatic, Subject, Variable};
use crate::dataset::{Kind, PumpLog};
use crate::fit::pump::{fit_pump, predict_segmented, PumpModelKind, Start};
use crate::fit::FitOptions;
use crate::model::pump::evaluate::{boyle_params, stagewise_params};
use crate::model::pump::{BoyleParams, Geometry, Regime};
use crate::model::Effect;
use crate::modelfile::ModelFile;
use crate::rig::Rig;
use crate::segment::strokes;
use crate::stats;
use crate::units::{KPA, MM};
use crate::{Error, Result};

/// The fewest samples of rest between two strokes that a held-out block is cut in: its
/// middle then stands clear of both corners by more than the motion's slope window
/// (three samples either side), so the block's own motion reads its first samples at
/// rest.
const BLOCK_REST: usize = 8;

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
        // the signatures, outliers and blocks read every row's pressure: a row whose
        // pressure is missing is left out whole here
        let logs: Vec<PumpLog> = logs.into_iter().map(PumpLog::whole_rows).collect();
        let (mut train, mut test) = (vec![], vec![]);
        for log in &logs {
            let m = strokes::motion(&log.t, &log.d);
            let travel = 0.2 * (rig.pump_initial_length - rig.pump_l2).max(5.0 * MM);
            let st = strokes::strokes(&log.d, &m, travel);
            if st.len() < 4 {
                continue;
            }
            // Blocks of whole strokes, at least four per log, cut in the rest between
            // strokes, or where the tester reverses without one, halfway up the extension
            // before (a cut at the reversal put the sample on its corner, at rest, first
            // in its block, where the block alone reads it as moving: -F_c on that
            // sample, 1.15x the floor with seal friction of 1.5 N).
            let per = (st.len() / 6).max(1);
            let mut cuts = vec![0usize];
            for (k, s) in st.iter().enumerate().skip(per).step_by(per) {
                let prev = &st[k - 1];
                let prev_end = prev.end.min(s.start);
                cuts.push(if s.start >= prev_end + BLOCK_REST {
                    (prev_end + s.start) / 2
                } else {
                    (prev.turn + prev_end) / 2
                });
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
        let opts = FitOptions {
            pump_model: model,
            effects: effects.to_vec(),
            start: Some(Start::from_model_file(start, None)),
            solver: self.solver,
            user: crate::fit::user_terms::UserTerms::of_model_file(start)?,
            ..Default::default()
        };
        let mut m = fit_pump(self.logs(part), &self.rig, &opts)?.to_model_file_unhashed();
        opts.user.store(&mut m);
        Ok(m)
    }

    fn evaluate(&self, model: &ModelFile, part: Part) -> Result<Evaluation> {
        let logs = self.logs(part);
        let held;
        let model = match part {
            Part::Test => {
                held = p_t0_fitted(model, logs)?;
                &held
            }
            Part::All | Part::Train => model,
        };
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
}

/// Gauss-Newton steps at most per block in [`p_t0_fitted`] (the readings are nearly
/// affine in `P_t0`: one step lands, the next confirms it).
const P_T0_STEPS: usize = 8;

/// A boyle `model` with the initial tank pressure `P_t0` (kPa gauge) of each of `logs` it
/// does not list fitted to that log, every other value held, as the fit fits its own
/// logs' (PHYSICS.md section 3: the pump only adds gas, so a start that is off persists
/// through the whole log): Gauss-Newton on `chi^2(P_t0) = sum (r_F / sigma_F)^2 + sum
/// (r_P / sigma_P)^2` with the noise floors of the whole of `logs` and a forward
/// difference, from the first readings less the model's pressure offset (what
/// [`predict_segmented`] takes for an unlisted log). Each block is segmented once. A
/// held-out block starts mid-log; its first readings' median is off by about half the
/// pressure's noise, held through the block.
fn p_t0_fitted(model: &ModelFile, logs: &[PumpLog]) -> Result<ModelFile> {
    use super::by_file::{gauss_newton_1d, set_nuisance};
    use crate::fit::pump::{predict_prepared, prepare_logs};
    use crate::modelfile::per_log::per_log;
    if PumpModelKind::from_name(&model.model) != Some(PumpModelKind::Boyle) {
        return Ok(model.clone());
    }
    let rig = model
        .rig
        .check(std::path::Path::new("rig.toml (in the model file)"))?;
    let sf = stats::pooled_noise_floor(logs.iter().map(|l| l.force.as_slice()));
    let sp = stats::pooled_noise_floor(logs.iter().map(|l| l.p_tank.as_slice()));
    if !(sf > 0.0 && sp > 0.0) {
        return Ok(model.clone());
    }
    let p_off = crate::model::offset::SensorOffset::of_model_file(model).pressure;
    let mut out = model.clone();
    for log in logs {
        if per_log(&model.nuisance, &log.path, "P_t0").is_some() {
            continue;
        }
        let prepared = prepare_logs(std::slice::from_ref(log), &rig)?;
        let mut m = model.clone();
        let weighted = |g: f64| -> Result<Vec<f64>> {
            set_nuisance(&mut m, &log.path, "P_t0", g, "kPa");
            let pr = predict_prepared(&m, &prepared, &rig)?.swap_remove(0);
            let rf = pr.force.iter().zip(&log.force).map(|(a, b)| (a - b) / sf);
            let rp = pr.p_tank.iter().zip(&log.p_tank).map(|(a, b)| (a - b) / sp);
            Ok(rf.chain(rp).collect())
        };
        let g0 = (prepared[0].p_t0 - p_off) / KPA;
        let g = gauss_newton_1d(g0, P_T0_STEPS, weighted)?;
        set_nuisance(&mut out, &log.path, "P_t0", g, "kPa");
    }
    Ok(out)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{simulate, PumpPlan, SynthConfig};

    /// A held-out block reads its first and last samples as the whole log reads them:
    /// where the tester rests at the top between strokes the block is cut in the rest,
    /// where it reverses at once halfway up the extension before, never on the corner
    /// (a sample there is at rest, yet first in its block it reads as moving, and the
    /// model charges it the seal friction).
    #[test]
    fn blocks_begin_and_end_where_their_motion_reads_as_the_logs() {
        for dwell_top_s in [0.0, 0.5] {
            let mut cfg = SynthConfig {
                seed: 3,
                kinds: vec![Kind::Pump],
                ..SynthConfig::default()
            };
            cfg.pump = PumpPlan {
                sample_hz: 20.0,
                dwell_top_s,
                ..cfg.pump
            };
            let rig = Rig::default();
            let sim = simulate(&cfg).unwrap();
            let logs: Vec<PumpLog> = sim.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect();
            let s = PumpSubject::new(logs.clone(), rig);
            let whole: Vec<_> = logs.iter().map(|l| strokes::motion(&l.t, &l.d)).collect();
            let mut blocks = 0;
            for b in s.train.iter().chain(&s.test) {
                let name = b.path.to_string_lossy();
                let j = logs
                    .iter()
                    .position(|l| name.starts_with(&*l.path.to_string_lossy()))
                    .unwrap();
                let at = logs[j].t.iter().position(|&t| t == b.t[0]).unwrap();
                let own = strokes::motion(&b.t, &b.d);
                let n = b.t.len();
                for i in [0, 1, 2, n - 3, n - 2, n - 1] {
                    assert_eq!(
                        own.dir[i],
                        whole[j].dir[at + i],
                        "top dwell {dwell_top_s} s, {name}: sample {i} of {n}"
                    );
                }
                blocks += 1;
            }
            assert!(blocks >= 8, "{blocks} blocks");
        }
    }
}
