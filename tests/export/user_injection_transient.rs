//! The injection tests of `user_injection` for a transient model's user effect (issue
//! 25, item 8): names that are not identifiers and formulas edited to break out are
//! refused, strings that carry the payload reach comments only and the exports still
//! compile, run and import with nothing of it executed; and what the transient does not
//! evaluate (a pressure term, a state, `P_c`, `stroke`) is refused, naming the effect.

use super::user::{compile_and_run, with_user, Spec};
use super::user_injection::{no_line_runs_the_payload, BAD_NAMES, PAYLOAD};
use super::which;
use std::process::Command;
use sysid::export::{Format, Source};

#[test]
fn what_the_transient_does_not_evaluate_is_refused_naming_the_effect() {
    let [base, _, _] = super::transient_models();
    let cases: [(Spec, &str); 3] = [
        (
            ("gain", Some("c * t"), Some("c * P_t"), &[("c", 0.1, "")]),
            "pressure term",
        ),
        (
            ("chamber", Some("c * P_c"), None, &[("c", 0.1, "")]),
            "variable `P_c`",
        ),
        (
            ("strokes", Some("c * stroke"), None, &[("c", 0.1, "")]),
            "variable `stroke`",
        ),
    ];
    for (spec, says) in cases {
        let m = with_user(base.file.clone(), &[spec], "e.toml", &"ab".repeat(32));
        let e = Source::new("m.json".into(), m).unwrap_err().to_string();
        assert!(
            e.contains("m.json") && e.contains(&format!("`{}`", spec.0)) && e.contains(says),
            "{e}"
        );
    }
    let m = with_user(
        base.file,
        &[("lag", Some("s - P_t"), None, &[("tau", 0.1, "s")])],
        "e.toml",
        &"ab".repeat(32),
    );
    let mut m = m;
    m.extra["user_effects"][0]["states"] =
        serde_json::json!({"s": {"rate": "(P_t - s) / tau", "start": "P_t"}});
    let e = Source::new("m.json".into(), m).unwrap_err().to_string();
    assert!(e.contains("`lag` has states"), "{e}");
}

/// A transient model's user effect (issue 25, item 8): names that are not identifiers and
/// formulas edited to break out are refused as for the pump, and an effect named `return`
/// whose file, sha256, unit and model path carry the payload is written prefixed, with
/// nothing of the payload reaching code: the C compiles and runs, the MATLAB runs, the
/// Python imports, each giving the library's force `f_scale delta + T`.
#[test]
fn a_transient_effects_hostile_names_and_strings_are_refused_or_neutralised() {
    let [base, _, _] = super::transient_models();
    let refused = |spec: &[Spec], name: Option<&str>| {
        let mut m = with_user(base.file.clone(), spec, "effects.toml", &"ab".repeat(32));
        if let Some(n) = name {
            m.extra["user_effects"][0]["name"] = serde_json::json!(n);
        }
        Source::new("m.json".into(), m).unwrap_err().to_string()
    };
    for bad in BAD_NAMES {
        let spec: [Spec; 1] = [("ok", Some("F0 * t"), None, &[("F0", 1.0, "N")])];
        let e = refused(&spec, Some(bad));
        assert!(
            e.contains("effect name") && e.contains("cannot be written"),
            "{bad:?}: {e}"
        );
        if bad.is_empty() {
            continue;
        }
        let force = format!("{{{bad}}} * t");
        let spec: [Spec; 1] = [("ok", Some(&force), None, &[(bad, 1.0, "N")])];
        let e = refused(&spec, None);
        assert!(
            e.contains("parameter name") && e.contains("cannot be written"),
            "{bad:?}: {e}"
        );
    }
    for text in [
        "F0 * t; system(\"x\")",
        "F0 * t */ int pwned; /*",
        "F0 * t\n#include <x>",
        "F0 # t",
    ] {
        let spec: [Spec; 1] = [("ok", Some(text), None, &[("F0", 1.0, "N")])];
        assert!(!refused(&spec, None).is_empty(), "{text:?} exported");
    }

    let spec: [Spec; 1] = [(
        "return",
        Some("int * P_t * t + end * A * d + lambda * sgn(v)"),
        None,
        &[
            ("int", 0.03, PAYLOAD),
            ("end", 1e-6, "N/mm^3"),
            ("lambda", 2.0, "N"),
        ],
    )];
    let m = with_user(base.file, &spec, PAYLOAD, PAYLOAD);
    let s = Source::new(format!("fits/{PAYLOAD}/v0003.json"), m).unwrap();
    assert_eq!(
        sysid::export::user_transient::extra_args(&s.user),
        ["d", "t", "area"]
    );
    // one point: delta, f_scale N, P_t Pa gauge, d m, t s, A m^2
    let (delta, f_scale, p, d, t, area) = (0.7, 120.0, 2e5, 0.03, 0.25, 8.3e-4);
    let x = sysid::effect_file::vars::transient_sample(d, p, t, area);
    let (mut f, mut q) = (vec![0.0], vec![0.0]);
    sysid::effect_file::record::add_terms(&s.file, &[x], &mut f, &mut q).unwrap();
    assert!(f[0].abs() > 1.0, "the term is {}", f[0]);
    let want = [f_scale * delta + f[0]];
    let a = [delta, f_scale, p, d, t, area]
        .map(|x| format!("{x:e}"))
        .join(", ");

    let c = tempfile::tempdir().unwrap();
    for path in super::user::write(&s, c.path(), Format::C) {
        let text = std::fs::read_to_string(&path).unwrap();
        no_line_runs_the_payload(&text, &path.display().to_string());
        assert!(text.contains("U_return_int"), "{}", path.display());
    }
    if which("cc") {
        let driver = format!("#include <stdio.h>\n#include \"sysid_transient.h\"\nint main(void)\n{{\n    printf(\"%.17g\\n\", sysid_transient_force({a}));\n    return 0;\n}}\n");
        std::fs::write(c.path().join("driver.c"), driver).unwrap();
        let got = compile_and_run(c.path(), "sysid_transient");
        assert!(
            super::user::rel(&got, &want, "C") <= super::user::TOL,
            "{got:?} {want:?}"
        );
    } else {
        println!("skipped compiling the C export: no `cc` on this machine");
    }

    let mdir = tempfile::tempdir().unwrap();
    let mfile = super::user::write(&s, mdir.path(), Format::Matlab).remove(0);
    no_line_runs_the_payload(
        &std::fs::read_to_string(&mfile).unwrap(),
        "sysid_transient.m",
    );
    if which("octave-cli") {
        let script = format!("m = sysid_transient();\nprintf('%.17g\\n', m.force({a}));\n");
        std::fs::write(mdir.path().join("check.m"), script).unwrap();
        let o = Command::new("octave-cli")
            .current_dir(mdir.path())
            .args(["--no-gui", "--norc", "--quiet", "check.m"])
            .output()
            .unwrap();
        let got: Vec<f64> = String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter_map(|l| l.trim().parse().ok())
            .collect();
        assert_eq!(got.len(), 1, "{}", String::from_utf8_lossy(&o.stderr));
        assert!(super::user::rel(&got, &want, "octave") <= super::user::TOL);
        assert!(!mdir.path().join("PWNED_M").exists());
    } else {
        println!("skipped running the MATLAB export: no octave-cli on this machine");
    }

    let py = tempfile::tempdir().unwrap();
    let pfile = super::user::write(&s, py.path(), Format::Python).remove(0);
    no_line_runs_the_payload(&std::fs::read_to_string(&pfile).unwrap(), "sysid_model.py");
    if which("python3") {
        let script = format!("import sys\nsys.path.insert(0, '.')\nimport sysid_model as s\nassert not hasattr(s, 'os')\nprint(repr(s.transient_force({delta:e}, {f_scale:e}, {p:e}, d={d:e}, t={t:e}, area={area:e}, width=0)))\n");
        std::fs::write(py.path().join("check.py"), script).unwrap();
        let o = Command::new("python3")
            .current_dir(py.path())
            .arg("check.py")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let got: Vec<f64> = String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(|l| l.trim().parse().unwrap())
            .collect();
        assert!(super::user::rel(&got, &want, "python") <= super::user::TOL);
        assert!(!py.path().join("PWNED_PY").exists());
    } else {
        println!("skipped importing the Python export: no python3 on this machine");
    }
}
