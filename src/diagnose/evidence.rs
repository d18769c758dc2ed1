//! One line of evidence per effect, in plain words, from the residual of a model without it
//! (PHYSICS.md section 6, last column), and whether what it reads argues for the effect;
//! the recommended candidate's line is read again with its own fit where the residual
//! alone argues against it ([`own_fit`]).

mod lag;
mod leak;
mod offset;
pub mod own_fit;
mod volume;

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

/// A line of evidence: its sentence, the figures it reads, and whether that reading argues
/// for the effect.
#[derive(Debug, Clone, PartialEq)]
pub struct Evidence {
    /// the sentence in plain words, the figures and what they say
    pub text: String,
    /// the figures alone, the sentence without its reading of them
    pub figures: String,
    /// whether the reading argues for the effect
    pub for_it: bool,
}

impl Evidence {
    /// `figures` and the reading `verdict`, joined by `sep` (`": "`, `", "`).
    fn read(figures: String, sep: &str, verdict: &str, for_it: bool) -> Evidence {
        Evidence {
            text: format!("{figures}{sep}{verdict}"),
            figures,
            for_it,
        }
    }

    /// A sentence that reads nothing for the effect: no such variable in the logs, or
    /// figures that show no dependence.
    fn none(text: impl Into<String>) -> Evidence {
        let text = text.into();
        Evidence {
            figures: text.clone(),
            text,
            for_it: false,
        }
    }
}

/// Below this |correlation| a residual "hardly" depends on a variable.
const WEAK: f64 = 0.1;

/// `x` as printed with `decimals` places: claims are decided on the printed figures, so a
/// sentence never contradicts what it shows.
fn shown(x: f64, decimals: i32) -> f64 {
    let f = 10f64.powi(decimals);
    (x * f).round() / f
}

/// The sign a missing friction term leaves on the residual (measured minus model) while
/// moving the way the test is about: the pump's force is compressive-positive, so friction
/// adds to it while compressing; the actuator's pushes, so friction takes away while
/// extending (PHYSICS.md sections 3 and 4).
fn friction_sign(kind: Kind) -> f64 {
    match kind {
        Kind::Pump => 1.0,
        Kind::Actuator | Kind::Transient => -1.0,
    }
}

/// Mean |r| over the third of the samples with the smallest and the largest `x`.
fn thirds(r: &[f64], x: &[f64]) -> (f64, f64) {
    let mut idx: Vec<usize> = (0..r.len().min(x.len())).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let k = (idx.len() / 3).max(1);
    let mean_abs =
        |ix: &[usize]| ix.iter().map(|&i| r[i].abs()).sum::<f64>() / ix.len().max(1) as f64;
    if idx.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    (
        mean_abs(&idx[..k.min(idx.len())]),
        mean_abs(&idx[idx.len().saturating_sub(k)..]),
    )
}

/// Seal friction: the residual's means by direction, and what they say.
fn seal(kind: Kind, r: &[f64], dir: &[f64], (fwd, back): (&str, &str)) -> Evidence {
    let sign = friction_sign(kind);
    let a = shown(mean_where(r, dir, |d| d > 0.5).unwrap_or(f64::NAN), 2);
    let b = shown(mean_where(r, dir, |d| d < -0.5).unwrap_or(f64::NAN), 2);
    if b.is_finite() && a.is_finite() {
        let (common, step) = (0.5 * (a + b), 0.5 * (a - b));
        if a * b < 0.0 {
            let for_it = step * sign > 0.0;
            let verdict = if for_it {
                "seal friction"
            } else {
                "the wrong way round for friction, which acts against the motion"
            };
            let figures = format!("residual flips sign with the direction of motion, {a:+.2} N {fwd}, {b:+.2} N {back}");
            Evidence::read(figures, ": ", verdict, for_it)
        } else {
            let figures = format!(
                "residual keeps its sign in both directions, {a:+.2} N {fwd}, {b:+.2} N {back}"
            );
            let verdict = format!(
                "mostly a common offset of {common:+.2} N, the step between directions is {:+.2} N",
                2.0 * step
            );
            Evidence::read(figures, ": ", &verdict, false)
        }
    } else {
        let rest = shown(mean_where(r, dir, |d| d.abs() < 0.5).unwrap_or(f64::NAN), 2);
        let step = a - rest;
        let for_it = step * sign > 0.0 && step.abs() > a.abs().min(rest.abs());
        let verdict = if for_it {
            "a step between motion and rest, as seal friction leaves"
        } else {
            "no step between motion and rest of friction's sign"
        };
        let figures = format!("residual is {a:+.2} N while moving and {rest:+.2} N at rest");
        Evidence::read(figures, ": ", verdict, for_it)
    }
}

/// Viscous friction: the residual's slope against the signed speed.
fn viscous(kind: Kind, r: &[f64], v: &[f64]) -> Evidence {
    let c = shown(residuals::correlation(r, v), 2);
    let k = shown(slope(r, v), 4);
    if c.abs() < WEAK || !c.is_finite() || k == 0.0 {
        return Evidence::none(format!(
            "residual hardly changes with speed ({k:+.4} N per mm/s, r = {c:.2})"
        ));
    }
    let way = if k > 0.0 { "rises" } else { "falls" };
    let for_it = k * friction_sign(kind) > 0.0;
    let verdict = if for_it {
        "viscous friction"
    } else {
        "the wrong way round for viscous friction"
    };
    let figures = format!("residual {way} with speed, {k:+.4} N per mm/s (r = {c:.2})");
    Evidence::read(figures, ": ", verdict, for_it)
}

/// The plain-words evidence for `effect` in the residual of `base`. Every claim in a
/// sentence is decided by the figures the sentence prints.
pub fn evidence(effect: Effect, kind: Kind, base: &Evaluation) -> String {
    judge(effect, kind, base).text
}

/// [`evidence`] with the figures it reads and whether the reading argues for `effect`.
pub fn judge(effect: Effect, kind: Kind, base: &Evaluation) -> Evidence {
    let r = &base.force_residual;
    let (fwd, back) = match kind {
        Kind::Pump => ("compressing", "extending"),
        Kind::Actuator | Kind::Transient => ("extending", "retracting"),
    };
    match effect {
        Effect::SealFriction => match base.variable(var::DIRECTION) {
            Some(dir) => seal(kind, r, dir, (fwd, back)),
            None => Evidence::none("no direction of motion in these logs"),
        },
        Effect::ViscousFriction => match base.variable(var::SPEED) {
            Some(v) => viscous(kind, r, v),
            None => Evidence::none("no speed in these logs"),
        },
        Effect::DeadVolume => volume::dead_volume(kind, r, base),
        // on actuator logs, where the gas escapes: the closed phase tells tank from seal
        Effect::Leak | Effect::ActuatorLeak if kind == Kind::Actuator => {
            match leak::phase_trends(base) {
                Some(t) => leak::where_it_leaks(effect, t),
                None => {
                    Evidence::none("no tank pressure on both sides of the valve edge in these logs")
                }
            }
        }
        Effect::ActuatorLeak => {
            Evidence::none("an actuator effect, and these are not actuator logs")
        }
        Effect::ValveCracking | Effect::Leak if !base.pressure_residual.is_empty() => {
            tank(effect, r, base)
        }
        Effect::ValveCracking | Effect::Leak => Evidence::none("no tank pressure in these logs"),
        Effect::Polytropic => polytropic(kind, r, base),
        Effect::ValveDelay => valve_delay(r, base),
        Effect::PressureDependence => pressure_dependence(r, base),
        Effect::LoadCellOffset => offset::offset(kind, base),
        Effect::SensorLag => lag::lag(kind, base),
        Effect::LineResonance => line_resonance(r, base),
    }
}

/// Cracking and leak: the tank-pressure residual's trend and its last tenth.
fn tank(effect: Effect, r: &[f64], base: &Evaluation) -> Evidence {
    let pr = &base.pressure_residual;
    let t = base.variable(var::TIME).unwrap_or(&[]);
    let s = shown(slope(pr, t) * 100.0, 2);
    let end = shown(
        pr.iter().rev().take(pr.len() / 10 + 1).sum::<f64>() / (pr.len() / 10 + 1) as f64,
        2,
    );
    if effect == Effect::Leak {
        let (way, sep, verdict) = if s < 0.0 {
            ("falls behind", ": ", "a leak")
        } else {
            ("runs ahead of", ", ", "not the fall a leak leaves")
        };
        let figures = format!("logged tank pressure {way} the model by {s:+.2} kPa per 100 s (last tenth {end:+.2} kPa)");
        Evidence::read(figures, sep, verdict, s < 0.0)
    } else {
        let open = mean_where(r, base.variable(var::D).unwrap_or(&[]), |_| true).unwrap_or(0.0);
        let (way, sep, verdict) = if end < 0.0 {
            ("less", ": ", "check-valve cracking pressure")
        } else {
            ("more", ", ", "not the shortfall cracking leaves")
        };
        let figures = format!("tank gains {way} per stroke than Boyle predicts ({end:+.2} kPa by the end, force {open:+.2} N)");
        Evidence::read(figures, sep, verdict, end < 0.0)
    }
}

/// Polytropic index: the error over the most and least worked thirds of the stroke.
fn polytropic(kind: Kind, r: &[f64], base: &Evaluation) -> Evidence {
    match base.variable(var::D) {
        Some(d) => {
            // the coordinate the gas is worked along: compression (-d) for the pump,
            // extension (d) for the actuator
            let (along, x): (&str, Vec<f64>) = match kind {
                Kind::Pump => ("compression", d.iter().map(|x| -x).collect()),
                Kind::Actuator | Kind::Transient => ("extension", d.to_vec()),
            };
            let (low, high) = thirds(r, &x);
            let (low, high) = (shown(low, 2), shown(high, 2));
            let figures = format!("{high:.2} N mean |residual| over the most worked third against {low:.2} N over the least");
            let (text, for_it) = if high > low {
                (
                    format!("error grows with {along}: {figures}: a polytropic index above 1"),
                    true,
                )
            } else {
                (
                    format!("error does not grow with {along}: {figures}"),
                    false,
                )
            };
            Evidence {
                text,
                figures: format!("error along the {along}: {figures}"),
                for_it,
            }
        }
        None => Evidence::none("no displacement in these logs"),
    }
}

/// Valve delay: the residual regressed on the modelled force's rate, `r ~ -tau dF/dt`.
fn valve_delay(r: &[f64], base: &Evaluation) -> Evidence {
    match base.variable(var::DFDT) {
        Some(fd) => {
            // r ~ -tau * dF/dt  =>  tau = -sum(r f') / sum(f'^2)
            let num: f64 = r.iter().zip(fd).map(|(a, b)| a * b).sum();
            let den: f64 = fd.iter().map(|b| b * b).sum();
            let tau = shown(if den > 0.0 { -num / den } else { 0.0 }, 4);
            if tau > 0.0 {
                let figures = format!(
                    "residual follows -{:.1} ms x dF/dt around the edge",
                    tau * 1e3
                );
                Evidence::read(
                    figures,
                    ": ",
                    "the model leads the data, a valve delay",
                    true,
                )
            } else {
                let figures = format!(
                    "residual follows +{:.1} ms x dF/dt around the edge",
                    -tau * 1e3
                );
                let verdict = "the model lags the data, the opposite of a valve delay";
                Evidence::read(figures, ": ", verdict, false)
            }
        }
        None => Evidence::none("no valve edge in these logs"),
    }
}

/// Pressure dependence: the rise residuals' order by tank pressure.
fn pressure_dependence(r: &[f64], base: &Evaluation) -> Evidence {
    match base.variable(var::P0_LOG) {
        Some(p) => {
            let a = r.iter().map(|x| x.abs()).collect::<Vec<_>>();
            let c = shown(residuals::correlation(&a, p), 2);
            let rr = shown(residuals::correlation(r, p), 2);
            if rr.abs().max(c.abs()) >= WEAK {
                let figures = format!("rise residuals are ordered by tank pressure (r = {rr:.2}; |residual| r = {c:.2})");
                Evidence::read(figures, ": ", "one ODE does not fit every pressure", true)
            } else {
                Evidence::none(format!("rise residuals are hardly ordered by tank pressure (r = {rr:.2}; |residual| r = {c:.2})"))
            }
        }
        None => Evidence::none("no tank pressure in these logs"),
    }
}

/// Line resonance: the strongest peak of the residual's spectrum.
fn line_resonance(r: &[f64], base: &Evaluation) -> Evidence {
    match residuals::refined_peaks(r, base.dt, (2.0, 400), 8.0, 1).first() {
        Some(p) => {
            let figures = format!(
                "a damped oscillation near {:.1} Hz rides on the rise (spectral peak {:.0} x the median)",
                p.freq_hz, p.prominence
            );
            Evidence::read(figures, ": ", "line resonance", true)
        }
        None => Evidence::none("no spectral peak stands out of the residual"),
    }
}

#[cfg(test)]
mod tests;
