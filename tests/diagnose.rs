//! Data with a hidden effect: for every effect of the catalogue, `sysid synth` data with
//! that effect alone; the baseline's diagnosis must recommend it, and the model with it
//! added must reach the noise floor and recover the parameter (issue 5). Clean data: no
//! recommendation, for every kind. Two pump effects at once: two rounds find both.

use sysid::dataset::Kind;
use sysid::diagnose::actuator::ActuatorSubject;
use sysid::diagnose::pump::PumpSubject;
use sysid::diagnose::transient::TransientSubject;
use sysid::diagnose::{diagnose, Diagnosis, Part, Subject};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, SynthConfig};

/// A subject over simulated logs of one kind, read through the nominal rig. Actuator
/// logs are simulated at two speeds (5 and 12 mm/s), the experiment that separates seal
/// from viscous friction (PHYSICS.md section 7).
fn subject(cfg: &SynthConfig, kind: Kind) -> Box<dyn Subject> {
    let mut sim = simulate(cfg).unwrap();
    if kind == Kind::Actuator {
        let mut fast = cfg.clone();
        fast.seed += 1000;
        fast.actuator.speed_mm_s = 12.0;
        for mut l in simulate(&fast).unwrap().logs {
            l.path = l.path.replace(".csv", "_fast.csv");
            sim.logs.push(l);
        }
    }
    subject_of(sim, kind)
}

fn subject_of(sim: sysid::synth::SimData, kind: Kind) -> Box<dyn Subject> {
    let rig = Rig::default();
    match kind {
        Kind::Pump => Box::new(PumpSubject::new(
            sim.of(kind).map(|l| l.to_pump_log(&rig)).collect(),
            rig,
        )),
        Kind::Actuator => Box::new(ActuatorSubject::new(
            sim.of(kind).map(|l| l.to_actuator_log(&rig)).collect(),
            rig,
        )),
        Kind::Transient => Box::new(TransientSubject::new(
            sim.of(kind).map(|l| l.to_transient_log(&rig)).collect(),
            rig,
        )),
    }
}

fn config(kind: Kind, seed: u64, effects: &[(Effect, &[f64])], rig: &[(&str, f64)]) -> SynthConfig {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![kind],
        ..SynthConfig::default()
    };
    // small pump logs: 20 Hz is plenty for strokes of several seconds
    cfg.pump = PumpPlan {
        sample_hz: 20.0,
        ..cfg.pump
    };
    for (e, v) in effects {
        cfg = cfg.with_kind_effect(kind, *e, v);
    }
    for (k, v) in rig {
        cfg.truth.set(k, *v).unwrap();
    }
    cfg
}

/// Fit the baseline (no effects) of `kind` on the subject, from the rig's nominal start.
fn baseline(s: &dyn Subject, kind: Kind, effects: &[Effect]) -> ModelFile {
    let model = match kind {
        Kind::Pump => "boyle",
        Kind::Actuator => "quasi-static",
        Kind::Transient => "ode2",
    };
    let start = ModelFile::new(kind, model, vec![], Rig::default().raw);
    s.fit(effects, &start, Part::All).unwrap()
}

/// A hidden effect: its values (file units), the seed, and the rig's departures.
type Case = (Effect, &'static [f64], u64, &'static [(&'static str, f64)]);

fn tolerance(e: Effect, name: &str, truth: f64) -> f64 {
    // The tolerances (pump and actuator issues).
    match (e, name) {
        (Effect::SealFriction, _) => 0.10 * truth,
        (Effect::ViscousFriction, _) => 0.20 * truth,
        (Effect::DeadVolume, _) => 0.15 * truth,
        (Effect::ValveCracking, _) => 0.15 * truth,
        (Effect::Polytropic, _) => 0.03,
        (Effect::Leak, _) => 0.20 * truth,
        (Effect::ActuatorLeak, _) => 0.20 * truth,
        (Effect::ValveDelay, _) => 1.0,
        (Effect::PressureDependence, _) => 0.05,
        (Effect::LineResonance, "f_r") => 0.03 * truth,
        (Effect::LineResonance, _) => f64::INFINITY,
        // the 5 % (issue 9)
        (Effect::LoadCellOffset, _) => 0.05 * truth.abs(),
        // issue 25's 10 %; a lag that is not there within 5 ms
        (Effect::SensorLag, _) if truth == 0.0 => 0.005,
        (Effect::SensorLag, _) => 0.10 * truth,
    }
}

fn check_found(kind: Kind, effect: Effect, values: &[f64], seed: u64, rig: &[(&str, f64)]) {
    let cfg = config(kind, seed, &[(effect, values)], rig);
    let s = subject(&cfg, kind);
    let base = baseline(s.as_ref(), kind, &[]);
    let d: Diagnosis = diagnose(s.as_ref(), &base).unwrap();
    let ctx = format!(
        "{} {effect} {values:?} seed {seed} rig {rig:?}: {}",
        kind.name(),
        d.verdict
    );
    assert_eq!(d.recommended.as_deref(), Some(effect.name()), "{ctx}");
    let c = d
        .candidates
        .iter()
        .find(|c| c.effect == effect.name())
        .unwrap();
    assert!(
        c.rmse.force_n <= 1.2 * d.noise_floor.force_n,
        "{ctx}: RMSE {} against noise floor {}",
        c.rmse.force_n,
        d.noise_floor.force_n
    );
    for (spec, truth) in effect.params(kind).iter().zip(values) {
        let got = c
            .parameters
            .get(spec.name)
            .unwrap_or_else(|| panic!("{ctx}: no {} among {:?}", spec.name, c.parameters.keys()))
            .value;
        let tol = tolerance(effect, spec.name, *truth);
        assert!(
            (got - truth).abs() <= tol,
            "{ctx}: {} = {got} against {truth} (tolerance {tol})",
            spec.name
        );
    }
}

#[test]
fn every_pump_effect_is_found_alone() {
    for (e, v, seed, rig) in pump_cases() {
        check_found(Kind::Pump, e, v, seed, rig);
    }
}

#[test]
fn every_actuator_effect_is_found_alone() {
    for (e, v, seed, rig) in actuator_cases() {
        check_found(Kind::Actuator, e, v, seed, rig);
    }
}

#[test]
fn every_transient_effect_is_found_alone() {
    for (e, v, seed, rig) in transient_cases() {
        check_found(Kind::Transient, e, v, seed, rig);
    }
}

#[test]
fn one_speed_cannot_tell_seal_from_viscous_friction_and_says_so() {
    let cfg = config(
        Kind::Actuator,
        71,
        &[(Effect::ViscousFriction, &[0.08])],
        &[],
    );
    let s = subject_of(simulate(&cfg).unwrap(), Kind::Actuator);
    let d = diagnose(s.as_ref(), &baseline(s.as_ref(), Kind::Actuator, &[])).unwrap();
    let summary: Vec<String> = d
        .candidates
        .iter()
        .map(|c| {
            format!(
                "{} dBIC {:.1} earns {} rmse {:.4}",
                c.effect, c.delta_bic, c.earns, c.rmse.force_n
            )
        })
        .collect();
    assert_eq!(d.recommended, None, "{}: {summary:?}", d.verdict);
    assert!(d.verdict.contains("second speed"), "{}", d.verdict);
}

#[test]
fn clean_data_gets_no_recommendation_for_any_kind() {
    for (kind, seed) in [
        (Kind::Pump, 51),
        (Kind::Actuator, 52),
        (Kind::Transient, 53),
    ] {
        let cfg = config(kind, seed, &[], &[("V_t", 195.0)]);
        let s = subject(&cfg, kind);
        let d = diagnose(s.as_ref(), &baseline(s.as_ref(), kind, &[])).unwrap();
        assert_eq!(
            d.recommended,
            None,
            "{} seed {seed}: {}",
            kind.name(),
            d.verdict
        );
        assert!(
            d.signature.terms.is_empty(),
            "{} seed {seed}: clean data claims {:?}",
            kind.name(),
            d.signature.terms
        );
    }
}

#[test]
fn two_pump_effects_are_found_in_two_rounds_and_a_third_says_none() {
    let cfg = config(
        Kind::Pump,
        61,
        &[
            (Effect::SealFriction, &[1.3]),
            (Effect::ValveCracking, &[10.0]),
        ],
        &[],
    );
    let s = subject(&cfg, Kind::Pump);
    let mut model = baseline(s.as_ref(), Kind::Pump, &[]);
    let mut found = vec![];
    for round in 0..2 {
        let d = diagnose(s.as_ref(), &model).unwrap();
        let name = d
            .recommended
            .clone()
            .unwrap_or_else(|| panic!("round {round}: {}", d.verdict));
        let e = Effect::from_name(&name).unwrap();
        found.push(e);
        let mut effects = model.effects.clone();
        effects.push(e);
        effects.sort();
        model = s.fit(&effects, &model, Part::All).unwrap();
    }
    found.sort();
    assert_eq!(found, vec![Effect::SealFriction, Effect::ValveCracking]);
    let d = diagnose(s.as_ref(), &model).unwrap();
    assert_eq!(d.recommended, None, "third round: {}", d.verdict);
}

/// The hidden-effect cases of pump logs: each effect twice, in different rigs.
fn pump_cases() -> [Case; 16] {
    [
        (Effect::SealFriction, &[1.0], 21, &[("V_t", 185.0)]),
        (
            Effect::SealFriction,
            &[2.1],
            121,
            &[("l2", 48.0), ("l1", 55.0)],
        ),
        (Effect::ViscousFriction, &[0.08], 22, &[("l1", 57.0)]),
        (Effect::ViscousFriction, &[0.03], 122, &[("V_t", 230.0)]),
        (Effect::DeadVolume, &[2.0], 23, &[("V_t", 215.0)]),
        (Effect::DeadVolume, &[1.2], 123, &[("bore2", 16.8)]),
        (Effect::ValveCracking, &[15.0], 24, &[]),
        (Effect::ValveCracking, &[8.0], 124, &[("V_t", 170.0)]),
        (Effect::Polytropic, &[1.2], 25, &[("bore1", 14.2)]),
        (Effect::Polytropic, &[1.1], 125, &[("V_t", 240.0)]),
        (Effect::Leak, &[300.0], 26, &[]),
        (Effect::Leak, &[700.0], 126, &[("l1", 57.0)]),
        (Effect::LoadCellOffset, &[0.7], 27, &[("V_t", 205.0)]),
        (Effect::LoadCellOffset, &[-0.5], 127, &[("bore2", 17.2)]),
        (Effect::SensorLag, &[0.0, 0.15], 28, &[("V_t", 205.0)]),
        (Effect::SensorLag, &[0.08, 0.3], 128, &[("bore2", 17.2)]),
    ]
}

/// The hidden-effect cases of actuator logs: each effect twice, in different rigs.
fn actuator_cases() -> [Case; 15] {
    [
        (Effect::SealFriction, &[2.5], 31, &[("V_t", 190.0)]),
        (Effect::SealFriction, &[1.4], 131, &[("bore_pa", 32.0)]),
        (Effect::ViscousFriction, &[0.06], 32, &[]),
        (Effect::ViscousFriction, &[0.1], 132, &[("V_t", 225.0)]),
        (Effect::DeadVolume, &[10.0], 33, &[("bore_pa", 33.0)]),
        (Effect::DeadVolume, &[6.0], 133, &[("V_t", 180.0)]),
        (Effect::Polytropic, &[1.25], 34, &[]),
        (Effect::Polytropic, &[1.1], 134, &[("bore_pa", 33.5)]),
        (Effect::Leak, &[90.0], 35, &[("V_t", 210.0)]),
        (Effect::Leak, &[200.0], 135, &[]),
        (Effect::ActuatorLeak, &[40.0], 38, &[("V_t", 205.0)]),
        (Effect::ActuatorLeak, &[150.0], 138, &[("bore_pa", 32.6)]),
        (Effect::LoadCellOffset, &[0.7], 36, &[("V_t", 195.0)]),
        (Effect::LoadCellOffset, &[-0.6], 136, &[("bore_pa", 32.8)]),
        (Effect::SensorLag, &[0.0, 0.15], 37, &[("V_t", 195.0)]),
    ]
}

/// The hidden-effect cases of transient logs: each effect twice, in different rigs.
fn transient_cases() -> [Case; 10] {
    [
        (Effect::ValveDelay, &[15.0], 41, &[("f_n", 9.0)]),
        (Effect::ValveDelay, &[6.0], 141, &[("zeta", 0.75)]),
        (Effect::PressureDependence, &[0.3], 42, &[]),
        (Effect::PressureDependence, &[0.5], 142, &[("f_n", 11.0)]),
        (Effect::LineResonance, &[45.0, 0.08], 43, &[("zeta", 0.65)]),
        (Effect::LineResonance, &[35.0, 0.05], 143, &[("f_n", 10.5)]),
        (Effect::LoadCellOffset, &[0.7], 44, &[("zeta", 0.72)]),
        (Effect::LoadCellOffset, &[-0.8], 144, &[("f_n", 9.5)]),
        // load-cell lags against rises of 34 ms and 42 ms (a valve delay in their place
        // leaves 2.5x and 1.5x the floor)
        (Effect::SensorLag, &[0.008], 45, &[("zeta", 0.72)]),
        (Effect::SensorLag, &[0.005], 145, &[("f_n", 8.0)]),
    ]
}

/// Every effect of the catalogue has a hidden-effect case for every kind it applies to,
/// and no case is of an effect the kind does not take: a new row of the catalogue fails
/// here until its cases are written.
#[test]
fn the_hidden_effect_cases_cover_the_catalogue() {
    for (kind, cases) in [
        (Kind::Pump, pump_cases().to_vec()),
        (Kind::Actuator, actuator_cases().to_vec()),
        (Kind::Transient, transient_cases().to_vec()),
    ] {
        for e in Effect::ALL {
            let n = cases.iter().filter(|c| c.0 == e).count();
            assert_eq!(n > 0, e.applies_to(kind), "{} {e}: {n} cases", kind.name());
        }
    }
}

/// The complete model, fitted on the training files, scores at the noise floor on the
/// held-out ones: its normalised RMS `sqrt(chi^2 / n)` is 1 up to the noise's own spread
/// (`1/sqrt(2n)`, about 1 % here) and the parameters' error from half the files (a few
/// per cent), so 1.10 bounds it. Each case hides one effect (and one the clean rig); the
/// model holds exactly the hidden ones. Held-out logs' nuisance values taken from their
/// readings instead of fitted scored the true models up to 16x the floor (an actuator's
/// `P_t0` from the readings before the valve opens sits above the pressure at the opening
/// by the leak over the closed phase) and 1.17-1.25x (a transient's command instant at
/// the middle of its sample interval).
#[test]
fn the_true_model_scores_at_the_noise_floor_on_held_out_files() {
    let mut cases: Vec<(Kind, Vec<Effect>, Case)> = vec![];
    for c in actuator_cases().into_iter().step_by(2) {
        cases.push((Kind::Actuator, vec![c.0], c));
    }
    for c in transient_cases().into_iter().step_by(2) {
        cases.push((Kind::Transient, vec![c.0], c));
    }
    cases.push((
        Kind::Actuator,
        vec![],
        (Effect::Leak, &[], 37, &[("V_t", 190.0)]),
    ));
    for (kind, effects, (e, v, seed, rig)) in cases {
        let hidden: Vec<(Effect, &[f64])> = if effects.is_empty() {
            vec![]
        } else {
            vec![(e, v)]
        };
        let cfg = config(kind, seed, &hidden, rig);
        let s = subject(&cfg, kind);
        let model = s
            .fit(&effects, &baseline(s.as_ref(), kind, &effects), Part::Train)
            .unwrap();
        let held = s.evaluate(&model, Part::Test).unwrap();
        let score = (held.chi2() / held.n() as f64).sqrt();
        assert!(
            score <= 1.10,
            "{} {effects:?} seed {seed}: held-out {score:.3} x the floor",
            kind.name()
        );
    }
}

/// A check valve's cracking pressure and a tank-pressure sensor that reads low leave
/// nearly the same pump logs (the valve opens `dP_c` above the logged pressure either
/// way; PHYSICS.md section 6): with cracking hidden the verdict recommends it and names
/// the look-alike, and the look-alike fitted instead finds `P_off = -dP_c` within 5 %
/// with each channel's RMSE within 10 % of the true model's. Each of the catalogue's
/// cracking cases.
#[test]
fn cracking_and_a_low_reading_tank_sensor_are_named_as_look_alikes() {
    for (e, v, seed, rig) in pump_cases() {
        if e != Effect::ValveCracking {
            continue;
        }
        let cfg = config(Kind::Pump, seed, &[(e, v)], rig);
        let s = subject(&cfg, Kind::Pump);
        let d = diagnose(s.as_ref(), &baseline(s.as_ref(), Kind::Pump, &[])).unwrap();
        assert_eq!(
            d.recommended.as_deref(),
            Some("valve-cracking"),
            "{}",
            d.verdict
        );
        assert!(
            d.verdict.contains("load-cell-offset")
                && d.verdict.contains("tare the pressure sensor"),
            "{}",
            d.verdict
        );
        let fitted = |effects: &[Effect]| {
            let m = s
                .fit(effects, &baseline(s.as_ref(), Kind::Pump, &[]), Part::All)
                .unwrap();
            let e = s.evaluate(&m, Part::All).unwrap();
            let rms = |r: &[f64]| (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt();
            (m, rms(&e.force_residual), rms(&e.pressure_residual))
        };
        let (truth, f_true, p_true) = fitted(&[Effect::ValveCracking]);
        let (alike, f_alike, p_alike) = fitted(&[Effect::LoadCellOffset]);
        let dp_c = truth.parameters["dP_c"].value;
        let p_off = alike.parameters["P_off"].value;
        assert!(
            (p_off + dp_c).abs() <= 0.05 * dp_c,
            "seed {seed}: P_off {p_off} against dP_c {dp_c}"
        );
        assert!(
            f_alike <= 1.1 * f_true && p_alike <= 1.1 * p_true,
            "seed {seed}: RMSE {f_alike} N, {p_alike} kPa against {f_true}, {p_true}"
        );
    }
}

/// A model file that is not at the optimum of its own effects is told to refit before
/// anything is added. The file: the true effects (polytropic, leak) with the stage
/// geometry where a round-by-round fit from a parent without the leak once settled
/// (bore1 11.25 mm, l1 at d_max, l2 42.6 mm: 11x the noise floor); a candidate fitted from
/// it reaches the floor with its effect fitted to nothing. The same effects fitted from
/// the rig's values are at the floor, and their diagnosis says so, not "refit".
#[test]
fn a_model_stuck_off_its_optimum_is_told_to_refit_first() {
    let cfg = config(
        Kind::Pump,
        3144,
        &[(Effect::Polytropic, &[1.1616]), (Effect::Leak, &[442.5365])],
        &[],
    );
    let s = subject(&cfg, Kind::Pump);
    let fresh = baseline(s.as_ref(), Kind::Pump, &[Effect::Polytropic, Effect::Leak]);
    let d = diagnose(s.as_ref(), &fresh).unwrap();
    assert!(!d.verdict.contains("refit first"), "{}", d.verdict);
    assert_eq!(d.recommended, None, "{}", d.verdict);
    let mut stuck = fresh.clone();
    for (name, v) in [
        ("bore1", 11.2463),
        ("l1", 103.9994),
        ("l2", 42.6329),
        ("V_t", 198.1377),
    ] {
        stuck.parameters.get_mut(name).unwrap().value = v;
    }
    let d = diagnose(s.as_ref(), &stuck).unwrap();
    assert_eq!(d.recommended, None, "{}", d.verdict);
    assert!(d.verdict.starts_with("refit first"), "{}", d.verdict);
    assert!(
        d.verdict.contains("--effects polytropic,leak"),
        "{}",
        d.verdict
    );
}
