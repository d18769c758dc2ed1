//! Residual signatures (issue 9, part 1) on `sysid::synth` data, several seeds: clean data
//! claims no term; an effect outside the catalogue is named by the term it is made of.
//!
//! The hidden effects are added to the simulated logs' force here, from the simulation's
//! own noise-free channels: the baseline simulator has no friction, so its clean force is
//! `(P_c) A(d)` (PHYSICS.md section 3) and `P_c = F_clean / A(d)`, with `A(d)` written
//! again from the page.

use std::f64::consts::PI;
use sysid::dataset::Kind;
use sysid::diagnose::pump::PumpSubject;
use sysid::diagnose::{diagnose, Diagnosis, Part, Subject};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, SimData, SimLog, SynthConfig};

/// Active area of the two-stage pump, m^2 (PHYSICS.md section 3: bore 17 mm below
/// l2 = 50 mm, 14 mm above l1 = 56 mm, linear between).
fn area(d: f64) -> f64 {
    let (a1, a2) = (PI * 0.007f64.powi(2), PI * 0.0085f64.powi(2));
    if d <= 0.050 {
        a2
    } else if d > 0.056 {
        a1
    } else {
        a2 + (a1 - a2) * (d - 0.050) / 0.006
    }
}

fn sim(seed: u64) -> SimData {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Pump],
        ..SynthConfig::default()
    };
    cfg.pump = PumpPlan {
        sample_hz: 20.0,
        ..cfg.pump
    };
    simulate(&cfg).unwrap()
}

/// Add `extra(P_c Pa, sgn(dd/dt), t s)` (N, compressive positive) to every pump log's
/// measured force; the logged Load is `-F`.
fn add_force(data: &mut SimData, extra: impl Fn(f64, f64, f64) -> f64) {
    let rig = Rig::default();
    for log in data.logs.iter_mut().filter(|l| l.kind == Kind::Pump) {
        let n = log.t.len();
        for i in 0..n {
            let d = rig.pump_initial_length + log.clean.extension[i];
            let p_c = -log.clean.load[i] / area(d);
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            // the noise-free extension: moving when it changes by more than 1 um a sample
            let dd = log.clean.extension[b] - log.clean.extension[a];
            let sgn = if dd.abs() > 1e-6 * (b - a) as f64 {
                dd.signum()
            } else {
                0.0
            };
            log.measured.load[i] -= extra(p_c, sgn, log.t[i]);
        }
    }
}

fn subject(data: &SimData) -> PumpSubject {
    let rig = Rig::default();
    let logs = data
        .of(Kind::Pump)
        .map(|l: &SimLog| l.to_pump_log(&rig))
        .collect();
    PumpSubject::new(logs, rig)
}

fn fit(s: &PumpSubject, effects: &[Effect]) -> ModelFile {
    let start = ModelFile::new(Kind::Pump, "boyle", vec![], Rig::default().raw);
    s.fit(effects, &start, Part::All).unwrap()
}

fn top(d: &Diagnosis, channel: &str) -> String {
    d.signature
        .terms
        .iter()
        .filter(|t| t.channel == channel)
        .max_by(|a, b| a.share.total_cmp(&b.share))
        .map(|t| t.term.clone())
        .unwrap_or_default()
}

#[test]
fn clean_data_claims_no_term() {
    for seed in [3, 103] {
        let data = sim(seed);
        let s = subject(&data);
        let d = diagnose(&s, &fit(&s, &[])).unwrap();
        assert!(
            d.signature.terms.is_empty(),
            "seed {seed}: {:?}",
            d.signature.terms
        );
        assert!(d.recommended.is_none(), "seed {seed}: {}", d.verdict);
    }
}

#[test]
fn pressure_dependent_friction_is_named_after_seal_friction() {
    // F = (F0 + k P_c) sgn, compressive positive while compressing (dd/dt < 0): the
    // friction opposes the motion, so it adds -(F0 + k P_c) sgn(dd/dt).
    let (f0, k) = (0.5, 0.012); // N, N/kPa
    for seed in [5, 105] {
        let mut data = sim(seed);
        add_force(&mut data, |p_c, sgn, _| -(f0 + k * p_c / 1e3) * sgn);
        let s = subject(&data);
        let model = fit(&s, &[Effect::SealFriction]);
        let d = diagnose(&s, &model).unwrap();
        let ctx = format!("seed {seed}: {:?}; {}", d.signature.terms, d.verdict);
        assert_eq!(top(&d, "force"), "P_c*sgn(v)", "{ctx}");
        let t = d
            .signature
            .terms
            .iter()
            .find(|t| t.term == "P_c*sgn(v)")
            .unwrap();
        assert_eq!(t.unit, "N/kPa");
        // The residual of a fitted model: F_c and the gas parameters have taken up part of
        // the term, so its coefficient is k less what they absorbed; 25 % allows that.
        assert!((-t.coefficient - k).abs() < 0.25 * k, "{ctx}");
        assert!(
            t.meaning.contains("friction that grows with pressure"),
            "{ctx}"
        );
    }
}

#[test]
fn a_load_cell_offset_is_named_an_offset() {
    // A model fitted before the load cell lost its tare, diagnosed on logs read 0.7 N
    // high. (Refitted on the offset logs, the gas parameters take up most of the offset
    // while the pump compresses and the residual is an offset of the extension only.)
    for seed in [7, 107] {
        let clean = sim(seed);
        let model = fit(&subject(&clean), &[]);
        let mut data = sim(seed + 1);
        add_force(&mut data, |_, _, _| 0.7);
        let d = diagnose(&subject(&data), &model).unwrap();
        let ctx = format!("seed {seed}: {:?}; {}", d.signature.terms, d.verdict);
        assert_eq!(top(&d, "force"), "1", "{ctx}");
        let t = d.signature.terms.iter().find(|t| t.term == "1").unwrap();
        // the model's own error on new logs is at the noise floor: 0.7 N within 5 %
        assert!((t.coefficient - 0.7).abs() < 0.035, "{ctx}");
        assert!(d.verdict.contains("offset"), "{ctx}");
    }
}

#[test]
fn a_drift_in_time_is_named_t() {
    for seed in [9, 109] {
        let mut data = sim(seed);
        add_force(&mut data, |_, _, t| 0.02 * t);
        let s = subject(&data);
        let d = diagnose(&s, &fit(&s, &[])).unwrap();
        let ctx = format!("seed {seed}: {:?}; {}", d.signature.terms, d.verdict);
        assert_eq!(top(&d, "force"), "t", "{ctx}");
    }
}

/// Pump logs at 20 Hz with seal friction and the hidden force term `term` (`v` = dd/dt
/// mm/s, the pump's convention), diagnosed after `seal-friction`: the signature's `v` term.
fn velocity_term(seed: u64, term: &str) -> (f64, f64, String, Diagnosis) {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Pump],
        force_terms: vec![term.to_string()],
        ..SynthConfig::default()
    }
    .with_effect(Effect::SealFriction, &[1.5]);
    cfg.pump = PumpPlan {
        sample_hz: 20.0,
        ..cfg.pump
    };
    let s = subject(&simulate(&cfg).unwrap());
    let d = diagnose(&s, &fit(&s, &[Effect::SealFriction])).unwrap();
    let t = d
        .signature
        .terms
        .iter()
        .find(|t| t.term == "v")
        .unwrap_or_else(|| panic!("seed {seed}, {term}: no v term in {:?}", d.signature.terms))
        .clone();
    (t.coefficient, t.stderr, t.meaning, d)
}

#[test]
fn friction_that_falls_with_speed_never_reads_as_damping() {
    // -(1.5 - 0.1 |v|) sgn(v): seal friction that weakens with speed. In the pump's
    // convention damping is -c_v v, so +0.1 v is the opposite of damping; seal friction
    // takes the constant part, and v and sgn(v) differ at two speeds (10 and 5 mm/s).
    for seed in [11, 111, 211] {
        let (c, se, meaning, d) = velocity_term(seed, "0.1*v");
        let ctx = format!("seed {seed}: {c} ± {se}: {meaning}; {}", d.verdict);
        assert!(c > 3.0 * se, "{ctx}");
        // the gas parameters and F_c absorb a little of it, as in the P_c*sgn(v) case
        assert!((c - 0.1).abs() < 0.25 * 0.1, "{ctx}");
        assert!(
            meaning.contains("friction that falls with speed") && !meaning.contains("damping:"),
            "{ctx}"
        );
        assert!(!d.verdict.contains("damping: viscous friction"), "{ctx}");
    }
}

#[test]
fn damping_still_reads_as_viscous_friction() {
    // -c_v v with c_v 0.05 N*s/mm, the catalogue's viscous friction written as a term:
    // viscous-friction earns and the signature names the same damping
    for seed in [13, 113, 213] {
        let (c, se, meaning, d) = velocity_term(seed, "-0.05*v");
        let ctx = format!("seed {seed}: {c} ± {se}: {meaning}; {}", d.verdict);
        assert!(c < -3.0 * se, "{ctx}");
        assert!((c + 0.05).abs() < 0.25 * 0.05, "{ctx}");
        assert!(meaning.ends_with("damping: viscous friction"), "{ctx}");
        assert_eq!(d.recommended.as_deref(), Some("viscous-friction"), "{ctx}");
    }
}
