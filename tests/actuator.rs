//! Accuracy of `fit-actuator` on `sysid::synth` data (issue 4): clean data over several
//! seeds and rigs that differ from the nominal one, each actuator effect alone, and the
//! logs it must refuse. Start values come from rig.toml and the data, never the truth.

use sysid::dataset::{ActuatorLog, Kind};
use sysid::fit::actuator::{fit_actuator, ActuatorFit};
use sysid::fit::FitOptions;
use sysid::model::Effect;
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

fn config(seed: u64, v_t: f64, bore: f64) -> SynthConfig {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Actuator],
        ..SynthConfig::default()
    };
    cfg.truth.tank_volume_ml = v_t;
    cfg.truth.actuator_bore_mm = bore;
    cfg
}

fn logs(cfg: &SynthConfig) -> Vec<ActuatorLog> {
    let rig = Rig::default();
    simulate(cfg)
        .unwrap()
        .of(Kind::Actuator)
        .map(|l| l.to_actuator_log(&rig))
        .collect()
}

fn fit(cfg: &SynthConfig, effects: &[Effect]) -> ActuatorFit {
    fit_actuator(
        &logs(cfg),
        &Rig::default(),
        &FitOptions {
            effects: effects.to_vec(),
            start: None,
            ..Default::default()
        },
    )
    .unwrap()
}

fn assert_at_noise(f: &ActuatorFit, what: &str) {
    let m = &f.model_file.metrics;
    assert!(
        m.rmse.force_n <= 1.2 * m.noise_floor.force_n,
        "{what}: RMSE {} N, noise floor {} N",
        m.rmse.force_n,
        m.noise_floor.force_n
    );
}

fn rel(f: &ActuatorFit, name: &str, truth: f64) -> f64 {
    (f.model_file.value(name).unwrap() / truth - 1.0).abs()
}

#[test]
fn clean_logs_give_tank_volume_and_bore() {
    for (seed, v_t, bore) in [(1, 200.0, 32.5), (4, 236.0, 31.2), (9, 171.0, 34.0)] {
        let f = fit(&config(seed, v_t, bore), &[]);
        assert_at_noise(&f, "clean");
        assert!(
            rel(&f, "V_t", v_t) < 0.02,
            "seed {seed}: V_t {:?} vs {v_t}",
            f.model_file.value("V_t")
        );
        assert!(
            rel(&f, "bore", bore) < 0.01,
            "seed {seed}: bore {:?} vs {bore}",
            f.model_file.value("bore")
        );
        assert_eq!(
            f.model_file.metrics.regimes.len(),
            4,
            "one regime per initial pressure"
        );
    }
}

#[test]
fn each_effect_alone() {
    // (effect, true value, tolerance, relative?)
    let cases = [
        (Effect::SealFriction, 2.6, 0.10, true),
        (Effect::DeadVolume, 10.0, 0.15, true),
        (Effect::Polytropic, 1.12, 0.03, false),
        (Effect::Leak, 90.0, 0.20, true),
        (Effect::ActuatorLeak, 90.0, 0.20, true),
    ];
    for (e, value, tol, relative) in cases {
        let f = fit(&config(2, 221.0, 33.0).with_effect(e, &[value]), &[e]);
        assert_at_noise(&f, e.name());
        let name = e.params(Kind::Actuator)[0].name;
        let got = f.model_file.value(name).unwrap();
        let err = if relative {
            (got / value - 1.0).abs()
        } else {
            (got - value).abs()
        };
        assert!(err < tol, "{e}: {name} = {got}, truth {value}");
        assert!(
            rel(&f, "V_t", 221.0) < 0.02 && rel(&f, "bore", 33.0) < 0.01,
            "{e}: V_t/bore off"
        );
    }
}

#[test]
fn viscous_friction_alone_at_one_speed() {
    // one speed: c_v v is a constant offset while moving, zero at rest; the fit finds it
    let f = fit(
        &config(3, 205.0, 32.0).with_effect(Effect::ViscousFriction, &[0.4]),
        &[Effect::ViscousFriction],
    );
    assert_at_noise(&f, "viscous-friction");
    assert!(
        rel(&f, "c_v", 0.4) < 0.10,
        "c_v {:?}",
        f.model_file.value("c_v")
    );
}

#[test]
fn a_model_without_the_effect_stays_above_the_noise() {
    let f = fit(
        &config(2, 221.0, 33.0).with_effect(Effect::DeadVolume, &[10.0]),
        &[],
    );
    let m = &f.model_file.metrics;
    assert!(m.rmse.force_n > 2.0 * m.noise_floor.force_n, "{:?}", m.rmse);
}

#[test]
fn refuses_logs_without_an_edge_or_already_open() {
    let base = logs(&config(1, 200.0, 32.5));
    let mut no_edge = base.clone();
    no_edge[0].valve.iter_mut().for_each(|v| *v = 0.0);
    let e = fit_actuator(&no_edge, &Rig::default(), &FitOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no valve edge") && e.contains("actuator_01"),
        "{e}"
    );
    let mut open = base;
    open[3].valve.iter_mut().for_each(|v| *v = 1.0);
    let e = fit_actuator(&open, &Rig::default(), &FitOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("already open") && e.contains("actuator_04"),
        "{e}"
    );
}

#[test]
fn a_refit_from_a_parent_lands_on_the_same_optimum() {
    let cfg = config(5, 214.0, 32.9).with_effect(Effect::DeadVolume, &[7.0]);
    let first = fit(&cfg, &[Effect::DeadVolume]);
    let start = sysid::fit::Start::with_nuisance(&first.model_file, None);
    let again = fit_actuator(
        &logs(&cfg),
        &Rig::default(),
        &FitOptions {
            effects: vec![Effect::DeadVolume],
            start: Some(start),
            ..Default::default()
        },
    )
    .unwrap();
    for name in ["V_t", "bore", "V_d"] {
        let (a, b) = (
            first.model_file.parameters[name].clone(),
            again.model_file.parameters[name].clone(),
        );
        assert!(
            (a.value - b.value).abs() < 0.01 * a.stderr.max(1e-9) + 1e-9 * a.value.abs(),
            "{name}: {} vs {}",
            a.value,
            b.value
        );
    }
}
