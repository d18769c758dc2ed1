//! Pump models fitted to `sysid synth` data (issue 3): accuracy of the Boyle-law fit on
//! rigs that differ from the nominal one, each pump effect alone, the stage-wise knees,
//! the error cases, the evaluator, and the command line.

use crate::common::{assert_ok, sysid};
use std::collections::BTreeMap;
use sysid::dataset::{Kind, PumpLog};
use sysid::fit::pump::{fit_pump, predict, PumpFit, PumpModelKind, Start};
use sysid::fit::FitOptions;
use sysid::model::pump::PumpModel;
use sysid::model::Effect;
use sysid::rig::Rig;
use sysid::synth::{self, SynthConfig};

struct Case {
    seed: u64,
    v_t: f64,
    bores: (f64, f64),
    l2_l1: (f64, f64),
    speeds: [f64; 2],
    hz: f64,
    noise: f64,
}

const CASES: [Case; 3] = [
    Case {
        seed: 11,
        v_t: 260.0,
        bores: (14.0, 17.0),
        l2_l1: (51.0, 58.0),
        speeds: [10.0, 5.0],
        hz: 25.0,
        noise: 1.0,
    },
    Case {
        seed: 12,
        v_t: 150.0,
        bores: (13.7, 17.3),
        l2_l1: (47.0, 54.0),
        speeds: [12.0, 6.0],
        hz: 30.0,
        noise: 2.0,
    },
    Case {
        seed: 13,
        v_t: 210.0,
        bores: (14.2, 16.8),
        l2_l1: (49.0, 57.5),
        speeds: [8.0, 4.0],
        hz: 20.0,
        noise: 0.5,
    },
];

fn config(c: &Case, effects: &[(Effect, f64)]) -> SynthConfig {
    let mut cfg = SynthConfig {
        seed: c.seed,
        kinds: vec![Kind::Pump],
        ..Default::default()
    };
    cfg.truth.tank_volume_ml = c.v_t;
    cfg.truth.pump_bore1_mm = c.bores.0;
    cfg.truth.pump_bore2_mm = c.bores.1;
    cfg.truth.pump_l2_mm = c.l2_l1.0;
    cfg.truth.pump_l1_mm = c.l2_l1.1;
    cfg.pump.sample_hz = c.hz;
    for (run, s) in cfg.pump.runs.iter_mut().zip(c.speeds) {
        run.speed_mm_s = s;
    }
    cfg.noise = cfg.noise.scaled(c.noise);
    cfg.effects = effects
        .iter()
        .map(|(e, v)| (*e, vec![*v]))
        .collect::<BTreeMap<_, _>>();
    cfg
}

fn logs(cfg: &SynthConfig) -> (Vec<PumpLog>, synth::SimData) {
    let data = synth::simulate(cfg).unwrap();
    let rig = Rig::default();
    (
        data.of(Kind::Pump).map(|l| l.to_pump_log(&rig)).collect(),
        data,
    )
}

fn value(fit: &PumpFit, name: &str) -> f64 {
    fit.parameters
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no {name} in {:?}", fit.parameters))
        .value
}

fn check_rig(fit: &PumpFit, c: &Case, what: &str) {
    let m = &fit.metrics;
    let msg = format!(
        "{what}: {:?}\nrmse {:?} noise floor {:?}",
        fit.parameters, m.rmse, m.noise_floor
    );
    assert!(
        m.rmse.force_n <= 1.2 * m.noise_floor.force_n,
        "force RMSE above 1.2 x noise floor; {msg}"
    );
    assert!((value(fit, "V_t") / c.v_t - 1.0).abs() < 0.02, "V_t; {msg}");
    assert!(
        (value(fit, "bore1") / c.bores.0 - 1.0).abs() < 0.01,
        "bore1; {msg}"
    );
    assert!(
        (value(fit, "bore2") / c.bores.1 - 1.0).abs() < 0.01,
        "bore2; {msg}"
    );
    assert!((value(fit, "l2") - c.l2_l1.0).abs() < 1.0, "l2; {msg}");
    assert!((value(fit, "l1") - c.l2_l1.1).abs() < 1.0, "l1; {msg}");
}

#[test]
fn boyle_recovers_rigs_that_differ_from_nominal() {
    for c in &CASES {
        let (logs, _) = logs(&config(c, &[]));
        let fit = fit_pump(&logs, &Rig::default(), &FitOptions::default()).unwrap();
        check_rig(&fit, c, &format!("seed {}", c.seed));
    }
}

/// Fit the baseline plus `e` to data with `e` at `v` on rig case `k`; the parameter must
/// come within `tol` (relative when `rel`) and the rig as in the baseline test.
fn effect_alone(e: Effect, v: f64, tol: f64, rel: bool, k: usize) {
    let c = &CASES[k];
    let (logs, _) = logs(&config(c, &[(e, v)]));
    let fit = fit_pump(
        &logs,
        &Rig::default(),
        &FitOptions {
            effects: vec![e],
            ..Default::default()
        },
    )
    .unwrap();
    let name = e.params(Kind::Pump)[0].name;
    check_rig(&fit, c, e.name());
    let got = value(&fit, name);
    let err = if rel {
        (got / v - 1.0).abs()
    } else {
        (got - v).abs()
    };
    assert!(err < tol, "{}: {name} = {got}, true {v}", e.name());
}

#[test]
fn boyle_recovers_seal_friction() {
    effect_alone(Effect::SealFriction, 1.2, 0.10, true, 0);
}

#[test]
fn boyle_recovers_viscous_friction() {
    effect_alone(Effect::ViscousFriction, 0.04, 0.20, true, 1);
}

#[test]
fn boyle_recovers_dead_volume() {
    effect_alone(Effect::DeadVolume, 2.0, 0.15, true, 2);
}

#[test]
fn boyle_recovers_valve_cracking() {
    effect_alone(Effect::ValveCracking, 15.0, 0.15, true, 0);
}

#[test]
fn boyle_recovers_the_polytropic_index() {
    effect_alone(Effect::Polytropic, 1.2, 0.03, false, 2);
}

#[test]
fn boyle_recovers_a_leak() {
    // the faster rig case, so that the pump out-runs the leak
    effect_alone(Effect::Leak, 300.0, 0.20, true, 1);
}

#[test]
fn a_refit_starts_from_the_parent_and_records_it() {
    let c = &CASES[0];
    let (logs, _) = logs(&config(c, &[(Effect::SealFriction, 1.5)]));
    let rig = Rig::default();
    let base = fit_pump(&logs, &rig, &FitOptions::default()).unwrap();
    let mut parent = base.to_model_file_unhashed();
    parent.version = 7;
    let start = Start::from_model_file(&parent, None);
    let fit = fit_pump(
        &logs,
        &rig,
        &FitOptions {
            effects: vec![Effect::SealFriction],
            start: Some(start),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(fit.parent.as_deref(), Some("pump/v0007.json"));
    assert!(
        fit.metrics.rmse.force_n < 0.5 * base.metrics.rmse.force_n,
        "{:?} vs {:?}",
        fit.metrics.rmse,
        base.metrics.rmse
    );
    assert!(fit.metrics.bic < base.metrics.bic);
    assert!((value(&fit, "F_c") / 1.5 - 1.0).abs() < 0.1);
}

#[test]
fn stagewise_knees_match_the_simulator() {
    let c = &CASES[0];
    let (logs, data) = logs(&config(c, &[]));
    let fit = fit_pump(
        &logs,
        &Rig::default(),
        &FitOptions {
            pump_model: PumpModelKind::Stagewise,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(fit.metrics.rmse.force_n.is_finite() && fit.metrics.rmse.force_n > 0.0);
    // The paper's stage 1 is a straight line through a Boyle curve, whose slope there is
    // small: its knees sit to about 2 mm. In stage 2 (knee below l2) the force climbs
    // steeply and the quadratic places the knee within the issue's 1 mm.
    let (mut worst, mut worst_stage2): (f64, f64) = (0.0, 0.0);
    let (mut n, mut n2) = (0, 0);
    for (log, sim) in logs.iter().zip(data.of(Kind::Pump)) {
        let truth = sim.truth.pump.as_ref().unwrap();
        let ours: Vec<_> = fit
            .strokes
            .iter()
            .filter(|s| s.file == log.path.display().to_string())
            .collect();
        assert_eq!(ours.len(), truth.strokes.len(), "{}", log.path.display());
        for (s, t) in ours.iter().zip(&truth.strokes) {
            // the stroke that starts at ambient opens at the top: no knee to place
            let (Some(a), Some(b)) = (s.knee_predicted_mm, t.knee_d_mm) else {
                continue;
            };
            if t.p_tank_start_kpa < 1.0 {
                continue;
            }
            worst = worst.max((a - b).abs());
            n += 1;
            if b < c.l2_l1.0 {
                worst_stage2 = worst_stage2.max((a - b).abs());
                n2 += 1;
            }
        }
    }
    assert!(n > 10 && n2 > 10, "{n} knees compared, {n2} in stage 2");
    assert!(
        worst_stage2 < 1.0,
        "worst stage-2 knee error {worst_stage2} mm over {n2} strokes; rmse {:?}",
        fit.metrics.rmse
    );
    assert!(
        worst < 2.5,
        "worst knee error {worst} mm over {n} strokes; rmse {:?}",
        fit.metrics.rmse
    );
}

#[test]
fn the_evaluator_reproduces_the_fit_for_both_models() {
    let c = &CASES[0];
    let (logs, _) = logs(&config(c, &[]));
    let rig = Rig::default();
    for model in [PumpModelKind::Boyle, PumpModelKind::Stagewise] {
        let fit = fit_pump(
            &logs,
            &rig,
            &FitOptions {
                pump_model: model,
                ..Default::default()
            },
        )
        .unwrap();
        let file = fit.to_model_file_unhashed();
        let pm = PumpModel::from_model_file(&file).unwrap();
        // compression at a mid-stroke length, valve closed at zero tank pressure? no: at
        // zero gauge the valve opens at once; the force is then the tank's pressure force
        let f_low = pm.force(0.03, -0.01, 50e3);
        let f_high = pm.force(0.03, -0.01, 200e3);
        assert!(f_high > f_low && f_low > 0.0, "{model:?}: {f_low} {f_high}");
        assert!(
            pm.force(0.03, 0.01, 200e3).abs() < 2.0,
            "{model:?}: extension only rubs"
        );
        let h = 1e-6;
        let fd = (pm.force(0.08 + h, -0.01, 200e3) - pm.force(0.08 - h, -0.01, 200e3)) / (2.0 * h);
        let an = pm.dforce_dd(0.08, -0.01, 200e3);
        assert!(
            (fd - an).abs() < 1e-3 * an.abs().max(1.0),
            "{model:?}: {fd} vs {an}"
        );
        let pred = predict(&file, &logs).unwrap();
        let r: Vec<f64> = pred
            .iter()
            .zip(&logs)
            .flat_map(|(p, l)| p.force.iter().zip(&l.force).map(|(a, b)| a - b))
            .collect();
        let rmse = sysid::stats::rmse(&r);
        assert!(
            (rmse - fit.metrics.rmse.force_n).abs() < 1e-6 * (1.0 + rmse),
            "{model:?}: {rmse} vs {:?}",
            fit.metrics.rmse
        );
    }
}

#[test]
fn thin_or_wrong_input_is_an_error_that_says_so() {
    let c = &CASES[0];
    let (good, _) = logs(&config(c, &[]));
    let rig = Rig::default();
    let opts = FitOptions::default();
    let mut still = good[0].clone();
    let d0 = still.d[0];
    still.d.iter_mut().for_each(|d| *d = d0);
    let e = fit_pump(&[still], &rig, &opts).unwrap_err();
    assert!(
        matches!(e, sysid::Error::Data(_)) && e.to_string().contains("no pump strokes"),
        "{e}"
    );
    let mut flat = good[0].clone();
    flat.p_tank.iter_mut().for_each(|p| *p = 0.0);
    let e = fit_pump(&[flat], &rig, &opts).unwrap_err();
    assert!(e.to_string().contains("never rises"), "{e}");
    let mut nopress = good[0].clone();
    nopress.p_tank.clear();
    let e = fit_pump(&[nopress], &rig, &opts).unwrap_err();
    assert!(e.to_string().contains("tank pressure"), "{e}");
    let mut broken = good[0].clone();
    broken.force.iter_mut().for_each(|f| *f = f64::NAN);
    let e = fit_pump(&[broken], &rig, &opts).unwrap_err();
    assert!(matches!(e, sysid::Error::NoConvergence(_)), "{e}");
    assert!(fit_pump(&[], &rig, &opts).is_err());
}

#[test]
fn cli_fit_pump_prints_the_issue_fields_and_writes_a_new_version_each_run() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    synth_pump_data(&data);
    let fits = dir.path().join("fits");
    let files: Vec<String> = (0..2).map(|_| fit_pump_json(&data, &fits)).collect();
    assert!(
        files[0].ends_with("pump/v0001.json") && files[1].ends_with("pump/v0002.json"),
        "{files:?}"
    );
    let m = sysid::modelfile::ModelFile::load(std::path::Path::new(&files[1])).unwrap();
    assert_eq!(m.data.len(), 2);
    assert!(m.data.iter().all(|d| d.sha256.len() == 64 && d.rows > 100));
    report_from_the_model_file_alone(&files[1], &dir.path().join("reports"));
    stagewise_fits_and_wrong_flags_exit_2(&data, &fits);
}

/// `sysid synth` of pump logs only into `data`.
fn synth_pump_data(data: &std::path::Path) {
    let out = sysid()
        .args([
            "synth",
            data.to_str().unwrap(),
            "--kinds",
            "pump",
            "--instron-hz",
            "20",
            "--seed",
            "5",
        ])
        .output()
        .unwrap();
    assert_ok(&out);
}

/// One `sysid fit-pump --json` of `data` into `fits`: it prints the issue's fields (kind,
/// model, effects, RMSE and noise floor per channel, each parameter with its unit and
/// standard error); returns the model file it wrote.
fn fit_pump_json(data: &std::path::Path, fits: &std::path::Path) -> String {
    let out = sysid()
        .args([
            "fit-pump",
            data.to_str().unwrap(),
            "--json",
            "--out",
            fits.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "model_file",
        "kind",
        "model",
        "effects",
        "rmse",
        "noise_floor",
        "parameters",
    ] {
        assert!(v.get(k).is_some(), "missing {k} in {v}");
    }
    assert_eq!(v["kind"], "pump");
    assert_eq!(v["model"], "boyle");
    for k in ["force_n", "pressure_kpa"] {
        assert!(
            v["rmse"][k].as_f64().is_some() && v["noise_floor"][k].as_f64().is_some(),
            "{k}: {v}"
        );
    }
    for (name, unit) in [
        ("V_t", "mL"),
        ("l1", "mm"),
        ("l2", "mm"),
        ("bore1", "mm"),
        ("bore2", "mm"),
    ] {
        let p = &v["parameters"][name];
        assert_eq!(p["unit"], unit, "{name}");
        assert!(
            p["value"].as_f64().is_some() && p["stderr"].as_f64().is_some(),
            "{name}: {p}"
        );
    }
    v["model_file"].as_str().unwrap().to_string()
}

/// `sysid report` draws its figures from the model file alone, into `reports`.
fn report_from_the_model_file_alone(file: &str, reports: &std::path::Path) {
    let out = sysid()
        .args(["report", file, "--out", reports.to_str().unwrap()])
        .output()
        .unwrap();
    assert_ok(&out);
    let svgs: Vec<_> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(String::from)
        .collect();
    assert!(svgs.len() >= 4, "{svgs:?}");
    for s in &svgs {
        let text = std::fs::read_to_string(s).unwrap();
        assert!(
            text.starts_with("<svg") && text.contains("(mm)")
                || text.contains("(s)")
                || text.contains("(kPa)"),
            "{s}"
        );
    }
}

/// A stagewise fit succeeds; an effect of another kind exits 2 naming it.
fn stagewise_fits_and_wrong_flags_exit_2(data: &std::path::Path, fits: &std::path::Path) {
    let out = sysid()
        .args([
            "fit-pump",
            data.to_str().unwrap(),
            "--model",
            "stagewise",
            "--json",
            "--out",
            fits.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_ok(&out);
    let out = sysid()
        .args([
            "fit-pump",
            data.to_str().unwrap(),
            "--effects",
            "valve-delay",
            "--out",
            fits.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("valve-delay"));
}

/// A fit `--from` a parent that lacks the data's effects, with them `--add`ed one round
/// at a time, ends where a fit of the same effects from the rig's nominal values ends:
/// within 2 % of its force RMSE, at the noise floor. The parent here (no leak, no
/// polytropic index, a pump that barely gains against its leak) bends the tank volume to
/// its 1000 mL bound; started from its values alone, the leak model and then the
/// leak-and-polytropic one settled with the stage geometry at its bounds, 11x the noise
/// floor, where the rig's start reaches the floor (`identify::fit` tries both).
#[test]
fn a_fit_from_a_misfitted_parent_ends_where_the_rigs_start_ends() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| -> serde_json::Value {
        let out = sysid().args(args).current_dir(tmp.path()).output().unwrap();
        assert_ok(&out);
        serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null)
    };
    run(&[
        "synth",
        "set",
        "--kinds",
        "pump",
        "--seed",
        "3144",
        "--instron-hz",
        "20",
        "--effects",
        "pump.polytropic=1.1616,pump.leak=442.5365",
    ]);
    let fit = |extra: &[&str]| {
        let mut args = vec![
            "fit-pump",
            "set",
            "--intervals",
            "none",
            "--out",
            "f",
            "--json",
        ];
        args.extend(extra);
        run(&args)
    };
    fit(&[]);
    fit(&["--from", "f/pump/v0001.json", "--add", "leak"]);
    let rounds = fit(&["--from", "f/pump/v0002.json", "--add", "polytropic"]);
    let fresh = fit(&["--effects", "leak,polytropic"]);
    let rmse = |v: &serde_json::Value| v["rmse"]["force_n"].as_f64().unwrap();
    let floor = fresh["noise_floor"]["force_n"].as_f64().unwrap();
    assert!(
        rmse(&rounds) <= 1.02 * rmse(&fresh) && rmse(&rounds) <= 1.1 * floor,
        "by rounds {} N, fresh {} N, floor {floor} N",
        rmse(&rounds),
        rmse(&fresh)
    );
}
