//! How sure is each number (issue 12): profile-likelihood intervals cover the truth 95 %
//! of the time on simulated data, a parameter on its bound is flagged with a bound or
//! open end, and two parameters the data cannot separate are named as confounded.

use sysid::dataset::Kind;
use sysid::fit::actuator::fit_actuator;
use sysid::fit::transient::fit_transient;
use sysid::fit::FitOptions;
use sysid::fit::IntervalMethod;
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

/// Small actuator sets: two tank pressures, 25 Hz, a short hold.
pub(crate) fn actuator_config(seed: u64, effect: Option<(Effect, f64)>) -> SynthConfig {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Actuator],
        ..SynthConfig::default()
    };
    cfg.actuator.p_t0_kpa = vec![120.0, 240.0];
    cfg.actuator.sample_hz = 25.0;
    if let Some((e, v)) = effect {
        cfg = cfg.with_effect(e, &[v]);
    }
    cfg
}

pub(crate) fn fit_actuator_profiled(cfg: &SynthConfig, effects: &[Effect]) -> ModelFile {
    let rig = Rig::default();
    let logs: Vec<_> = simulate(cfg)
        .unwrap()
        .of(Kind::Actuator)
        .map(|l| l.to_actuator_log(&rig))
        .collect();
    fit_actuator(
        &logs,
        &rig,
        &FitOptions {
            effects: effects.to_vec(),
            intervals: IntervalMethod::Profile,
            ..Default::default()
        },
    )
    .unwrap()
    .model_file
}

/// Small transient sets: two step pressures, 1 kHz, 0.4 s.
pub(crate) fn transient_config(seed: u64, effect: Option<(Effect, &[f64])>) -> SynthConfig {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Transient],
        ..SynthConfig::default()
    };
    cfg.transient.p_t0_kpa = vec![120.0, 240.0];
    // 0.35 s after the step: the response has settled to 1e-6 of the plateau, which the
    // fit estimates from the last 15 % (at 0.25 s, 1e-3 is left and biases k3 by 7
    // standard errors)
    cfg.transient.sample_hz = 1000.0;
    cfg.transient.duration_s = 0.4;
    // the valve command falls anywhere in a sample interval, as on a real rig (on a
    // sample instant, the held mid-interval instant biases tau_d by dt / 2)
    cfg.transient.t_c_s = 0.05 + ((seed * 7919) % 97) as f64 / 97.0 / cfg.transient.sample_hz;
    if let Some((e, v)) = effect {
        cfg = cfg.with_effect(e, v);
    }
    cfg
}

pub(crate) fn fit_transient_profiled(cfg: &SynthConfig, effects: &[Effect]) -> ModelFile {
    let rig = Rig::default();
    let logs: Vec<_> = simulate(cfg)
        .unwrap()
        .of(Kind::Transient)
        .map(|l| l.to_transient_log(&rig))
        .collect();
    fit_transient(
        &logs,
        &rig,
        &FitOptions {
            effects: effects.to_vec(),
            intervals: IntervalMethod::Profile,
            ..Default::default()
        },
    )
    .unwrap()
    .model_file
}

/// Whether the profile interval of `name` covers `truth` (an open end covers its side),
/// and the error in standard errors.
pub(crate) fn covers(m: &ModelFile, name: &str, truth: f64) -> (bool, f64) {
    let u = m.uncertainty.as_ref().expect("uncertainty");
    assert_eq!(u.method, "profile", "{:?}", u.note);
    let iv = u.intervals[name];
    let p = &m.parameters[name];
    (
        iv.lo.is_none_or(|lo| lo <= truth) && iv.hi.is_none_or(|hi| truth <= hi),
        (p.value - truth) / p.stderr,
    )
}

/// One simulated case: the fit's effects and the true value of each parameter scored.
struct Case {
    kind: Kind,
    effect: Option<(Effect, Vec<f64>)>,
    truths: Vec<(&'static str, f64)>,
}

fn cases() -> Vec<Case> {
    let t = SynthConfig::default().truth;
    let act = |e: Option<(Effect, f64)>, extra: Vec<(&'static str, f64)>| {
        let mut truths = vec![("V_t", t.tank_volume_ml), ("bore", t.actuator_bore_mm)];
        truths.extend(extra);
        Case {
            kind: Kind::Actuator,
            effect: e.map(|(e, v)| (e, vec![v])),
            truths,
        }
    };
    let (w, z) = (
        2.0 * std::f64::consts::PI * t.transient_f_n_hz,
        t.transient_zeta,
    );
    let tr = |e: Option<(Effect, Vec<f64>)>, extra: Vec<(&'static str, f64)>| {
        let mut truths = vec![("k1", 1.0 / (w * w)), ("k2", 2.0 * z / w), ("k3", 1.0)];
        truths.extend(extra);
        Case {
            kind: Kind::Transient,
            effect: e,
            truths,
        }
    };
    vec![
        act(Some((Effect::SealFriction, 2.0)), vec![("F_c", 2.0)]),
        act(Some((Effect::ViscousFriction, 0.3)), vec![("c_v", 0.3)]),
        act(Some((Effect::DeadVolume, 9.0)), vec![("V_d", 9.0)]),
        act(Some((Effect::Polytropic, 1.2)), vec![("n", 1.2)]),
        act(Some((Effect::Leak, 60.0)), vec![("tau", 60.0)]),
        tr(Some((Effect::ValveDelay, vec![8.0])), vec![("tau_d", 8.0)]),
        tr(
            Some((Effect::PressureDependence, vec![0.3])),
            vec![("beta", 0.3)],
        ),
    ]
}

/// Covered and scored intervals of one case over `seeds`.
fn coverage(case: &Case, seeds: std::ops::Range<u64>) -> Vec<(&'static str, (bool, f64))> {
    let effects: Vec<Effect> = case.effect.iter().map(|(e, _)| *e).collect();
    let mut out = Vec::new();
    for seed in seeds {
        let m = match case.kind {
            Kind::Actuator => {
                let e = case.effect.as_ref().map(|(e, v)| (*e, v[0]));
                fit_actuator_profiled(&actuator_config(seed, e), &effects)
            }
            _ => {
                let e = case.effect.as_ref().map(|(e, v)| (*e, v.as_slice()));
                fit_transient_profiled(&transient_config(seed, e), &effects)
            }
        };
        for (name, truth) in &case.truths {
            out.push((*name, covers(&m, name, *truth)));
        }
    }
    out
}

/// Coverage pooled over every parameter of every case: each of the 7 cases (every
/// actuator effect alone, two transient ones) is fitted over `SEEDS` seeds and scores
/// 3-4 parameters, about 7 x 24 x 3.4 = 570 intervals. Pooled, the binomial standard
/// error of a true 95 % coverage is sqrt(0.95 0.05 / 570) = 0.9 %, so 95 % -+ 3 % is
/// over 3 standard errors wide (the parameters of one fit are correlated, which
/// inflates that a little). Each parameter's own coverage (24 intervals) is only checked
/// against gross failure (below 75 %: 4 standard errors of 4.4 %).
#[test]
fn profile_intervals_cover_the_truth_95_percent_of_the_time() {
    const SEEDS: u64 = 24;
    let cases = cases();
    let results: Vec<Vec<(&'static str, (bool, f64))>> = std::thread::scope(|s| {
        let handles: Vec<_> = cases
            .iter()
            .map(|c| s.spawn(move || coverage(c, 100..100 + SEEDS)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut report = Vec::new();
    let mut gross = Vec::new();
    let (mut hit, mut n) = (0usize, 0usize);
    for (case, r) in cases.iter().zip(&results) {
        for (name, _) in &case.truths {
            let mine: Vec<(bool, f64)> = r.iter().filter(|(p, _)| p == name).map(|x| x.1).collect();
            let c = mine.iter().filter(|b| b.0).count();
            let bias = mine.iter().map(|b| b.1).sum::<f64>() / mine.len() as f64;
            report.push(format!(
                "{name}: {c}/{} (mean error {bias:+.2} stderr)",
                mine.len()
            ));
            if (c as f64) < 0.75 * mine.len() as f64 {
                gross.push(*name);
            }
            hit += c;
            n += mine.len();
        }
    }
    let cov = hit as f64 / n as f64;
    eprintln!("pooled coverage {cov:.3} over {n} intervals: {report:?}");
    assert!(gross.is_empty(), "{gross:?} covered below 75 %: {report:?}");
    assert!(
        (cov - 0.95).abs() <= 0.03,
        "pooled coverage {cov:.3} over {n} intervals: {report:?}"
    );
}

/// A leak that is not there: the rate fits near zero, `tau` sits at its upper bound
/// (1e6 s), the interval says so and its upper end is that bound.
#[test]
fn a_parameter_at_its_bound_is_flagged_with_a_bound_end() {
    let m = fit_actuator_profiled(&actuator_config(5, None), &[Effect::Leak]);
    let u = m.uncertainty.as_ref().unwrap();
    let iv = u.intervals["tau"];
    let upper = Effect::Leak.params(Kind::Actuator)[0].upper;
    let v = m.value("tau").unwrap();
    if v >= upper {
        assert!(iv.at_bound, "tau = {v}: {iv:?}");
    }
    // with no leak in the data, large tau is as good as infinite: the top end is open
    // or the bound
    assert!(
        iv.hi.is_none_or(|h| h >= upper * (1.0 - 1e-9)),
        "tau = {v}: {iv:?}"
    );
    // and the base parameters are nowhere near theirs
    assert!(!u.intervals["V_t"].at_bound && !u.intervals["bore"].at_bound);
}

/// One speed: seal friction and viscous friction add the same offset while the piston
/// moves, so the fit names them as confounded.
#[test]
fn seal_and_viscous_friction_at_one_speed_are_named_confounded() {
    let cfg = actuator_config(7, Some((Effect::SealFriction, 2.0)));
    let m = fit_actuator_profiled(&cfg, &[Effect::SealFriction, Effect::ViscousFriction]);
    let u = m.uncertainty.as_ref().unwrap();
    let both = u.confounded.iter().find(|c| {
        c.parameters.iter().any(|p| p == "F_c") && c.parameters.iter().any(|p| p == "c_v")
    });
    let c = both.unwrap_or_else(|| panic!("{:?}", u.confounded));
    assert!(
        c.meaning.contains("seal friction") && c.meaning.contains("viscous friction"),
        "{}",
        c.meaning
    );
}

/// The README's "How sure is each number" commands, run as written on the demo data
/// (`sysid` the test binary, `/tmp/fits` a fresh folder): each succeeds, the fits print
/// intervals, and the leak fit and `compare` name the pair the section quotes.
#[test]
fn the_readme_section_runs_on_the_demo_data() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let section = readme
        .split("## How sure is each number")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("README section");
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let commands: Vec<Vec<String>> = section
        .lines()
        .filter_map(|l| l.strip_prefix("    sysid "))
        .map(|l| {
            let l = l.split(" #").next().unwrap();
            l.split_whitespace()
                .map(|w| {
                    w.replace("/tmp/fits", dir.path().to_str().unwrap())
                        .replace("data/", &format!("{root}/data/"))
                })
                .collect()
        })
        .collect();
    assert_eq!(commands.len(), 3, "{section}");
    let mut outputs = Vec::new();
    for args in &commands {
        let out = crate::common::sysid().args(args).output().unwrap();
        crate::common::assert_ok(&out);
        outputs.push(String::from_utf8_lossy(&out.stdout).to_string());
    }
    assert!(
        outputs[0].contains("95 % interval") && outputs[1].contains("(bound)"),
        "{outputs:?}"
    );
    for o in &outputs[1..] {
        assert!(
            o.contains("tank volume and leak time constant trade off against each other"),
            "{o}"
        );
    }
}
