//! Is the logged tank pressure in the reference `rig.toml` says? Each kind's force pins
//! the gauge pressure independently of the pressure channel, so a log read in the wrong
//! reference is off by the ambient pressure `P0`, far more than any effect can explain.
//!
//! - actuator, at the valve opening with `d` at rest: `F = (P - P0) A_pa` (PHYSICS.md
//!   section 4; no friction at rest), against the logged tank pressure after it;
//! - transient, on the plateau: `F = A_pa (P_t0 V_t / (V_t + A_pa d) - P0)`, against the
//!   logged pressure before the edge;
//! - pump, at the deepest compression: `F >= (P_t - P0) A2` with the check valve open
//!   (section 3), against the highest logged tank pressure.
//!
//! The nominal rig's areas and volumes are within a few per cent of the truth, cracking
//! and friction add tens of kPa at most: half of `P0` separates the two references.

use super::{ActuatorLog, PumpLog, TransientLog};
use crate::rig::{PressureReference, Rig};
use crate::units::KPA;
use crate::{Error, Result};
use std::f64::consts::PI;
use std::path::Path;

/// The median of a slice (NaN for an empty one).
fn median(v: &[f64]) -> f64 {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The error for a log whose pressure channel disagrees with its force by `gap` (Pa,
/// logged minus force-implied gauge pressure); `slack` (Pa) more is allowed below zero
/// where the force carries terms of its own (the pump's cracking and friction).
fn mismatch(
    rig_path: &Path,
    rig: &Rig,
    log: &Path,
    first: f64,
    implied: f64,
    (gap, slack): (f64, f64),
) -> Option<Error> {
    let said = match rig.pressure_reference {
        PressureReference::Gauge => "gauge",
        PressureReference::Absolute => "absolute",
    };
    let logged = match rig.pressure_reference {
        PressureReference::Gauge => first,
        PressureReference::Absolute => first + rig.p0,
    };
    let (is, fix) = if gap > 0.5 * rig.p0 {
        ("absolute", "reference = \"absolute\"")
    } else if gap < -0.5 * rig.p0 - slack {
        ("gauge", "reference = \"gauge\"")
    } else {
        return None;
    };
    if is == said {
        return None;
    }
    Some(Error::Rig {
        path: rig_path.to_path_buf(),
        message: format!(
            "[pressure] reference = \"{said}\", but {} logs a tank pressure that starts at {:.1} kPa while its force says {:.1} kPa gauge: a {said} log cannot start there; the log is {is}. Set [pressure] {fix} (and [ambient] pressure_kpa, now {:.3} kPa)",
            log.display(),
            logged / KPA,
            implied / KPA,
            rig.p0 / KPA
        ),
    })
}

/// Check an actuator log: the force at rest just after the valve opens against the
/// logged tank pressure there.
pub(crate) fn check_actuator(rig_path: &Path, rig: &Rig, log: &ActuatorLog) -> Result<()> {
    let Some(edge) = log.valve.iter().position(|v| *v > 0.5) else {
        return Ok(());
    };
    let area = PI * (0.5 * rig.actuator_bore).powi(2);
    // a few samples after the opening, before the tester moves (the hold)
    let (a, b) = ((edge + 2).min(log.t.len()), (edge + 7).min(log.t.len()));
    if b <= a {
        return Ok(());
    }
    let implied = median(&log.force[a..b]) / area;
    let logged = median(&log.p_tank[a..b]);
    match mismatch(
        rig_path,
        rig,
        &log.path,
        log.p_tank[0],
        implied,
        (logged - implied, 0.0),
    ) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Check a transient log: the plateau force against the tank pressure before the edge.
pub(crate) fn check_transient(rig_path: &Path, rig: &Rig, log: &TransientLog) -> Result<()> {
    let Some(edge) = log.valve.iter().position(|v| *v > 0.5) else {
        return Ok(());
    };
    if log.p_tank.len() != log.t.len() || edge == 0 {
        return Ok(());
    }
    let n = log.force.len();
    let plateau = median(&log.force[n - (n / 10).max(1)..]);
    let area = PI * (0.5 * rig.actuator_bore).powi(2);
    let d = median(&log.d);
    let d = if d.is_finite() { d } else { 0.0 };
    // F = A (P_t0 V_t / (V_t + A d) - P0), solved for the gauge P_t0
    let v = rig.tank_volume;
    let implied = (plateau / area + rig.p0) * (v + area * d) / v - rig.p0;
    let logged = median(&log.p_tank[..edge]);
    match mismatch(
        rig_path,
        rig,
        &log.path,
        log.p_tank[0],
        implied,
        (logged - implied, 0.0),
    ) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Check a pump log: the highest compressive force over the stage-2 area bounds the tank
/// gauge pressure from above (the valve open, friction and cracking on top), and the
/// highest logged tank pressure must lie near it.
pub(crate) fn check_pump(rig_path: &Path, rig: &Rig, log: &PumpLog) -> Result<()> {
    let area2 = PI * (0.5 * rig.pump_bore2).powi(2);
    let f_max = log.force.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // a log whose pump never opened its valve against a charged tank says nothing here
    if !(f_max / area2 > 0.3 * rig.p0) {
        return Ok(());
    }
    let top = log.p_tank.len().saturating_sub(5);
    let mut sorted: Vec<f64> = log
        .p_tank
        .iter()
        .copied()
        .filter(|p| p.is_finite())
        .collect();
    sorted.sort_by(f64::total_cmp);
    let logged = sorted
        .get(top.min(sorted.len().saturating_sub(1)))
        .copied()
        .unwrap_or(f64::NAN);
    let implied = f_max / area2;
    let gap = (logged - implied, 0.4 * rig.p0);
    match mismatch(rig_path, rig, &log.path, log.p_tank[0], implied, gap) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
