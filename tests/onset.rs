//! Motion onset and reversal between samples (issue 13, PHYSICS.md section 3 "Motion
//! between samples"): with seal friction, a sample still at its rest displacement is at
//! rest and the sample after an onset moves, so no single sample carries `F_c` of error.
//! Every file must then sit at the noise floor. The bound 1.05 is the floor's own
//! sampling spread (a few thousand samples per file give about 2 %) plus margin; one
//! mislabelled sample of `F_c = 3 N` in 4000 rows at 0.05 N noise would give 1.39.

use sysid::dataset::{ActuatorLog, Kind, PumpLog};
use sysid::fit::actuator::fit_actuator;
use sysid::fit::pump::fit_pump;
use sysid::fit::FitOptions;
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpRun, SynthConfig};

/// Every file's force RMSE within `bound` times the noise floor.
fn assert_every_file_at_floor(mf: &ModelFile, bound: f64, what: &str) {
    let floor = mf.metrics.noise_floor.force_n;
    assert!(!mf.metrics.files.is_empty(), "{what}: no per-file metrics");
    for f in &mf.metrics.files {
        assert!(
            f.rmse_force_n <= bound * floor,
            "{what}: {} has RMSE {:.4} N = {:.3} x the floor {:.4} N",
            f.name,
            f.rmse_force_n,
            f.rmse_force_n / floor,
            floor
        );
    }
}

/// Actuator logs at `speed`, the tester starting `frac` of a sample interval after a
/// sample (0: on a sample).
fn actuator_logs(seed: u64, speed: f64, frac: f64, f_c: f64) -> Vec<ActuatorLog> {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Actuator],
        ..SynthConfig::default()
    }
    .with_effect(Effect::SealFriction, &[f_c]);
    cfg.actuator.speed_mm_s = speed;
    cfg.actuator.p_t0_kpa = vec![150.0, 250.0];
    cfg.actuator.hold_s = 1.0 + frac / cfg.actuator.sample_hz;
    let rig = Rig::default();
    simulate(&cfg)
        .unwrap()
        .of(Kind::Actuator)
        .map(|l| {
            let mut log = l.to_actuator_log(&rig);
            // one file name per speed, so the per-file metrics tell the logs apart
            let name = log.path.file_name().unwrap().to_string_lossy().to_string();
            log.path = log.path.with_file_name(format!("v{speed}_{name}"));
            log
        })
        .collect()
}

#[test]
fn actuator_onsets_between_samples_leave_every_file_at_the_floor() {
    for (seed, f_c) in [(21, 3.0), (22, 1.7)] {
        let mut logs = Vec::new();
        for (speed, frac) in [(1.0, 0.37), (2.5, 0.81), (5.0, 0.12), (3.0, 0.0)] {
            logs.extend(actuator_logs(seed, speed, frac, f_c));
        }
        let fit = fit_actuator(
            &logs,
            &Rig::default(),
            &FitOptions {
                effects: vec![Effect::SealFriction],
                start: None,
                ..Default::default()
            },
        )
        .unwrap();
        let mf = &fit.model_file;
        assert_every_file_at_floor(mf, 1.05, &format!("actuator seed {seed}"));
        let got = mf.value("F_c").unwrap();
        assert!((got / f_c - 1.0).abs() < 0.01, "F_c {got} vs {f_c}");
    }
}

/// The distance from `t` to the nearest sample of a `hz` grid, in sample intervals.
fn off_grid(t: f64, hz: f64) -> f64 {
    let x = t * hz;
    (x - x.round()).abs()
}

#[test]
fn pump_reversals_between_samples_leave_every_file_at_the_floor() {
    let mut cfg = SynthConfig {
        seed: 23,
        kinds: vec![Kind::Pump],
        ..SynthConfig::default()
    }
    .with_effect(Effect::SealFriction, &[2.5]);
    // speeds whose strokes start, turn and end between samples (100 mm / 3.1 mm/s)
    cfg.pump.runs = vec![
        PumpRun {
            speed_mm_s: 3.1,
            p_start_kpa: 0.0,
        },
        PumpRun {
            speed_mm_s: 2.3,
            p_start_kpa: 120.0,
        },
    ];
    cfg.pump.max_strokes = 3;
    cfg.pump.dwell_top_s = 0.523;
    cfg.pump.lead_s = 1.013;
    let data = simulate(&cfg).unwrap();
    // The premise: every corner lies between samples, at least a tenth of an interval
    // from each (far beyond a corner's resolution, about sigma_d / v = 0.5 ms here), so
    // each sample is unambiguously before or after it.
    let hz = cfg.pump.sample_hz;
    let mut corners = 0;
    for log in data.truth.logs.iter().filter_map(|l| l.pump.as_ref()) {
        for s in &log.strokes {
            let turn = s.t_bottom_s + cfg.pump.dwell_bottom_s;
            for c in [s.t_start_s, s.t_bottom_s, turn, s.t_end_s] {
                assert!(off_grid(c, hz) > 0.1, "a corner at {c} s is on a sample");
                corners += 1;
            }
        }
    }
    assert!(corners >= 16, "{corners} corners");
    let rig = Rig::default();
    let logs: Vec<PumpLog> = data.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect();
    let fit = fit_pump(
        &logs,
        &rig,
        &FitOptions {
            effects: vec![Effect::SealFriction],
            ..Default::default()
        },
    )
    .unwrap();
    assert_every_file_at_floor(&fit.to_model_file_unhashed(), 1.05, "pump");
}
