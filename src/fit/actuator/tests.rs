//! The actuator fit on logs of its own forward model.

use super::*;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Logs from this crate's own forward model (mechanics only): hold 1 s shut, open,
/// hold 0.5 s, extend 100 mm at 10 mm/s, at 50 Hz.
fn synth(truth: &ActuatorModel, pressures_kpa: &[f64], seed: u64) -> Vec<ActuatorLog> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (nf, np, nd) = (
        Normal::new(0.0, 0.05).unwrap(),
        Normal::new(0.0, 150.0).unwrap(),
        Normal::new(0.0, 2e-6).unwrap(),
    );
    pressures_kpa
        .iter()
        .enumerate()
        .map(|(k, &g)| {
            let t: Vec<f64> = (0..625).map(|i| i as f64 * 0.02).collect();
            let d_true: Vec<f64> = t
                .iter()
                .map(|&t| (0.01 * (t - 1.5)).clamp(0.0, 0.1))
                .collect();
            // PHYSICS.md "Motion between samples": the samples on the corners (75, at
            // the onset, and 575, at the stop) have not left their rest values
            let speed: Vec<f64> = (0..t.len())
                .map(|i| if (76..575).contains(&i) { 0.01 } else { 0.0 })
                .collect();
            let motion = Motion::from_extension_speeds(&speed);
            let edge = 50;
            let (f, p) = truth.simulate(&t, &d_true, edge, g * KPA, &motion);
            ActuatorLog {
                path: PathBuf::from(format!("mem/act{k}.csv")),
                force: f.iter().map(|v| v + nf.sample(&mut rng)).collect(),
                p_tank: p.iter().map(|v| v + np.sample(&mut rng)).collect(),
                d: d_true.iter().map(|v| v + nd.sample(&mut rng)).collect(),
                valve: (0..t.len()).map(|i| (i >= edge) as i32 as f64).collect(),
                lines: (0..t.len()).map(|i| i + 2).collect(),
                excluded: vec![],
                t,
            }
        })
        .collect()
}

fn truth() -> ActuatorModel {
    ActuatorModel::baseline(214.0 * ML, 33.1 * MM, 101_325.0, 0.0)
}

#[test]
fn recovers_tank_volume_and_bore_from_clean_logs() {
    let logs = synth(&truth(), &[120.0, 200.0, 290.0], 1);
    let f = fit_actuator(&logs, &Rig::default(), &FitOptions::default()).unwrap();
    let m = &f.model_file;
    let vt = m.value("V_t").unwrap();
    let bore = m.value("bore").unwrap();
    assert!((vt / 214.0 - 1.0).abs() < 0.02, "V_t {vt}");
    assert!((bore / 33.1 - 1.0).abs() < 0.01, "bore {bore}");
    assert!(
        m.metrics.rmse.force_n <= 1.2 * m.metrics.noise_floor.force_n,
        "{:?}",
        m.metrics
    );
    assert_eq!(m.metrics.regimes.len(), 3);
}

#[test]
fn each_effect_alone_is_recovered() {
    let cases: [(Effect, f64, f64); 5] = [
        (Effect::SealFriction, 2.3, 0.1),
        (Effect::DeadVolume, 9.0, 0.15),
        (Effect::Polytropic, 1.17, 0.03),
        (Effect::Leak, 100.0, 0.2),
        (Effect::ActuatorLeak, 100.0, 0.2),
    ];
    for (e, value, tol) in cases {
        let mut a = truth();
        match e {
            Effect::SealFriction => a.f_c = value,
            Effect::DeadVolume => a.v_d = value * ML,
            Effect::Polytropic => a.n = value,
            Effect::Leak => a.tau = value,
            Effect::ActuatorLeak => a.tau_a = value,
            Effect::ViscousFriction
            | Effect::ValveCracking
            | Effect::ValveDelay
            | Effect::PressureDependence
            | Effect::LineResonance
            | Effect::LoadCellOffset
            | Effect::SensorLag => unreachable!("no case for {e}"),
        }
        let logs = synth(&a, &[120.0, 200.0, 290.0], 2);
        let f = fit_actuator(
            &logs,
            &Rig::default(),
            &FitOptions {
                effects: vec![e],
                start: None,
                ..Default::default()
            },
        )
        .unwrap();
        let name = e.params(Kind::Actuator)[0].name;
        let got = f.model_file.value(name).unwrap();
        let err = if e == Effect::Polytropic {
            (got - value).abs()
        } else {
            (got / value - 1.0).abs()
        };
        assert!(err < tol, "{e}: {got} vs {value}");
        let m = &f.model_file.metrics;
        assert!(
            m.rmse.force_n <= 1.2 * m.noise_floor.force_n,
            "{e}: {:?}",
            m.rmse
        );
    }
}

#[test]
fn a_log_without_an_edge_is_refused() {
    let mut logs = synth(&truth(), &[200.0], 3);
    logs[0].valve.iter_mut().for_each(|v| *v = 0.0);
    let e = fit_actuator(&logs, &Rig::default(), &FitOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no valve edge"), "{e}");
}
