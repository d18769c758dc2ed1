//! Every builder over constructed residuals: each claim a sentence makes is checked
//! against the figures it prints (issue 9: "flips sign" only for opposite signs).
use super::*;
use crate::diagnose::subject::Variable;
use crate::fit::actuator::CLOSED;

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

/// Actuator logs at `gauges` (kPa) with 20 samples before the valve opens and 80 after;
/// the tank-pressure residual `before(g)` closed and `after(g)` open.
fn opening(gauges: &[f64], before: impl Fn(f64) -> f64, after: impl Fn(f64) -> f64) -> Evaluation {
    let mut e = Evaluation::default();
    let mut p0 = Vec::new();
    for (f, &g) in gauges.iter().enumerate() {
        e.files.push(format!("actuator_{f}.csv"));
        for i in 0..100 {
            let closed = i < 20;
            let ripple = 0.01 * ((i % 5) as f64 - 2.0);
            e.push_force(0.0, 0.0);
            e.pressure_residual
                .push(if closed { before(g) } else { after(g) } + ripple);
            e.push_place(
                i as f64 * 0.05,
                f,
                i + 7,
                if closed { CLOSED } else { "open" },
            );
            p0.push(g);
        }
    }
    e.variables = vec![Variable::new(var::P0_LOG, p0)];
    e
}

/// The actuator's dead volume is told by the tank pressure's drop at the valve opening,
/// in proportion to the gauge pressure (PHYSICS.md section 4, `P_eq`): the share and the
/// drops printed are the constructed ones, and the claim follows the share's sign.
#[test]
fn actuator_dead_volume_reads_the_drop_as_the_valve_opens() {
    let gauges = [100.0, 150.0, 240.0];
    for (a, b) in [(0.02, 0.005), (-0.01, 0.002), (0.0, 0.0), (0.004, 0.004)] {
        // closed residual +a g, open -b g: the logged tank falls (a + b) g further
        let e = opening(&gauges, |g| a * g, |g| -b * g);
        let s = evidence(Effect::DeadVolume, Kind::Actuator, &e);
        let n = numbers(&s);
        let share = 100.0 * (a + b);
        assert!((n[0] - share).abs() < 0.051, "{a} {b}: {s}");
        assert!(
            (n[1] - (a + b) * 100.0).abs() < 0.006 && n[2] == 100.0,
            "{s}"
        );
        assert!(
            (n[3] - (a + b) * 240.0).abs() < 0.006 && n[4] == 240.0,
            "{s}"
        );
        assert_eq!(s.contains("fills a dead volume"), n[0] > 0.0, "{s}");
        assert_eq!(s.contains("not the drop"), n[0] <= 0.0, "{s}");
    }
    // no log with samples before the opening: the force near d = 0 speaks instead
    let mut e = opening(&gauges, |_| 0.0, |g| -0.02 * g);
    e.regime.iter_mut().for_each(|r| *r = 1);
    e.variables.push(Variable::new(var::D, vec![0.0; 300]));
    e.variables
        .push(Variable::new(var::PRESSURE, vec![100.0; 300]));
    let s = evidence(Effect::DeadVolume, Kind::Actuator, &e);
    assert!(s.starts_with("force near d = 0"), "{s}");
}
