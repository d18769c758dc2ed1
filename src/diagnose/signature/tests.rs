//! Unit tests of the selection on constructed residuals with a known answer.

use super::*;
use crate::dataset::Kind;
use crate::diagnose::evidence::var;
use crate::diagnose::signature::terms::extra;
use crate::diagnose::subject::Variable;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Eight pump-like logs of triangle strokes (d falls while compressing) with a chamber
/// pressure that rises while compressing, and a residual `effect(i) + N(0, 0.1)`.
fn eval(seed: u64, effect: impl Fn(&Evaluation, usize) -> f64) -> Evaluation {
    let mut e = Evaluation {
        force_noise: 0.1,
        pressure_noise: f64::NAN,
        dt: 0.01,
        ..Default::default()
    };
    let (mut d, mut dir, mut speed, mut pc) = (vec![], vec![], vec![], vec![]);
    for f in 0..8 {
        for i in 0..600 {
            let ph = i % 100;
            let (x, s) = if ph < 50 {
                (60.0 - ph as f64, 1.0)
            } else {
                (ph as f64 + 10.0 - 50.0, -1.0)
            };
            d.push(x);
            dir.push(s);
            // strokes at two speeds, so that v and sgn(v) differ
            speed.push(s * if (i / 100) % 2 == 0 { 100.0 } else { 60.0 });
            pc.push(if s > 0.0 {
                4.0 * ph as f64
            } else {
                200.0 - 4.0 * (ph - 50) as f64
            });
            e.time.push(i as f64 * 0.01);
            e.file.push(f);
            e.push_regime(if s > 0.0 { "stage 1" } else { "extension" });
        }
    }
    e.variables = vec![
        Variable::new(var::DIRECTION, dir),
        Variable::new(var::SPEED, speed),
        Variable::new(var::D, d),
        Variable::new(extra::P_C, pc),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.1).unwrap();
    e.force_residual = (0..e.time.len())
        .map(|i| effect(&e, i) + noise.sample(&mut rng))
        .collect();
    e
}

#[test]
fn white_noise_claims_no_term() {
    for seed in 1..4 {
        let s = signature(&eval(seed, |_, _| 0.0));
        assert!(s.terms.is_empty(), "seed {seed}: {:?}", s.terms);
    }
}

#[test]
fn an_offset_is_named_with_its_size_and_unit() {
    let s = signature(&eval(5, |_, _| 0.7));
    let t = &s.terms[0];
    assert_eq!(
        (t.term.as_str(), t.unit.as_str()),
        ("1", "N"),
        "{:?}",
        s.terms
    );
    // 4800 samples of sigma 0.1: the mean is known to 0.1/sqrt(4800) ~ 0.0015 N
    assert!(
        (t.coefficient - 0.7).abs() < 5.0 * t.stderr.max(0.0015),
        "{t:?}"
    );
    assert!(
        t.share > 0.95
            && t.meaning
                .contains(&format!("lacks about {} N everywhere", sig3(t.coefficient))),
        "{t:?}"
    );
    assert_eq!(s.terms.len(), 1, "{:?}", s.terms);
}

#[test]
fn pressure_times_direction_is_told_from_its_parts() {
    // friction -0.004 P_c sgn(dd/dt) (the pump compresses with d falling) and a 0.2 N offset
    let s = signature(&eval(7, |e, i| {
        let dir = e.variable(var::DIRECTION).unwrap()[i];
        let pc = e.variable(extra::P_C).unwrap()[i];
        0.2 + 0.004 * pc * dir
    }));
    let top = s
        .terms
        .iter()
        .max_by(|a, b| a.share.total_cmp(&b.share))
        .unwrap();
    assert_eq!(top.term, "P_c*sgn(v)", "{:?}", s.terms);
    assert_eq!(top.unit, "N/kPa");
    assert!((top.coefficient + 0.004).abs() < 1e-4, "{top:?}");
    assert!(s.terms.iter().any(|t| t.term == "1"), "{:?}", s.terms);
    assert!(s.explained("force") > 0.95);
    assert!(
        top.meaning.contains("friction that grows with pressure"),
        "{}",
        top.meaning
    );
}

#[test]
fn a_drift_in_time_is_named_t() {
    let s = signature(&eval(9, |e, i| 0.05 * e.time[i]));
    assert_eq!(s.terms[0].term, "t", "{:?}", s.terms);
    assert_eq!(s.terms[0].unit, "N/s");
    assert!(
        (s.terms[0].coefficient - 0.05).abs() < 0.005,
        "{:?}",
        s.terms[0]
    );
}

#[test]
fn units_and_figures_read_as_printed() {
    assert_eq!(unit_of("N", "kPa*mm/s"), "N/(kPa*mm/s)");
    assert_eq!(unit_of("kPa", ""), "kPa");
    assert_eq!(sig3(0.012345), "0.0123");
    assert_eq!(sig3(-12.345), "-12.3");
    assert_eq!(sig3(1234.5), "1234");
}

#[test]
fn seal_friction_reads_so_in_either_kind_and_its_opposite_does_not() {
    // The pump compresses with d falling and its friction adds to the compressive force
    // (+F_c while compressing); the actuator extends with d rising and its friction takes
    // from the push (-F_c while extending): evidence::friction_sign. Either way the term
    // is -F_c sgn(dd/dt), and the reverse sign is a force along the motion.
    let actuator = |mut e: Evaluation| {
        for v in &mut e.variables {
            if v.name == var::D {
                v.values.iter_mut().for_each(|x| *x = 120.0 - *x);
            }
        }
        e
    };
    for (kind, flip, friction) in [(Kind::Pump, false, 1.0), (Kind::Actuator, true, -1.0)] {
        for sign in [1.0, -1.0] {
            let f_c = 0.8 * sign;
            let mut e = eval(11, |e, i| {
                friction * f_c * e.variable(var::DIRECTION).unwrap()[i]
            });
            if flip {
                e = actuator(e);
            }
            let s = signature(&e);
            let t = s.terms.iter().find(|t| t.term == "sgn(v)");
            let t = t.unwrap_or_else(|| panic!("{kind:?} {f_c}: {:?}", s.terms));
            // 4800 samples of sigma 0.1
            assert!((t.coefficient + f_c).abs() < 0.01, "{kind:?}: {t:?}");
            assert_eq!(
                t.meaning.ends_with("seal friction"),
                f_c > 0.0,
                "{kind:?}: {}",
                t.meaning
            );
            assert_eq!(
                t.meaning.contains("the opposite of friction"),
                f_c < 0.0,
                "{kind:?}: {}",
                t.meaning
            );
        }
    }
}
