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
