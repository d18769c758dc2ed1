//! Where a leak is (issue 26, section 4): the tank's `leak` loses gas whether or not the
//! valve is open, the actuator's `actuator-leak` only while it is open. On actuator logs
//! with either (tau 40 s) and seal friction (1.5 N), at two speeds, `diagnose` names the
//! right leak, its evidence says so from the closed phase, and the loop of `--add`s ends
//! with both channels at their noise floors.

use sysid::dataset::Kind;
use sysid::diagnose::actuator::ActuatorSubject;
use sysid::diagnose::{diagnose, Part, Subject};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

/// Actuator logs at two pressures, each at 5 and 12 mm/s, with `leak` seal friction.
fn subject(leak: Effect, seed: u64) -> ActuatorSubject {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Actuator],
        ..SynthConfig::default()
    };
    cfg.actuator.p_t0_kpa = vec![120.0, 220.0, 170.0, 250.0];
    cfg.actuator.speeds_mm_s = vec![5.0, 5.0, 12.0, 12.0];
    let cfg = cfg
        .with_kind_effect(Kind::Actuator, leak, &[40.0])
        .with_kind_effect(Kind::Actuator, Effect::SealFriction, &[1.5]);
    let rig = Rig::default();
    let sim = simulate(&cfg).unwrap();
    ActuatorSubject::new(
        sim.of(Kind::Actuator)
            .map(|l| l.to_actuator_log(&rig))
            .collect(),
        rig,
    )
}

/// The loop a user runs: diagnose, add what it recommends, refit, until it recommends
/// nothing (at most four rounds). Returns the effects in the order added, the evidence of
/// each recommended leak when it was recommended, and the last model.
fn the_loop(s: &ActuatorSubject) -> (Vec<Effect>, Vec<String>, ModelFile) {
    let start = ModelFile::new(Kind::Actuator, "quasi-static", vec![], Rig::default().raw);
    let mut model = s.fit(&[], &start, Part::All).unwrap();
    let (mut added, mut evidence) = (vec![], vec![]);
    for _ in 0..4 {
        let d = diagnose(s, &model).unwrap();
        let Some(name) = d.recommended.clone() else {
            return (added, evidence, model);
        };
        let e = Effect::from_name(&name).unwrap();
        if matches!(e, Effect::Leak | Effect::ActuatorLeak) {
            let c = d.candidates.iter().find(|c| c.effect == name).unwrap();
            evidence.push(c.evidence.clone());
        }
        added.push(e);
        let mut effects = model.effects.clone();
        effects.push(e);
        model = s.fit(&effects, &model, Part::All).unwrap();
    }
    panic!("still recommending after four rounds: {added:?}");
}

fn check(truth: Effect, seed: u64) {
    let wrong = match truth {
        Effect::Leak => Effect::ActuatorLeak,
        _ => Effect::Leak,
    };
    let s = subject(truth, seed);
    let (added, evidence, model) = the_loop(&s);
    let ctx = format!("{truth} seed {seed}: added {added:?}, evidence {evidence:?}");
    assert!(added.contains(&truth), "{ctx}");
    assert!(!added.contains(&wrong), "{ctx}");
    // the evidence names the closed phase the right way
    let words = match truth {
        Effect::Leak => "loses pressure against the model before the valve opens as well",
        _ => "holds its pressure before the valve opens",
    };
    assert!(evidence.iter().any(|e| e.contains(words)), "{ctx}");
    // both channels at their floors: 1.1x leaves room for the noise floor's own estimate
    // (a few per cent from the second differences) and the fitted parameters
    let (r, f) = (&model.metrics.rmse, &model.metrics.noise_floor);
    assert!(
        r.force_n <= 1.1 * f.force_n,
        "{ctx}: force {r:?} against {f:?}"
    );
    let (rp, fp) = (r.pressure_kpa.unwrap(), f.pressure_kpa.unwrap());
    assert!(rp <= 1.1 * fp, "{ctx}: pressure {rp} kPa against {fp} kPa");
    // and the leak's time constant recovered within the actuator's 20 % (issue 5)
    let name = truth.params(Kind::Actuator)[0].name;
    let tau = model.value(name).unwrap();
    assert!((tau / 40.0 - 1.0).abs() < 0.2, "{ctx}: {name} = {tau}");
}

#[test]
fn a_seal_leak_is_named_as_the_actuators() {
    for seed in [1, 2, 3] {
        check(Effect::ActuatorLeak, seed);
    }
}

#[test]
fn a_tank_leak_is_named_as_the_tanks() {
    for seed in [1, 2, 3] {
        check(Effect::Leak, seed);
    }
}
