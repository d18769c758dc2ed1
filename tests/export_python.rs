//! `sysid export --format python`: the module run by `python3` on the C export's grids
//! against the library's own evaluation, on every backend that imports here (math
//! always; numpy and CasADi when installed, else said and skipped). With CasADi, the
//! symbolic path: `casadi.jacobian` of the lumped force in `d` against `dforce_dd`.

use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use sysid::dataset::Kind;
use sysid::export::{self, Evaluator, Format, Options, Source};
use sysid::model::actuator::ActuatorModel;
use sysid::model::lumped::{PneuState, PneumaticModel};
use sysid::model::pump::PumpModel;
use sysid::model::transient::TransientModel;
use sysid::model::Effect;
use sysid::modelfile::{ModelFile, Param};

/// Double precision with room for a few dozen roundings (the formulas are the library's).
const TOL: f64 = 1e-9;

use crate::export::model_file as file;

fn source(m: ModelFile) -> Source {
    Source::new(format!("fits/{}/v0003.json", m.kind.name()), m).unwrap()
}

/// Model files with every effect (plausible magnitudes, PHYSICS.md), and baselines: the
/// same as the C export's test. `[all effects, baseline]` per kind, then the transient
/// with a whole-sample delay and a negative beta.
pub(crate) fn model_files() -> (Vec<ModelFile>, Vec<ModelFile>, ModelFile) {
    let (pump_all, pump_base) = pump_files();
    let (act_all, act_base) = actuator_files();
    let (tr_all, tr_base, tr_whole) = transient_files();
    (
        vec![pump_all, act_all, tr_all],
        vec![pump_base, act_base, tr_base],
        tr_whole,
    )
}

/// The Boyle pump with every pump effect, and its baseline: the C export test's.
fn pump_files() -> (ModelFile, ModelFile) {
    let [all, base, _] = crate::export::pump_models();
    (all.file, base.file)
}

/// The actuator with every actuator effect but the sensor offset (and a log's tank
/// pressure), and its baseline.
fn actuator_files() -> (ModelFile, ModelFile) {
    use Effect::*;
    let mut act_all = file(
        Kind::Actuator,
        "quasi-static",
        vec![
            SealFriction,
            ViscousFriction,
            DeadVolume,
            Polytropic,
            Leak,
            ActuatorLeak,
        ],
        &[
            ("V_t", 200.0, "mL"),
            ("bore", 32.5, "mm"),
            ("F_c", 2.0, "N"),
            ("c_v", 0.05, "N*s/mm"),
            ("V_d", 8.0, "mL"),
            ("n", 1.15, ""),
            ("tau", 120.0, "s"),
            ("tau_a", 60.0, "s"),
        ],
    );
    act_all.nuisance.insert(
        "a.csv:P_t0".into(),
        Param {
            value: 250.0,
            stderr: 0.5,
            unit: "kPa",
        }
        .into(),
    );
    let act_base = file(
        Kind::Actuator,
        "quasi-static",
        vec![],
        &[("V_t", 190.0, "mL"), ("bore", 32.0, "mm")],
    );
    (act_all, act_base)
}

/// The transient with every transient effect but the sensor offset, its baseline, and
/// one with a whole-sample delay and a negative beta.
fn transient_files() -> (ModelFile, ModelFile, ModelFile) {
    use Effect::*;
    let (w, z, k3) = (2.0 * std::f64::consts::PI * 12.0, 0.6, 1.05);
    let k = [
        ("k1", k3 / (w * w), "s^2"),
        ("k2", 2.0 * z * k3 / w, "s"),
        ("k3", k3, ""),
    ];
    let tr_base = file(Kind::Transient, "ode2", vec![], &k);
    let mut all = k.to_vec();
    all.extend([
        ("tau_d", 12.34, "ms"),
        ("beta", 0.4, ""),
        ("f_r", 40.0, "Hz"),
        ("zeta_r", 0.06, ""),
    ]);
    let tr_all = file(
        Kind::Transient,
        "ode2",
        vec![ValveDelay, PressureDependence, LineResonance],
        &all,
    );
    let mut whole = k.to_vec();
    whole.extend([("tau_d", 12.0, "ms"), ("beta", -0.3, "")]);
    let tr_whole = file(
        Kind::Transient,
        "ode2",
        vec![ValveDelay, PressureDependence],
        &whole,
    );
    (tr_all, tr_base, tr_whole)
}

fn pump_grid() -> Vec<[f64; 3]> {
    let mut g = vec![];
    for i in 0..40 {
        for dd in [-0.05, -0.01, 0.0, 0.02] {
            for p in [0.0, 60e3, 150e3, 320e3] {
                g.push([0.0043 + 0.0025 * i as f64, dd, p]);
            }
        }
    }
    g
}

fn actuator_grid() -> Vec<[f64; 2]> {
    (0..41)
        .flat_map(|i| [50e3, 150e3, 250e3, 400e3].map(|p| [0.0025 * i as f64, p]))
        .collect()
}

fn actuator_moving() -> Vec<[f64; 3]> {
    actuator_grid()
        .into_iter()
        .flat_map(|[d, p]| [-0.03, 0.0, 0.01, 0.2].map(|v| [d, v, p]))
        .collect()
}

const PRESSURES: [f64; 3] = [60e3, 200e3, 350e3];

/// (x..., u, p): states spread over a few units, the valve shut and open.
fn rhs_grid(nx: usize) -> Vec<Vec<f64>> {
    let mut g = vec![];
    for (i, p) in PRESSURES.into_iter().enumerate() {
        for j in 0..6 {
            let mut row: Vec<f64> = (0..nx)
                .map(|k| (1.3 * (i * 7 + j * 3 + k) as f64).sin() * 2.0)
                .collect();
            row.extend([(j % 2) as f64, p]);
            g.push(row);
        }
    }
    g
}

fn delta_grid() -> Vec<[f64; 2]> {
    PRESSURES
        .into_iter()
        .flat_map(|p| (0..60).map(move |k| [k as f64 * 2.5e-3, p]))
        .collect()
}

/// (d, d_dot, p, valve, t since the valve opened)
fn lumped_grid() -> Vec<[f64; 5]> {
    let mut g = vec![];
    for i in 0..20 {
        for dd in [-0.05, -0.01, 0.0, 0.02] {
            for p in PRESSURES {
                for valve in [0.0, 1.0] {
                    for t in [0.005, 0.03, 0.2] {
                        g.push([0.0043 + 0.005 * i as f64, dd, p, valve, t]);
                    }
                }
            }
        }
    }
    g
}

fn grids() -> Value {
    json!({
        "pump": pump_grid(), "actuator": actuator_grid(), "actuator_moving": actuator_moving(),
        "rhs2": rhs_grid(2), "rhs4": rhs_grid(4), "delta": delta_grid(),
        "valve": delta_grid().iter().map(|&[t, _]| [t, 0.004]).collect::<Vec<_>>(),
        "lumped": lumped_grid(), "pressures": PRESSURES,
    })
}

fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The library's values, by the names the driver prints.
type Values = BTreeMap<String, Vec<f64>>;

/// What the library evaluates, under the names the driver prints (numeric backends).
fn reference(sources: &[Source]) -> Values {
    let mut r = BTreeMap::new();
    let (mut pump, mut act, mut tr) = (None, None, None);
    for s in sources {
        match &s.model {
            Evaluator::Pump(m) => pump = Some(m.clone()),
            Evaluator::Actuator(a) => act = Some(a.clone()),
            Evaluator::Transient(t) => tr = Some(t.clone()),
        }
    }
    if let Some(m) = &pump {
        pump_values(m, &mut r);
    }
    if let Some(a) = &act {
        actuator_values(a, &mut r);
    }
    if let Some(t) = &tr {
        transient_values(t, &mut r);
    }
    if let (Some(p), Some(a), Some(t)) = (pump, act, tr) {
        pneumatic_values(PneumaticModel::new(p, a, t), &mut r);
    }
    r
}

/// The pump's force (also under the default width) and its slope in d on the pump grid.
fn pump_values(m: &PumpModel, r: &mut Values) {
    let mut put = |name: &str, v: Vec<f64>| {
        r.insert(name.to_string(), v);
    };
    let f: Vec<f64> = pump_grid()
        .iter()
        .map(|&[d, v, p]| m.force(d, v, p))
        .collect();
    put("pump_force", f.clone());
    put("pump_force_default_width", f);
    put(
        "pump_dforce_dd",
        pump_grid()
            .iter()
            .map(|&[d, v, p]| m.dforce_dd(d, v, p))
            .collect(),
    );
}

/// The actuator's static force and its slope in d, and the force while moving.
fn actuator_values(a: &ActuatorModel, r: &mut Values) {
    let mut put = |name: &str, v: Vec<f64>| {
        r.insert(name.to_string(), v);
    };
    put(
        "actuator_force_static",
        actuator_grid()
            .iter()
            .map(|&[d, p]| a.force_static_at(d, p))
            .collect(),
    );
    put(
        "actuator_dforce_dd",
        actuator_grid()
            .iter()
            .map(|&[d, p]| a.dforce_dd_at(d, p))
            .collect(),
    );
    let moving = |&[d, v, p]: &[f64; 3]| a.force_static_at(d, p) - (a.f_c * sign(v) + a.c_v * v);
    put(
        "actuator_force",
        actuator_moving().iter().map(moving).collect(),
    );
}

/// The transient's state derivatives, its response delta, its A matrices at the
/// pressures and the valve command.
fn transient_values(t: &TransientModel, r: &mut Values) {
    let mut put = |name: &str, v: Vec<f64>| {
        r.insert(name.to_string(), v);
    };
    let nx = if t.line.is_some() { 4 } else { 2 };
    let rows = rhs_grid(nx);
    for k in 0..nx {
        let xdot = |row: &Vec<f64>| {
            let (a, b, _) = t.state_space(row[nx + 1]);
            (0..nx).map(|j| a.at(k, j) * row[j]).sum::<f64>() + b[k] * row[nx]
        };
        put(
            &format!("transient_rhs_{k}"),
            rows.iter().map(xdot).collect(),
        );
    }
    put(
        "transient_delta",
        delta_grid()
            .iter()
            .map(|&[s, p]| t.response(&[s], 0.0, p)[0])
            .collect(),
    );
    let a = PRESSURES
        .iter()
        .flat_map(|&p| {
            let (m, _, _) = t.state_space(p);
            (0..nx * nx).map(move |k| m.at(k / nx, k % nx))
        })
        .collect();
    put("transient_a", a);
    put(
        "transient_valve",
        delta_grid()
            .iter()
            .map(|&[s, _]| f64::from(u8::from(s >= 0.004 + t.tau_d)))
            .collect(),
    );
}

/// The lumped pneumatic model's force and its slope in d on the lumped grid.
fn pneumatic_values(lumped: PneumaticModel, r: &mut Values) {
    let mut put = |name: &str, v: Vec<f64>| {
        r.insert(name.to_string(), v);
    };
    let state = |&[d, d_dot, p, valve, t]: &[f64; 5]| PneuState {
        d,
        d_dot,
        p_tank_gauge: p,
        valve_open: valve != 0.0,
        t_since_open: t,
    };
    put(
        "pneumatic_force",
        lumped_grid()
            .iter()
            .map(|x| lumped.force(&state(x)))
            .collect(),
    );
    put(
        "pneumatic_dforce_dd",
        lumped_grid()
            .iter()
            .map(|x| lumped.dforce_dd(&state(x)))
            .collect(),
    );
}

/// Largest relative error of one series (absolute floor: 1e-3 of its largest value).
fn worst(got: &[f64], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    let floor = 1e-3 * want.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-300);
    got.iter()
        .zip(want)
        .map(|(g, w)| (g - w).abs() / w.abs().max(floor))
        .fold(0.0, f64::max)
}

fn python3_has(module: &str) -> bool {
    Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Export `sources` into `dir`, run the driver, and compare every backend's series with
/// the library's: (backend, worst relative error, values compared) per backend run.
fn check(dir: &Path, sources: &[Source]) -> Vec<(String, f64, usize)> {
    let files = export::export(
        sources,
        dir,
        Options {
            format: Format::Python,
            float: false,
        },
    )
    .unwrap();
    assert_eq!(files, vec![dir.join("sysid_model.py")]);
    let text = std::fs::read_to_string(&files[0]).unwrap();
    for s in sources {
        assert!(
            text.contains(&s.path)
                && text.contains(&s.sha256)
                && text.contains(&format!("v{:04}", s.file.version)),
            "{text}"
        );
        for e in &s.file.effects {
            assert!(text.contains(e.name()), "the module does not name {e}");
        }
        if s.file.effects.contains(&Effect::LoadCellOffset) {
            assert!(
                text.contains("load-cell-offset (F_off, P_off) is left out"),
                "{text}"
            );
        }
    }
    let grids_path = dir.join("grids.json");
    std::fs::write(&grids_path, grids().to_string()).unwrap();
    let driver = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/export/check_python.py");
    let o = Command::new("python3")
        .arg(&driver)
        .arg(dir)
        .arg(&grids_path)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "python3 failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out: Value = serde_json::from_slice(&o.stdout).unwrap();
    let want = reference(sources);
    let mut results = vec![];
    for backend in ["math", "numpy", "casadi"] {
        let Some(series) = out[backend].as_object() else {
            continue;
        };
        let (mut max, mut n) = (0.0f64, 0);
        for (name, got) in series {
            let got: Vec<f64> = got
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let w = want
                .get(name)
                .unwrap_or_else(|| panic!("no reference for {name}"));
            let e = worst(&got, w);
            assert!(e < TOL, "{backend} {name}: worst relative error {e:.2e}");
            max = max.max(e);
            n += got.len();
        }
        if backend != "casadi" {
            let missing: Vec<_> = want
                .keys()
                .filter(|k| !series.contains_key(*k) && *k != "transient_a")
                .collect();
            assert!(missing.is_empty(), "{backend} did not evaluate {missing:?}");
        }
        results.push((backend.to_string(), max, n));
    }
    results
}

#[test]
fn the_python_export_evaluates_what_the_library_does_on_every_backend() {
    if !python3_has("math") {
        println!("skipped: no python3 on this machine");
        return;
    }
    for (module, note) in [
        ("numpy", "the numpy backend"),
        ("casadi", "the CasADi symbolic path (pip install casadi)"),
    ] {
        if !python3_has(module) {
            println!("skipped {note}: python3 cannot import {module}");
        }
    }
    let (all, base, tr_whole) = model_files();
    let shipped = |kind: &str| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fits")
            .join(kind);
        Source::load(&sysid::modelfile::versions(&dir).unwrap().pop().unwrap().1).unwrap()
    };
    let modules: Vec<(&str, Vec<Source>)> = vec![
        ("every effect", all.into_iter().map(source).collect()),
        ("baselines", base.into_iter().map(source).collect()),
        (
            "transient alone, whole-sample delay",
            vec![source(tr_whole)],
        ),
        (
            "the shipped fits/",
            vec![shipped("pump"), shipped("actuator"), shipped("transient")],
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    let mut overall: BTreeMap<String, f64> = BTreeMap::new();
    for (i, (name, sources)) in modules.iter().enumerate() {
        let out = dir.path().join(format!("m{i}"));
        for (backend, e, n) in check(&out, sources) {
            println!("python {name}, {backend}: worst relative error {e:.2e} over {n} values");
            let w = overall.entry(backend).or_default();
            *w = w.max(e);
        }
    }
    println!("python export, worst relative error per backend: {overall:?} (tolerance {TOL:e})");
    assert!(overall.contains_key("math"));
}
