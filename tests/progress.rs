//! Progress of long work (issue 13): a sink installed by the caller hears every candidate
//! of a diagnosis, the fits' evaluations and cost, and the reading of a large log; the
//! command line draws nothing when stderr is not a terminal.

use crate::common::sysid;
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::{Arc, Mutex};
use sysid::dataset::Kind;
use sysid::diagnose::actuator::ActuatorSubject;
use sysid::diagnose::{diagnose, Part, Subject};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::progress::{self, Event, ReadStage, Sink};
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

/// One event as the test keeps it: the task, and the event with its borrowed text owned.
#[derive(Debug, Clone, PartialEq)]
enum Heard {
    CandidateStarted(String),
    CandidateFinished(String, f64),
    FitStarted(u64),
    FitProgress(u64, usize, f64),
    FitFinished(u64, bool, usize),
    Read(ReadStage, u64, u64),
}

#[derive(Default)]
struct Recorder(Mutex<Vec<(Option<String>, Heard)>>);

impl Sink for Recorder {
    fn event(&self, task: Option<&str>, event: &Event<'_>) {
        let heard = match *event {
            Event::CandidateStarted { effect } => Heard::CandidateStarted(effect.into()),
            Event::CandidateFinished {
                effect, delta_bic, ..
            } => Heard::CandidateFinished(effect.into(), delta_bic),
            Event::FitStarted { fit, .. } => Heard::FitStarted(fit),
            Event::FitProgress {
                fit,
                evaluations,
                cost,
                ..
            } => Heard::FitProgress(fit, evaluations, cost),
            Event::FitFinished {
                fit,
                ok,
                iterations,
                ..
            } => Heard::FitFinished(fit, ok, iterations),
            Event::Read {
                stage, done, total, ..
            } => Heard::Read(stage, done, total),
            _ => return,
        };
        self.0
            .lock()
            .unwrap()
            .push((task.map(str::to_string), heard));
    }
}

impl Recorder {
    fn heard(&self) -> Vec<(Option<String>, Heard)> {
        self.0.lock().unwrap().clone()
    }
}

#[test]
fn a_diagnosis_reports_every_candidate_and_the_fits_inside_it() {
    let cfg = SynthConfig {
        seed: 13,
        kinds: vec![Kind::Actuator],
        ..SynthConfig::default()
    }
    .with_kind_effect(Kind::Actuator, Effect::SealFriction, &[2.0]);
    let rig = Rig::default();
    let sim = simulate(&cfg).unwrap();
    let logs = sim.of(Kind::Actuator).map(|l| l.to_actuator_log(&rig));
    let subject = ActuatorSubject::new(logs.collect(), rig.clone());
    let rec = Arc::new(Recorder::default());
    let (baseline, d) = {
        let _scope = progress::install(rec.clone());
        let start = ModelFile::new(Kind::Actuator, "quasi-static", vec![], rig.raw.clone());
        let baseline = subject.fit(&[], &start, Part::All).unwrap();
        let d = diagnose(&subject, &baseline).unwrap();
        (baseline, d)
    };
    let heard = rec.heard();
    // The baseline fit, on this thread, outside any task: started, progress, finished.
    let first = match &heard[0] {
        (None, Heard::FitStarted(id)) => *id,
        other => panic!("the baseline fit should start first, heard {other:?}"),
    };
    assert!(heard.iter().any(|h| matches!(h, (None, Heard::FitProgress(id, n, c)) if *id == first && *n > 0 && c.is_finite())));
    assert!(
        heard.iter().any(
            |h| matches!(h, (None, Heard::FitFinished(id, true, iterations)) if *id == first && *iterations > 0)
        ),
        "the baseline fit should finish with its iterations"
    );
    // Every candidate starts and finishes once, in its own task, with its result.
    let expected: BTreeSet<String> = Effect::ALL
        .into_iter()
        .filter(|e| e.applies_to(Kind::Actuator) && !baseline.effects.contains(e))
        .map(|e| e.name().to_string())
        .collect();
    let started: Vec<String> = heard
        .iter()
        .filter_map(|(t, h)| match h {
            Heard::CandidateStarted(e) => {
                assert_eq!(t.as_deref(), Some(e.as_str()));
                Some(e.clone())
            }
            _ => None,
        })
        .collect();
    let finished: Vec<(String, f64)> = heard
        .iter()
        .filter_map(|(_, h)| match h {
            Heard::CandidateFinished(e, b) => Some((e.clone(), *b)),
            _ => None,
        })
        .collect();
    assert_eq!(started.len(), expected.len(), "{started:?}");
    assert_eq!(started.iter().cloned().collect::<BTreeSet<_>>(), expected);
    assert_eq!(finished.len(), expected.len(), "{finished:?}");
    for c in &d.candidates {
        let reported = finished.iter().find(|(e, _)| *e == c.effect).unwrap();
        assert!(
            reported.1 == c.delta_bic || (reported.1.is_nan() && c.delta_bic.is_nan()),
            "{}: reported dBIC {} against {}",
            c.effect,
            reported.1,
            c.delta_bic
        );
    }
    // Each candidate's fits report their evaluations and cost under its task, and every
    // fit that starts also finishes.
    for effect in &expected {
        assert!(
            heard
                .iter()
                .any(|(t, h)| t.as_deref() == Some(effect.as_str())
                    && matches!(h, Heard::FitProgress(_, n, c) if *n > 0 && c.is_finite())),
            "no fit progress under the task {effect}"
        );
    }
    let ids = |f: fn(&Heard) -> Option<u64>| -> BTreeSet<u64> {
        heard.iter().filter_map(|(_, h)| f(h)).collect()
    };
    let fits_started = ids(|h| match h {
        Heard::FitStarted(id) => Some(*id),
        _ => None,
    });
    let fits_finished = ids(|h| match h {
        Heard::FitFinished(id, ..) => Some(*id),
        _ => None,
    });
    assert_eq!(fits_started, fits_finished);
    assert!(fits_started.len() > expected.len());
}

/// A pump-style log of `rows` rows: time, extension, load.
fn write_log(path: &Path, rows: usize) {
    use std::io::Write;
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    writeln!(f, "Time,Extension,Load\n(s),(mm),(N)").unwrap();
    for i in 0..rows {
        let t = i as f64 * 0.001;
        writeln!(
            f,
            "{t:.4},{:.5},{:.5}",
            50.0 + 40.0 * t.sin(),
            3.0 * t.cos()
        )
        .unwrap();
    }
}

#[test]
fn a_large_read_reports_its_bytes_and_a_small_one_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (big, small) = (dir.path().join("big.csv"), dir.path().join("small.csv"));
    write_log(&big, 420_000);
    write_log(&small, 1_000);
    let size = std::fs::metadata(&big).unwrap().len();
    assert!(size > progress::READ_MIN_BYTES, "{size} bytes");
    let rec = Arc::new(Recorder::default());
    {
        let _scope = progress::install(rec.clone());
        let opts = sysid::log::ReadOptions::default();
        sysid::log::read_log(&small, &opts).unwrap();
        assert!(rec.heard().is_empty(), "{:?}", rec.heard());
        let log = sysid::log::read_log(&big, &opts).unwrap();
        assert_eq!(log.rows, 420_000);
    }
    let heard = rec.heard();
    let stage = |s: ReadStage| -> Vec<(u64, u64)> {
        heard
            .iter()
            .filter_map(|(_, h)| match h {
                Heard::Read(st, done, total) if *st == s => Some((*done, *total)),
                _ => None,
            })
            .collect()
    };
    for s in [ReadStage::Loading, ReadStage::Parsing] {
        let seen = stage(s);
        let &(done, total) = seen.last().unwrap_or_else(|| panic!("no {s:?} events"));
        assert_eq!(done, total, "{s:?} ends complete");
        assert!(total >= size - 3, "{s:?}: {total} of {size} bytes");
        assert!(
            seen.windows(2).all(|w| w[0].0 <= w[1].0),
            "{s:?} never goes back"
        );
    }
}

/// A path in the repository.
fn root(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// The bytes of a progress bar: escape codes, carriage returns, spinner glyphs.
fn has_bar(stderr: &str) -> bool {
    stderr.contains('\u{1b}') || stderr.contains('\r') || stderr.contains('⠁')
}

#[test]
fn with_stderr_piped_the_commands_print_only_todays_lines() {
    let dir = tempfile::tempdir().unwrap();
    let diag = sysid()
        .args(["diagnose"])
        .arg(root("fits/actuator/v0001.json"))
        .arg(root("data"))
        .output()
        .unwrap();
    assert!(diag.status.success());
    let err = String::from_utf8(diag.stderr).unwrap();
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 2, "{err:?}");
    assert!(
        lines[0].starts_with("diagnosing ")
            && lines[0].ends_with("fitting every candidate effect ...")
    );
    assert!(lines[1].starts_with("done in ") && lines[1].ends_with(" s"));
    assert!(!has_bar(&err), "{err:?}");

    let fit = sysid()
        .args(["fit-actuator"])
        .arg(root("data"))
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(fit.status.success());
    assert_eq!(String::from_utf8(fit.stderr).unwrap(), "");

    let big = dir.path().join("big.csv");
    write_log(&big, 420_000);
    let inspect = sysid().arg("inspect").arg(&big).output().unwrap();
    assert!(inspect.status.success());
    assert_eq!(String::from_utf8(inspect.stderr).unwrap(), "");
}
