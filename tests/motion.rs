//! Pump logs that begin in motion (issue 26, section 3): a tensile tester logs from the
//! moment its crosshead moves, so the log begins inside a compression with no rest before
//! it. Its chamber starts where the physics puts it (the intake stroke before the log left
//! it at ambient at the top of the stroke, PHYSICS.md section 3, "A log that starts in
//! motion"), never where the first force reading puts it. On such logs the true model
//! fits at the noise floor, scores at it on held-out blocks, and the diagnosis of seal
//! friction with check-valve cracking names cracking, not the tank sensor's offset.

use sysid::dataset::{Kind, PumpLog};
use sysid::diagnose::pump::PumpSubject;
use sysid::diagnose::{diagnose, Evaluation, Part, Subject};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, SynthConfig};

/// Pump logs that begin `start_mm` into their first compression, with `effects` hidden,
/// at 20 Hz (plenty for strokes of several seconds), in the true rig `rig`.
fn logs(
    seed: u64,
    effects: &[(Effect, &[f64])],
    start_mm: f64,
    rig: &[(&str, f64)],
) -> Vec<PumpLog> {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Pump],
        ..SynthConfig::default()
    };
    cfg.pump = PumpPlan {
        sample_hz: 20.0,
        start_in_motion_mm: Some(start_mm),
        ..cfg.pump
    };
    for (e, v) in effects {
        cfg = cfg.with_kind_effect(Kind::Pump, *e, v);
    }
    for (k, v) in rig {
        cfg.truth.set(k, *v).unwrap();
    }
    let sim = simulate(&cfg).unwrap();
    let rig = Rig::default();
    sim.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect()
}

/// The true model of `effects`, fitted on `part` from the rig's nominal values.
fn fitted(s: &PumpSubject, effects: &[Effect], part: Part) -> ModelFile {
    let start = ModelFile::new(Kind::Pump, "boyle", vec![], Rig::default().raw);
    s.fit(effects, &start, part).unwrap()
}

/// RMSE over the noise floor, force and tank pressure.
fn ratios(e: &Evaluation) -> (f64, f64) {
    let rms = |r: &[f64]| (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt();
    (
        rms(&e.force_residual) / e.force_noise,
        rms(&e.pressure_residual) / e.pressure_noise,
    )
}

/// A case: the hidden effects with their values (file units), the seed, how far into the
/// first compression the logs begin (mm), and the true rig's departures.
type Case = (
    &'static [(Effect, &'static [f64])],
    u64,
    f64,
    &'static [(&'static str, f64)],
);

/// Every pump effect alone, and every pair with seal friction, each on logs that begin
/// in motion: at the first moving sample (0 mm), or 8-30 mm in (the chamber well above
/// ambient, the valve still shut at 0 kPa), in rigs away from the nominal one.
const CASES: [Case; 13] = [
    (&[(Effect::SealFriction, &[1.2])], 201, 0.0, &[]),
    (
        &[(Effect::ViscousFriction, &[0.06])],
        202,
        12.0,
        &[("V_t", 185.0)],
    ),
    (&[(Effect::DeadVolume, &[1.5])], 203, 0.0, &[("l1", 57.0)]),
    (&[(Effect::ValveCracking, &[10.0])], 204, 20.0, &[]),
    (
        &[(Effect::Polytropic, &[1.15])],
        205,
        8.0,
        &[("bore1", 14.2)],
    ),
    (&[(Effect::Leak, &[400.0])], 206, 0.0, &[("V_t", 220.0)]),
    (&[(Effect::LoadCellOffset, &[0.5])], 207, 30.0, &[]),
    (
        &[
            (Effect::SealFriction, &[1.2]),
            (Effect::ViscousFriction, &[0.05]),
        ],
        208,
        0.0,
        &[],
    ),
    (
        &[(Effect::SealFriction, &[1.5]), (Effect::DeadVolume, &[1.2])],
        209,
        15.0,
        &[("V_t", 210.0)],
    ),
    (
        &[
            (Effect::SealFriction, &[1.2]),
            (Effect::ValveCracking, &[10.0]),
        ],
        210,
        0.0,
        &[],
    ),
    (
        &[(Effect::SealFriction, &[2.2]), (Effect::Polytropic, &[1.2])],
        211,
        10.0,
        &[],
    ),
    (
        &[(Effect::SealFriction, &[1.0]), (Effect::Leak, &[300.0])],
        212,
        0.0,
        &[("bore2", 16.8)],
    ),
    (
        &[
            (Effect::SealFriction, &[1.5]),
            (Effect::LoadCellOffset, &[-0.4]),
        ],
        213,
        25.0,
        &[],
    ),
];

/// The true model fitted to all the logs reaches the noise floor on both channels. With
/// 2 x 10^4 samples a channel at the floor reads 1 within about 1 %; the fitted
/// parameters and the per-log start pressures take a little more. 1.05 leaves room for
/// that and fails on the start the force reading gave: seal friction with cracking, 1.2 N
/// and 10 kPa, fitted at 1.24x the floor, its first compression off by -1.2 N.
#[test]
fn the_true_model_fits_logs_that_begin_in_motion_at_the_noise_floor() {
    for (hidden, seed, start_mm, rig) in CASES {
        let s = PumpSubject::new(logs(seed, hidden, start_mm, rig), Rig::default());
        let effects: Vec<Effect> = hidden.iter().map(|h| h.0).collect();
        let model = fitted(&s, &effects, Part::All);
        let (f, p) = ratios(&s.evaluate(&model, Part::All).unwrap());
        assert!(
            f <= 1.05 && p <= 1.05,
            "{effects:?} seed {seed}, {start_mm} mm in: force {f:.3}x, pressure {p:.3}x the floor"
        );
    }
}

/// The true model fitted on the training blocks scores at the noise floor on the held-out
/// ones, `sqrt(chi^2 / n)` within 1.1 (1 up to the noise's spread, about 1 %, and the
/// error of parameters fitted on half the strokes). The first block of each log, a
/// training one, begins where the log does, in motion; each held-out block fits its own
/// initial tank pressure. With the chamber started from the first force reading, seal
/// friction of 2.2 N scored 13.5x the floor on held-out blocks, every candidate alike.
#[test]
fn the_true_model_scores_at_the_noise_floor_on_held_out_blocks_of_logs_that_begin_in_motion() {
    for (hidden, seed, start_mm, rig) in CASES {
        let s = PumpSubject::new(logs(seed, hidden, start_mm, rig), Rig::default());
        assert!(s.can_hold_out());
        let effects: Vec<Effect> = hidden.iter().map(|h| h.0).collect();
        let model = fitted(&s, &effects, Part::Train);
        let held = s.evaluate(&model, Part::Test).unwrap();
        let score = (held.chi2() / held.n() as f64).sqrt();
        assert!(
            score <= 1.10,
            "{effects:?} seed {seed}, {start_mm} mm in: held-out {score:.3}x the floor"
        );
    }
}

/// Seal friction (1.2 N) with check-valve cracking (10 kPa), on logs that begin at their
/// first moving sample: the seal-friction model's diagnosis recommends cracking and names
/// the tank sensor's offset as its look-alike. With the chamber started from the force,
/// the first compression's error made the offset (P_off = -9.97 kPa) rank level with
/// cracking, and it was recommended. Three seeds.
#[test]
fn seal_friction_with_cracking_from_a_start_in_motion_is_diagnosed_as_cracking() {
    let hidden: &[(Effect, &[f64])] = &[
        (Effect::SealFriction, &[1.2]),
        (Effect::ValveCracking, &[10.0]),
    ];
    for seed in [221, 222, 223] {
        let s = PumpSubject::new(logs(seed, hidden, 0.0, &[]), Rig::default());
        let model = fitted(&s, &[Effect::SealFriction], Part::All);
        let d = diagnose(&s, &model).unwrap();
        assert_eq!(
            d.recommended.as_deref(),
            Some("valve-cracking"),
            "seed {seed}: {}",
            d.verdict
        );
        assert!(
            d.verdict.contains("load-cell-offset"),
            "seed {seed}: the look-alike is not named: {}",
            d.verdict
        );
    }
}
