//! The README's loop to the robot: `synth --force-term` hides pressure-dependent seal
//! friction, `fit-pump --from baseline --add pressure-friction --effect-file F` fits it,
//! and `sysid export` writes the model for the controller (C), Simulink (MATLAB) and the
//! optimiser (Python). Each export's user term agrees with the library's evaluation
//! within 1e-9 relative at samples spread over the logs and at the samples at rest and
//! slowest, whatever values the fit found.

use super::user::{compile_and_run, rel, terms, TOL};
use super::which;
use crate::common::{assert_ok, run_in};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use sysid::modelfile::ModelFile;

const EFFECTS: &str = r#"[effects.pressure-friction]
kinds = ["pump"]
force = "-(F0 + k_p * P_c) * sgn(v)"
[effects.pressure-friction.params]
F0  = { unit = "N",     start = 0.5, min = 0.0,  max = 50.0 }
k_p = { unit = "N/kPa", start = 0.0, min = -1.0, max = 1.0 }
"#;

fn model_file(args: &[&str], dir: &Path) -> String {
    let out = run_in(dir, args);
    assert_ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v["model_file"].as_str().unwrap().to_string()
}

/// SI points of the logs as the fitted model sees them: every 97th sample, the first 20
/// at rest and the 20 slowest in motion.
fn data_points(model: &ModelFile, data: &Path) -> Vec<[f64; 7]> {
    let logs = sysid::dataset::Dataset::open(data)
        .unwrap()
        .pump_logs()
        .unwrap();
    let preds = sysid::fit::pump::predict(model, &logs).unwrap();
    let x: Vec<[f64; 7]> = preds
        .iter()
        .flat_map(|p| p.physical.iter().copied())
        .collect();
    let si = |v: &[f64; 7]| {
        [
            v[0] * 1e-3,
            v[1] * 1e-3,
            v[2] * 1e3,
            v[3] * 1e3,
            v[4],
            v[5],
            v[6] * 1e-6,
        ]
    };
    let mut pts: Vec<[f64; 7]> = x.iter().step_by(97).map(si).collect();
    pts.extend(x.iter().filter(|v| v[1] == 0.0).take(20).map(si));
    let mut moving: Vec<&[f64; 7]> = x.iter().filter(|v| v[1] != 0.0).collect();
    moving.sort_by(|a, b| a[1].abs().total_cmp(&b[1].abs()));
    pts.extend(moving.into_iter().take(20).map(si));
    assert!(pts.iter().filter(|p| p[1] == 0.0).count() >= 20 && pts.len() > 100);
    pts
}

#[test]
fn a_fitted_user_effect_exported_from_the_cli_evaluates_as_the_library_does() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let synth = [
        "synth",
        "d",
        "--kinds",
        "pump",
        "--instron-hz",
        "20",
        "--seed",
        "7",
        "--force-term",
        "-(0.8 + 0.01*P_c)*sgn(v)",
    ];
    assert_ok(&run_in(dir, &synth));
    std::fs::write(dir.join("friction.toml"), EFFECTS).unwrap();
    let v1 = model_file(&["fit-pump", "d", "--out", "f", "--json"], dir);
    let add = [
        "fit-pump",
        "d",
        "--from",
        &v1,
        "--add",
        "pressure-friction",
        "--effect-file",
        "friction.toml",
        "--out",
        "f",
        "--json",
    ];
    let v2 = model_file(&add, dir);
    for format in ["c", "matlab", "python"] {
        assert_ok(&run_in(
            dir,
            &["export", &v2, "--format", format, "--out", format],
        ));
    }
    let model = ModelFile::load(&dir.join(&v2)).unwrap();
    let pts = data_points(&model, &dir.join("d"));
    let (want, _) = terms(&model, &pts);
    assert!(
        want.iter().any(|f| f.abs() > 0.5),
        "the fitted term is not there: {want:?}"
    );
    let args = |p: &[f64; 7]| p.map(|x| format!("{x:e}")).join(", ");

    if which("cc") {
        let mut c =
            String::from("#include <stdio.h>\n#include \"sysid_pump.h\"\nint main(void)\n{\n");
        for p in &pts {
            writeln!(
                c,
                "    printf(\"%.17g\\n\", sysid_pump_user_pressure_friction_force({}));",
                args(p)
            )
            .unwrap();
        }
        c += "    return 0;\n}\n";
        std::fs::write(dir.join("c/driver.c"), c).unwrap();
        let e = rel(&compile_and_run(&dir.join("c"), "sysid_pump"), &want, "C");
        println!("C: {e:.1e} over {} samples", pts.len());
        assert!(e <= TOL, "C {e}");
    } else {
        println!("skipped compiling the C export: no `cc` on this machine");
    }

    if which("octave-cli") {
        let mut o = String::from("m = sysid_pump();\n");
        for p in &pts {
            writeln!(
                o,
                "printf('%.17g\\n', m.user_pressure_friction_force({}));",
                args(p)
            )
            .unwrap();
        }
        std::fs::write(dir.join("matlab/check.m"), o).unwrap();
        let run = Command::new("octave-cli")
            .current_dir(dir.join("matlab"))
            .args(["--no-gui", "--norc", "--quiet", "check.m"])
            .output()
            .unwrap();
        let got: Vec<f64> = String::from_utf8_lossy(&run.stdout)
            .lines()
            .filter_map(|l| l.trim().parse().ok())
            .collect();
        let e = rel(&got, &want, "octave");
        println!("octave: {e:.1e} over {} samples", pts.len());
        assert!(e <= TOL, "octave {e}");
    } else {
        println!("skipped running the MATLAB export: no octave-cli on this machine");
    }

    if which("python3") {
        std::fs::write(
            dir.join("python/points.json"),
            serde_json::to_string(&pts).unwrap(),
        )
        .unwrap();
        let script = "import json, sys\nsys.path.insert(0, '.')\nimport sysid_model as s\nfor p in json.load(open('points.json')):\n    print(repr(s.pump_user_pressure_friction_force(*p, width=0)))\n";
        std::fs::write(dir.join("python/check.py"), script).unwrap();
        let run = Command::new("python3")
            .current_dir(dir.join("python"))
            .arg("check.py")
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let got: Vec<f64> = String::from_utf8_lossy(&run.stdout)
            .lines()
            .map(|l| l.trim().parse().unwrap())
            .collect();
        let e = rel(&got, &want, "python");
        println!("python: {e:.1e} over {} samples", pts.len());
        assert!(e <= TOL, "python {e}");
    } else {
        println!("skipped importing the Python export: no python3 on this machine");
    }
}
