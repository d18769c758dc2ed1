use super::*;

const GOOD: &str = r#"
[effects.pressure-friction]
kinds = ["pump"]
force = "-(F0 + k_p * P_c) * sgn(v)"
[effects.pressure-friction.params]
F0  = { unit = "N",     start = 0.5, min = 0.0,  max = 50.0 }
k_p = { unit = "N/kPa", start = 0.0, min = -1.0, max = 1.0 }
"#;

fn err(text: &str) -> String {
    EffectFile::parse(text, Path::new("effects.toml"))
        .unwrap_err()
        .to_string()
}

#[test]
fn the_issue_s_example_reads_and_evaluates() {
    let f = EffectFile::parse(GOOD, Path::new("effects.toml")).unwrap();
    let e = f.get("pressure-friction").unwrap();
    assert_eq!(e.kinds, vec![Kind::Pump]);
    assert_eq!(e.params.len(), 2);
    // compressing (v < 0) at 100 kPa: friction 0.8 + 1.0 N pushes back, compressive +
    let x = [50.0, -10.0, 100.0, 90.0, 1.0, 0.0, 227.0];
    assert!((e.force.as_ref().unwrap().eval(&x, &[0.8, 0.01]) - 1.8).abs() < 1e-12);
    assert!(e.pressure.is_none());
}

#[test]
fn each_bad_input_names_file_effect_expression_and_position() {
    let cases = [
        // unknown variable, on line 4 at the `w`
        (GOOD.replace("sgn(v)", "sgn(w)"), "effects.toml:4:", "`w`"),
        // a parameter used but not declared
        (
            GOOD.replace("k_p * P_c", "k_q * P_c"),
            "effects.toml:4:",
            "`k_q`",
        ),
        // a syntax error: the unclosed parenthesis
        (
            GOOD.replace("-(F0", "-((F0"),
            "effects.toml:4:",
            "syntax error",
        ),
    ];
    for (text, at, what) in cases {
        let e = err(&text);
        assert!(e.contains(at) && e.contains(what), "{e}");
        assert!(
            e.contains("pressure-friction") && e.contains("force = \""),
            "{e}"
        );
    }
    let e = err(&GOOD.replace("pressure-friction", "seal-friction"));
    assert!(
        e.contains("effects.toml:2:") && e.contains("clashes"),
        "{e}"
    );
    let e = err(&GOOD.replace("kinds = [\"pump\"]", "kinds = [\"pumps\"]"));
    assert!(e.contains("effects.toml:3:") && e.contains("pumps"), "{e}");
    let e = err(&GOOD.replace("k_p * P_c", "0.01 * P_c"));
    assert!(e.contains("k_p") && e.contains("does not use it"), "{e}");
}

#[test]
fn the_column_points_at_the_name() {
    let e = err(&GOOD.replace("sgn(v)", "sgn(w)"));
    // force = "-(F0 + k_p * P_c) * sgn(w)": the `w` is character 34 of the line
    let col = "force = \"-(F0 + k_p * P_c) * sgn(".len() + 1;
    assert!(e.contains(&format!("effects.toml:4:{col}:")), "{e}");
}

#[test]
fn a_pressure_term_alone_reads_and_its_parameter_counts_as_used() {
    let text = r#"
[effects.sensor-drift]
kinds = ["pump", "actuator"]
pressure = "c_t * t"
[effects.sensor-drift.params]
c_t = { unit = "kPa/s", start = 0.0, min = -1.0, max = 1.0 }
"#;
    let f = EffectFile::parse(text, Path::new("effects.toml")).unwrap();
    let e = f.get("sensor-drift").unwrap();
    assert!(e.force.is_none());
    let x = [50.0, -10.0, 100.0, 90.0, 20.0, 0.0, 227.0];
    assert!((e.pressure.as_ref().unwrap().eval(&x, &[0.003]) - 0.06).abs() < 1e-12);
    assert_eq!(e.terms_text(), "pressure = \"c_t * t\"");
    // a syntax error in the pressure term points into it: line 4, the `(` at column 18
    let e = err(&text.replace("c_t * t", "c_t * (t"));
    assert!(
        e.contains("effects.toml:4:") && e.contains("pressure = \"c_t * (t\""),
        "{e}"
    );
}
