//! One line of evidence per effect, in plain words, from the residual of a model without it
//! (PHYSICS.md section 6, last column).

mod offset;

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
        _ => ("extending", "retracting"),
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

/// Dead volume: the pump's error toward small d; the actuator's force near d = 0 against
/// tank pressure.
fn dead_volume(kind: Kind, r: &[f64], base: &Evaluation) -> String {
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
                _ => ("extension", d.to_vec()),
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
    let spec = residuals::periodogram(r, base.dt, 2.0, 400);
    match residuals::peaks(&spec, 8.0).first() {
        Some(p) => format!("a damped oscillation near {:.1} Hz rides on the rise (spectral peak {:.0} x the median): line resonance", p.freq_hz, p.prominence),
        None => "no spectral peak stands out of the residual".into(),
    }
}

#[cfg(test)]
mod tests {
    //! Every builder over constructed residuals: each claim a sentence makes is checked
    //! against the figures it prints (issue 9: "flips sign" only for opposite signs).
    use super::*;
    use crate::diagnose::subject::Variable;

    /// The numbers a sentence prints, in order (`+0.25`, `-0.69`, `0.0123`, `12`).
    pub(super) fn numbers(s: &str) -> Vec<f64> {
        let b = s.as_bytes();
        let mut out = Vec::new();
        let mut i = 0;
        while i < b.len() {
            let start = i;
            if (b[i] == b'+' || b[i] == b'-') && i + 1 < b.len() && b[i + 1].is_ascii_digit() {
                i += 1;
            }
            if i < b.len()
                && b[i].is_ascii_digit()
                && (start == 0 || !b[start - 1].is_ascii_alphanumeric())
            {
                while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                    i += 1;
                }
                let text = s[start..i].trim_end_matches('.');
                out.push(text.parse().unwrap());
            } else {
                i = start + 1;
            }
        }
        out
    }

    fn eval(r: Vec<f64>, vars: Vec<(&'static str, Vec<f64>)>) -> Evaluation {
        let n = r.len();
        Evaluation {
            force_residual: r,
            time: (0..n).map(|i| i as f64 * 0.01).collect(),
            variables: vars.into_iter().map(|(k, v)| Variable::new(k, v)).collect(),
            dt: 0.01,
            ..Default::default()
        }
    }

    /// Alternating direction, a mean of `a` one way and `b` the other, small ripple.
    fn by_direction(a: f64, b: f64) -> Evaluation {
        let dir: Vec<f64> = (0..400)
            .map(|i| if (i / 50) % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let r = dir
            .iter()
            .enumerate()
            .map(|(i, d)| if *d > 0.0 { a } else { b } + 0.01 * ((i % 7) as f64 - 3.0))
            .collect();
        eval(r, vec![(var::DIRECTION, dir)])
    }

    #[test]
    fn seal_friction_flips_sign_only_when_its_two_means_do() {
        for kind in [Kind::Pump, Kind::Actuator] {
            for (a, b) in [
                (0.3, -0.3),
                (-0.25, -0.69),
                (0.5, 0.2),
                (-0.4, 0.4),
                (0.004, -0.3),
            ] {
                let s = evidence(Effect::SealFriction, kind, &by_direction(a, b));
                let n = numbers(&s);
                let flips = n[0] * n[1] < 0.0;
                assert_eq!(s.contains("flips sign"), flips, "{kind:?} {a} {b}: {s}");
                assert_eq!(s.contains("keeps its sign"), !flips, "{s}");
                if s.contains(": seal friction") {
                    assert!(flips && (n[0] - n[1]) * friction_sign(kind) > 0.0, "{s}");
                }
            }
        }
        // the case: both negative, so no flip and no friction claimed
        let s = evidence(
            Effect::SealFriction,
            Kind::Pump,
            &by_direction(-0.25, -0.69),
        );
        assert!(
            !s.contains("flips") && !s.contains(": seal friction"),
            "{s}"
        );
    }

    #[test]
    fn viscous_friction_rises_or_falls_as_its_slope_says() {
        let v: Vec<f64> = (0..300).map(|i| ((i % 60) as f64 - 30.0) / 3.0).collect();
        for kind in [Kind::Pump, Kind::Actuator] {
            for k in [0.02, -0.02, 0.0] {
                let r = v
                    .iter()
                    .enumerate()
                    .map(|(i, x)| k * x + 0.001 * (i % 5) as f64)
                    .collect();
                let s = evidence(
                    Effect::ViscousFriction,
                    kind,
                    &eval(r, vec![(var::SPEED, v.clone())]),
                );
                let n = numbers(&s);
                assert_eq!(
                    s.contains("rises"),
                    n[0] > 0.0 && !s.contains("hardly"),
                    "{s}"
                );
                assert_eq!(
                    s.contains("falls"),
                    n[0] < 0.0 && !s.contains("hardly"),
                    "{s}"
                );
                if s.contains(": viscous friction") {
                    assert!(n[0] * friction_sign(kind) > 0.0, "{s}");
                }
            }
        }
    }

    #[test]
    fn the_other_builders_claim_what_their_figures_show() {
        let d: Vec<f64> = (0..300).map(|i| 4.0 + i as f64 / 3.0).collect();
        for g in [1.0, -1.0] {
            // dead volume, pump: error large at small d or at large d
            let r = d.iter().map(|x| g * (100.0 - x) / 50.0).collect();
            let s = evidence(
                Effect::DeadVolume,
                Kind::Pump,
                &eval(r, vec![(var::D, d.clone())]),
            );
            let n = numbers(&s);
            assert_eq!(
                s.contains("error grows toward small d"),
                n[0].abs() > n[2].abs(),
                "{s}"
            );
            // polytropic: error grows along the worked coordinate or not
            for kind in [Kind::Pump, Kind::Actuator] {
                let r = d.iter().map(|x| g * x / 100.0).collect();
                let s = evidence(
                    Effect::Polytropic,
                    kind,
                    &eval(r, vec![(var::D, d.clone())]),
                );
                let n = numbers(&s);
                assert_eq!(s.contains("error grows with"), n[0] > n[1], "{kind:?}: {s}");
            }
            // dead volume, actuator: force near d = 0 against pressure
            let p: Vec<f64> = (0..300).map(|i| 100.0 + (i % 4) as f64 * 50.0).collect();
            let r = p.iter().map(|x| g * 0.01 * x).collect();
            let dd = vec![0.0; 300];
            let s = evidence(
                Effect::DeadVolume,
                Kind::Actuator,
                &eval(r, vec![(var::D, dd), (var::PRESSURE, p.clone())]),
            );
            let n = numbers(&s);
            assert_eq!(s.contains(", lower at higher pressure"), n[1] < 0.0, "{s}");
            // leak and cracking: the pressure residual drifts down or up
            let t: Vec<f64> = (0..300).map(|i| i as f64).collect();
            let mut e = eval(
                vec![0.0; 300],
                vec![(var::TIME, t.clone()), (var::D, d.clone())],
            );
            e.pressure_residual = t.iter().map(|x| g * x / 100.0).collect();
            let s = evidence(Effect::Leak, Kind::Pump, &e);
            assert_eq!(s.contains("falls behind"), numbers(&s)[0] < 0.0, "{s}");
            let s = evidence(Effect::ValveCracking, Kind::Pump, &e);
            assert_eq!(s.contains("gains less"), numbers(&s)[0] < 0.0, "{s}");
            // valve delay: the residual is -tau dF/dt with tau of either sign
            let fd: Vec<f64> = (0..300)
                .map(|i| ((i as f64) / 20.0).sin() * 100.0)
                .collect();
            let r = fd.iter().map(|x| -g * 0.012 * x).collect();
            let s = evidence(
                Effect::ValveDelay,
                Kind::Transient,
                &eval(r, vec![(var::DFDT, fd)]),
            );
            assert_eq!(
                s.contains("the model leads"),
                s.contains("follows -"),
                "{s}"
            );
            assert_eq!(s.contains("the model leads"), g > 0.0, "{s}");
            // pressure dependence: residuals ordered by pressure, or not
            let r: Vec<f64> = p
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    if g > 0.0 {
                        x / 100.0
                    } else {
                        ((i * 7919) % 13) as f64 - 6.0
                    }
                })
                .collect();
            let s = evidence(
                Effect::PressureDependence,
                Kind::Transient,
                &eval(r, vec![(var::P0_LOG, p)]),
            );
            let n = numbers(&s);
            let strong = n[0].abs().max(n[1].abs()) >= WEAK;
            assert_eq!(s.contains("are ordered"), strong, "{s}");
        }
    }
}
