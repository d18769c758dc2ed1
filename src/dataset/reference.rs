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

/// The upper median of a slice's finite values (NaN for none), as
/// [`crate::stats::upper_median`] takes it.
fn median(v: &[f64]) -> f64 {
    crate::stats::upper_median(v.len(), |i| v[i]).unwrap_or(f64::NAN)
}

/// What one log says about its pressure reference: its first logged value and the gauge
/// pressure its force implies where it also logs one (Pa, as read under the rig).
struct Evidence<'a> {
    log: &'a Path,
    first: f64,
    implied: f64,
    logged: f64,
    /// how far (Pa) the logged value may lie below the implied one before it is read as
    /// the other reference: where the force carries terms of its own (the pump's cracking
    /// and friction)
    slack: f64,
}

impl<'a> Evidence<'a> {
    /// The evidence of a log whose force carries nothing but the gauge pressure.
    fn of(log: &'a Path, p_tank: &[f64], implied: f64, logged: f64) -> Evidence<'a> {
        Evidence {
            log,
            first: p_tank.first().copied().unwrap_or(f64::NAN),
            implied,
            logged,
            slack: 0.0,
        }
    }
}

/// An error when the log disagrees with its force by more than half the ambient, in the
/// direction of the other reference.
fn mismatch(rig_path: &Path, rig: &Rig, e: Evidence<'_>) -> Result<()> {
    let gap = e.logged - e.implied;
    let said = match rig.pressure_reference {
        PressureReference::Gauge => "gauge",
        PressureReference::Absolute => "absolute",
    };
    // the values as the file writes them, kPa
    let as_written = |p: f64| match rig.pressure_reference {
        PressureReference::Gauge => p / KPA,
        PressureReference::Absolute => (p + rig.p0) / KPA,
    };
    let (is, fix) = if gap > 0.5 * rig.p0 {
        ("absolute", "reference = \"absolute\"")
    } else if gap < -0.5 * rig.p0 - e.slack {
        ("gauge", "reference = \"gauge\"")
    } else {
        return Ok(());
    };
    if is == said {
        return Ok(());
    }
    Err(Error::Rig {
        path: rig_path.to_path_buf(),
        message: format!(
            "[pressure] reference = \"{said}\", but {} logs a tank pressure that starts at {:.1} kPa and reads {:.1} kPa where its force says {:.1} kPa gauge: a {said} log cannot read so; the log is {is}. Set [pressure] {fix} (and [ambient] pressure_kpa, now {:.3} kPa)",
            e.log.display(),
            as_written(e.first),
            as_written(e.logged),
            e.implied / KPA,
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
    // the last few samples of the hold after the opening, before the tester moves: the
    // readings settled there, a lagging transducer's too (sensor-lag)
    let d0 = log.d.get(edge).copied().unwrap_or(f64::NAN);
    let moves = (edge..log.t.len())
        .find(|&i| !((log.d[i] - d0).abs() <= 0.05 * crate::units::MM))
        .unwrap_or(log.t.len());
    let b = moves.max((edge + 7).min(log.t.len()));
    let (a, b) = ((edge + 2).max(b.saturating_sub(5)).min(log.t.len()), b);
    if b <= a {
        return Ok(());
    }
    let implied = median(&log.force[a..b]) / area;
    let logged = median(&log.p_tank[a..b]);
    let e = Evidence::of(&log.path, &log.p_tank, implied, logged);
    mismatch(rig_path, rig, e)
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
    let e = Evidence::of(&log.path, &log.p_tank, implied, logged);
    mismatch(rig_path, rig, e)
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
    let mut finite: Vec<f64> = log
        .p_tank
        .iter()
        .copied()
        .filter(|p| p.is_finite())
        .collect();
    // that order statistic alone: no sort of the whole channel
    let logged = match finite.len() {
        0 => f64::NAN,
        n => {
            *finite
                .select_nth_unstable_by(top.min(n - 1), f64::total_cmp)
                .1
        }
    };
    let implied = f_max / area2;
    let first = log.p_tank[0];
    let slack = 0.4 * rig.p0;
    let e = Evidence {
        log: &log.path,
        first,
        implied,
        logged,
        slack,
    };
    mismatch(rig_path, rig, e)
}
