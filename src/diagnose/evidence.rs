//! One line of evidence per effect, in plain words, from the residual of a model without it
//! (PHYSICS.md section 6, last column).

use super::residuals;
use super::subject::Evaluation;
use crate::dataset::Kind;
use crate::model::Effect;

/// Names of the variables subjects provide.
pub mod var {
    /// +1 for the motion the test is about (pump compressing, actuator extending), -1 the other way, 0 at rest
    pub const DIRECTION: &str = "direction of motion";
    /// speed with the sign of the direction, mm/s
    pub const SPEED: &str = "speed (mm/s)";
    /// pump or actuator length, mm
    pub const D: &str = "d (mm)";
    /// time since the valve edge, s (transient and actuator)
    pub const SINCE_EDGE: &str = "time since the valve edge (s)";
    /// tank pressure, kPa gauge
    pub const PRESSURE: &str = "tank pressure (kPa)";
    /// time, s
    pub const TIME: &str = "time (s)";
    /// model's force rate of change, N/s
    pub const DFDT: &str = "model force rate (N/s)";
    /// the log's initial tank pressure, kPa gauge
    pub const P0_LOG: &str = "initial tank pressure of the log (kPa)";
}

fn mean_where(r: &[f64], v: &[f64], pred: impl Fn(f64) -> bool) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for (x, y) in r.iter().zip(v) {
        if pred(*y) {
            s += x;
            n += 1;
        }
    }
    (n > 0).then(|| s / n as f64)
}

/// Least-squares slope of `r` against `x` (with an intercept).
fn slope(r: &[f64], x: &[f64]) -> f64 {
    let n = r.len().min(x.len()) as f64;
    if n < 3.0 {
        return 0.0;
    }
    let mx = x.iter().sum::<f64>() / n;
    let mr = r.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxr: f64 = x.iter().zip(r).map(|(a, b)| (a - mx) * (b - mr)).sum();
    if sxx > 0.0 {
        sxr / sxx
    } else {
        0.0
    }
}

/// The plain-words evidence for `effect` in the residual of `base`.
pub fn evidence(effect: Effect, kind: Kind, base: &Evaluation) -> String {
    let r = &base.force_residual;
    let (fwd, back) = match kind {
        Kind::Pump => ("compressing", "extending"),
        _ => ("extending", "retracting"),
    };
    match effect {
        Effect::SealFriction => match base.variable(var::DIRECTION) {
            Some(dir) => {
                let a = mean_where(r, dir, |d| d > 0.5).unwrap_or(f64::NAN);
                let b = mean_where(r, dir, |d| d < -0.5).unwrap_or(f64::NAN);
                if b.is_finite() {
                    format!("residual flips sign with the direction of motion, {a:+.2} N {fwd}, {b:+.2} N {back}: seal friction")
                } else {
                    let rest = mean_where(r, dir, |d| d.abs() < 0.5).unwrap_or(f64::NAN);
                    format!("residual is {a:+.2} N while moving and {rest:+.2} N at rest: seal friction")
                }
            }
            None => "no direction of motion in these logs".into(),
        },
        Effect::ViscousFriction => {
            match base.variable(var::SPEED) {
                Some(v) => {
                    let c = residuals::correlation(r, v);
                    format!("residual grows with speed, {:+.4} N per mm/s (r = {c:.2}): viscous friction", slope(r, v))
                }
                None => "no speed in these logs".into(),
            }
        }
        Effect::DeadVolume => match (kind, base.variable(var::D), base.variable(var::PRESSURE)) {
            (Kind::Pump, Some(d), _) => {
                let small = mean_where(r, d, |x| x < 20.0).unwrap_or(f64::NAN);
                let large = mean_where(r, d, |x| x > 60.0).unwrap_or(f64::NAN);
                format!("error grows toward small d: {small:+.2} N below 20 mm against {large:+.2} N above 60 mm: a dead volume moves the knee")
            }
            (_, Some(d), Some(p)) => {
                let near: Vec<(f64, f64)> = r
                    .iter()
                    .zip(d)
                    .zip(p)
                    .filter(|((_, d), _)| **d < 5.0)
                    .map(|((r, _), p)| (*r, *p))
                    .collect();
                let (rr, pp): (Vec<f64>, Vec<f64>) = near.into_iter().unzip();
                format!(
                    "force near d = 0 is off by {:+.3} N per kPa of tank pressure: a dead volume lowers the equalised pressure",
                    slope(&rr, &pp)
                )
            }
            _ => "no displacement in these logs".into(),
        },
        Effect::ValveCracking | Effect::Leak if !base.pressure_residual.is_empty() => {
            let pr = &base.pressure_residual;
            let t = base.variable(var::TIME).unwrap_or(&[]);
            let s = slope(pr, t) * 100.0;
            let end =
                pr.iter().rev().take(pr.len() / 10 + 1).sum::<f64>() / (pr.len() / 10 + 1) as f64;
            if effect == Effect::Leak {
                format!("logged tank pressure falls behind the model by {s:+.2} kPa per 100 s (last tenth {end:+.2} kPa): a leak")
            } else {
                let open =
                    mean_where(r, base.variable(var::D).unwrap_or(&[]), |_| true).unwrap_or(0.0);
                format!("tank gains less per stroke than Boyle predicts ({end:+.2} kPa by the end, force {open:+.2} N): check-valve cracking pressure")
            }
        }
        Effect::ValveCracking | Effect::Leak => "no tank pressure in these logs".into(),
        Effect::Polytropic => match base.variable(var::D) {
            Some(d) => {
                let c = residuals::correlation(r, &d.iter().map(|x| -x).collect::<Vec<_>>());
                format!("curvature error that grows with compression (r = {c:.2} against -d): a polytropic index above 1")
            }
            None => "no displacement in these logs".into(),
        },
        Effect::ValveDelay => match base.variable(var::DFDT) {
            Some(fd) => {
                // r ~ -tau * dF/dt  =>  tau = -sum(r f') / sum(f'^2)
                let num: f64 = r.iter().zip(fd).map(|(a, b)| a * b).sum();
                let den: f64 = fd.iter().map(|b| b * b).sum();
                let tau = if den > 0.0 { -num / den } else { 0.0 };
                format!("residual follows -{:.1} ms x dF/dt around the edge: the model leads the data, a valve delay", tau * 1e3)
            }
            None => "no valve edge in these logs".into(),
        },
        Effect::PressureDependence => match base.variable(var::P0_LOG) {
            Some(p) => {
                let a = r.iter().map(|x| x.abs()).collect::<Vec<_>>();
                let c = residuals::correlation(&a, p);
                let rr = residuals::correlation(r, p);
                format!("rise residuals are ordered by tank pressure (r = {rr:.2}; |residual| r = {c:.2}): one ODE does not fit every pressure")
            }
            None => "no tank pressure in these logs".into(),
        },
        Effect::LineResonance => {
            let spec = residuals::periodogram(r, base.dt, 2.0, 400);
            match residuals::peaks(&spec, 8.0).first() {
                Some(p) => format!("a damped oscillation near {:.1} Hz rides on the rise (spectral peak {:.0} x the median): line resonance", p.freq_hz, p.prominence),
                None => "no spectral peak stands out of the residual".into(),
            }
        }
    }
}
