//! Exports of a user effect's states (issue 25, item 8): the issue's `slow-transducer`
//! (`dp_m/dt = (P_t - p_m) / tau`, `p_m(t_0) = P_t`, pressure term `p_m - P_t`) fitted by
//! the CLI to pump logs whose pressure sensor lags by 0.15 s, exported as C, MATLAB and
//! Python. Each export's rate, start and term functions agree with the library's
//! evaluation (`Formula::eval` on the compiled record with `[u..., s...]`) within 1e-9
//! relative at samples spread over the logs, each at several state values; and the C
//! caller that integrates the rate as the export's comment says (the exact step of
//! `fit::user_states`) reproduces the library's pressure term along a whole log within
//! 1e-9 of the log's pressure range (the term is a difference of two such pressures).

use super::user::{compile_and_run, rel, TOL};
use super::which;
use crate::common::{assert_ok, run_in};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use sysid::effect_file::{record, vars, UserEffect};
use sysid::modelfile::ModelFile;
use sysid::units::KPA;

const SLOW: &str = r#"
[effects.slow-transducer]
kinds = ["pump", "actuator"]
states = { p_m = { rate = "(P_t - p_m) / tau", start = "P_t" } }
pressure = "p_m - P_t"
[effects.slow-transducer.params]
tau = { unit = "s", start = 0.05, min = 0.0005, max = 10.0 }
"#;

/// The slow-transducer model the CLI fits in `dir`: its path.
fn fitted(dir: &Path) -> String {
    let synth = [
        "synth",
        "set",
        "--kinds",
        "pump",
        "--instron-hz",
        "20",
        "--seed",
        "5",
        "--pump-speeds",
        "5,12",
        "--effects",
        "sensor-lag=0:0.15",
    ];
    assert_ok(&run_in(dir, &synth));
    std::fs::write(dir.join("set/effects.toml"), SLOW).unwrap();
    assert_ok(&run_in(dir, &["fit-pump", "set", "--out", "fits"]));
    let add = [
        "fit-pump",
        "set",
        "--from",
        "fits/pump/v0001.json",
        "--add",
        "slow-transducer",
        "--out",
        "fits",
        "--json",
    ];
    let out = run_in(dir, &add);
    assert_ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v["model_file"].as_str().unwrap().to_string()
}

/// Formula units to the exports' SI arguments.
fn si(v: &[f64; 7]) -> [f64; 7] {
    [
        v[0] * 1e-3,
        v[1] * 1e-3,
        v[2] * 1e3,
        v[3] * 1e3,
        v[4],
        v[5],
        v[6] * 1e-6,
    ]
}

/// Each log's samples as the fitted model sees them (SI).
fn logs(model: &ModelFile, data: &Path) -> Vec<Vec<[f64; 7]>> {
    let logs = sysid::dataset::Dataset::open(data)
        .unwrap()
        .pump_logs()
        .unwrap();
    let preds = sysid::fit::pump::predict(model, &logs).unwrap();
    preds
        .iter()
        .map(|p| p.physical.iter().map(si).collect())
        .collect()
}

/// Rows `(SI point, p_m kPa)`: every 53rd sample of the logs and each log's first, each
/// with p_m at 0, at P_t, 7.5 kPa above it, at -40 kPa and at 1000 kPa.
fn rows(logs: &[Vec<[f64; 7]>]) -> Vec<([f64; 7], f64)> {
    let mut pts: Vec<[f64; 7]> = logs.iter().flatten().step_by(53).copied().collect();
    pts.extend(logs.iter().map(|l| l[0]));
    assert!(pts.len() > 50, "{} points", pts.len());
    pts.iter()
        .flat_map(|p| {
            let pt = p[3] / KPA;
            [0.0, pt, pt + 7.5, -40.0, 1000.0].map(|s| (*p, s))
        })
        .collect()
}

/// The library's values at each row: force term N, pressure term Pa, rate kPa/s, start kPa.
fn library(e: &UserEffect, u: &[f64], rows: &[([f64; 7], f64)]) -> [Vec<f64>; 4] {
    let mut out: [Vec<f64>; 4] = Default::default();
    for (p, s) in rows {
        let x = vars::sample(p[0], p[1], p[2], p[3], p[4], p[5], p[6]);
        let us: Vec<f64> = u.iter().copied().chain([*s]).collect();
        out[0].push(e.force.as_ref().map_or(0.0, |f| f.eval(&x, &us)));
        out[1].push(e.pressure.as_ref().unwrap().eval(&x, &us) * KPA);
        out[2].push(e.states[0].rate.eval(&x, &us));
        out[3].push(e.states[0].start.eval(&x, u));
    }
    out
}

/// Compare four columns printed row by row (`got`, 4 per row) with the library's.
fn check(got: &[f64], want: &[Vec<f64>; 4], what: &str) {
    let n = want[0].len();
    assert_eq!(
        got.len(),
        4 * n,
        "{what}: {} values for {n} rows",
        got.len()
    );
    for (k, name) in ["force", "pressure", "rate", "start"].iter().enumerate() {
        let col: Vec<f64> = got.iter().skip(k).step_by(4).copied().collect();
        let e = rel(&col, &want[k], &format!("{what} {name}"));
        println!("{what} {name}: {e:.1e} over {n} rows");
        assert!(e <= TOL, "{what} {name}: {e}");
    }
}

/// C: the effect's functions at each row (the sums beside each effect's own), then a
/// caller that integrates the state along `log` as the header says, printing the
/// pressure term at each sample.
fn c_driver(rows: &[([f64; 7], f64)], log: &[[f64; 7]]) -> String {
    let mut c =
        String::from("#include <math.h>\n#include <stdio.h>\n#include \"sysid_pump.h\"\n\n");
    c += "static const double X[][7] = {\n";
    for p in log {
        writeln!(c, "    {{{}}},", p.map(|x| format!("{x:e}")).join(", ")).unwrap();
    }
    c += "};\n\n#define A(i) X[i][0], X[i][1], X[i][2], X[i][3], X[i][4], X[i][5], X[i][6]\n";
    c += r#"
/* the rate as a + b s at sample i: b from two calls one unit of s apart */
static void coef(int i, double s, double *a, double *b)
{
    const double r = sysid_pump_user_slow_transducer_p_m_rate(A(i), s);
    *b = sysid_pump_user_slow_transducer_p_m_rate(A(i), s + 1.0) - r;
    *a = r - *b * s;
}

int main(void)
{
"#;
    writeln!(c, "    static const double R[][8] = {{").unwrap();
    for (p, s) in rows {
        let r: Vec<String> = p.iter().chain([s]).map(|x| format!("{x:e}")).collect();
        writeln!(c, "        {{{}}},", r.join(", ")).unwrap();
    }
    writeln!(
        c,
        "    }};\n    int r;\n    for (r = 0; r < {}; r++) {{",
        rows.len()
    )
    .unwrap();
    c += r#"        const double *x = R[r];
#define B x[0], x[1], x[2], x[3], x[4], x[5], x[6]
        printf("%.17g\n%.17g\n%.17g\n%.17g\n", sysid_pump_user_slow_transducer_force(B, x[7]),
               sysid_pump_user_slow_transducer_pressure(B, x[7]),
               sysid_pump_user_slow_transducer_p_m_rate(B, x[7]),
               sysid_pump_user_slow_transducer_p_m_start(B));
        printf("%.17g\n%.17g\n", sysid_pump_user_force(B, x[7]), sysid_pump_user_pressure(B, x[7]));
    }
"#;
    writeln!(c, "    {{\n        const int n = {};", log.len()).unwrap();
    c += r#"        double s = sysid_pump_user_slow_transducer_p_m_start(A(0)), a0, b0, a1, b1;
        int i;
        coef(0, s, &a0, &b0);
        printf("%.17g\n", sysid_pump_user_slow_transducer_pressure(A(0), s));
        for (i = 1; i < n; i++) {
            const double h = X[i][4] - X[i - 1][4];
            coef(i, s, &a1, &b1);
            if (h > 0.0) {
                const double z = 0.5 * (b0 + b1) * h, e = exp(z);
                double f1, f2;
                if (fabs(z) < 1e-2) {
                    f1 = 1.0 + z / 2.0 + z * z / 6.0 + z * z * z / 24.0;
                    f2 = 0.5 + z / 6.0 + z * z / 24.0 + z * z * z / 120.0;
                } else {
                    f1 = expm1(z) / z;
                    f2 = (expm1(z) - z) / (z * z);
                }
                s = e * s + a0 * h * f1 + (a1 - a0) * h * f2;
            }
            a0 = a1;
            b0 = b1;
            printf("%.17g\n", sysid_pump_user_slow_transducer_pressure(A(i), s));
        }
    }
    return 0;
}
"#;
    c
}

#[test]
fn a_fitted_state_exports_its_rate_start_and_terms_as_the_library_evaluates_them() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let v2 = fitted(dir);
    for format in ["c", "matlab", "python"] {
        assert_ok(&run_in(
            dir,
            &["export", &v2, "--format", format, "--out", format],
        ));
    }
    let model = ModelFile::load(&dir.join(&v2)).unwrap();
    let (e, u) = record::fitted(&model).unwrap().remove(0);
    assert_eq!((e.states.len(), u.len()), (1, 1), "{e:?}");
    let logs = logs(&model, &dir.join("set"));
    let rows = rows(&logs);
    let want = library(&e, &u, &rows);
    // the lag is there: the term reaches kPa along the logs
    let along = |log: &[[f64; 7]]| {
        let x: Vec<_> = (log.iter())
            .map(|p| vars::sample(p[0], p[1], p[2], p[3], p[4], p[5], p[6]))
            .collect();
        let (mut f, mut q) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        record::add_terms(&model, &x, &mut f, &mut q).unwrap();
        q
    };
    let log = &logs[0];
    let lagged = along(log);
    // the state trails P_t by about tau dP_t/dt (hundreds of Pa here), and the check
    // tells integrators apart: a forward-Euler step at h / tau = 1/3 is far off
    let big = lagged.iter().fold(0.0f64, |a, q| a.max(q.abs()));
    assert!(
        big > 50.0 && (u[0] / 0.15 - 1.0).abs() < 0.2,
        "tau {}, |term| {big} Pa",
        u[0]
    );
    let x: Vec<_> = (log.iter())
        .map(|p| vars::sample(p[0], p[1], p[2], p[3], p[4], p[5], p[6]))
        .collect();
    let mut s = e.states[0].start.eval(&x[0], &u);
    let mut euler = vec![];
    for (i, xi) in x.iter().enumerate() {
        if i > 0 {
            s += (xi[4] - x[i - 1][4]) * e.states[0].rate.eval(&x[i - 1], &[u[0], s]);
        }
        euler.push(e.pressure.as_ref().unwrap().eval(xi, &[u[0], s]) * KPA);
    }
    // the term is p_m - P_t, two pressures of the log's range apart by hundreds of Pa:
    // its error is measured against that range (the integrated state's own precision)
    let range = log.iter().fold(0.0f64, |a, p| a.max(p[3].abs()));
    let off = |got: &[f64]| {
        assert_eq!(got.len(), lagged.len());
        (got.iter().zip(&lagged)).fold(0.0f64, |a, (g, w)| a.max((g - w).abs() / range))
    };
    let euler = off(&euler);
    assert!(euler > 1e3 * TOL, "an Euler step agrees within {euler}");

    if which("cc") {
        std::fs::write(dir.join("c/driver.c"), c_driver(&rows, log)).unwrap();
        let got = compile_and_run(&dir.join("c"), "sysid_pump");
        let n = rows.len();
        assert_eq!(got.len(), 6 * n + log.len());
        let own: Vec<f64> = (0..n)
            .flat_map(|r| got[6 * r..6 * r + 4].to_vec())
            .collect();
        check(&own, &want, "C");
        let sums: Vec<f64> = (0..n)
            .flat_map(|r| got[6 * r + 4..6 * r + 6].to_vec())
            .collect();
        let col = |k: usize| sums.iter().skip(k).step_by(2).copied().collect::<Vec<_>>();
        assert!(rel(&col(0), &want[0], "C sum force") <= TOL);
        assert!(rel(&col(1), &want[1], "C sum pressure") <= TOL);
        let e = off(&got[6 * n..]);
        println!(
            "C integrated as the header says: {e:.1e} of the pressure's range over {} samples (Euler {euler:.1e})",
            log.len()
        );
        assert!(e <= TOL, "C integrated {e}");
    } else {
        println!("skipped compiling the C export: no `cc` on this machine");
    }

    if which("octave-cli") {
        let mut o = String::from("m = sysid_pump();\n");
        for (k, n) in ["d", "dd", "pc", "pt", "t", "st", "ar"].iter().enumerate() {
            let col: Vec<String> = rows.iter().map(|(p, _)| format!("{:e}", p[k])).collect();
            writeln!(o, "{n} = [{}];", col.join(" ")).unwrap();
        }
        let s: Vec<String> = rows.iter().map(|(_, s)| format!("{s:e}")).collect();
        writeln!(o, "s = [{}];", s.join(" ")).unwrap();
        o += "a = {d, dd, pc, pt, t, st, ar};\n";
        o += "y = [m.user_slow_transducer_force(a{:}, s); m.user_slow_transducer_pressure(a{:}, s); m.user_slow_transducer_p_m_rate(a{:}, s); m.user_slow_transducer_p_m_start(a{:})];\nprintf('%.17g\\n', y(:));\n";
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
        check(&got, &want, "octave");
    } else {
        println!("skipped running the MATLAB export: no octave-cli on this machine");
    }

    if which("python3") {
        let json: Vec<Vec<f64>> = (rows.iter())
            .map(|(p, s)| p.iter().copied().chain([*s]).collect())
            .collect();
        std::fs::write(
            dir.join("python/rows.json"),
            serde_json::to_string(&json).unwrap(),
        )
        .unwrap();
        let script = "import json, sys\nsys.path.insert(0, '.')\nimport sysid_model as m\nassert m.PROVENANCE['pump']['user_effects'][0]['states'] == ['p_m']\nfor r in json.load(open('rows.json')):\n    x, s = r[:7], r[7]\n    for v in (m.pump_user_slow_transducer_force(*x, s), m.pump_user_slow_transducer_pressure(*x, s), m.pump_user_slow_transducer_p_m_rate(*x, s), m.pump_user_slow_transducer_p_m_start(*x)):\n        print(repr(float(v)))\n";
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
        check(&got, &want, "python");
    } else {
        println!("skipped importing the Python export: no python3 on this machine");
    }
}
