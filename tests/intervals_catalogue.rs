//! Profile-interval coverage for the rest of the catalogue (issue 12): every pump effect
//! of the Boyle model, and the actuator and transient effects `tests/intervals.rs` does
//! not pool (line resonance, and the load-cell offset of the actuator and the transient).
//! Each case simulates one effect, fits the baseline plus that effect with profile
//! intervals, and asks whether each interval covers the true value.

use crate::intervals::{
    actuator_config, covers, fit_actuator_profiled, fit_transient_profiled, transient_config,
};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use sysid::dataset::Kind;
use sysid::fit::pump::fit_pump;
use sysid::fit::FitOptions;
use sysid::fit::IntervalMethod;
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, PumpPlan, PumpRun, SynthConfig};

/// Small pump sets: two speeds (so friction's two parts and the valve's timing are
/// seen at two rates), three strokes a log, 20 Hz (a stroke lasts 10-20 s each way).
pub(crate) fn small_pump_set(seed: u64) -> SynthConfig {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Pump],
        ..SynthConfig::default()
    };
    cfg.pump = PumpPlan {
        runs: vec![
            PumpRun {
                speed_mm_s: 10.0,
                p_start_kpa: 0.0,
            },
            PumpRun {
                speed_mm_s: 5.0,
                p_start_kpa: 100.0,
            },
        ],
        max_strokes: 3,
        sample_hz: 20.0,
        ..PumpPlan::default()
    };
    cfg
}

/// [`small_pump_set`] with `effect` at `values`.
fn pump_config(seed: u64, effect: Effect, values: &[f64]) -> SynthConfig {
    small_pump_set(seed).with_effect(effect, values)
}

fn fit_pump_profiled(cfg: &SynthConfig, effects: &[Effect]) -> ModelFile {
    let rig = Rig::default();
    let logs: Vec<_> = simulate(cfg)
        .unwrap()
        .of(Kind::Pump)
        .map(|l| l.to_pump_log(&rig))
        .collect();
    let fit = fit_pump(
        &logs,
        &rig,
        &FitOptions {
            effects: effects.to_vec(),
            intervals: IntervalMethod::Profile,
            ..Default::default()
        },
    )
    .unwrap();
    fit.to_model_file_unhashed()
}

/// One simulated case: the effect simulated and fitted, its true values (file units,
/// `ParamSpec` order), and the parameters scored with their true values.
struct Case {
    kind: Kind,
    effect: Effect,
    values: Vec<f64>,
    truths: Vec<(&'static str, f64)>,
}

impl Case {
    fn fit(&self, seed: u64) -> ModelFile {
        let effects = [self.effect];
        match self.kind {
            Kind::Pump => {
                fit_pump_profiled(&pump_config(seed, self.effect, &self.values), &effects)
            }
            Kind::Actuator => {
                let cfg = actuator_config(seed, None).with_effect(self.effect, &self.values);
                fit_actuator_profiled(&cfg, &effects)
            }
            Kind::Transient => {
                let cfg = transient_config(seed, Some((self.effect, &self.values)));
                fit_transient_profiled(&cfg, &effects)
            }
        }
    }
}

/// The pump cases: each effect alone, at about its nominal magnitude (PHYSICS.md 6).
fn pump_cases() -> Vec<Case> {
    let t = SynthConfig::default().truth;
    let base = [
        ("V_t", t.tank_volume_ml),
        ("bore1", t.pump_bore1_mm),
        ("bore2", t.pump_bore2_mm),
        ("l2", t.pump_l2_mm),
        ("l1", t.pump_l1_mm),
    ];
    let case = |effect: Effect, values: Vec<f64>| {
        let mut truths = base.to_vec();
        truths.extend(
            effect
                .params(Kind::Pump)
                .iter()
                .zip(&values)
                .map(|(s, v)| (s.name, *v)),
        );
        Case {
            kind: Kind::Pump,
            effect,
            values,
            truths,
        }
    };
    vec![
        case(Effect::SealFriction, vec![1.5]),
        case(Effect::ViscousFriction, vec![0.05]),
        case(Effect::DeadVolume, vec![1.5]),
        case(Effect::ValveCracking, vec![12.0]),
        case(Effect::Polytropic, vec![1.2]),
        case(Effect::Leak, vec![300.0]),
        case(Effect::LoadCellOffset, vec![0.5, 1.0]),
        case(Effect::SensorLag, vec![0.05, 0.15]),
    ]
}

#[test]
fn the_pump_cases_cover_every_pump_effect() {
    let cases: Vec<Effect> = pump_cases().iter().map(|c| c.effect).collect();
    for e in Effect::ALL.into_iter().filter(|e| e.applies_to(Kind::Pump)) {
        assert!(
            cases.contains(&e),
            "no interval case for the pump effect {e}"
        );
    }
}

/// Line resonance, the load-cell offsets of the actuator and the transient, and the
/// transient's load-cell lag.
fn other_cases() -> Vec<Case> {
    let t = SynthConfig::default().truth;
    let (w, z) = (
        2.0 * std::f64::consts::PI * t.transient_f_n_hz,
        t.transient_zeta,
    );
    let transient = |effect: Effect, values: Vec<f64>, extra: Vec<(&'static str, f64)>| {
        let mut truths = vec![("k1", 1.0 / (w * w)), ("k2", 2.0 * z / w), ("k3", 1.0)];
        truths.extend(extra);
        Case {
            kind: Kind::Transient,
            effect,
            values,
            truths,
        }
    };
    vec![
        transient(
            Effect::LineResonance,
            vec![40.0, 0.06],
            vec![("f_r", 40.0), ("zeta_r", 0.06)],
        ),
        transient(Effect::LoadCellOffset, vec![0.5], vec![("F_off", 0.5)]),
        transient(Effect::SensorLag, vec![0.008], vec![("tau_F", 0.008)]),
        Case {
            kind: Kind::Actuator,
            effect: Effect::LoadCellOffset,
            values: vec![0.5, 1.0],
            truths: vec![
                ("V_t", t.tank_volume_ml),
                ("bore", t.actuator_bore_mm),
                ("F_off", 0.5),
                ("P_off", 1.0),
            ],
        },
    ]
}

/// Seeds per case: `SYSID_COVERAGE_SEEDS` for a longer Monte Carlo run by hand.
fn seeds(default: u64) -> u64 {
    std::env::var("SYSID_COVERAGE_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Per case, per scored parameter: (covered, error in standard errors) over `seeds`
/// seeds, the fits shared out over the cores. Each case has seeds of its own, so that the
/// cases' noise draws are independent and the pooled count is binomial.
fn run(cases: &[Case], seeds: u64) -> Vec<Vec<(&'static str, (bool, f64))>> {
    let jobs: Vec<(usize, u64)> = (0..cases.len())
        .flat_map(|c| (0..seeds).map(move |s| (c, 1000 * c as u64 + 300 + s)))
        .collect();
    let next = AtomicUsize::new(0);
    let out = Mutex::new(vec![Vec::new(); cases.len()]);
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let Some(&(c, seed)) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) else {
                    break;
                };
                let m = cases[c].fit(seed);
                let scored: Vec<_> = cases[c]
                    .truths
                    .iter()
                    .map(|(name, truth)| (*name, covers(&m, name, *truth)))
                    .collect();
                out.lock().unwrap()[c].extend(scored);
            });
        }
    });
    out.into_inner().unwrap()
}

/// Coverage per effect (its own parameters) and pooled: the report lines, the effects
/// covered below `gross`, and (covered, scored) of the effects' parameters and of the
/// base parameters.
struct Tally {
    report: Vec<String>,
    gross: Vec<String>,
    /// per case: its report line and (covered, scored) of the effect's own parameters
    own: Vec<(String, (usize, usize))>,
    effects: (usize, usize),
    base: (usize, usize),
}

impl Tally {
    /// (covered, scored) of every interval, effects' and base parameters'
    fn all(&self) -> (usize, usize) {
        (self.effects.0 + self.base.0, self.effects.1 + self.base.1)
    }

    /// The coverages in words, with each case's report line.
    fn summary(&self) -> String {
        let all = self.all();
        format!(
            "effects {:.3} over {}, base {:.3} over {}, pooled {:.3} over {}: {:#?}",
            ratio(self.effects),
            self.effects.1,
            ratio(self.base),
            self.base.1,
            ratio(all),
            all.1,
            self.report
        )
    }
}

fn tally(cases: &[Case], results: &[Vec<(&'static str, (bool, f64))>], gross: f64) -> Tally {
    let mut t = Tally {
        report: vec![],
        gross: vec![],
        own: vec![],
        effects: (0, 0),
        base: (0, 0),
    };
    for (case, r) in cases.iter().zip(results) {
        let own: Vec<&str> = case
            .effect
            .params(case.kind)
            .iter()
            .map(|s| s.name)
            .collect();
        let mut line = format!("{} {}:", case.kind.name(), case.effect);
        let (mut hit, mut n) = (0, 0);
        for (name, _) in &case.truths {
            let mine: Vec<(bool, f64)> = r.iter().filter(|(p, _)| p == name).map(|x| x.1).collect();
            let c = mine.iter().filter(|b| b.0).count();
            let bias = mine.iter().map(|b| b.1).sum::<f64>() / mine.len() as f64;
            let spread = (mine.iter().map(|b| b.1 * b.1).sum::<f64>() / mine.len() as f64).sqrt();
            line += &format!(
                " {name} {c}/{} ({bias:+.2} se, rms {spread:.2} se)",
                mine.len()
            );
            let slot = if own.contains(name) {
                (hit, n) = (hit + c, n + mine.len());
                &mut t.effects
            } else {
                &mut t.base
            };
            slot.0 += c;
            slot.1 += mine.len();
        }
        if (hit as f64) < gross * n as f64 {
            t.gross.push(line.clone());
        }
        t.own.push((line.clone(), (hit, n)));
        t.report.push(line);
    }
    t
}

fn ratio((hit, n): (usize, usize)) -> f64 {
    hit as f64 / n.max(1) as f64
}

/// Every pump effect of the Boyle model, alone, over `SEEDS` seeds a case: 8 cases, 10
/// effect parameters (the offset and the lag have two each), 10 x 24 = 240 effect
/// intervals, and the base geometry (5 parameters x 8 x 24 = 960). The cases' seeds are
/// disjoint, so the counts are binomial (the parameters of one fit are correlated, which
/// inflates the spread a little): for a true 95 %, the standard error is
/// sqrt(0.95 0.05 / 1200) = 0.6 % pooled (-+ 3 % is 4.8 standard errors) and 1.4 % for
/// the effects alone.
///
/// Each effect's own parameters are held to 95 % -+ 3 % where the seed count makes that
/// a fair test, and to -+ 4 binomial standard errors where it does not:
/// sqrt(0.95 0.05 / seeds), counting one draw a fit (an offset's two parameters come from
/// one fit). At the default 24 seeds that is -+ 17.8 % (19/24 passes, 18/24 fails: a
/// true 95 % misses 6 of 24 with probability 0.1 %, so one of the 7 effects fails by
/// chance under 1 % of the time); at 128 seeds -+ 7.7 % (a true 95 % misses 17 with
/// probability 2e-4, and the old 84 % fails); -+ 3 % itself from 845 seeds.
///
/// The polytropic index and the dead volume used to fall short (84 % and 85 % over 128
/// seeds): the model took the measured `d` as exact, and near `d_min` its noise (0.002
/// mm) moves the chamber volume by 5e-4 and the force about as much as the load cell's
/// own noise (errors in variables). Most of it came from a dwell: the chamber state
/// `P V(d)^n` was re-anchored at each rest sample's noisy `d`, so the last one's noise
/// carried through the whole re-expansion. The model now holds a dwell at its fitted
/// level, and the fit weights each reading by its effective variance (the response of
/// the model to `d` times the extension's noise floor, added to the channel's own;
/// `src/fit/pump/boyle/weights.rs`). Over 128 seeds (`SYSID_COVERAGE_SEEDS=128`) `n`
/// covers 118/128 = 92.2 % and `V_c` 121/128 = 94.5 % (their errors' RMS 1.18 and 1.00
/// standard errors, `n` +0.26 on average); the effects pool to 95.7 % over 1024,
/// everything to 95.4 % over 5504 (the weights alone, without the held dwell, moved
/// neither at 24 seeds). What is left on `n` is the error of each dwell's fitted level,
/// which the samples of one re-expansion share.
#[test]
fn pump_profile_intervals_cover_the_truth_95_percent_of_the_time() {
    const SEEDS: u64 = 24;
    let cases = pump_cases();
    let results = run(&cases, seeds(SEEDS));
    let t = tally(&cases, &results, 0.75);
    let (all, summary) = (t.all(), t.summary());
    eprintln!("pump coverage: {summary}");
    let fits = seeds(SEEDS) as f64;
    let tol = (4.0 * (0.95 * 0.05 / fits).sqrt()).max(0.03);
    let off: Vec<&String> = t
        .own
        .iter()
        .filter(|(_, own)| (ratio(*own) - 0.95).abs() > tol)
        .map(|(line, _)| line)
        .collect();
    assert!(
        off.is_empty(),
        "an effect's own coverage is outside 95 % -+ {:.1} %: {off:?}; {summary}",
        100.0 * tol
    );
    assert!((ratio(all) - 0.95).abs() <= 0.03, "{summary}");
}

/// Line resonance (`f_r`, `zeta_r`), the load-cell offsets of the transient (`F_off`)
/// and the actuator (`F_off`, `P_off`) and the transient's load-cell lag (`tau_F`), each
/// alone with its kind's base parameters, over `SEEDS` seeds a case (disjoint): 17
/// parameters (6 of them the effects'), 17 x 32 = 544 intervals; the binomial standard
/// error of a true 95 % is sqrt(0.95 0.05 / 544) = 0.93 %, so -+ 3 % is 3.2 standard
/// errors. Each effect's own parameters (32 or 64 intervals) only against gross failure:
/// below 75 % is 5.2 standard errors (3.9 %) under 95 % for 32.
#[test]
fn line_resonance_and_offset_intervals_cover_the_truth_95_percent_of_the_time() {
    const SEEDS: u64 = 32;
    let cases = other_cases();
    let results = run(&cases, seeds(SEEDS));
    let t = tally(&cases, &results, 0.75);
    let (all, summary) = (t.all(), t.summary());
    eprintln!("line-resonance and offset coverage: {summary}");
    assert!(
        t.gross.is_empty(),
        "covered below 75 %: {:?}; {summary}",
        t.gross
    );
    assert!((ratio(all) - 0.95).abs() <= 0.03, "{summary}");
}
