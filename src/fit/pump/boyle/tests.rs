//! Tests of the Boyle-law fit on logs from its own forward model (the fitter's
//! mechanics; `tests/pump.rs` checks the physics against `sysid synth`).

use super::*;
use crate::dataset::PumpLog;
use crate::fit::pump::fit_pump;
use crate::fit::FitOptions;
use crate::model::pump::Geometry;
use crate::model::Effect;
use crate::segment::strokes;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// A pump log from this module's own forward model (checks the fitter's mechanics,
/// not the physics): strokes 104 -> 4 mm with dwells, noise on every channel.
pub(crate) fn own_log(
    truth: &BoyleParams,
    hz: f64,
    speed: f64,
    n_strokes: usize,
    p_start: f64,
    seed: u64,
) -> PumpLog {
    let (mut t, mut d) = (vec![], vec![]);
    let (top, bottom) = (0.104, 0.004);
    let travel = (top - bottom) / speed;
    let period = travel * 2.0 + 0.2 + 0.5;
    let total = 1.0 + period * n_strokes as f64;
    let mut i = 0;
    loop {
        let tt = i as f64 / hz;
        if tt > total {
            break;
        }
        let ph = (tt - 1.0).max(0.0) % period;
        let dd = if tt < 1.0 {
            top
        } else if ph < travel {
            top - speed * ph
        } else if ph < travel + 0.2 {
            bottom
        } else if ph < 2.0 * travel + 0.2 {
            bottom + speed * (ph - travel - 0.2)
        } else {
            top
        };
        t.push(tt);
        d.push(dd);
        i += 1;
    }
    let m = strokes::motion(&t, &d);
    let sim = truth.simulate(&t, &d, &m, p_start);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (nf, np, nd) = (
        Normal::new(0.0, 0.05).unwrap(),
        Normal::new(0.0, 150.0).unwrap(),
        Normal::new(0.0, 2e-6).unwrap(),
    );
    PumpLog {
        path: format!("own-{seed}.csv").into(),
        force: sim.force.iter().map(|f| f + nf.sample(&mut rng)).collect(),
        p_tank: sim.p_tank.iter().map(|p| p + np.sample(&mut rng)).collect(),
        d: d.iter().map(|x| x + nd.sample(&mut rng)).collect(),
        lines: (0..t.len()).map(|i| i + 2).collect(),
        excluded: vec![],
        t,
    }
}

pub(crate) fn truth() -> BoyleParams {
    BoyleParams {
        p0: 101_325.0,
        v_t: 230e-6,
        geometry: Geometry::new(0.0142, 0.0168, 0.048, 0.0555, 0.0),
        f_c: 0.0,
        c_v: 0.0,
        dp_c: 0.0,
        n: 1.0,
        leak_rate: 0.0,
    }
}

#[test]
fn the_forward_difference_jacobian_matches_central_differences() {
    let mut tr = truth();
    tr.f_c = 1.0;
    tr.n = 1.1;
    let logs = vec![
        own_log(&tr, 10.0, 0.01, 3, 0.0, 5),
        own_log(&tr, 10.0, 0.01, 2, 80e3, 6),
    ];
    let rig = Rig::default();
    let prepared = super::super::prepare::prepare(&logs, &rig).unwrap();
    let layout = BoyleLayout::new(
        vec![Effect::SealFriction, Effect::Polytropic, Effect::Leak],
        2,
        &rig,
    );
    let none = crate::fit::user_terms::UserTerms::default();
    let problem = BoyleProblem::new(
        &prepared,
        layout.clone(),
        weights::uniform(&prepared, 0.05, 150.0),
        &none,
    );
    let x = layout.start(&rig, None, &[1e3, 79e3]);
    let ours = problem.jacobian(&x).unwrap();
    let central = crate::fit::nonlinear::numeric_jacobian(&problem, &x, 1e-6).unwrap();
    for j in 0..x.len() {
        let (a, b) = (ours.column(j), central.column(j));
        let scale = b.norm().max(1e-12);
        // rows where a difference straddles a valve opening differ; they are few
        let err = (a - b).norm() / scale;
        assert!(err < 1e-3, "column {j}: relative error {err}");
    }
}

#[test]
fn a_log_cut_inside_a_stroke_starts_from_its_first_force() {
    let tr = truth();
    let whole = own_log(&tr, 20.0, 0.01, 6, 60e3, 9);
    // cut in the middle of the third compression, valve open (d about 20 mm)
    let a = (1.0 + 2.0 * 20.7 + 8.4) as usize * 20;
    let cut = |v: &Vec<f64>| v[a..].to_vec();
    let log = PumpLog {
        path: "cut.csv".into(),
        t: cut(&whole.t),
        d: cut(&whole.d),
        force: cut(&whole.force),
        p_tank: cut(&whole.p_tank),
        lines: whole.lines[a..].to_vec(),
        excluded: vec![],
    };
    assert!(
        log.d[0] < 0.03 && log.force[0] > 10.0,
        "{} {}",
        log.d[0],
        log.force[0]
    );
    let fit = fit_pump(&[log], &Rig::default(), &FitOptions::default()).unwrap();
    let m = &fit.metrics;
    assert!(m.rmse.force_n < 1.2 * m.noise_floor.force_n, "{m:?}");
}

#[test]
fn recovers_its_own_forward_model_with_seal_friction() {
    let mut tr = truth();
    tr.f_c = 1.2;
    let logs = vec![
        own_log(&tr, 20.0, 0.01, 8, 0.0, 1),
        own_log(&tr, 20.0, 0.005, 4, 120e3, 2),
    ];
    let rig = Rig::default();
    let t0 = std::time::Instant::now();
    let fit = fit_pump(
        &logs,
        &rig,
        &FitOptions {
            effects: vec![Effect::SealFriction],
            ..Default::default()
        },
    )
    .unwrap();
    let el = t0.elapsed();
    let get = |n: &str| fit.parameters.iter().find(|p| p.name == n).unwrap().value;
    let m = &fit.metrics;
    assert!(
        m.rmse.force_n < 1.2 * m.noise_floor.force_n,
        "{m:?} in {el:?}"
    );
    assert!(
        (get("V_t") / 230.0 - 1.0).abs() < 0.02,
        "{:?}",
        fit.parameters
    );
    assert!(
        (get("bore1") / 14.2 - 1.0).abs() < 0.01 && (get("bore2") / 16.8 - 1.0).abs() < 0.01,
        "{:?}",
        fit.parameters
    );
    assert!(
        (get("l1") - 55.5).abs() < 1.0 && (get("l2") - 48.0).abs() < 1.0,
        "{:?}",
        fit.parameters
    );
    assert!((get("F_c") / 1.2 - 1.0).abs() < 0.1, "{:?}", fit.parameters);
}
