//! `sysid plan` (issue 12): for actuator logs at one speed with seal and viscous friction,
//! which the fit cannot tell apart, plan proposes a test at a second speed; simulating that
//! test and refitting on the old and new logs separates F_c and c_v with the standard
//! errors plan predicted.

use sysid::dataset::{ActuatorLog, Kind};
use sysid::fit::actuator::fit_actuator;
use sysid::fit::FitOptions;
use sysid::model::Effect;
use sysid::plan::{plan, PlanOptions, TestPlan};
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

/// The true friction: F_c = 1.5 N, c_v = 0.08 N*s/mm (0.4 N at the logs' 5 mm/s).
const F_C: f64 = 1.5;
const C_V: f64 = 0.08;

fn logs(cfg: &SynthConfig, prefix: &str) -> Vec<ActuatorLog> {
    let rig = Rig::default();
    let mut sim = simulate(cfg).unwrap();
    for l in &mut sim.logs {
        l.path = format!("{prefix}/{}", l.path);
    }
    sim.of(Kind::Actuator)
        .map(|l| l.to_actuator_log(&rig))
        .collect()
}

fn fit_both(logs: &[ActuatorLog]) -> sysid::fit::actuator::ActuatorFit {
    let opts = FitOptions {
        effects: vec![Effect::SealFriction, Effect::ViscousFriction],
        ..Default::default()
    };
    fit_actuator(logs, &Rig::default(), &opts).unwrap()
}

#[test]
fn one_speed_friction_gets_a_second_speed_that_separates_seal_from_viscous() {
    let mut cfg = SynthConfig {
        seed: 41,
        kinds: vec![Kind::Actuator],
        ..SynthConfig::default()
    }
    .with_effect(Effect::SealFriction, &[F_C])
    .with_effect(Effect::ViscousFriction, &[C_V]);
    // four logs at the default 5 mm/s: F_c + c_v v is all the data see of the friction
    assert_eq!(cfg.actuator.speed_mm_s, 5.0);
    let old = logs(&cfg, "old");
    let before = fit_both(&old).model_file;
    let se = |m: &sysid::modelfile::ModelFile, n: &str| m.parameters[n].stderr;

    let p = plan(
        &before,
        None,
        &PlanOptions {
            top: 3,
            ..Default::default()
        },
    )
    .unwrap();
    let best = &p.candidates[0];
    let TestPlan::Actuator(test) = &best.test else {
        panic!("plan proposes {:?}", best.test)
    };
    assert!(
        (test.speed_mm_s - 5.0).abs() > 1.0,
        "plan proposes the same speed: {}",
        best.meaning
    );
    assert!(
        best.meaning.contains("F_c/c_v ambiguity is resolved"),
        "{}",
        best.meaning
    );

    // play the proposed test on the same rig, with new noise, and refit on old + new
    best.test.apply(&mut cfg);
    cfg.seed = 42;
    let mut all = old.clone();
    all.extend(logs(&cfg, "new"));
    let after = fit_both(&all).model_file;
    for (name, truth) in [("F_c", F_C), ("c_v", C_V)] {
        let predicted = best.stderr_after[name];
        let (was, got) = (se(&before, name), se(&after, name));
        eprintln!("{name}: stderr {was} -> {got} measured, {predicted} predicted");
        // the prediction is linear (the Fisher information at the one-speed model) and the
        // noise floors are estimates from the data: +-30 %
        assert!(
            (got / predicted - 1.0).abs() < 0.3,
            "{name}: stderr {got} after the test, plan predicted {predicted} (was {was}); {}",
            best.meaning
        );
        assert!(got < 0.2 * was, "{name}: {was} -> {got} is no separation");
        let value = after.parameters[name].value;
        // the truth within 4 standard errors (a 1-in-15000 miss for a Gaussian estimate)
        assert!(
            (value - truth).abs() < 4.0 * got,
            "{name} = {value} +- {got}, truth {truth}"
        );
    }
}
