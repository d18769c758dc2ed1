//! The simulator as a source of data: its noise has the configured spread, one seed gives
//! the same bytes, a written data set reads back as simulated, and the shipped demo data
//! is what `data/README.md`'s command makes.

use crate::common::assert_ok;
use crate::signatures::{first, run};
use sysid::dataset::{Dataset, Kind};
use sysid::model::effects::Effect;
use sysid::synth::{self, SimLog, SynthConfig};

#[test]
fn noise_has_the_configured_spread() {
    let data = run(&SynthConfig {
        kinds: vec![Kind::Pump, Kind::Transient],
        ..SynthConfig::default()
    });
    let sd = |a: &[f64], b: &[f64]| {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
    };
    let p = first(&data, Kind::Pump);
    assert!((sd(&p.measured.load, &p.clean.load) / 0.05 - 1.0).abs() < 0.05);
    assert!((sd(&p.measured.p_tank, &p.clean.p_tank) / 150.0 - 1.0).abs() < 0.05);
    assert!((sd(&p.measured.extension, &p.clean.extension) / 2e-6 - 1.0).abs() < 0.05);
    let t = first(&data, Kind::Transient);
    assert!((sd(&t.measured.load, &t.clean.load) / 0.2 - 1.0).abs() < 0.1);
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    let cfg = SynthConfig {
        seed: 11,
        ..SynthConfig::default()
    }
    .with_effect(Effect::LineResonance, &[40.0]);
    let (a, b) = (run(&cfg), run(&cfg));
    let c = run(&SynthConfig {
        seed: 12,
        ..cfg.clone()
    });
    for ((x, y), z) in a.logs.iter().zip(&b.logs).zip(&c.logs) {
        let bytes = |l: &SimLog| synth::log_bytes(&cfg.style, l);
        assert_eq!(bytes(x), bytes(y));
        assert_ne!(bytes(x), bytes(z));
    }
    assert_eq!(a.truth, b.truth);
}

#[test]
fn a_written_data_set_reads_back_as_simulated() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ds");
    let mut cfg = SynthConfig::default().with_kind_effect(Kind::Pump, Effect::SealFriction, &[1.2]);
    cfg.pump.runs.truncate(1);
    cfg.pump.target_kpa = 60.0;
    let truth = synth::write(&cfg, &out).unwrap();
    assert!(
        synth::write(&cfg, &out).is_err(),
        "refuses a non-empty folder"
    );
    synth::write_with(&cfg, &out, synth::WriteOptions { force: true }).unwrap();
    let text = std::fs::read_to_string(out.join("truth.json")).unwrap();
    assert_eq!(text, truth.to_json());
    let parsed: synth::Truth = serde_json::from_str(&text).unwrap();
    assert_eq!(
        (parsed.logs.len(), &parsed.effects),
        (truth.logs.len(), &truth.effects)
    );
    let ds = Dataset::open(&out).unwrap();
    let data = run(&cfg);
    let sims: Vec<&SimLog> = data.of(Kind::Pump).collect();
    let logs = ds.pump_logs().unwrap();
    assert_eq!(logs.len(), sims.len());
    for (log, sim) in logs.iter().zip(sims) {
        let want = sim.to_pump_log(&ds.rig);
        assert_eq!(log.t.len(), want.t.len());
        for i in 0..log.t.len() {
            assert!((log.d[i] - want.d[i]).abs() <= 5e-9 + 1e-12);
            assert!((log.force[i] - want.force[i]).abs() <= 5e-5 + 1e-12);
            assert!((log.p_tank[i] - want.p_tank[i]).abs() <= 0.05 + 1e-9);
        }
        assert_eq!(log.lines[0], want.lines[0]);
    }
    assert_eq!(ds.actuator_logs().unwrap().len(), 4);
    assert_eq!(ds.transient_logs().unwrap().len(), 4);
}

#[test]
fn demo_data_is_reproducible() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let cmd = readme
        .lines()
        .map(str::trim)
        .find(|l| l.starts_with("sysid synth data "))
        .expect("data/README.md holds the command");
    let dir = tempfile::tempdir().unwrap();
    let args: Vec<String> = cmd
        .split_whitespace()
        .skip(1)
        .map(|a| {
            if a == "data" {
                dir.path().display().to_string()
            } else {
                a.to_string()
            }
        })
        .collect();
    let out = crate::common::sysid().args(&args).output().unwrap();
    assert_ok(&out);
    let mut files = vec![];
    let mut stack = vec![dir.path().to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p)
            } else {
                files.push(p.strip_prefix(dir.path()).unwrap().to_path_buf())
            }
        }
    }
    assert_eq!(files.len(), 12, "{files:?}");
    for f in files {
        let (want, got) = (
            std::fs::read(root.join(&f)),
            std::fs::read(dir.path().join(&f)).unwrap(),
        );
        assert!(
            want.as_ref().is_ok_and(|w| *w == got),
            "data/{} differs from what `{cmd}` writes",
            f.display()
        );
    }
}
