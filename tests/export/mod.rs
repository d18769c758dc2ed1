//! `sysid export`: the C99 export compiled with the machine's `cc` and run on a grid
//! (and step sequences) against the library's own evaluation; the MATLAB export run
//! with Octave when it is installed.
//!
//! This module holds what every export test shares (the models, their inputs and the
//! library's values there, the error measure); `c` and `matlab` run the exports; `user`
//! and `user_injection` export models that hold user effects, `transient_user` a fitted
//! transient model that holds them (`user_injection_transient`: its refusals).

mod c;
mod matlab;
mod transient_user;
mod user;
mod user_cli;
mod user_injection;
mod user_injection_transient;
mod user_scripts;
mod user_states;

use std::fmt::Write as _;
use std::process::Command;
use sysid::dataset::Kind;
use sysid::export::{Evaluator, Source};
use sysid::model::pump::PumpModel;
use sysid::model::transient::TransientModel;
use sysid::model::Effect;
use sysid::modelfile::{DataRef, ModelFile, Param};
use sysid::rig::RawRig;

/// A model file of `kind` with these parameters (file units; 1 % standard errors), as
/// version 3 fitted from one data file.
pub(crate) fn model_file(
    kind: Kind,
    model: &str,
    effects: Vec<Effect>,
    params: &[(&str, f64, &'static str)],
) -> ModelFile {
    let mut m = ModelFile::new(kind, model, effects, RawRig::default());
    for &(name, value, unit) in params {
        m.parameters.insert(
            name.into(),
            Param {
                value,
                stderr: 0.01 * value.abs(),
                unit,
            }
            .into(),
        );
    }
    m.version = 3;
    m.data.push(DataRef {
        path: format!("data/{}/a.csv", kind.name()),
        sha256: "ab".repeat(32),
        rows: 100,
    });
    m
}

/// [`model_file`] as an export source at `fits/<kind>/v0003.json`.
fn file(
    kind: Kind,
    model: &str,
    effects: Vec<Effect>,
    params: &[(&str, f64, &'static str)],
) -> Source {
    let path = format!("fits/{}/v0003.json", kind.name());
    Source::new(path, model_file(kind, model, effects, params)).unwrap()
}

/// Every model the export handles, every effect at least once; plausible magnitudes (PHYSICS.md).
pub(crate) fn models() -> Vec<Source> {
    let mut all = Vec::from(pump_models());
    all.extend(actuator_models());
    all.extend(transient_models());
    all
}

/// The pump models: Boyle with every pump effect, the Boyle baseline, the stagewise fit.
pub(crate) fn pump_models() -> [Source; 3] {
    use Effect::*;
    let pump_all = file(
        Kind::Pump,
        "boyle",
        vec![
            SealFriction,
            ViscousFriction,
            DeadVolume,
            ValveCracking,
            Polytropic,
            Leak,
            LoadCellOffset,
        ],
        &[
            ("V_t", 200.0, "mL"),
            ("bore1", 14.0, "mm"),
            ("bore2", 17.0, "mm"),
            ("l2", 50.0, "mm"),
            ("l1", 56.0, "mm"),
            ("V_c", 1.5, "mL"),
            ("F_c", 1.5, "N"),
            ("c_v", 0.05, "N*s/mm"),
            ("dP_c", 12.0, "kPa"),
            ("n", 1.15, ""),
            ("tau", 400.0, "s"),
            // a sensor offset: the export leaves it out, as the library's evaluator does
            ("F_off", 0.7, "N"),
            ("P_off", 1.5, "kPa"),
        ],
    );
    let pump_base = file(
        Kind::Pump,
        "boyle",
        vec![],
        &[
            ("V_t", 210.0, "mL"),
            ("bore1", 14.2, "mm"),
            ("bore2", 16.8, "mm"),
            ("l2", 49.0, "mm"),
            ("l1", 57.0, "mm"),
        ],
    );
    let mut sw = vec![("l2", 50.0, "mm"), ("l1", 56.0, "mm"), ("F_ext", -1.8, "N")];
    // d in mm in the file: F = m d + b, c1 d^2 + c2 d + c3, shape c4 d^2 + c5 d + c6
    for (n, v, u) in [
        ("m1", -0.3, "N/mm"),
        ("b1", 31.0, "N"),
        ("m2", -1.5, "N/mm"),
        ("b2", 98.0, "N"),
        ("c1", 0.02, "N/mm^2"),
        ("c2", -3.5, "N/mm"),
        ("c3", 150.0, "N"),
    ] {
        sw.push((n, v, u));
    }
    sw.extend([
        ("c4", 1e-5, "1/mm^2"),
        ("c5", -2e-3, "1/mm"),
        ("c6", 1.1, ""),
    ]);
    let pump_sw = file(Kind::Pump, "stagewise", vec![], &sw);
    [pump_all, pump_base, pump_sw]
}

/// The actuator models: every actuator effect (and a log's tank pressure), the baseline.
fn actuator_models() -> [Source; 2] {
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
            LoadCellOffset,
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
            ("F_off", -0.4, "N"),
            ("P_off", 0.8, "kPa"),
        ],
    );
    act_all.file.nuisance.insert(
        "a.csv:P_t0".into(),
        Param {
            value: 250.0,
            stderr: 0.5,
            unit: "kPa",
        }
        .into(),
    );
    let act_all = Source::new(act_all.path, act_all.file).unwrap();
    let act_base = file(
        Kind::Actuator,
        "quasi-static",
        vec![],
        &[("V_t", 190.0, "mL"), ("bore", 32.0, "mm")],
    );
    [act_all, act_base]
}

/// The transient models: the baseline, every transient effect, a valve delay with a
/// negative pressure exponent.
fn transient_models() -> [Source; 3] {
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
        ("F_off", 0.3, "N"),
    ]);
    let tr_all = file(
        Kind::Transient,
        "ode2",
        vec![
            ValveDelay,
            PressureDependence,
            LineResonance,
            LoadCellOffset,
        ],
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
    [tr_base, tr_all, tr_whole]
}

pub(crate) fn which(tool: &str) -> bool {
    Command::new("sh")
        .arg("-c")
        .arg(format!("command -v {tool}"))
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

/// Inputs, the values the library gives there, and whether a value may be compared in
/// float (not within float rounding of a jump: a knee or the valve opening).
pub(crate) struct Case {
    pub(crate) driver: String,
    /// the driver's body as one `{ ... }` block, to join with others' in one `main`
    pub(crate) block: String,
    pub(crate) reference: Vec<f64>,
    pub(crate) smooth: Vec<bool>,
}

pub(crate) const D_DOTS: [f64; 4] = [-0.05, -0.01, 0.0, 0.02];

pub(crate) fn pump_grid() -> Vec<(f64, f64, f64)> {
    let mut g = vec![];
    for i in 0..40 {
        for &dd in &D_DOTS {
            for p in [0.0, 60e3, 150e3, 320e3] {
                g.push((0.0043 + 0.0025 * i as f64, dd, p));
            }
        }
    }
    g
}

pub(crate) fn actuator_grid() -> Vec<(f64, f64)> {
    (0..41)
        .flat_map(|i| [50e3, 150e3, 250e3, 400e3].map(|p| (0.0025 * i as f64, p)))
        .collect()
}

/// Valve sequences: (tank gauge Pa, dt s, first open sample, first closed sample again, steps).
pub(crate) const SEQUENCES: [(f64, f64, usize, usize, usize); 6] = [
    (100e3, 1e-4, 5, usize::MAX, 1500),
    (200e3, 1e-4, 5, 505, 1500),
    (350e3, 1e-4, 0, 900, 1500),
    (200e3, 5e-4, 3, usize::MAX, 800),
    (350e3, 5e-4, 2, 300, 800),
    (120e3, 2e-5, 7, 2000, 3000),
];

/// The library's delta after each step: the response to the opening minus the response
/// to the closing (the model is linear), with the valve command at a sample instant.
pub(crate) fn transient_reference(
    m: &TransientModel,
    p: f64,
    dt: f64,
    on: usize,
    off: usize,
    n: usize,
) -> Vec<f64> {
    let t: Vec<f64> = (0..=n).map(|k| k as f64 * dt).collect();
    let up = m.response(&t, on as f64 * dt, p);
    let down = if off < n {
        m.response(&t, off as f64 * dt, p)
    } else {
        vec![0.0; n + 1]
    };
    (1..=n).map(|k| up[k] - down[k]).collect()
}

pub(crate) fn case(s: &Source) -> Case {
    case_as(s, &s.stem())
}

/// [`case`] for `s` exported under another stem (a variant).
pub(crate) fn case_as(s: &Source, stem: &str) -> Case {
    let mut c = format!("    {{\n    typedef {stem}_real R;\n");
    let (mut reference, mut smooth) = (vec![], vec![]);
    // a value is smooth where moving the input by float rounding cannot jump it
    let jump = |f: &dyn Fn(f64) -> f64, x: f64| {
        let (a, b) = (f(x * (1.0 - 1e-6)), f(x * (1.0 + 1e-6)));
        (a - b).abs() <= 1e-4 * f(x).abs().max(1e-3)
    };
    match &s.model {
        Evaluator::Pump(m) => {
            for (d, dd, p) in pump_grid() {
                writeln!(c, "    printf(\"%.17g\\n%.17g\\n\", (double){stem}_force((R){d:e}, (R){dd:e}, (R){p:e}), (double){stem}_dforce_dd((R){d:e}, (R){dd:e}, (R){p:e}));").unwrap();
                reference.extend([m.force(d, dd, p), m.dforce_dd(d, dd, p)]);
                smooth.extend([
                    jump(&|x| m.force(x, dd, p), d),
                    jump(&|x| m.dforce_dd(x, dd, p), d),
                ]);
            }
            if let PumpModel::Stagewise(w) = m {
                // the cached-knee entry points give the same values
                for p in [60e3, 150e3] {
                    let dc = w.knee(p);
                    writeln!(c, "    {{ R dc = 0; int has = {stem}_knee((R){p:e}, &dc); printf(\"%d\\n%.17g\\n%.17g\\n\", has, (double)dc, (double){stem}_force_knee((R)0.02, (R)-0.01, has, dc)); }}").unwrap();
                    reference.extend([
                        f64::from(u8::from(dc.is_some())),
                        dc.unwrap_or(0.0),
                        m.force(0.02, -0.01, p),
                    ]);
                    smooth.extend([true, true, true]);
                }
            }
        }
        Evaluator::Actuator(a) => {
            for (d, p) in actuator_grid() {
                writeln!(c, "    printf(\"%.17g\\n%.17g\\n\", (double){stem}_force_static((R){d:e}, (R){p:e}), (double){stem}_dforce_dd((R){d:e}, (R){p:e}));").unwrap();
                reference.extend([a.force_static_at(d, p), a.dforce_dd_at(d, p)]);
                smooth.extend([true, true]);
            }
        }
        Evaluator::Transient(m) => {
            c += &format!("    {stem}_state s;\n    int k;\n");
            for (p, dt, on, off, n) in SEQUENCES {
                writeln!(
                    c,
                    "    if ({stem}_init(&s, (R){p:e}, (R){dt:e}) != 0) return 3;"
                )
                .unwrap();
                writeln!(c, "    for (k = 0; k < {n}; k++) printf(\"%.17g\\n\", (double){stem}_step(&s, k >= {on} && k < {} ? (R)1 : (R)0));", off.min(n)).unwrap();
                let r = transient_reference(m, p, dt, on, off, n);
                smooth.extend(vec![true; r.len()]);
                reference.extend(r);
            }
            // refusals: a sample time that is not positive, a pressure with no model
            writeln!(c, "    printf(\"%d\\n%d\\n\", {stem}_init(&s, (R)1e5, (R)0), {stem}_init(&s, (R)-1e5, (R)1e-4));").unwrap();
            reference.extend([-1.0, if m.beta != 0.0 { -3.0 } else { 0.0 }]);
            smooth.extend([true, true]);
        }
    }
    c += "    }\n";
    Case {
        driver: format!(
            "#include <stdio.h>\n#include \"{stem}.h\"\nint main(void)\n{{\n{c}    return 0;\n}}\n"
        ),
        block: c,
        reference,
        smooth,
    }
}

/// Largest relative error (absolute floor: 1e-3 of the largest value of that run).
pub(crate) fn worst(
    got: &[f64],
    want: &[f64],
    smooth: &[bool],
    float: bool,
) -> (f64, usize, usize) {
    assert_eq!(
        got.len(),
        want.len(),
        "the driver printed {} values, expected {}",
        got.len(),
        want.len()
    );
    let floor = 1e-3 * want.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-300);
    let (mut max, mut n, mut skipped) = (0.0f64, 0, 0);
    for ((g, w), ok) in got.iter().zip(want).zip(smooth) {
        if float && !ok {
            skipped += 1;
            continue;
        }
        let e = (g - w).abs() / w.abs().max(floor);
        assert!(e.is_finite(), "{g} vs {w}");
        max = max.max(e);
        n += 1;
    }
    (max, n, skipped)
}
