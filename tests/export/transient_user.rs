//! Exports of a fitted transient model that holds user effects (issue 25, item 8): the
//! `drift` of `tests/transient_user.rs` (`c * P_t * t`, hidden in `synth`'s logs and
//! fitted by `fit-transient --add`), and beside it an effect in every other variable a
//! valve step gives (`d`, `v = 0` inside `sgn`, `A`, `exp` of `t`) at chosen values.
//! The exported force `F = f_scale delta + T` is checked against the library's own
//! transient prediction (`predict_transient`, which adds the terms to each log's
//! reading) at points spread over every log, before, during and after the step, within
//! 1e-9 relative: compiled C (with the library's delta, and with the C step evaluator's
//! along a log), the MATLAB in Octave (its own `m.response`), and Python on every backend
//! that imports (its own `transient_delta`). Without the terms the same points miss by
//! more than 1e-3, so each comparison can fail. What the transient does not evaluate (a
//! pressure term, `P_c`) is refused, exit 2.

use super::user::{compile_and_run, rel, with_user, Spec, TOL};
use super::which;
use crate::common::{assert_exit, run_in};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use sysid::dataset::Dataset;
use sysid::effect_file::{record, vars};
use sysid::export::{self, user_transient, Format, Options, Source};
use sysid::fit::transient::predict_transient;
use sysid::model::transient::TransientModel;
use sysid::modelfile::ModelFile;
use sysid::units::MM;

const EFFECTS: &str = r#"
[effects.drift]
kinds = ["transient"]
force = "c * P_t * t"
[effects.drift.params]
c = { unit = "N/(kPa s)", start = 0.0, min = -0.1, max = 0.1 }
"#;

/// An effect in the transient's other variables: about 1 N from `d` and `A` on the logs
/// above 150 kPa, 0 from `sgn(v)` (the tester holds the actuator), 2 N decaying over
/// 0.1 s from `t`.
const WALL: Spec = (
    "wall",
    Some("k_w * (d + 10) * A / 1000 * (1 + sgn(P_t - 150)) + s_w * sgn(v) + e_w * exp(-t / 0.1)"),
    None,
    &[
        ("k_w", 0.05, "N/mm^3"),
        ("s_w", 1.0, "N"),
        ("e_w", 2.0, "N"),
    ],
);

/// Points compared per log, evenly over its rows.
const PER_LOG: usize = 41;

/// One point of a log: the exported force's inputs there and the library's force.
#[derive(Debug, Clone, serde::Serialize)]
struct Row {
    t: f64,
    t_c: f64,
    p: f64,
    f_scale: f64,
    d: f64,
    area: f64,
    /// the library's delta (TransientModel::response)
    delta: f64,
    /// the library's prediction of the reading
    force: f64,
}

/// One log for the C step evaluator: its first time, sample time, rows and a row of it.
struct Log {
    t0: f64,
    dt: f64,
    n: usize,
    row: Row,
}

/// `synth` logs with the drift hidden, the baseline and the drift fitted by the CLI
/// (`fits/transient/v0002.json`).
fn fit_drift(dir: &Path) {
    let out = run_in(
        dir,
        &[
            "synth",
            "set",
            "--kinds",
            "transient",
            "--seed",
            "5",
            "--force-term",
            "0.03 * P_t * t",
        ],
    );
    assert_exit(&out, 0, &[]);
    std::fs::write(dir.join("set/effects.toml"), EFFECTS).unwrap();
    assert_exit(
        &run_in(dir, &["fit-transient", "set", "--out", "fits"]),
        0,
        &[],
    );
    let add = [
        "fit-transient",
        "set",
        "--from",
        "fits/transient/v0001.json",
        "--add",
        "drift",
        "--out",
        "fits",
    ];
    assert_exit(&run_in(dir, &add), 0, &[]);
}

/// The fitted model with [`WALL`] recorded beside the drift, and the points: per log,
/// `f_scale` from the library's prediction at its last row (`(F - T) / delta`, the
/// force the step settles to), the held `d`, `P_t` and `A` from the variables the
/// prediction used.
fn fitted(dir: &Path) -> (ModelFile, Vec<Row>, Vec<Log>) {
    fit_drift(dir);
    let mut m = ModelFile::load(&dir.join("fits/transient/v0002.json")).unwrap();
    let wall = with_user(m.clone(), &[WALL], "wall.toml", &"ab".repeat(32));
    for (name, _, _) in WALL.3 {
        m.parameters
            .insert(name.to_string(), wall.parameters[*name].clone());
    }
    let rec = wall.extra["user_effects"][0].clone();
    m.extra["user_effects"].as_array_mut().unwrap().push(rec);
    let logs = Dataset::open(&dir.join("set"))
        .unwrap()
        .transient_logs()
        .unwrap();
    let preds = predict_transient(&m, &logs).unwrap();
    assert_eq!(preds.len(), 4);
    let tm = TransientModel::from_model_file(&m).unwrap();
    let (mut rows, mut steps) = (vec![], vec![]);
    for p in &preds {
        let n = p.t.len();
        let y = tm.response(&p.t, p.t_c, p.p_t0_gauge);
        let (mut terms, mut q) = (vec![0.0; n], vec![0.0; n]);
        record::add_terms(&m, &p.physical, &mut terms, &mut q).unwrap();
        let f_scale = (p.force[n - 1] - terms[n - 1]) / y[n - 1];
        let row = |i: usize| {
            let x = p.physical[i];
            Row {
                t: p.t[i],
                t_c: p.t_c,
                p: p.p_t0_gauge,
                f_scale,
                d: x[0] * MM,
                area: x[6] * MM * MM,
                delta: y[i],
                force: p.force[i],
            }
        };
        rows.extend((0..PER_LOG).map(|k| row(k * (n - 1) / (PER_LOG - 1))));
        steps.push(Log {
            t0: p.t[0],
            dt: p.t[1] - p.t[0],
            n: n - 1,
            row: row(0),
        });
    }
    (m, rows, steps)
}

fn source(m: ModelFile) -> Source {
    Source::new("fits/transient/v0002.json".into(), m).unwrap()
}

fn write(s: &Source, out: &Path, format: Format, float: bool) {
    export::export(std::slice::from_ref(s), out, Options { format, float }).unwrap();
}

/// The exported force's arguments after `delta, f_scale, p` at a row, as the export's
/// signature asks them (`d`, `t`, `area` where a term uses them).
fn extra(s: &Source, r: &Row) -> Vec<f64> {
    (user_transient::extra_args(&s.user).iter())
        .map(|a| match *a {
            "d" => r.d,
            "t" => r.t,
            _ => r.area,
        })
        .collect()
}

/// The rows' forces, and that leaving the terms out misses them by more than 1e-3.
fn want(rows: &[Row]) -> Vec<f64> {
    let force: Vec<f64> = rows.iter().map(|r| r.force).collect();
    let bare: Vec<f64> = rows.iter().map(|r| r.f_scale * r.delta).collect();
    let miss = rel(&bare, &force, "without the terms");
    assert!(miss > 1e-3, "the terms change the force by only {miss:e}");
    force
}

#[test]
fn the_cli_exports_a_fitted_transient_user_effect_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    fit_drift(dir.path());
    for (format, file, has) in [
        (
            "c",
            "sysid_transient.c",
            ["U_drift_c", "sysid_transient_force("],
        ),
        ("matlab", "sysid_transient.m", ["P.u_drift_c", "m.force = "]),
        (
            "python",
            "sysid_model.py",
            ["TRANSIENT_U_drift_c", "def transient_force("],
        ),
    ] {
        let out = format!("ex-{format}");
        let args = [
            "export",
            "fits/transient/v0002.json",
            "--format",
            format,
            "--out",
            &out,
        ];
        assert_exit(&run_in(dir.path(), &args), 0, &[]);
        let text = std::fs::read_to_string(dir.path().join(&out).join(file)).unwrap();
        for h in has {
            assert!(text.contains(h), "{format}: no {h}");
        }
        assert!(
            text.contains("user effect drift"),
            "{format}: no provenance"
        );
    }
    // the transient's variables only: a term in P_c is refused, saying what to do
    let path = dir.path().join("fits/transient/v0002.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    m["extra"]["user_effects"][0]["force"] = "c * P_c * t".into();
    std::fs::create_dir_all(dir.path().join("edited/transient")).unwrap();
    let edited = dir.path().join("edited/transient/v0002.json");
    std::fs::write(&edited, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let out = run_in(
        dir.path(),
        &[
            "export",
            edited.to_str().unwrap(),
            "--format",
            "c",
            "--out",
            "ex-edited",
        ],
    );
    assert_exit(&out, 2, &["user effect `drift`", "variable `P_c`", "refit"]);
    assert!(!dir.path().join("ex-edited/sysid_transient.c").exists());
}

#[test]
fn c_export_of_a_fitted_transient_user_effect_matches_the_library() {
    if !which("cc") {
        println!("skipped: no `cc` on this machine to compile the C export");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (m, rows, logs) = fitted(dir.path());
    let s = source(m.clone());
    assert_eq!(user_transient::extra_args(&s.user), ["d", "t", "area"]);
    let out = dir.path().join("c");
    write(&s, &out, Format::C, false);
    let mut c = String::from("#include <stdio.h>\n#include \"sysid_transient.h\"\nint main(void)\n{\n    typedef sysid_transient_real R;\n    sysid_transient_state s;\n    int k;\n");
    for r in &rows {
        let mut a = vec![r.delta, r.f_scale, r.p];
        a.extend(extra(&s, r));
        let a: Vec<String> = a.iter().map(|x| format!("{x:e}")).collect();
        writeln!(
            c,
            "    printf(\"%.17g\\n\", sysid_transient_force({}));",
            a.join(", ")
        )
        .unwrap();
    }
    // along each log with the C step evaluator, the valve opened at the sample nearest
    // the fitted command instant; every 20th sample printed
    let tm = TransientModel::from_model_file(&m).unwrap();
    let mut stepped = vec![];
    let mut x = vec![];
    for l in &logs {
        let r = &l.row;
        let on = ((r.t_c - l.t0) / l.dt).round() as usize;
        writeln!(
            c,
            "    if (sysid_transient_init(&s, (R){:e}, (R){:e}) != 0) return 3;",
            r.p, l.dt
        )
        .unwrap();
        writeln!(c, "    for (k = 0; k < {}; k++) {{\n        R delta = sysid_transient_step(&s, k >= {on} ? (R)1 : (R)0);\n        R t = (R){:e} + (R)(k + 1) * (R){:e};\n        if ((k + 1) % 20 == 0) printf(\"%.17g\\n\", sysid_transient_force(delta, (R){:e}, (R){:e}, (R){:e}, t, (R){:e}));\n    }}", l.n, l.t0, l.dt, r.f_scale, r.p, r.d, r.area).unwrap();
        let delta = super::transient_reference(&tm, r.p, l.dt, on, usize::MAX, l.n);
        for k in (20..=l.n).step_by(20) {
            let t = l.t0 + k as f64 * l.dt;
            stepped.push(r.f_scale * delta[k - 1]);
            x.push(vars::transient_sample(r.d, r.p, t, r.area));
        }
    }
    c += "    return 0;\n}\n";
    std::fs::write(out.join("driver.c"), c).unwrap();
    let got = compile_and_run(&out, "sysid_transient");
    let n = rows.len();
    let e = rel(&got[..n], &want(&rows), "C force");
    // the library's step response and its terms along the same samples
    let (mut terms, mut q) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    record::add_terms(&m, &x, &mut terms, &mut q).unwrap();
    let along: Vec<f64> = stepped.iter().zip(&terms).map(|(a, b)| a + b).collect();
    let es = rel(&got[n..], &along, "C stepped force");
    println!(
        "C transient with user effects: force {e:.1e} over {n} points, stepped {es:.1e} over {} samples",
        along.len()
    );
    assert!(e <= TOL && es <= TOL, "{e} {es}");

    // float: every operation in float (a double literal or function would promote)
    let fdir = dir.path().join("float");
    write(&s, &fdir, Format::C, true);
    let o = Command::new("cc")
        .current_dir(&fdir)
        .args([
            "-std=c99",
            "-pedantic",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-Wdouble-promotion",
            "-c",
            "sysid_transient.c",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// An Octave row vector of one field of the rows.
fn column(rows: &[&Row], f: impl Fn(&Row) -> f64) -> String {
    let v: Vec<String> = rows.iter().map(|r| format!("{:e}", f(r))).collect();
    format!("[{}]", v.join(" "))
}

#[test]
fn matlab_export_of_a_fitted_transient_user_effect_matches_the_library_in_octave() {
    if !which("octave-cli") {
        println!("skipped: no octave-cli on this machine");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (m, rows, _) = fitted(dir.path());
    let s = source(m);
    let out = dir.path().join("m");
    write(&s, &out, Format::Matlab, false);
    let mut o = String::from("m = sysid_transient();\n");
    for log in rows.chunks(PER_LOG) {
        let log: Vec<&Row> = log.iter().collect();
        let r = log[0];
        // the export's own delta, its response to the step at the fitted instant
        o += &format!(
            "t = {}; delta = m.response(t, {:e}, {:e});\nF = m.force(delta, {:e}, {:e}, {}, t, {}); printf('%.17g\\n', F(:));\n",
            column(&log, |r| r.t),
            r.t_c,
            r.p,
            r.f_scale,
            r.p,
            column(&log, |r| r.d),
            column(&log, |r| r.area)
        );
    }
    std::fs::write(out.join("check.m"), o).unwrap();
    let run = Command::new("octave-cli")
        .current_dir(&out)
        .args(["--no-gui", "--norc", "--quiet", "check.m"])
        .output()
        .unwrap();
    let got: Vec<f64> = String::from_utf8_lossy(&run.stdout)
        .lines()
        .filter_map(|l| l.trim().parse().ok())
        .collect();
    assert_eq!(
        got.len(),
        rows.len(),
        "octave printed {} values\n{}",
        got.len(),
        String::from_utf8_lossy(&run.stderr)
    );
    let e = rel(&got, &want(&rows), "octave force");
    println!(
        "octave transient with user effects: force {e:.1e} over {} points",
        rows.len()
    );
    assert!(e <= TOL, "{e}");
}

/// Per backend that imports, the exported force at every row, its delta the module's own
/// `transient_delta` (exact sign: width 0), as JSON.
const PY_CHECK: &str = r#"
import json, sys
sys.path.insert(0, ".")
import sysid_model as s
rows = json.load(open("rows.json"))
delta = [s.transient_delta(r["t"] - r["t_c"], r["p"]) for r in rows]
out = {}
for backend in ("math", "numpy", "casadi"):
    if backend != "math":
        try:
            __import__(backend)
        except ImportError:
            print("skip", backend, file=sys.stderr)
            continue
    if backend == "casadi":
        import casadi as ca
        x = ca.SX.sym("x", 6)
        f = s.transient_force(x[0], x[1], x[2], d=x[3], t=x[4], area=x[5], width=0,
                              backend="casadi")
        fn = ca.Function("f", [x], [f])
        out[backend] = [float(fn([y, r["f_scale"], r["p"], r["d"], r["t"], r["area"]]))
                        for y, r in zip(delta, rows)]
    elif backend == "numpy":
        import numpy as np
        col = lambda k: np.array([r[k] for r in rows])
        y = s.transient_delta(col("t") - col("t_c"), col("p"), backend="numpy")
        f = s.transient_force(y, col("f_scale"), col("p"), d=col("d"), t=col("t"),
                              area=col("area"), width=0, backend="numpy")
        out[backend] = np.broadcast_to(f, (len(rows),)).tolist()
    else:
        out[backend] = [float(s.transient_force(y, r["f_scale"], r["p"], d=r["d"], t=r["t"],
                                                area=r["area"], width=0))
                        for y, r in zip(delta, rows)]
try:
    s.transient_force(1.0, 100.0, 2e5, t=0.1, area=8e-4)
    out["needs_d"] = False
except ValueError as e:
    out["needs_d"] = "d=" in str(e)
print(json.dumps(out))
"#;

#[test]
fn python_export_of_a_fitted_transient_user_effect_matches_the_library_on_every_backend() {
    if !which("python3") {
        println!("skipped: no python3 on this machine");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (m, rows, _) = fitted(dir.path());
    let s = source(m);
    let out = dir.path().join("py");
    write(&s, &out, Format::Python, false);
    std::fs::write(out.join("rows.json"), serde_json::to_string(&rows).unwrap()).unwrap();
    std::fs::write(out.join("check.py"), PY_CHECK).unwrap();
    let run = Command::new("python3")
        .current_dir(&out)
        .arg("check.py")
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let want = want(&rows);
    for (backend, r) in v.as_object().unwrap() {
        if backend == "needs_d" {
            continue;
        }
        let got: Vec<f64> = (r.as_array().unwrap().iter())
            .map(|y| y.as_f64().unwrap())
            .collect();
        let e = rel(&got, &want, &format!("{backend} force"));
        println!(
            "python {backend} transient with user effects: force {e:.1e} over {} points",
            rows.len()
        );
        assert!(e <= TOL, "{backend}: {e}");
    }
    assert!(v.get("math").is_some());
    // a term in d asks for it, as t
    assert_eq!(v["needs_d"], true, "{v}");
}
