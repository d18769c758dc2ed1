//! One line of evidence per effect, in plain words, from the residual of a model without it
//! (PHYSICS.md section 6, last column).

mod leak;
mod offset;

use super::residuals;
use super::subject::Evaluation;
use crate::dataset::Kind;
use crate::fit::actuator::CLOSED;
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
fn seal(kind: Kind, r: &[f64], dir: &[f64], (fwd, back): (&str, &str)) -> String {
    let sign = friction_sign(kind);
    let a = shown(mean_where(r, dir, |d| d > 0.5).unwrap_or(f64::NAN), 2);
    let b = shown(mean_where(r, dir, |d| d < -0.5).unwrap_or(f64::NAN), 2);
    if b.is_finite() && a.is_finite() {
        let (common, step) = (0.5 * (a + b), 0.5 * (a - b));
        if a * b < 0.0 {
            let verdict = if step * sign > 0.0 {
                "seal friction"
            } else {
                "the wrong way round for friction, which acts against the motion"
            };
            format!("residual flips sign with the direction of motion, {a:+.2} N {fwd}, {b:+.2} N {back}: {verdict}")
        } else {
            format!("residual keeps its sign in both directions, {a:+.2} N {fwd}, {b:+.2} N {back}: mostly a common offset of {common:+.2} N, the step between directions is {:+.2} N", 2.0 * step)
        }
    } else {
        let rest = shown(mean_where(r, dir, |d| d.abs() < 0.5).unwrap_or(f64::NAN), 2);
        let step = a - rest;
        let verdict = if step * sign > 0.0 && step.abs() > a.abs().min(rest.abs()) {
            "a step between motion and rest, as seal friction leaves"
        } else {
            "no step between motion and rest of friction's sign"
        };
        format!("residual is {a:+.2} N while moving and {rest:+.2} N at rest: {verdict}")
    }
}

/// Viscous friction: the residual's slope against the signed speed.
fn viscous(kind: Kind, r: &[f64], v: &[f64]) -> String {
    let c = shown(residuals::correlation(r, v), 2);
    let k = shown(slope(r, v), 4);
    if c.abs() < WEAK || !c.is_finite() || k == 0.0 {
        return format!("residual hardly changes with speed ({k:+.4} N per mm/s, r = {c:.2})");
    }
    let way = if k > 0.0 { "rises" } else { "falls" };
    let verdict = if k * friction_sign(kind) > 0.0 {
        "viscous friction"
    } else {
        "the wrong way round for viscous friction"
    };
    format!("residual {way} with speed, {k:+.4} N per mm/s (r = {c:.2}): {verdict}")
}

/// The plain-words evidence for `effect` in the residual of `base`. Every claim in a
/// sentence is decided by the figures the sentence prints.
pub fn evidence(effect: Effect, kind: Kind, base: &Evaluation) -> String {
    let r = &base.force_residual;
    let (fwd, back) = match kind {
        Kind::Pump => ("compressing", "extending"),
        Kind::Actuator | Kind::Transient => ("extending", "retracting"),
    };
    match effect {
        Effect::SealFriction => match base.variable(var::DIRECTION) {
            Some(dir) => seal(kind, r, dir, (fwd, back)),
            None => "no direction of motion in these logs".into(),
        },
        Effect::ViscousFriction => match base.variable(var::SPEED) {
            Some(v) => viscous(kind, r, v),
            None => "no speed in these logs".into(),
        },
        Effect::DeadVolume => dead_volume(kind, r, base),
        // on actuator logs, where the gas escapes: the closed phase tells tank from seal
        Effect::Leak | Effect::ActuatorLeak if kind == Kind::Actuator => {
            match leak::phase_trends(base) {
                Some(t) => leak::where_it_leaks(effect, t),
                None => "no tank pressure on both sides of the valve edge in these logs".into(),
            }
        }
        Effect::ActuatorLeak => "an actuator effect, and these are not actuator logs".into(),
        Effect::ValveCracking | Effect::Leak if !base.pressure_residual.is_empty() => {
            tank(effect, r, base)
        }
        Effect::ValveCracking | Effect::Leak => "no tank pressure in these logs".into(),
        Effect::Polytropic => polytropic(kind, r, base),
        Effect::ValveDelay => valve_delay(r, base),
        Effect::PressureDependence => pressure_dependence(r, base),
        Effect::LoadCellOffset => offset::offset(kind, base),
        Effect::LineResonance => line_resonance(r, base),
    }
}

/// Dead volume: the pump's error toward small d; the actuator's tank-pressure drop as
/// the valve opens, or without a tank pressure its force near d = 0 against pressure.
fn dead_volume(kind: Kind, r: &[f64], base: &Evaluation) -> String {
    if kind == Kind::Actuator {
        if let Some(drops) = opening_drops(base) {
            return equalisation(&drops);
        }
    }
    match (kind, base.variable(var::D), base.variable(var::PRESSURE)) {
        (Kind::Pump, Some(d), _) => {
            let small = shown(mean_where(r, d, |x| x < 20.0).unwrap_or(f64::NAN), 2);
            let large = shown(mean_where(r, d, |x| x > 60.0).unwrap_or(f64::NAN), 2);
            if small.abs() > large.abs() {
                format!("error grows toward small d: {small:+.2} N below 20 mm against {large:+.2} N above 60 mm: a dead volume moves the knee")
            } else {
                format!("error does not grow toward small d: {small:+.2} N below 20 mm against {large:+.2} N above 60 mm")
            }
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
            let k = shown(slope(&rr, &pp), 3);
            if k < 0.0 {
                format!("force near d = 0 is off by {k:+.3} N per kPa of tank pressure, lower at higher pressure: a dead volume lowers the equalised pressure")
            } else {
                format!("force near d = 0 is off by {k:+.3} N per kPa of tank pressure, not lower at higher pressure as a dead volume would leave it")
            }
        }
        _ => "no displacement in these logs".into(),
    }
}

/// Per actuator log with samples both before and after the valve opens: its initial tank
/// gauge pressure `g` (kPa, [`var::P0_LOG`]) and how much further the logged tank
/// pressure falls than the model's as the valve opens,
///
/// `drop = mean(r_p | closed) - mean(r_p | open)`
///
/// (kPa, `r_p` the tank-pressure residual). A dead volume `V_d` the gas fills on opening
/// makes it `g V_d / (V_t + V_d)` (PHYSICS.md section 4: `P_eq`), in proportion to
/// pressure. None without a tank-pressure residual or with no such log.
fn opening_drops(base: &Evaluation) -> Option<Vec<(f64, f64)>> {
    let pr = &base.pressure_residual;
    let g = base.variable(var::P0_LOG)?;
    if pr.len() != base.file.len() || g.len() != pr.len() {
        return None;
    }
    // per file: (sum, count) closed, (sum, count) open, its gauge pressure
    let mut acc = vec![((0.0, 0usize), (0.0, 0usize), f64::NAN); base.files.len()];
    for (i, &f) in base.file.iter().enumerate() {
        let Some(a) = acc.get_mut(f) else { continue };
        let part = if base.regime_of(i) == CLOSED {
            &mut a.0
        } else {
            &mut a.1
        };
        part.0 += pr[i];
        part.1 += 1;
        a.2 = g[i];
    }
    let drops: Vec<(f64, f64)> = acc
        .into_iter()
        .filter(|(c, o, g)| c.1 > 0 && o.1 > 0 && g.is_finite())
        .map(|(c, o, g)| (g, c.0 / c.1 as f64 - o.0 / o.1 as f64))
        .collect();
    (!drops.is_empty()).then_some(drops)
}

/// The sentence of [`opening_drops`]: the drop as a share of the gauge pressure (least
/// squares through the origin, `sum g drop / sum g^2`) and at the lowest and highest
/// pressure.
fn equalisation(drops: &[(f64, f64)]) -> String {
    let gg: f64 = drops.iter().map(|(g, _)| g * g).sum();
    let share = if gg > 0.0 {
        shown(
            100.0 * drops.iter().map(|(g, s)| g * s).sum::<f64>() / gg,
            1,
        )
    } else {
        0.0
    };
    let at = |(g, s): (f64, f64)| format!("{:+.2} kPa at {g:.0} kPa", shown(s, 2));
    let lo = drops.iter().copied().min_by(|a, b| a.0.total_cmp(&b.0));
    let hi = drops.iter().copied().max_by(|a, b| a.0.total_cmp(&b.0));
    let range = match (lo, hi) {
        (Some(lo), Some(hi)) if lo.0 != hi.0 => format!("{} to {}", at(lo), at(hi)),
        (Some(one), _) => at(one),
        _ => String::new(),
    };
    if share > 0.0 {
        format!("tank pressure falls further than the model as the valve opens, by {share:.1} % of the tank's gauge pressure ({range}): the gas fills a dead volume")
    } else {
        format!("tank pressure falls no further than the model as the valve opens ({share:+.1} % of the tank's gauge pressure; {range}): not the drop a dead volume leaves")
    }
}

/// Cracking and leak: the tank-pressure residual's trend and its last tenth.
fn tank(effect: Effect, r: &[f64], base: &Evaluation) -> String {
    let pr = &base.pressure_residual;
    let t = base.variable(var::TIME).unwrap_or(&[]);
    let s = shown(slope(pr, t) * 100.0, 2);
    let end = shown(
        pr.iter().rev().take(pr.len() / 10 + 1).sum::<f64>() / (pr.len() / 10 + 1) as f64,
        2,
    );
    if effect == Effect::Leak {
        let (way, verdict) = if s < 0.0 {
            ("falls behind", ": a leak")
        } else {
            ("runs ahead of", ", not the fall a leak leaves")
        };
        format!("logged tank pressure {way} the model by {s:+.2} kPa per 100 s (last tenth {end:+.2} kPa){verdict}")
    } else {
        let open = mean_where(r, base.variable(var::D).unwrap_or(&[]), |_| true).unwrap_or(0.0);
        let (way, verdict) = if end < 0.0 {
            ("less", ": check-valve cracking pressure")
        } else {
            ("more", ", not the shortfall cracking leaves")
        };
        format!("tank gains {way} per stroke than Boyle predicts ({end:+.2} kPa by the end, force {open:+.2} N){verdict}")
    }
}

/// Polytropic index: the error over the most and least worked thirds of the stroke.
fn polytropic(kind: Kind, r: &[f64], base: &Evaluation) -> String {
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
            if high > low {
                format!("error grows with {along}: {high:.2} N mean |residual| over the most worked third against {low:.2} N over the least: a polytropic index above 1")
            } else {
                format!("error does not grow with {along}: {high:.2} N mean |residual| over the most worked third against {low:.2} N over the least")
            }
        }
        None => "no displacement in these logs".into(),
    }
}

/// Valve delay: the residual regressed on the modelled force's rate, `r ~ -tau dF/dt`.
fn valve_delay(r: &[f64], base: &Evaluation) -> String {
    match base.variable(var::DFDT) {
        Some(fd) => {
            // r ~ -tau * dF/dt  =>  tau = -sum(r f') / sum(f'^2)
            let num: f64 = r.iter().zip(fd).map(|(a, b)| a * b).sum();
            let den: f64 = fd.iter().map(|b| b * b).sum();
            let tau = shown(if den > 0.0 { -num / den } else { 0.0 }, 4);
            if tau > 0.0 {
                format!("residual follows -{:.1} ms x dF/dt around the edge: the model leads the data, a valve delay", tau * 1e3)
            } else {
                format!("residual follows +{:.1} ms x dF/dt around the edge: the model lags the data, the opposite of a valve delay", -tau * 1e3)
            }
        }
        None => "no valve edge in these logs".into(),
    }
}

/// Pressure dependence: the rise residuals' order by tank pressure.
fn pressure_dependence(r: &[f64], base: &Evaluation) -> String {
    match base.variable(var::P0_LOG) {
        Some(p) => {
            let a = r.iter().map(|x| x.abs()).collect::<Vec<_>>();
            let c = shown(residuals::correlation(&a, p), 2);
            let rr = shown(residuals::correlation(r, p), 2);
            if rr.abs().max(c.abs()) >= WEAK {
                format!("rise residuals are ordered by tank pressure (r = {rr:.2}; |residual| r = {c:.2}): one ODE does not fit every pressure")
            } else {
                format!("rise residuals are hardly ordered by tank pressure (r = {rr:.2}; |residual| r = {c:.2})")
            }
        }
        None => "no tank pressure in these logs".into(),
    }
}

/// Line resonance: the strongest peak of the residual's spectrum.
fn line_resonance(r: &[f64], base: &Evaluation) -> String {
    match residuals::refined_peaks(r, base.dt, (2.0, 400), 8.0, 1).first() {
        Some(p) => format!("a damped oscillation near {:.1} Hz rides on the rise (spectral peak {:.0} x the median): line resonance", p.freq_hz, p.prominence),
        None => "no spectral peak stands out of the residual".into(),
    }
}

#[cfg(test)]
mod tests;
