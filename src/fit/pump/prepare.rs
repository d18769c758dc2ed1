//! Logs made ready for the pump fits: motion, strokes, starting pressures, checks.

use crate::dataset::PumpLog;
use crate::model::pump::chamber::ChamberStart;
use crate::rig::Rig;
use crate::segment::strokes::{self, Motion, Stroke};
use crate::stats;
use crate::units::{KPA, MM};
use crate::{Error, Result};
use std::path::PathBuf;

/// A pump log with its motion and strokes. The columns are the log's own, borrowed: a
/// fit holds no second copy of them.
#[derive(Debug, Clone)]
pub struct Prepared<'l> {
    /// the file
    pub path: PathBuf,
    /// time, s
    pub t: &'l [f64],
    /// pump length, m
    pub d: &'l [f64],
    /// force, compressive positive, N
    pub force: &'l [f64],
    /// tank pressure, gauge, Pa
    pub p_tank: &'l [f64],
    /// direction, speed, reversals
    pub motion: Motion,
    /// the strokes
    pub strokes: Vec<Stroke>,
    /// initial tank pressure from the first readings, gauge, Pa
    pub p_t0: f64,
    /// where the chamber's gas starts ([`chamber_start`]): never the force reading
    pub chamber: ChamberStart,
    /// the log's own noise floors ([`stats::noise_floor`], found once): force N, tank
    /// pressure Pa, pump length m
    pub floors: LogFloors,
}

/// One log's noise floors, [`stats::noise_floor`] of each channel (NaN where a channel
/// is too short to tell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogFloors {
    /// force, N
    pub force: f64,
    /// tank pressure, Pa
    pub p_tank: f64,
    /// pump length, m
    pub d: f64,
}

/// One stroke's figures, as model files and reports show them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StrokeInfo {
    /// the file
    pub file: String,
    /// stroke number in the file, from 0
    pub index: usize,
    /// time the compression starts, s
    pub t_start_s: f64,
    /// tank pressure at the start (logged), kPa gauge
    pub p_start_kpa: f64,
    /// knee d_C measured from the force (where F reaches P_t,gauge A(d)), mm
    pub knee_measured_mm: Option<f64>,
    /// knee d_C the model predicts, mm
    pub knee_predicted_mm: Option<f64>,
    /// RMS force residual over the stroke, N
    pub rmse_force_n: f64,
}

/// Median of the first readings of a signal (up to 5).
pub fn first_readings(p: &[f64]) -> f64 {
    stats::median(&p[..p.len().min(5)])
}

/// Rows no pump model can start from, named by file and line: time that does not
/// increase, or a pump length at or below zero (the chamber would have no volume). Both
/// are what a misplaced decimal mark or a stepped-back clock leave when `--keep-flagged`
/// keeps them.
fn check_rows(log: &PumpLog) -> Result<()> {
    let line = |i: usize| log.lines.get(i).copied().unwrap_or(i + 1);
    let hint =
        "the reader flags such rows (`sysid inspect`); fits leave them out unless --keep-flagged";
    if let Some(i) = (1..log.t.len()).find(|&i| !(log.t[i] > log.t[i - 1])) {
        return Err(Error::Row {
            path: log.path.clone(),
            line: line(i),
            message: format!(
                "time {} s does not increase from {} s on line {}: a pump model steps forward in time; {hint}",
                log.t[i],
                log.t[i - 1],
                line(i - 1)
            ),
        });
    }
    if let Some(i) = log.d.iter().position(|d| !(*d > 0.0)) {
        return Err(Error::Row {
            path: log.path.clone(),
            line: line(i),
            message: format!(
                "the pump length d = {:.3} mm is not positive (rig.toml's initial length plus Extension): the chamber would have no volume; {hint}",
                log.d[i] / MM
            ),
        });
    }
    Ok(())
}

/// Check the logs and find their strokes. Errors name the file and what is missing.
pub fn prepare<'l>(logs: &'l [PumpLog], rig: &Rig) -> Result<Vec<Prepared<'l>>> {
    if logs.is_empty() {
        return Err(Error::Data(
            "no pump logs to fit: the data set's instron/pump/ folder is empty or missing".into(),
        ));
    }
    // one log per thread: each log's checks, motion and strokes are its own
    crate::par::map(logs, |log| prepare_one(log, rig))
        .into_iter()
        .collect()
}

/// [`prepare`] of one log.
fn prepare_one<'l>(log: &'l PumpLog, rig: &Rig) -> Result<Prepared<'l>> {
    let name = log.path.display();
    let n = log.t.len();
    if log.p_tank.len() != n || log.d.len() != n || log.force.len() != n {
        return Err(Error::Data(format!(
            "{name}: a pump log needs time, displacement, force and tank pressure on every row"
        )));
    }
    if n < 20 {
        return Err(Error::Data(format!(
            "{name}: only {n} rows; a pump log needs whole strokes"
        )));
    }
    check_rows(log)?;
    let floors = LogFloors {
        force: stats::noise_floor(&log.force),
        p_tank: stats::noise_floor(&log.p_tank),
        d: stats::noise_floor(&log.d),
    };
    // every column has the log's n rows (checked above): the motion's floor of `d` is
    // this one
    let motion = strokes::motion_with_floor(&log.t, &log.d, floors.d);
    let travel = 0.2 * (rig.pump_initial_length - rig.pump_l2).max(5.0 * MM);
    let st = strokes::strokes(&log.d, &motion, travel);
    if st.is_empty() {
        return Err(Error::Data(format!(
            "{name}: no pump strokes found (no compression of at least {:.1} mm followed by an extension)",
            travel / MM
        )));
    }
    let p_t0 = first_readings(&log.p_tank);
    let sigma_p = floors.p_tank.max(0.01 * KPA);
    // The pump charges the tank during each compression: the largest gain from a
    // stroke's start to its bottom (a leaky tank may still lose pressure overall).
    let around = |i: usize| stats::median(&log.p_tank[i.saturating_sub(2)..(i + 3).min(n)]);
    let gain = st
        .iter()
        .map(|s| around(s.turn.saturating_sub(1)) - strokes::start_pressure(&log.p_tank, s))
        .fold(f64::NEG_INFINITY, f64::max);
    if !(gain > (5.0 * sigma_p).max(0.5 * KPA)) {
        return Err(Error::Data(format!(
            "{name}: the tank pressure never rises during a compression (at most {:.2} kPa over {} strokes, from {:.2} kPa): the pump is not charging the tank, or the pressure channel is not the tank's",
            gain / KPA,
            st.len(),
            p_t0 / KPA
        )));
    }
    let chamber = chamber_start(&log.d, &motion, &st, rig);
    Ok(Prepared {
        path: log.path.clone(),
        t: &log.t,
        d: &log.d,
        force: &log.force,
        p_tank: &log.p_tank,
        motion,
        strokes: st,
        p_t0,
        chamber,
        floors,
    })
}

/// Where a log's chamber gas starts (PHYSICS.md section 3, "A log that starts in
/// motion"), from the motion of its first sample, its strokes `st` and the rig:
/// - at rest: at `P0` ([`ChamberStart::AT_REST`]; a log starts at the top of a stroke);
/// - moving, where `rig.toml` gives `[pump] start_chamber_kpa`: that;
/// - compressing: the intake stroke before the log drew in `P0` at the top of the
///   stroke ([`strokes::top`]: the log's later strokes begin there; with one stroke, the
///   rig's initial length), compressed closed to the first sample
///   ([`ChamberStart::Intake`]);
/// - extending: the gas the compression before left at the bottom
///   ([`strokes::bottom`], or the log's shortest length), re-expanding
///   ([`ChamberStart::Reexpansion`]).
///
/// Never the force reading: the first forces over the area counted the seal friction as
/// gas (7.5 kPa at 1.2 N), which a cracking valve then kept through the first stroke.
pub fn chamber_start(d: &[f64], motion: &Motion, st: &[Stroke], rig: &Rig) -> ChamberStart {
    let dir = motion.dir.first().copied().unwrap_or(0);
    let top = || strokes::top(d, motion, st).unwrap_or(rig.pump_initial_length);
    match (dir, rig.pump_start_chamber) {
        (0, _) => ChamberStart::AT_REST,
        (_, Some(p)) => ChamberStart::Gauge(p),
        (1, None) => ChamberStart::Intake { d_top: top() },
        (_, None) => ChamberStart::Reexpansion {
            d_top: top(),
            d_bottom: strokes::bottom(st)
                .unwrap_or_else(|| d.iter().copied().fold(f64::INFINITY, f64::min)),
        },
    }
}

/// Noise floors of force (N) and tank pressure (Pa), from the data alone.
pub fn noise_floors(p: &[Prepared]) -> (f64, f64) {
    let f = stats::pooled_floors(p.iter().map(|x| (x.floors.force, x.force.len())));
    let pp = stats::pooled_floors(p.iter().map(|x| (x.floors.p_tank, x.p_tank.len())));
    let f = if f.is_finite() && f > 0.0 { f } else { 1e-4 };
    let pp = if pp.is_finite() && pp > 0.0 { pp } else { 1.0 };
    (f, pp)
}

/// Per-stroke figures from a prediction and the measured knees.
pub fn stroke_infos(
    p: &Prepared,
    force: &[f64],
    knees_pred: &[Option<f64>],
    area: impl Fn(f64) -> f64,
) -> Vec<StrokeInfo> {
    let sigma = p.floors.force;
    p.strokes
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let p_start = strokes::start_pressure(&p.p_tank, s);
            let knee = strokes::knee(&p.d, &p.force, s, p_start, sigma, &area);
            let r: Vec<f64> = (s.start..s.end).map(|i| force[i] - p.force[i]).collect();
            StrokeInfo {
                file: p.path.display().to_string(),
                index: k,
                t_start_s: p.t[s.start],
                p_start_kpa: p_start / KPA,
                knee_measured_mm: knee.map(|x| x / MM),
                knee_predicted_mm: knees_pred.get(k).copied().flatten().map(|x| x / MM),
                rmse_force_n: stats::rmse(&r),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Strokes 104 -> 4 -> 104 mm at 10 mm/s with rests of 0.5 s at the top, sampled at
    /// 20 Hz, logged from `t0` s on (the first compression starts at 1 s).
    fn log(t0: f64) -> (Vec<f64>, Vec<f64>) {
        (0..1000)
            .map(|i| t0 + i as f64 * 0.05)
            .map(|t| {
                let ph = (t - 1.0).rem_euclid(20.5);
                let d = if t < 1.0 || ph >= 20.0 {
                    0.104
                } else if ph < 10.0 {
                    0.104 - 0.01 * ph
                } else {
                    0.004 + 0.01 * (ph - 10.0)
                };
                (t, d)
            })
            .unzip()
    }

    /// At rest, the chamber at ambient; compressing, from the intake at the top of the
    /// log's later strokes; extending, from the bottom; moving, the rig's value where it
    /// gives one.
    #[test]
    fn a_log_that_begins_in_motion_starts_its_chamber_from_the_physics_or_the_rig() {
        let rig = Rig::default();
        let set = Rig::parse(
            "[pump]\nstart_chamber_kpa = 7\n",
            std::path::Path::new("rig.toml"),
        )
        .unwrap();
        for (t0, moving) in [(0.0, 0), (2.5, 1), (12.5, -1)] {
            let (t, d) = log(t0);
            let m = strokes::motion(&t, &d);
            assert_eq!(m.dir[0], moving, "from {t0} s");
            let st = strokes::strokes(&d, &m, 0.02);
            let start = chamber_start(&d, &m, &st, &rig);
            let near = |x: f64, want: f64| (x - want).abs() < 1e-5;
            match (moving, start) {
                (0, ChamberStart::Gauge(p)) => assert_eq!(p, 0.0),
                (1, ChamberStart::Intake { d_top }) => assert!(near(d_top, 0.104), "{d_top}"),
                (-1, ChamberStart::Reexpansion { d_top, d_bottom }) => {
                    assert!(near(d_top, 0.104) && near(d_bottom, 0.004), "{start:?}")
                }
                _ => panic!("from {t0} s: {start:?}"),
            }
            let given = chamber_start(&d, &m, &st, &set);
            let want = if moving == 0 { 0.0 } else { 7.0 * KPA };
            assert_eq!(given, ChamberStart::Gauge(want), "from {t0} s");
        }
    }
}
