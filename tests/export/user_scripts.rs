//! The MATLAB and Python exports of models that hold user effects, run in Octave and
//! imported on every Python backend that imports here (math always; numpy and CasADi
//! when installed, else said and skipped), against the library as in `user`.

use super::user::{
    actuator_with_user, main_force_name, model_force, points, pump_with_user, rel, source, terms,
    write, TOL,
};
use super::which;
use std::process::Command;
use sysid::export::{Evaluator, Format};

/// An Octave vector literal of one coordinate of the points.
fn column(pts: &[[f64; 7]], k: usize) -> String {
    pts.iter()
        .map(|p| format!("{:e}", p[k]))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn matlab_export_of_user_effects_matches_the_library_in_octave() {
    let dir = tempfile::tempdir().unwrap();
    let pts = points();
    let sources = [source(pump_with_user()), source(actuator_with_user())];
    for s in &sources {
        let out = dir.path().join(s.stem());
        let text = std::fs::read_to_string(&write(s, &out, Format::Matlab)[0]).unwrap();
        assert!(text.contains("m.user_effects = {"), "{}", s.stem());
    }
    if !which("octave-cli") {
        println!("skipped running the MATLAB export: no octave-cli on this machine");
        return;
    }
    for s in &sources {
        let out = dir.path().join(s.stem());
        let mut o = format!("m = {}();\n", s.stem());
        let names = ["d", "dd", "pc", "pt", "t", "st", "ar"];
        for (k, n) in names.iter().enumerate() {
            o += &format!("{n} = [{}];\n", column(&pts, k));
        }
        o += "y = m.user_force(d, dd, pc, pt, t, st, ar); printf('%.17g\\n', y(:));\n";
        o += "y = m.user_pressure(d, dd, pc, pt, t, st, ar); printf('%.17g\\n', y(:));\n";
        let pump = matches!(s.model, Evaluator::Pump(_));
        let mut args = vec!["d", "dd", "pt"];
        for a in sysid::export::user::extra_args(&s.user, pump) {
            args.push(if a == "t" { "t" } else { "st" });
        }
        o += &format!(
            "y = m.{}({}); printf('%.17g\\n', y(:));\n",
            main_force_name(s),
            args.join(", ")
        );
        std::fs::write(out.join("check.m"), o).unwrap();
        let run = Command::new("octave-cli")
            .current_dir(&out)
            .args(["--no-gui", "--norc", "--quiet", "check.m"])
            .output()
            .unwrap();
        let got: Vec<f64> = String::from_utf8_lossy(&run.stdout)
            .lines()
            .filter_map(|l| match l.trim() {
                "NaN" => Some(f64::NAN),
                x => x.parse().ok(),
            })
            .collect();
        let n = pts.len();
        assert_eq!(
            got.len(),
            3 * n,
            "{}: octave printed {} values\n{}",
            s.stem(),
            got.len(),
            String::from_utf8_lossy(&run.stderr)
        );
        let (f, q) = terms(&s.file, &pts);
        let ef = rel(&got[..n], &f, "force");
        let ep = rel(&got[n..2 * n], &q, "pressure");
        let em = rel(&got[2 * n..], &model_force(s, &pts, false), "model force");
        println!("octave {}: user force {ef:.1e}, user pressure {ep:.1e}, model force {em:.1e} over {n} points", s.stem());
        assert!(
            ef <= TOL && ep <= TOL && em <= TOL,
            "{}: {ef} {ep} {em}",
            s.stem()
        );
    }
}

/// The Python module run on every backend that imports: each prints, per point, the user
/// force, the user pressure and the model's force (exact sign, width 0), as JSON.
const PY_CHECK: &str = r#"
import json, sys
sys.path.insert(0, ".")
import sysid_model as s
pts = json.load(open("points.json"))
kind, extra = sys.argv[1], sys.argv[2].split(",") if sys.argv[2] else []
user_f, user_p, force = (getattr(s, kind + n) for n in ("_user_force", "_user_pressure", "_force"))


def three(x, backend):
    kw = {"t": x[4]} if "t" in extra else {}
    if "stroke" in extra:
        kw["stroke"] = x[5]
    return (user_f(*x, width=0, backend=backend), user_p(*x, width=0, backend=backend),
            force(x[0], x[1], x[3], width=0, backend=backend, **kw))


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
        x = ca.SX.sym("x", 7)
        fn = ca.Function("f", [x], list(three([x[i] for i in range(7)], "casadi")))
        rows = [[float(v) for v in fn(p)] for p in pts]
    elif backend == "numpy":
        import numpy as np
        cols = [np.array([p[i] for p in pts]) for i in range(7)]
        rows = list(zip(*[np.broadcast_to(v, (len(pts),)).tolist() for v in three(cols, "numpy")]))
    else:
        rows = [[float(v) for v in three(p, "math")] for p in pts]
    out[backend] = [[r[k] for r in rows] for k in range(3)]
print(json.dumps(out).replace("NaN", "null"))
"#;

#[test]
fn python_export_of_user_effects_matches_the_library_on_every_backend() {
    if !which("python3") {
        println!("skipped: no python3 on this machine");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let pts = points();
    for m in [pump_with_user(), actuator_with_user()] {
        let s = source(m);
        let out = dir.path().join(s.stem());
        write(&s, &out, Format::Python);
        std::fs::write(
            out.join("points.json"),
            serde_json::to_string(&pts).unwrap(),
        )
        .unwrap();
        std::fs::write(out.join("check.py"), PY_CHECK).unwrap();
        let kind = s.file.kind.name();
        let pump = matches!(s.model, Evaluator::Pump(_));
        let extra = sysid::export::user::extra_args(&s.user, pump).join(",");
        let run = Command::new("python3")
            .current_dir(&out)
            .args(["check.py", kind, &extra])
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        let (f, q) = terms(&s.file, &pts);
        let want_m = model_force(&s, &pts, !pump);
        let floats = |x: &serde_json::Value| -> Vec<f64> {
            x.as_array()
                .unwrap()
                .iter()
                .map(|y| y.as_f64().unwrap_or(f64::NAN))
                .collect()
        };
        for (backend, r) in v.as_object().unwrap() {
            let ef = rel(&floats(&r[0]), &f, &format!("{backend} force"));
            let ep = rel(&floats(&r[1]), &q, &format!("{backend} pressure"));
            let em = rel(&floats(&r[2]), &want_m, &format!("{backend} model force"));
            println!("python {backend} {kind}: user force {ef:.1e}, user pressure {ep:.1e}, model force {em:.1e} over {} points", pts.len());
            assert!(
                ef <= TOL && ep <= TOL && em <= TOL,
                "{backend} {kind}: {ef} {ep} {em}"
            );
        }
        assert!(v.get("math").is_some());
    }
}
