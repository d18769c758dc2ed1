//! The delta-method force band of the lumped model (issue 12) against Monte Carlo: the
//! parameters drawn from N(theta, C), the force evaluated at a few states, the sample
//! standard deviation compared with `force_band`'s sigma.

use crate::export::model_file;
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use sysid::dataset::Kind;
use sysid::model::actuator::ActuatorModel;
use sysid::model::lumped::{PneuState, PneumaticModel};
use sysid::model::pump::PumpModel;
use sysid::model::transient::TransientModel;
use sysid::model::Effect;
use sysid::modelfile::{Covariance, ModelFile};

/// Give `m` a covariance: standard deviations `rel` of each value, correlations from
/// `B B^T + I` normalised (a fixed random `B`, so the parameters move together).
pub(crate) fn with_covariance(mut m: ModelFile, rel: f64, seed: u64) -> ModelFile {
    let names: Vec<String> = m.parameters.keys().cloned().collect();
    let n = names.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let b = DMatrix::<f64>::from_fn(n, n, |_, _| StandardNormal.sample(&mut rng));
    let a = &b * b.transpose() + DMatrix::<f64>::identity(n, n);
    let sd: Vec<f64> = names
        .iter()
        .map(|k| rel * m.value(k).unwrap().abs())
        .collect();
    let matrix = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| a[(i, j)] / (a[(i, i)] * a[(j, j)]).sqrt() * sd[i] * sd[j])
                .collect()
        })
        .collect();
    for (k, s) in names.iter().zip(&sd) {
        m.parameters.get_mut(k).unwrap().stderr = *s;
    }
    m.covariance = Covariance { names, matrix };
    m
}

/// A pump, an actuator and a transient file with plausible values (PHYSICS.md), every
/// parameter uncertain by 2 % and correlated with the others of its file.
pub(crate) fn files() -> [ModelFile; 3] {
    use Effect::*;
    let pump = model_file(
        Kind::Pump,
        "boyle",
        vec![
            SealFriction,
            ViscousFriction,
            DeadVolume,
            ValveCracking,
            Polytropic,
        ],
        &[
            ("V_t", 200.0, "mL"),
            ("bore1", 14.0, "mm"),
            ("bore2", 17.0, "mm"),
            ("l2", 50.0, "mm"),
            ("l1", 56.0, "mm"),
            ("V_c", 1.5, "mL"),
            ("F_c", 1.5, "N"),
            ("c_v", 0.05, "N*s/mm"),
            ("dP_c", 12.0, "kPa"),
            ("n", 1.15, ""),
        ],
    );
    let actuator = model_file(
        Kind::Actuator,
        "quasi-static",
        vec![DeadVolume, Polytropic],
        &[
            ("V_t", 200.0, "mL"),
            ("bore", 32.5, "mm"),
            ("V_d", 8.0, "mL"),
            ("n", 1.15, ""),
        ],
    );
    let (w, z, k3) = (2.0 * std::f64::consts::PI * 12.0, 0.6, 1.02);
    let transient = model_file(
        Kind::Transient,
        "ode2",
        vec![ValveDelay],
        &[
            ("k1", k3 / (w * w), "s^2"),
            ("k2", 2.0 * z * k3 / w, "s"),
            ("k3", k3, ""),
            ("tau_d", 9.0, "ms"),
        ],
    );
    [
        with_covariance(pump, 0.02, 1),
        with_covariance(actuator, 0.02, 2),
        with_covariance(transient, 0.02, 3),
    ]
}

/// The states: each is where the force is near-linear in the parameters over their 2 %
/// spread, away from a kink in parameter space (the pump valve opening, the end of the
/// valve delay), where a linearised band does not hold.
fn states() -> Vec<(&'static str, PneuState)> {
    let s = |d, d_dot, p_kpa, valve_open, t_ms| PneuState {
        d,
        d_dot,
        p_tank_gauge: p_kpa * 1e3,
        valve_open,
        t_since_open: t_ms * 1e-3,
    };
    vec![
        // the chamber still closed: about 15 kPa above ambient against a 150 kPa tank
        ("pump, chamber closed", s(0.09, -0.1, 150.0, false, 0.0)),
        // the chamber long open: tank plus cracking pressure on the stage-2 area
        ("pump, valve open", s(0.02, -0.2, 150.0, false, 0.0)),
        // the actuator settled (delta = 1 / k3) and while delta still rises, 21 ms after
        // the 9 ms delay (its spread of 0.18 ms stays far from the delay's end)
        ("actuator, settled", s(0.03, 0.3, 200.0, true, 400.0)),
        ("actuator, rising", s(0.03, 0.3, 200.0, true, 30.0)),
    ]
}

#[test]
fn the_force_band_matches_monte_carlo() {
    let [p, a, t] = files();
    let model = PneumaticModel::from_model_files(&p, &a, &t).unwrap();
    let states = states();
    let bands: Vec<_> = states
        .iter()
        .map(|(_, s)| model.force_band(s, 0.95).unwrap())
        .collect();

    // draw each file's parameters from N(theta, C) through C = L L^T
    let draws = 4000;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let mut draw = |m: &ModelFile| {
        let c = &m.covariance;
        let n = c.names.len();
        let l = DMatrix::from_fn(n, n, |i, j| c.matrix[i][j])
            .cholesky()
            .expect("the test's covariance is positive definite")
            .l();
        let zv = DMatrix::<f64>::from_fn(n, 1, |_, _| StandardNormal.sample(&mut rng));
        let shift = l * zv;
        let mut out = m.clone();
        for (i, name) in c.names.iter().enumerate() {
            out.parameters.get_mut(name).unwrap().value += shift[i];
        }
        out
    };
    let mut samples = vec![vec![]; states.len()];
    for _ in 0..draws {
        let m = PneumaticModel::new(
            PumpModel::from_model_file(&draw(&p)).unwrap(),
            ActuatorModel::from_model_file(&draw(&a)).unwrap(),
            TransientModel::from_model_file(&draw(&t)).unwrap(),
        );
        for (k, (_, s)) in states.iter().enumerate() {
            samples[k].push(m.force(s));
        }
    }

    // a sample standard deviation of N normal draws has relative standard error
    // 1/sqrt(2N) (1.1 % here): allow 4 of them, plus 1 % for the curvature the band
    // leaves out (second-order terms of a 2 % spread change sigma by about 1e-4)
    let tol = 4.0 / (2.0 * draws as f64).sqrt() + 0.01;
    // the share inside the 95 % band: binomial, 4 standard errors
    let share_tol = 4.0 * (0.05f64 * 0.95 / draws as f64).sqrt();
    for (((name, s), b), ys) in states.iter().zip(&bands).zip(&samples) {
        let n = ys.len() as f64;
        let mean = ys.iter().sum::<f64>() / n;
        let sd = (ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let inside = ys.iter().filter(|y| (b.lo..=b.hi).contains(*y)).count() as f64 / n;
        println!(
            "{name}: F = {:.4} N, delta-method sigma {:.5} N, Monte Carlo {sd:.5} N ({:+.2} %), {:.1} % inside the 95 % band",
            b.nominal,
            b.sigma,
            100.0 * (sd / b.sigma - 1.0),
            100.0 * inside
        );
        assert_eq!(b.nominal, model.force(s));
        assert!(
            b.sigma > 1e-4 * b.nominal.abs(),
            "{name}: a band of {}",
            b.sigma
        );
        assert!(
            (sd / b.sigma - 1.0).abs() < tol,
            "{name}: {sd} vs {}",
            b.sigma
        );
        assert!((inside - 0.95).abs() < share_tol, "{name}: {inside}");
        assert!((b.hi - b.nominal - 1.959964 * b.sigma).abs() < 1e-6 * b.sigma);
    }
}

#[test]
fn no_force_no_band_and_the_level_is_a_probability() {
    let [p, a, t] = files();
    let model = PneumaticModel::from_model_files(&p, &a, &t).unwrap();
    let extending = PneuState {
        d: 0.05,
        d_dot: 0.2,
        p_tank_gauge: 150e3,
        valve_open: false,
        t_since_open: 0.0,
    };
    let b = model.force_band(&extending, 0.95).unwrap();
    assert_eq!((b.nominal, b.sigma, b.lo, b.hi), (0.0, 0.0, 0.0, 0.0));
    for level in [0.0, 1.0, 95.0] {
        let e = model.force_band(&extending, level).unwrap_err().to_string();
        assert!(e.contains("between 0 and 1"), "{e}");
    }
    // a model assembled from parts has no covariance to draw on
    let parts = PneumaticModel::new(
        model.pump.clone(),
        model.actuator.clone(),
        model.transient.clone(),
    );
    let e = parts.force_band(&extending, 0.95).unwrap_err().to_string();
    assert!(e.contains("from_model_files"), "{e}");
}
