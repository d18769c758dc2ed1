//! Logs made ready for the pump fits: motion, strokes, starting pressures, checks.

use crate::dataset::PumpLog;
use crate::model::pump::Geometry;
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
    /// initial chamber gauge pressure, Pa: 0 for a log that starts at rest at the top;
    /// for one cut from inside a stroke, the first forces over the area (friction ignored)
    pub p_ch0: f64,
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
    // A log cut from inside a stroke starts with gas above ambient in the chamber.
    let f0 = stats::median(&log.force[..3]);
    let sigma_f = floors.force;
    let nominal = Geometry::nominal(rig);
    let p_ch0 = if motion.dir[0] != 0 && f0 > 5.0 * sigma_f {
        f0 / nominal.area(log.d[0])
    } else {
        0.0
    };
    Ok(Prepared {
        path: log.path.clone(),
        t: &log.t,
        d: &log.d,
        force: &log.force,
        p_tank: &log.p_tank,
        motion,
        strokes: st,
        p_t0,
        p_ch0,
        floors,
    })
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
