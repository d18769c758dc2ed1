//! Exports of models that hold user effects (issue 25, item 8): the C compiled and run
//! (here), the MATLAB run in Octave and the Python imported on every backend that imports
//! here (`user_scripts`), each user term against the library's evaluation of it
//! (`effect_file::record::add_terms`) within 1e-9 relative, at points spread over the
//! variables' ranges and at and near v = 0, and the model's force with the terms added
//! against the library's force plus them. Every function the formula language accepts is
//! written at least once; a term that is NaN in the library is NaN in each export.

use super::which;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use sysid::dataset::Kind;
use sysid::effect_file::{record, vars};
use sysid::export::{self, Evaluator, Format, Options, Source};
use sysid::model::actuator::ActuatorModel;
use sysid::model::pump::PumpModel;
use sysid::model::Effect;
use sysid::modelfile::{ModelFile, Param};

/// Double precision with room for a few dozen roundings: the same operations in the
/// same order, on the same doubles (the export converts its SI arguments as
/// `vars::sample` does).
pub(crate) const TOL: f64 = 1e-9;

/// A user effect for a test model: name, force and pressure formulas, parameters.
pub(crate) type Spec<'a> = (
    &'a str,
    Option<&'a str>,
    Option<&'a str>,
    &'a [(&'a str, f64, &'static str)],
);

/// `m` with the user effects `specs` recorded as a fit records them (`extra.user_effects`,
/// the fitted values in `parameters`), from the effect file `file` with `sha256`.
pub(crate) fn with_user(mut m: ModelFile, specs: &[Spec], file: &str, sha256: &str) -> ModelFile {
    let mut records = vec![];
    for (name, force, pressure, params) in specs {
        let mut decl = serde_json::Map::new();
        for &(p, v, unit) in *params {
            decl.insert(
                p.to_string(),
                json!({"unit": unit, "start": v, "min": -1e6, "max": 1e6}),
            );
            m.parameters.insert(
                p.to_string(),
                Param {
                    value: v,
                    stderr: 0.01 * v.abs(),
                    unit,
                }
                .into(),
            );
        }
        let mut r = json!({"name": name, "kinds": [m.kind.name()], "params": decl, "file": file, "sha256": sha256});
        if let Some(f) = force {
            r["force"] = json!(f);
        }
        if let Some(p) = pressure {
            r["pressure"] = json!(p);
        }
        records.push(r);
    }
    if !m.extra.is_object() {
        m.extra = json!({});
    }
    m.extra["user_effects"] = json!(records);
    m
}

/// Every function and constant of the formula language, in four force terms (`a`
/// scales each to newtons; four, not one, so that exmex's derivatives of each stay
/// shallow), and a pressure term NaN where `P_c < 100 kPa` or `v < 0` (as it is in the
/// library: sqrt of a negative, a negative base to a fractional power).
const EVERY_FUNCTION: [&str; 4] = [
    "a * (abs(d - 30)^1.5 + sqrt(max(P_c, 0)) + ln(1 + abs(P_t)) + log(A) + log2(A) + log10(A) + tanh(v / 3) + sinh(v / 50) + cosh(v / 50) + sin(d))",
    "a * (cos(d) + tan(d / 100) + asin(0.5) + acos(0.2) + atan(v) + asinh(v) + acosh(2 + abs(v)) + atanh(0.5) + floor(d) + ceil(d))",
    "a * (round(d) + trunc(v) + fract(d) + cbrt(v) + min(d, 40) + max(v, -3) + atan2(v, d) + signum(v) + exp(-t / 50) + stroke)",
    "a * (PI + π + E + e + TAU + 2^-1 + (-2)^3 + v^2 - -d^2 + 2^3^2 / 512 + 1e-3 * t)",
];

/// The Boyle pump of the C export's test with six user effects: the textbook Stribeck
/// friction, pressure-dependent friction with a pressure-channel drift, and
/// [`EVERY_FUNCTION`].
pub(crate) fn pump_with_user() -> ModelFile {
    let [_, base, _] = super::pump_models();
    let specs: [Spec; 6] = [
        (
            "stribeck",
            Some("-(Fc + (Fs - Fc) * exp(-(v / vs)^2)) * sgn(v)"),
            None,
            &[("Fc", 0.4, "N"), ("Fs", 1.6, "N"), ("vs", 4.0, "mm/s")],
        ),
        (
            "pressure-friction",
            Some("-(F0 + k_p * P_c) * sgn(v)"),
            Some("c_t * t + g * P_t"),
            &[
                ("F0", 0.8, "N"),
                ("k_p", 0.01, "N/kPa"),
                ("c_t", 0.003, "kPa/s"),
                ("g", -0.002, ""),
            ],
        ),
        (
            "functions-1",
            Some(EVERY_FUNCTION[0]),
            Some("b * (sqrt(P_c - 100) + v^0.5)"),
            &[("a", 0.01, "N"), ("b", 0.5, "kPa")],
        ),
        (
            "functions-2",
            Some(EVERY_FUNCTION[1]),
            None,
            &[("a", 0.02, "N")],
        ),
        (
            "functions-3",
            Some(EVERY_FUNCTION[2]),
            None,
            &[("a", 0.03, "N")],
        ),
        (
            "functions-4",
            Some(EVERY_FUNCTION[3]),
            None,
            &[("a", 0.04, "N")],
        ),
    ];
    with_user(base.file, &specs, "effects.toml", &"cd".repeat(32))
}

/// The actuator baseline with a speed- and time-dependent user force.
pub(crate) fn actuator_with_user() -> ModelFile {
    let m = super::model_file(
        Kind::Actuator,
        "quasi-static",
        vec![Effect::SealFriction],
        &[
            ("V_t", 190.0, "mL"),
            ("bore", 32.0, "mm"),
            ("F_c", 1.5, "N"),
        ],
    );
    let specs: [Spec; 1] = [(
        "actuator-drag",
        Some("-c * v * abs(v)^0.5 + h * t * P_c / (1 + P_t)"),
        None,
        &[("c", 0.02, "N*s/mm"), ("h", 0.001, "N/s")],
    )];
    with_user(m, &specs, "effects.toml", &"ef".repeat(32))
}

/// SI points `(d, d_dot, p_chamber_gauge, p_tank_gauge, t, stroke, area)` spread over a
/// pump's and an actuator's ranges, with `d_dot` at 0, at +-1e-12 and spread otherwise.
pub(crate) fn points() -> Vec<[f64; 7]> {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let speeds = [0.0, 1e-12, -1e-12, 1e-9, -3e-6];
    (0..240)
        .map(|i| {
            let d_dot = if i % 4 == 0 {
                speeds[(i / 4) % speeds.len()]
            } else {
                (next() - 0.6) * 0.03
            };
            [
                0.005 + 0.095 * next(),
                d_dot,
                300e3 * next(),
                350e3 * next(),
                120.0 * next(),
                (6.0 * next()).floor(),
                (150.0 + 80.0 * next()) * 1e-6,
            ]
        })
        .collect()
}

/// The library's user terms at SI points: force N, pressure Pa, each summed over `m`'s
/// user effects.
pub(crate) fn terms(m: &ModelFile, pts: &[[f64; 7]]) -> (Vec<f64>, Vec<f64>) {
    let x: Vec<_> = pts
        .iter()
        .map(|p| vars::sample(p[0], p[1], p[2], p[3], p[4], p[5], p[6]))
        .collect();
    let (mut f, mut q) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    record::add_terms(m, &x, &mut f, &mut q).unwrap();
    (f, q)
}

/// The library's model force with the user force terms, at SI points, as the export
/// composes it: the pump's chamber gauge pressure compressing or at rest (0 extending)
/// and its area at d; the actuator's gauge pressure for P_c and P_t, its bore's area,
/// stroke 0. `friction` adds the actuator's seal and viscous friction (Python's
/// `actuator_force`).
pub(crate) fn model_force(s: &Source, pts: &[[f64; 7]], friction: bool) -> Vec<f64> {
    let mut with = vec![];
    let mut base = vec![];
    for p in pts {
        let (d, dd, pt, t, stroke) = (p[0], p[1], p[3], p[4], p[5]);
        match &s.model {
            Evaluator::Pump(m @ PumpModel::Boyle { params, d_max }) => {
                let g = params.geometry;
                let closed = params.p0 * (g.volume(*d_max) / g.volume(d)).powf(params.n);
                let pc = closed.min(params.p0 + pt + params.dp_c) - params.p0;
                let pc = if dd > 0.0 { 0.0 } else { pc };
                with.push([d, dd, pc, pt, t, stroke, g.area(d)]);
                base.push(m.force(d, dd, pt));
            }
            Evaluator::Actuator(a) => {
                let ActuatorModel { area, f_c, c_v, .. } = a;
                let fs = a.force_static_at(d, pt);
                let pg = fs / area;
                with.push([d, dd, pg, pg, t, 0.0, *area]);
                let sgn = if dd > 0.0 {
                    1.0
                } else if dd < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                base.push(if friction {
                    fs - f_c * sgn - c_v * dd
                } else {
                    fs
                });
            }
            _ => unreachable!("a model with user effects is a boyle pump or an actuator"),
        }
    }
    let (f, _) = terms(&s.file, &with);
    base.iter().zip(f).map(|(b, f)| b + f).collect()
}

/// Largest relative error of `got` against `want` (both NaN agree; one NaN does not),
/// with an absolute floor of 1e-12 of the largest value.
pub(crate) fn rel(got: &[f64], want: &[f64], what: &str) -> f64 {
    assert_eq!(
        got.len(),
        want.len(),
        "{what}: {} values, expected {}",
        got.len(),
        want.len()
    );
    let big = want
        .iter()
        .filter(|w| w.is_finite())
        .fold(0.0f64, |a, w| a.max(w.abs()));
    let mut worst = 0.0f64;
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        if w.is_nan() || g.is_nan() {
            assert!(
                w.is_nan() && g.is_nan(),
                "{what}[{i}]: {g} against the library's {w}"
            );
            continue;
        }
        let e = if g == w {
            0.0
        } else {
            (g - w).abs() / w.abs().max(1e-12 * big)
        };
        assert!(e.is_finite(), "{what}[{i}]: {g} against {w}");
        worst = worst.max(e);
    }
    worst
}

pub(crate) fn source(m: ModelFile) -> Source {
    Source::new(format!("fits/{}/v0003.json", m.kind.name()), m).unwrap()
}

/// The export of `s` as `format` into `out`.
pub(crate) fn write(s: &Source, out: &Path, format: Format) -> Vec<std::path::PathBuf> {
    export::export(
        std::slice::from_ref(s),
        out,
        Options {
            format,
            float: false,
        },
    )
    .unwrap()
}

/// The main force's extra arguments at point `p`, as the export's signature asks them
/// (t, and stroke for the pump, where a force term uses them).
pub(crate) fn extra(s: &Source, p: &[f64; 7]) -> Vec<f64> {
    let pump = matches!(s.model, Evaluator::Pump(_));
    sysid::export::user::extra_args(&s.user, pump)
        .iter()
        .map(|a| if *a == "t" { p[4] } else { p[5] })
        .collect()
}

pub(crate) fn main_force_name(s: &Source) -> &'static str {
    match s.model {
        Evaluator::Pump(_) => "force",
        _ => "force_with_user",
    }
}

#[test]
fn c_export_of_user_effects_matches_the_library_within_1e_9() {
    if !which("cc") {
        println!("skipped: no `cc` on this machine to compile the C export");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let pts = points();
    for m in [pump_with_user(), actuator_with_user()] {
        let s = source(m);
        let out = dir.path().join(s.stem());
        write(&s, &out, Format::C);
        let stem = s.stem();
        let mut c = format!("#include <stdio.h>\n#include \"{stem}.h\"\nint main(void)\n{{\n");
        for p in &pts {
            let a = p.map(|x| format!("{x:e}")).join(", ");
            writeln!(c, "    printf(\"%.17g\\n%.17g\\n\", {stem}_user_force({a}), {stem}_user_pressure({a}));").unwrap();
        }
        for p in &pts {
            let mut a = vec![p[0], p[1], p[3]];
            a.extend(extra(&s, p));
            let a: Vec<String> = a.iter().map(|x| format!("{x:e}")).collect();
            writeln!(
                c,
                "    printf(\"%.17g\\n\", {stem}_{}({}));",
                main_force_name(&s),
                a.join(", ")
            )
            .unwrap();
        }
        c += "    return 0;\n}\n";
        std::fs::write(out.join("driver.c"), c).unwrap();
        let got = compile_and_run(&out, &stem);
        let (f, q) = terms(&s.file, &pts);
        let n = pts.len();
        let terms_got: Vec<f64> = got[..2 * n].to_vec();
        let ef = rel(
            &terms_got.iter().step_by(2).copied().collect::<Vec<_>>(),
            &f,
            "force",
        );
        let ep = rel(
            &terms_got
                .iter()
                .skip(1)
                .step_by(2)
                .copied()
                .collect::<Vec<_>>(),
            &q,
            "pressure",
        );
        let em = rel(&got[2 * n..], &model_force(&s, &pts, false), "model force");
        println!("C {stem}: user force {ef:.1e}, user pressure {ep:.1e}, model force {em:.1e} over {n} points");
        assert!(
            ef <= TOL && ep <= TOL && em <= TOL,
            "{stem}: {ef} {ep} {em}"
        );
    }
}

/// Compile `driver.c` with `<stem>.c` (C99, pedantic, warnings as errors) and read what
/// it prints.
pub(crate) fn compile_and_run(out: &Path, stem: &str) -> Vec<f64> {
    let o = Command::new("cc")
        .current_dir(out)
        .args([
            "-std=c99",
            "-pedantic",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-O2",
            "-o",
            "driver",
            "driver.c",
        ])
        .arg(format!("{stem}.c"))
        .arg("-lm")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "cc failed in {}:\n{}",
        out.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    let run = Command::new(out.join("driver")).output().unwrap();
    assert!(run.status.success(), "driver exit {:?}", run.status);
    String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(|l| l.trim().parse().unwrap())
        .collect()
}

#[test]
fn the_c_export_of_user_effects_compiles_in_float() {
    if !which("cc") {
        println!("skipped: no `cc` on this machine to compile the C export");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for m in [pump_with_user(), actuator_with_user()] {
        let s = source(m);
        let out = dir.path().join(s.stem());
        export::export(
            std::slice::from_ref(&s),
            &out,
            Options {
                format: Format::C,
                float: true,
            },
        )
        .unwrap();
        // every operation in float: a double literal or function would promote
        let o = Command::new("cc")
            .current_dir(&out)
            .args([
                "-std=c99",
                "-pedantic",
                "-Wall",
                "-Wextra",
                "-Werror",
                "-Wdouble-promotion",
                "-c",
            ])
            .arg(format!("{}.c", s.stem()))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
}
