//! Accuracy of `fit-transient` on `sysid::synth` data (issue 4): clean data over several
//! seeds and rigs that differ from the nominal one, each transient effect alone, and the
//! logs it must refuse. Start values come from rig.toml and the data, never the truth.

use sysid::dataset::{Kind, TransientLog};
use sysid::fit::transient::{fit_transient, TransientFit};
use sysid::fit::FitOptions;
use sysid::model::Effect;
use sysid::rig::Rig;
use sysid::synth::{simulate, SynthConfig};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

fn config(seed: u64, f_n: f64, zeta: f64) -> SynthConfig {
    let mut cfg = SynthConfig {
        seed,
        kinds: vec![Kind::Transient],
        ..SynthConfig::default()
    };
    cfg.truth.transient_f_n_hz = f_n;
    cfg.truth.transient_zeta = zeta;
    cfg
}

fn logs(cfg: &SynthConfig) -> Vec<TransientLog> {
    let rig = Rig::default();
    simulate(cfg)
        .unwrap()
        .of(Kind::Transient)
        .map(|l| l.to_transient_log(&rig))
        .collect()
}

fn fit(cfg: &SynthConfig, effects: &[Effect]) -> TransientFit {
    fit_transient(
        &logs(cfg),
        &Rig::default(),
        &FitOptions {
            effects: effects.to_vec(),
            ..Default::default()
        },
    )
    .unwrap()
}

fn assert_at_noise(f: &TransientFit, what: &str) {
    let m = &f.model_file.metrics;
    assert!(
        m.rmse.force_n <= 1.2 * m.noise_floor.force_n,
        "{what}: RMSE {} N, noise floor {} N",
        m.rmse.force_n,
        m.noise_floor.force_n
    );
}

#[test]
fn clean_logs_give_omega_zeta_and_k3() {
    for (seed, f_n, zeta) in [(3, 10.0, 0.7), (11, 12.5, 0.55), (29, 8.0, 0.85)] {
        let f = fit(&config(seed, f_n, zeta), &[]);
        assert_at_noise(&f, "clean");
        let w = f.model.omega_n;
        assert!(
            (w / (TWO_PI * f_n) - 1.0).abs() < 0.02,
            "seed {seed}: omega_n {w} vs {}",
            TWO_PI * f_n
        );
        assert!(
            (f.model.zeta - zeta).abs() < 0.02,
            "seed {seed}: zeta {} vs {zeta}",
            f.model.zeta
        );
        assert!(
            (f.model.k3 - 1.0).abs() < 0.01,
            "seed {seed}: k3 {}",
            f.model.k3
        );
        let d = &f.model_file.extra["derived"];
        assert!(
            (d["omega_n"]["value"].as_f64().unwrap() - w).abs() < 1e-9
                && d["zeta"]["stderr"].as_f64().unwrap() > 0.0
        );
        assert_eq!(
            f.model_file
                .metrics
                .regimes
                .iter()
                .map(|r| r.name.as_str())
                .collect::<Vec<_>>(),
            ["before", "rise", "after"]
        );
    }
}

#[test]
fn valve_delay_alone() {
    let f = fit(
        &config(5, 11.0, 0.65).with_effect(Effect::ValveDelay, &[9.0]),
        &[Effect::ValveDelay],
    );
    assert_at_noise(&f, "valve-delay");
    let tau_d = f.model_file.value("tau_d").unwrap();
    assert!((tau_d - 9.0).abs() < 1.0, "tau_d {tau_d} ms");
}

#[test]
fn pressure_dependence_alone() {
    let f = fit(
        &config(6, 9.0, 0.7).with_effect(Effect::PressureDependence, &[0.3]),
        &[Effect::PressureDependence],
    );
    assert_at_noise(&f, "pressure-dependence");
    let beta = f.model_file.value("beta").unwrap();
    assert!((beta - 0.3).abs() < 0.05, "beta {beta}");
    assert!(
        (f.model.omega_n / (TWO_PI * 9.0) - 1.0).abs() < 0.02,
        "omega_n,ref {}",
        f.model.omega_n
    );
}

#[test]
fn line_resonance_alone() {
    let f = fit(
        &config(7, 10.0, 0.7).with_effect(Effect::LineResonance, &[47.0, 0.08]),
        &[Effect::LineResonance],
    );
    assert_at_noise(&f, "line-resonance");
    let f_r = f.model_file.value("f_r").unwrap();
    assert!((f_r / 47.0 - 1.0).abs() < 0.03, "f_r {f_r} Hz");
}

#[test]
fn a_model_without_the_effect_stays_above_the_noise() {
    // the check above could be passed by a model that fits anything: it must not
    let f = fit(
        &config(5, 11.0, 0.65).with_effect(Effect::ValveDelay, &[9.0]),
        &[],
    );
    let m = &f.model_file.metrics;
    assert!(m.rmse.force_n > 2.0 * m.noise_floor.force_n, "{:?}", m.rmse);
}

#[test]
fn refuses_logs_without_an_edge_already_open_or_never_settling() {
    let base = logs(&config(8, 10.0, 0.7));
    let opts = FitOptions::default();
    let mut no_edge = base.clone();
    no_edge[1].valve.iter_mut().for_each(|v| *v = 0.0);
    let e = fit_transient(&no_edge, &Rig::default(), &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no valve edge") && e.contains("transient_02"),
        "{e}"
    );
    let mut open = base.clone();
    open[0].valve.iter_mut().for_each(|v| *v = 1.0);
    let e = fit_transient(&open, &Rig::default(), &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("already open"), "{e}");
    // cut a log in the middle of its rise
    let mut cut = base.clone();
    let t_end = cut[2].t[0] + 0.075;
    let n = cut[2].t.iter().position(|&t| t > t_end).unwrap();
    let c = &mut cut[2];
    for v in [&mut c.t, &mut c.force, &mut c.valve, &mut c.p_tank] {
        v.truncate(n);
    }
    let nd = n.min(c.d.len());
    c.d.truncate(nd);
    c.lines.truncate(n);
    let e = fit_transient(&cut, &Rig::default(), &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("never settles"), "{e}");
}

#[test]
fn the_cli_fits_writes_a_model_file_and_reports_both_kinds() {
    use crate::common::sysid;
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let cfg = SynthConfig {
        seed: 12,
        kinds: vec![Kind::Actuator, Kind::Transient],
        ..SynthConfig::default()
    };
    sysid::synth::write(&cfg, &data).unwrap();
    let fits = dir.path().join("fits");
    let run = |args: &[&str]| {
        let out = sysid().args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let (d, f) = (data.to_str().unwrap(), fits.to_str().unwrap());
    let a: serde_json::Value =
        serde_json::from_str(&run(&["fit-actuator", d, "--out", f, "--json"])).unwrap();
    assert_eq!(a["kind"], "actuator");
    assert!(
        a["rmse"]["force_n"].as_f64().unwrap() > 0.0
            && a["noise_floor"]["pressure_kpa"].as_f64().unwrap() > 0.0
    );
    assert_eq!(a["parameters"]["V_t"]["unit"], "mL");
    let act = a["model_file"].as_str().unwrap().to_string();
    let t: serde_json::Value = serde_json::from_str(&run(&[
        "fit-transient",
        d,
        "--effects",
        "valve-delay",
        "--static",
        &act,
        "--out",
        f,
        "--json",
    ]))
    .unwrap();
    assert_eq!(t["parameters"]["tau_d"]["unit"], "ms");
    for k in ["k1", "k2", "k3"] {
        assert!(t["parameters"][k]["stderr"].as_f64().unwrap() > 0.0, "{k}");
    }
    assert_eq!(t["derived"]["omega_n"]["unit"], "rad/s");
    let m =
        sysid::modelfile::ModelFile::load(std::path::Path::new(t["model_file"].as_str().unwrap()))
            .unwrap();
    assert!(m.data.iter().all(|r| r.sha256.len() == 64));
    let reports = dir.path().join("reports");
    for model in [act.as_str(), t["model_file"].as_str().unwrap()] {
        let listed = run(&["report", model, "--out", reports.to_str().unwrap()]);
        assert!(
            listed.lines().count() >= 4
                && listed.lines().all(|l| std::path::Path::new(l).is_file()),
            "{listed}"
        );
    }
}

#[test]
fn a_refit_from_a_parent_lands_on_the_same_optimum() {
    let cfg = config(9, 10.5, 0.68).with_effect(Effect::ValveDelay, &[6.0]);
    let first = fit(&cfg, &[Effect::ValveDelay]);
    let start = Some(sysid::fit::Start::with_nuisance(&first.model_file, None));
    let again = fit_transient(
        &logs(&cfg),
        &Rig::default(),
        &FitOptions {
            effects: vec![Effect::ValveDelay],
            start,
            ..Default::default()
        },
    )
    .unwrap();
    for name in ["k1", "k2", "k3", "tau_d"] {
        let (a, b) = (
            first.model_file.parameters[name].clone(),
            again.model_file.parameters[name].clone(),
        );
        assert!(
            (a.value - b.value).abs() < 0.05 * a.stderr + 1e-9 * a.value.abs(),
            "{name}: {} vs {}",
            a.value,
            b.value
        );
    }
}
