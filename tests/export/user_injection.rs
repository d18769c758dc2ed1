//! An effect file is input, and the generated C runs on the robot's controller: names,
//! strings and comments of a model's user effects that try to break out of the code
//! (`*/`, `"`, `;`, a newline, `#include`, a Python `import`, a MATLAB `!` shell escape)
//! are refused, or neutralised where they only reach a comment, and the exports still
//! compile, run and import with nothing of them executed.

use super::user::{compile_and_run, with_user, Spec};
use super::which;
use std::process::Command;
use sysid::export::{Format, Source};

/// Each line breaks out of a comment or a string in one of the three languages: a C
/// preprocessor line (an `#error` fails the compile if it is ever read as code), a
/// MATLAB shell escape and a Python statement that would each leave a file behind.
pub(super) const PAYLOAD: &str = "x*/ \" ; ' \n#error PWNED\n#include <stdlib.h>\n!touch PWNED_M\nimport os; os.system('touch PWNED_PY')\r\n\u{2028}*/ int pwned; /*";

/// Names that are not identifiers, each as an effect's name and as a parameter's.
pub(super) const BAD_NAMES: [&str; 9] = [
    "a*/b",
    "x\ny",
    "x;y",
    "#include",
    "import os",
    "!touch",
    "q\"",
    "é",
    "",
];

/// `m` with a state `name` (`ds/dt = rate`, `s(t_0) = start`) in its user effect `k`, as
/// a model file records it.
fn with_state(
    mut m: sysid::modelfile::ModelFile,
    k: usize,
    name: &str,
    rate: &str,
    start: &str,
) -> sysid::modelfile::ModelFile {
    let e = &mut m.extra["user_effects"][k];
    if e.get("states").is_none() {
        e["states"] = serde_json::json!({});
    }
    e["states"][name] = serde_json::json!({"rate": rate, "start": start});
    m
}

fn pump() -> sysid::modelfile::ModelFile {
    let [_, base, _] = super::pump_models();
    base.file
}

#[test]
fn names_that_are_not_identifiers_are_refused_naming_why() {
    for bad in BAD_NAMES {
        // as the effect's name
        let spec: [Spec; 1] = [("ok", Some("F0 * v"), None, &[("F0", 1.0, "N")])];
        let mut m = with_user(pump(), &spec, "effects.toml", &"ab".repeat(32));
        m.extra["user_effects"][0]["name"] = serde_json::json!(bad);
        let e = Source::new("m.json".into(), m).unwrap_err().to_string();
        assert!(
            e.contains("m.json") && e.contains("effect name") && e.contains("cannot be written"),
            "{bad:?}: {e}"
        );
        // as a parameter's, used in braces
        if bad.is_empty() {
            continue;
        }
        let force = format!("{{{bad}}} * v");
        let spec: [Spec; 1] = [("ok", Some(&force), None, &[(bad, 1.0, "N")])];
        let m = with_user(pump(), &spec, "effects.toml", &"ab".repeat(32));
        let e = Source::new("m.json".into(), m).unwrap_err().to_string();
        assert!(
            e.contains("parameter name") && e.contains("cannot be written"),
            "{bad:?}: {e}"
        );
    }
    // a formula's text edited in the model file is compiled again, never pasted
    for text in [
        "F0 * v; system(\"x\")",
        "F0 * v /* */",
        "F0 * v\n#include <x>",
        "F0 # v",
    ] {
        let spec: [Spec; 1] = [("ok", Some(text), None, &[("F0", 1.0, "N")])];
        let m = with_user(pump(), &spec, "effects.toml", &"ab".repeat(32));
        assert!(
            Source::new("m.json".into(), m).is_err(),
            "{text:?} exported"
        );
    }
    // as a state's name, read in braces by its rate and the pressure term
    for bad in BAD_NAMES.iter().filter(|b| !b.is_empty()) {
        let pressure = format!("{{{bad}}} - P_t");
        let spec: [Spec; 1] = [("ok", None, Some(&pressure), &[("tau", 0.1, "s")])];
        let m = with_user(pump(), &spec, "effects.toml", &"ab".repeat(32));
        let m = with_state(m, 0, bad, &format!("(P_t - {{{bad}}}) / tau"), "P_t");
        let e = Source::new("m.json".into(), m).unwrap_err().to_string();
        assert!(
            e.contains("state name") && e.contains("cannot be written"),
            "{bad:?}: {e}"
        );
    }
    // a rate or a start edited in the model file is compiled again, never pasted; a
    // state named as a variable or as a parameter is refused
    let spec: [Spec; 1] = [("ok", None, Some("p_m - P_t"), &[("tau", 0.1, "s")])];
    let slow = || with_user(pump(), &spec, "effects.toml", &"ab".repeat(32));
    for (name, rate, start) in [
        ("p_m", "(P_t - p_m) / tau; system(\"x\")", "P_t"),
        ("p_m", "(P_t - p_m) / tau */ int pwned; /*", "P_t"),
        ("p_m", "(P_t - p_m) / tau\n#include <x>", "P_t"),
        ("p_m", "(P_t - p_m) / tau", "P_t\nimport os"),
        ("p_m", "(P_t - p_m) / tau", "p_m"),
        ("v", "(P_t - v) / tau", "P_t"),
        ("tau", "(P_t - tau) / tau", "P_t"),
    ] {
        let m = with_state(slow(), 0, name, rate, start);
        assert!(
            Source::new("m.json".into(), m).is_err(),
            "{name} {rate:?} {start:?} exported"
        );
    }
    // two effects' states one identifier apart (user_a_b_c_rate)
    let spec: [Spec; 2] = [
        ("a", None, Some("b_c - P_t"), &[("tau", 0.1, "s")]),
        ("a-b", None, Some("c - P_t"), &[("tau2", 0.1, "s")]),
    ];
    let m = with_user(pump(), &spec, "effects.toml", &"ab".repeat(32));
    let m = with_state(
        with_state(m, 0, "b_c", "-b_c / tau", "P_t"),
        1,
        "c",
        "-c / tau2",
        "P_t",
    );
    let e = Source::new("m.json".into(), m).unwrap_err().to_string();
    assert!(e.contains("states") && e.contains("one identifier"), "{e}");
    // two effects one identifier apart
    let spec: [Spec; 2] = [
        ("a-b", Some("F0 * v"), None, &[("F0", 1.0, "N")]),
        ("a_b", Some("G0 * v"), None, &[("G0", 1.0, "N")]),
    ];
    let m = with_user(pump(), &spec, "effects.toml", &"ab".repeat(32));
    let e = Source::new("m.json".into(), m).unwrap_err().to_string();
    assert!(e.contains("a_b"), "{e}");
}

#[test]
fn the_cli_refuses_a_name_that_is_not_an_identifier_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let spec: [Spec; 1] = [("ok", Some("F0 * v"), None, &[("F0", 1.0, "N")])];
    let mut m = with_user(pump(), &spec, "effects.toml", &"ab".repeat(32));
    m.extra["user_effects"][0]["name"] = serde_json::json!("x*/ #include");
    let path = m.write_new(&dir.path().join("fits")).unwrap();
    let o = crate::common::sysid()
        .arg("export")
        .arg(&path)
        .args(["--format", "c", "--out"])
        .arg(dir.path().join("ex"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("effect name") && err.contains(&path.display().to_string()),
        "{err}"
    );
    assert!(!dir.path().join("ex").join("sysid_pump.c").exists());
}

/// A model whose effect file path, sha256, parameter unit and model path all carry the
/// payload, and whose names are keywords of the three languages (written with a prefix).
fn poisoned() -> Source {
    let spec: [Spec; 2] = [
        (
            "return",
            Some("-(int + end * P_c) * sgn(v) + lambda * t"),
            Some("import * P_t"),
            &[
                ("int", 0.8, PAYLOAD),
                ("end", 0.01, "N/kPa"),
                ("lambda", 0.002, "N/s"),
                ("import", -0.001, ""),
            ],
        ),
        ("while", Some("for * v"), None, &[("for", 0.05, "N*s/mm")]),
    ];
    let m = with_user(pump(), &spec, PAYLOAD, PAYLOAD);
    Source::new(format!("fits/{PAYLOAD}/v0003.json"), m).unwrap()
}

/// No line of `text` starts (past blanks and a comment's `*` or `%`) with what the
/// payload would run.
pub(super) fn no_line_runs_the_payload(text: &str, file: &str) {
    for line in text.lines() {
        let l = line.trim_start();
        for bad in [
            "#error",
            "#include <stdlib.h>",
            "!touch",
            "import os",
            "int pwned",
        ] {
            assert!(
                !l.starts_with(bad),
                "{file}: the line {line:?} runs the payload"
            );
        }
    }
    assert!(
        !text.contains('\r') && !text.contains('\u{2028}'),
        "{file}: a raw line break"
    );
}

#[test]
fn a_payload_in_the_effect_files_strings_reaches_no_code() {
    let dir = tempfile::tempdir().unwrap();
    let s = poisoned();
    let pt = [0.03, -0.01, 80e3, 90e3, 5.0, 1.0, 2e-4];
    let (f, q) = super::user::terms(&s.file, &[pt]);

    // C: compiles with warnings as errors (an #error or a stray `int pwned` would fail),
    // and evaluates the terms
    let c = dir.path().join("c");
    for p in super::user::write(&s, &c, Format::C) {
        no_line_runs_the_payload(
            &std::fs::read_to_string(&p).unwrap(),
            &p.display().to_string(),
        );
    }
    if which("cc") {
        let a = pt.map(|x| format!("{x:e}")).join(", ");
        let driver = format!("#include <stdio.h>\n#include \"sysid_pump.h\"\nint main(void)\n{{\n    printf(\"%.17g\\n%.17g\\n\", sysid_pump_user_force({a}), sysid_pump_user_pressure({a}));\n    return 0;\n}}\n");
        std::fs::write(c.join("driver.c"), driver).unwrap();
        let got = compile_and_run(&c, "sysid_pump");
        assert!(super::user::rel(&got, &[f[0], q[0]], "C") <= super::user::TOL);
    } else {
        println!("skipped compiling the C export: no `cc` on this machine");
    }

    // MATLAB: run in Octave, no shell escape taken
    let mdir = dir.path().join("m");
    let mfile = super::user::write(&s, &mdir, Format::Matlab).remove(0);
    no_line_runs_the_payload(&std::fs::read_to_string(&mfile).unwrap(), "sysid_pump.m");
    if which("octave-cli") {
        let a = pt.map(|x| format!("{x:e}")).join(", ");
        let script = format!("m = sysid_pump();\nprintf('%.17g\\n', m.user_force({a}));\nprintf('%.17g\\n', m.user_pressure({a}));\n");
        std::fs::write(mdir.join("check.m"), script).unwrap();
        let o = Command::new("octave-cli")
            .current_dir(&mdir)
            .args(["--no-gui", "--norc", "--quiet", "check.m"])
            .output()
            .unwrap();
        let got: Vec<f64> = String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter_map(|l| l.trim().parse().ok())
            .collect();
        assert_eq!(got.len(), 2, "{}", String::from_utf8_lossy(&o.stderr));
        assert!(super::user::rel(&got, &[f[0], q[0]], "octave") <= super::user::TOL);
        assert!(
            !mdir.join("PWNED_M").exists(),
            "the MATLAB export ran a shell escape"
        );
    } else {
        println!("skipped running the MATLAB export: no octave-cli on this machine");
    }

    // Python: imports, holds no `os`, runs nothing
    let py = dir.path().join("py");
    let pfile = super::user::write(&s, &py, Format::Python).remove(0);
    no_line_runs_the_payload(&std::fs::read_to_string(&pfile).unwrap(), "sysid_model.py");
    if which("python3") {
        let a = pt.map(|x| format!("{x:e}")).join(", ");
        let script = format!("import sys\nsys.path.insert(0, '.')\nimport sysid_model as s\nassert not hasattr(s, 'os')\nprint(repr(s.pump_user_force({a}, width=0)))\nprint(repr(s.pump_user_pressure({a}, width=0)))\nprint(s.PROVENANCE['pump']['user_effects'][0]['sha256'])\n");
        std::fs::write(py.join("check.py"), script).unwrap();
        let o = Command::new("python3")
            .current_dir(&py)
            .arg("check.py")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let out = String::from_utf8_lossy(&o.stdout);
        let got: Vec<f64> = out
            .lines()
            .take(2)
            .map(|l| l.trim().parse().unwrap())
            .collect();
        assert!(super::user::rel(&got, &[f[0], q[0]], "python") <= super::user::TOL);
        // the sha256 that is not one is left out
        assert_eq!(out.lines().nth(2), Some("None"), "{out}");
        assert!(
            !py.join("PWNED_PY").exists(),
            "the Python export ran the payload"
        );
    } else {
        println!("skipped importing the Python export: no python3 on this machine");
    }
}

/// States named as keywords of the three languages (`end`, `import`), one reading the
/// other, in an effect named `return` whose file, sha256 and units carry the payload: the
/// exports write them prefixed (`s_end`), compile, run and import with nothing of the
/// payload executed, and the rates, starts and the model's force (which takes the state
/// its force term reads) are the library's.
#[test]
fn states_named_as_keywords_are_written_prefixed_and_run_as_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let spec: [Spec; 1] = [(
        "return",
        Some("-0.01 * (end - P_t) * sgn(v)"),
        Some("import - P_t"),
        &[("lambda", 0.12, PAYLOAD)],
    )];
    let m = with_user(pump(), &spec, PAYLOAD, PAYLOAD);
    let m = with_state(m, 0, "end", "(P_t - end) / lambda", "P_t");
    let m = with_state(m, 0, "import", "(end - import) / lambda", "P_t + 1");
    let s = Source::new(format!("fits/{PAYLOAD}/v0003.json"), m).unwrap();
    assert_eq!(s.user.force_states(), ["s_return_end"]);
    let pt = [0.03, -0.01, 80e3, 90e3, 5.0, 1.0, 2e-4];
    let (se, si) = (93.5, 88.25);
    let (e, u) = sysid::effect_file::record::fitted(&s.file)
        .unwrap()
        .remove(0);
    let x = sysid::effect_file::vars::sample(pt[0], pt[1], pt[2], pt[3], pt[4], pt[5], pt[6]);
    let us = [u[0], se, si];
    let want = [
        e.states[0].rate.eval(&x, &us),
        e.states[1].rate.eval(&x, &us),
        e.states[0].start.eval(&x, &u),
        e.states[1].start.eval(&x, &u),
        e.pressure.as_ref().unwrap().eval(&x, &us) * 1e3,
    ];
    assert!(want.iter().all(|w| w.is_finite() && *w != 0.0), "{want:?}");
    // the model's force, the state at its start (P_t, kPa), as the library adds it
    let p0 = pt[3] / 1e3;
    let force = super::user::model_force(&s, &[pt], false)[0];
    let a = pt.map(|x| format!("{x:e}")).join(", ");

    let c = dir.path().join("c");
    for p in super::user::write(&s, &c, Format::C) {
        let text = std::fs::read_to_string(&p).unwrap();
        no_line_runs_the_payload(&text, &p.display().to_string());
        assert!(
            text.contains("s_end") && text.contains("s_return_import"),
            "{}",
            p.display()
        );
    }
    if which("cc") {
        let driver = format!("#include <stdio.h>\n#include \"sysid_pump.h\"\nint main(void)\n{{\n    printf(\"%.17g\\n%.17g\\n%.17g\\n%.17g\\n%.17g\\n%.17g\\n\", sysid_pump_user_return_end_rate({a}, {se:e}, {si:e}), sysid_pump_user_return_import_rate({a}, {se:e}, {si:e}), sysid_pump_user_return_end_start({a}), sysid_pump_user_return_import_start({a}), sysid_pump_user_pressure({a}, {se:e}, {si:e}), sysid_pump_force({:e}, {:e}, {:e}, {p0:e}));\n    return 0;\n}}\n", pt[0], pt[1], pt[3]);
        std::fs::write(c.join("driver.c"), driver).unwrap();
        let got = compile_and_run(&c, "sysid_pump");
        assert!(super::user::rel(&got[..5], &want, "C") <= super::user::TOL);
        assert!(super::user::rel(&got[5..], &[force], "C force") <= super::user::TOL);
    } else {
        println!("skipped compiling the C export: no `cc` on this machine");
    }

    let mdir = dir.path().join("m");
    let mfile = super::user::write(&s, &mdir, Format::Matlab).remove(0);
    let text = std::fs::read_to_string(&mfile).unwrap();
    no_line_runs_the_payload(&text, "sysid_pump.m");
    assert!(text.contains("m.user_states = {'s_return_end', 's_return_import'};"));
    if which("octave-cli") {
        let script = format!("m = sysid_pump();\nprintf('%.17g\\n', [m.user_return_end_rate({a}, {se:e}, {si:e}), m.user_return_import_rate({a}, {se:e}, {si:e}), m.user_return_end_start({a}), m.user_return_import_start({a}), m.user_pressure({a}, {se:e}, {si:e}), m.force({:e}, {:e}, {:e}, {p0:e})]);\n", pt[0], pt[1], pt[3]);
        std::fs::write(mdir.join("check.m"), script).unwrap();
        let o = Command::new("octave-cli")
            .current_dir(&mdir)
            .args(["--no-gui", "--norc", "--quiet", "check.m"])
            .output()
            .unwrap();
        let got: Vec<f64> = String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter_map(|l| l.trim().parse().ok())
            .collect();
        assert_eq!(got.len(), 6, "{}", String::from_utf8_lossy(&o.stderr));
        assert!(super::user::rel(&got[..5], &want, "octave") <= super::user::TOL);
        assert!(super::user::rel(&got[5..], &[force], "octave force") <= super::user::TOL);
        assert!(!mdir.join("PWNED_M").exists());
    } else {
        println!("skipped running the MATLAB export: no octave-cli on this machine");
    }

    let py = dir.path().join("py");
    let pfile = super::user::write(&s, &py, Format::Python).remove(0);
    no_line_runs_the_payload(&std::fs::read_to_string(&pfile).unwrap(), "sysid_model.py");
    if which("python3") {
        let script = format!("import sys\nsys.path.insert(0, '.')\nimport sysid_model as s\nassert not hasattr(s, 'os')\nfor v in (s.pump_user_return_end_rate({a}, {se:e}, {si:e}), s.pump_user_return_import_rate({a}, {se:e}, {si:e}), s.pump_user_return_end_start({a}), s.pump_user_return_import_start({a}), s.pump_user_pressure({a}, {se:e}, {si:e}), s.pump_force({:e}, {:e}, {:e}, s_return_end={p0:e}, width=0)):\n    print(repr(float(v)))\ntry:\n    s.pump_force(0.03, 0.0, 9e4)\n    print('no error')\nexcept ValueError as e:\n    print('needs', 's_return_end' in str(e))\n", pt[0], pt[1], pt[3]);
        std::fs::write(py.join("check.py"), script).unwrap();
        let o = Command::new("python3")
            .current_dir(&py)
            .arg("check.py")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let out = String::from_utf8_lossy(&o.stdout);
        let got: Vec<f64> = out
            .lines()
            .take(6)
            .map(|l| l.trim().parse().unwrap())
            .collect();
        assert!(super::user::rel(&got[..5], &want, "python") <= super::user::TOL);
        assert!(super::user::rel(&got[5..], &[force], "python force") <= super::user::TOL);
        // the state the force reads is a keyword it asks for, as t
        assert_eq!(out.lines().nth(6), Some("needs True"), "{out}");
        assert!(!py.join("PWNED_PY").exists());
    } else {
        println!("skipped importing the Python export: no python3 on this machine");
    }
}
