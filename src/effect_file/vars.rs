//! The physical variables of [`super::formula::VARIABLES`], sample by sample, from a
//! prepared log and its model's prediction.

use super::formula::Vars;
use crate::segment::strokes::Stroke;
use crate::units::{KPA, MM};

/// The stroke each of `n` samples belongs to: 0 up to the second stroke's start, then 1, ...
pub fn stroke_index(strokes: &[Stroke], n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n];
    for (k, s) in strokes.iter().enumerate().skip(1) {
        for x in out.iter_mut().skip(s.start) {
            *x = k as f64;
        }
    }
    out
}

/// One sample's variables from SI values: `d` m, `v` = dd/dt m/s, pressures gauge Pa,
/// `t` s, the stroke index, `A` m^2 (converted to mm, mm/s, kPa, mm^2).
pub fn sample(d: f64, v: f64, p_c: f64, p_t: f64, t: f64, stroke: f64, a: f64) -> Vars {
    [
        d / MM,
        v / MM,
        p_c / KPA,
        p_t / KPA,
        t,
        stroke,
        a / (MM * MM),
    ]
}

/// Which of [`super::formula::VARIABLES`] a valve-step transient log gives a user
/// effect's `force` term, in that order: `d` (the held displacement), `v` (0: the tester
/// holds the actuator), `P_t` (the log's tank pressure before the valve edge), `t` and
/// `A`; not `P_c` (the transient models the force's response, not the chamber's
/// pressure) nor `stroke` (a log is one step, not strokes).
pub const TRANSIENT: [bool; 7] = [true, true, false, true, true, false, true];

/// The first variable `used` names (by [`super::formula::VARIABLES`] index) that a log of
/// `kind` does not give a user effect, if any (only the transient leaves some out,
/// [`TRANSIENT`]).
pub fn unavailable(
    kind: crate::dataset::Kind,
    used: impl Fn(&str) -> bool,
) -> Option<&'static str> {
    if kind != crate::dataset::Kind::Transient {
        return None;
    }
    super::formula::VARIABLES
        .iter()
        .zip(TRANSIENT)
        .find(|(name, ok)| !ok && used(name))
        .map(|(name, _)| *name)
}

/// One sample of a transient log, from SI values: the held displacement `d_hold` m, the
/// tank gauge pressure before the valve edge `p_t0` Pa (NaN when the log has none), `t`
/// s and the piston area `a` m^2; `v = 0`, and NaN for the variables the transient does
/// not give ([`TRANSIENT`]).
pub fn transient_sample(d_hold: f64, p_t0: f64, t: f64, a: f64) -> Vars {
    let mut x = sample(d_hold, 0.0, 0.0, p_t0, t, 0.0, a);
    for (v, ok) in x.iter_mut().zip(TRANSIENT) {
        if !ok {
            *v = f64::NAN;
        }
    }
    x
}
