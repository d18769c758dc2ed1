//! Speed of the Boyle-law pump fit (issue 3): one 25-stroke pump log at 5 mm/s sampled at
//! 100 Hz (about 100k rows), and the same strokes at 1 kHz (10x the rows).
//!
//! `cargo bench --bench fit_pump`; for one core: `taskset -c 0 cargo bench --bench fit_pump`.

use sysid::dataset::{Kind, PumpLog};
use sysid::fit::pump::fit_pump;
use sysid::fit::FitOptions;
use sysid::rig::Rig;
use sysid::synth::{self, SynthConfig};

fn main() {
    divan::main();
}

fn log_at(hz: f64) -> Vec<PumpLog> {
    let mut cfg = SynthConfig {
        seed: 1,
        kinds: vec![Kind::Pump],
        ..Default::default()
    };
    cfg.pump.sample_hz = hz;
    cfg.pump.runs.truncate(1);
    cfg.pump.runs[0].speed_mm_s = 5.0;
    cfg.pump.max_strokes = 25;
    cfg.pump.target_kpa = 1e4;
    let data = synth::simulate(&cfg).expect("synth");
    let rig = Rig::default();
    data.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect()
}

#[divan::bench(args = [100.0, 1000.0], sample_count = 5)]
fn boyle(bencher: divan::Bencher, hz: f64) {
    let logs = log_at(hz);
    let rig = Rig::default();
    bencher
        .counter(divan::counter::ItemsCount::new(
            logs.iter().map(|l| l.t.len()).sum::<usize>(),
        ))
        .bench(|| fit_pump(divan::black_box(&logs), &rig, &FitOptions::default()).expect("fit"));
}

/// The Stribeck set: pump logs at 2, 5 and 12 mm/s from 0, 50 and 100 kPa (20 Hz),
/// seed 1, with `F_c = 0.4 N`, `F_s = 1.6 N`, `v_s = 4 mm/s` hidden.
fn stribeck_config() -> SynthConfig {
    let mut cfg = SynthConfig {
        seed: 1,
        kinds: vec![Kind::Pump],
        ..Default::default()
    };
    cfg.pump.sample_hz = 20.0;
    cfg.pump.runs = [(2.0, 0.0), (5.0, 50.0), (12.0, 100.0)]
        .iter()
        .map(|&(speed_mm_s, p_start_kpa)| synth::PumpRun {
            speed_mm_s,
            p_start_kpa,
        })
        .collect();
    cfg.force_terms = vec!["-(0.4 + 1.2*exp(-(v/4)^2))*sgn(v)".into()];
    cfg
}

/// The Stribeck set's pump logs, in memory.
fn stribeck_logs() -> Vec<PumpLog> {
    let data = synth::simulate(&stribeck_config()).expect("synth");
    let rig = Rig::default();
    data.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect()
}

/// Issue 25's speed: a user effect (the textbook Stribeck form, three parameters, from
/// its declared start) against a catalogue fit with as many effect parameters
/// (seal-friction, viscous-friction, polytropic), on pump logs at 2, 5 and 12 mm/s
/// (20 Hz) that hide Stribeck friction. `fit-pump` also starts the user effect from the
/// residuals of a first fit without it (`fit::user_start`, through `identify::fit`, with
/// or without a parent), which this library call does not
/// ([`three_parameters_as_the_command`] times that).
#[divan::bench(args = ["catalogue", "user"], sample_count = 3)]
fn three_parameters(bencher: divan::Bencher, which: &str) {
    use sysid::model::Effect;
    let logs = stribeck_logs();
    let rig = Rig::default();
    let file =
        sysid::effect_file::EffectFile::parse(STRIBECK, std::path::Path::new("effects.toml"))
            .expect("effect file");
    let opts = match which {
        "user" => FitOptions {
            user: sysid::fit::user_terms::UserTerms::of_file(&file.effects, &file, "effects.toml"),
            ..Default::default()
        },
        _ => FitOptions {
            effects: vec![
                Effect::SealFriction,
                Effect::ViscousFriction,
                Effect::Polytropic,
            ],
            ..Default::default()
        },
    };
    bencher.bench(|| fit_pump(divan::black_box(&logs), &rig, &opts).ok());
}

/// Issue 25's speed as a user meets it without a parent: `fit-pump SET --effects
/// stribeck` against `fit-pump SET --effects seal-friction,viscous-friction,polytropic`,
/// both through `identify::fit` (the logs read from the files written by `synth`, covariance
/// intervals, as the commands do). Without a parent the user effect starts from its
/// data-driven start on the residuals of a first fit without it (the catalogue effects of
/// the request alone), as a refit from a parent does.
#[divan::bench(args = ["catalogue", "user"], sample_count = 5)]
fn three_parameters_as_the_command(bencher: divan::Bencher, which: &str) {
    use sysid::identify::{fit, FitRequest, KindOptions, UserEffects};
    use sysid::model::Effect;
    let dir = tempfile::tempdir().expect("a temporary folder");
    synth::write(&stribeck_config(), dir.path()).expect("synth");
    let ds = sysid::dataset::Dataset::open(dir.path()).expect("the data set");
    let file =
        sysid::effect_file::EffectFile::parse(STRIBECK, std::path::Path::new("effects.toml"))
            .expect("effect file");
    let effects: Vec<&sysid::effect_file::UserEffect> = file.effects.iter().collect();
    let req = match which {
        "user" => FitRequest {
            user: Some(UserEffects {
                effects: &effects,
                file: &file,
                label: "effects.toml",
            }),
            options: KindOptions::Pump(Default::default()),
            ..Default::default()
        },
        _ => FitRequest {
            effects: vec![
                Effect::SealFriction,
                Effect::ViscousFriction,
                Effect::Polytropic,
            ],
            options: KindOptions::Pump(Default::default()),
            ..Default::default()
        },
    };
    bencher.bench(|| fit(Kind::Pump, divan::black_box(&ds), &req).ok());
}

/// The textbook Stribeck form, from a declared `v_s` 4x below the data's.
const STRIBECK: &str = "[effects.stribeck]\nkinds = [\"pump\"]\nforce = \"-(Fc + (Fs - Fc) * exp(-(v / vs)^2)) * sgn(v)\"\n[effects.stribeck.params]\nFc = { unit = \"N\", start = 0.5, min = 0.0, max = 20.0 }\nFs = { unit = \"N\", start = 1.0, min = 0.0, max = 20.0 }\nvs = { unit = \"mm/s\", start = 1.0, min = 0.01, max = 100.0 }\n";

/// [`three_parameters`] as `fit-pump --from v0001.json --add` makes its first fit: the
/// Boyle baseline fitted first (outside the timing), and both fits started from its
/// values, the user effect from its data-driven start on the baseline's residuals
/// (`diagnose::seed_user_start`, as `identify::fit` does).
#[divan::bench(args = ["catalogue", "user"], sample_count = 3)]
fn three_parameters_from_parent(bencher: divan::Bencher, which: &str) {
    use sysid::diagnose::{pump::PumpSubject, Part, Subject};
    use sysid::fit::Start;
    use sysid::model::Effect;
    let logs = stribeck_logs();
    let rig = Rig::default();
    let parent = fit_pump(&logs, &rig, &FitOptions::default())
        .expect("baseline")
        .to_model_file_unhashed();
    let file =
        sysid::effect_file::EffectFile::parse(STRIBECK, std::path::Path::new("effects.toml"))
            .expect("effect file");
    let opts = match which {
        "user" => {
            let e = PumpSubject::new(logs.clone(), rig.clone())
                .evaluate(&parent, Part::All)
                .expect("the parent's evaluation");
            let effect = &file.effects[0];
            let declared: Vec<f64> = effect.params.iter().map(|p| p.start).collect();
            let mut seeded = parent.clone();
            sysid::diagnose::seed_user_start(&mut seeded, effect, &e, &declared);
            FitOptions {
                start: Some(Start::from_model_file(&seeded, None)),
                user: sysid::fit::user_terms::UserTerms::of_file(
                    &file.effects,
                    &file,
                    "effects.toml",
                ),
                ..Default::default()
            }
        }
        _ => FitOptions {
            start: Some(Start::from_model_file(&parent, None)),
            effects: vec![
                Effect::SealFriction,
                Effect::ViscousFriction,
                Effect::Polytropic,
            ],
            ..Default::default()
        },
    };
    bencher.bench(|| fit_pump(divan::black_box(&logs), &rig, &opts).ok());
}

/// Three user effects of one effect file, on pump logs: Stribeck friction (force, three
/// parameters), friction that grows with the chamber pressure (force through the
/// modelled `P_c`, two) and a drift of the tank-pressure sensor (pressure, one).
const THREE_EFFECTS: &str = "[effects.stribeck]\nkinds = [\"pump\"]\nforce = \"-(Fc + (Fs - Fc) * exp(-(v / vs)^2)) * sgn(v)\"\n[effects.stribeck.params]\nFc = { unit = \"N\", start = 0.5, min = 0.0, max = 20.0 }\nFs = { unit = \"N\", start = 1.0, min = 0.0, max = 20.0 }\nvs = { unit = \"mm/s\", start = 1.0, min = 0.01, max = 100.0 }\n\n[effects.pressure-friction]\nkinds = [\"pump\"]\nforce = \"-(F0 + k_p * P_c) * sgn(v)\"\n[effects.pressure-friction.params]\nF0 = { unit = \"N\", start = 0.5, min = 0.0, max = 50.0 }\nk_p = { unit = \"N/kPa\", start = 0.0, min = -1.0, max = 1.0 }\n\n[effects.sensor-drift]\nkinds = [\"pump\"]\npressure = \"c_t * t\"\n[effects.sensor-drift.params]\nc_t = { unit = \"kPa/s\", start = 0.0, min = -1.0, max = 1.0 }\n";

/// Issue 25's second figure: `diagnose` of the Boyle baseline (no effects) fitted to the
/// Stribeck logs of [`three_parameters`], without user effects (the catalogue's
/// candidates alone) and with [`THREE_EFFECTS`] in the effect file (each also fitted
/// as a candidate, on all data and on the training half). The library call that
/// `sysid diagnose` makes after reading the logs.
#[divan::bench(args = ["without", "three_user_effects"], sample_count = 3)]
fn diagnose(bencher: divan::Bencher, which: &str) {
    use sysid::diagnose::{custom::Registry, engine, pump::PumpSubject};
    let logs = stribeck_logs();
    let rig = Rig::default();
    let model = fit_pump(&logs, &rig, &FitOptions::default())
        .expect("baseline")
        .to_model_file_unhashed();
    let subject = PumpSubject::new(logs, rig)
        .with_solver(sysid::fit::Solver::default_for(sysid::dataset::Kind::Pump));
    let file =
        sysid::effect_file::EffectFile::parse(THREE_EFFECTS, std::path::Path::new("effects.toml"))
            .expect("effect file");
    let mut registry = Registry::new();
    if which == "three_user_effects" {
        for e in &file.effects {
            registry.register_user(e.clone(), &file, "effects.toml");
        }
    }
    bencher.bench(|| engine::diagnose_with(divan::black_box(&subject), &model, &registry).ok());
}

/// The Stribeck force term's value and partials in its three parameters at 72 000
/// samples, one call per sample (`Formula::value_partials_into`, what a fit does where a
/// term reads a modelled variable) against one call over them all
/// (`Formula::param_partials_block`, what the pump's sensitivities take otherwise).
#[divan::bench(args = ["per_sample", "block"], sample_count = 10)]
fn stribeck_term(bencher: divan::Bencher, how: &str) {
    use sysid::effect_file::formula::{Formula, Vars};
    let names: Vec<String> = ["Fc", "Fs", "vs"].iter().map(|s| s.to_string()).collect();
    let f = Formula::compile("-(Fc + (Fs - Fc) * exp(-(v / vs)^2)) * sgn(v)", &names)
        .expect("the formula");
    let speeds = [-2.0, -5.0, -12.0, 2.0, 5.0, 12.0, 0.0];
    let vars: Vec<Vars> = (0..72_000)
        .map(|i| {
            [
                1.0,
                speeds[i % 7] + 1e-3 * (i % 13) as f64,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ]
        })
        .collect();
    let u = [0.4, 1.6, 4.0];
    let (mut value, mut du) = (vec![0.0; vars.len()], vec![0.0; 3 * vars.len()]);
    bencher
        .counter(divan::counter::ItemsCount::new(vars.len()))
        .bench_local(|| match how {
            "block" => {
                f.param_partials_block(divan::black_box(&vars), &u, &mut value, &mut du);
            }
            _ => {
                let mut dv = [0.0; 7];
                for (i, x) in divan::black_box(&vars).iter().enumerate() {
                    value[i] = f.value_partials_into(
                        x,
                        &u,
                        &[false; 7],
                        &mut dv,
                        &mut du[3 * i..3 * i + 3],
                    );
                }
            }
        });
}
