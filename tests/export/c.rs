//! The C99 export, compiled with the machine's `cc` and run against the library.

use super::{case, case_as, models, user, which, worst};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use sysid::export::{self, variants, Format, Options, Source, Variants};
use sysid::model::band::{Axis, Uncertain};

fn run_c(dir: &Path, s: &Source, float: bool) -> (f64, usize, usize) {
    let out = dir.join(format!(
        "{}-{}",
        s.stem(),
        if float { "float" } else { "double" }
    ));
    let files = export::export(
        std::slice::from_ref(s),
        &out,
        Options {
            format: Format::C,
            float,
        },
    )
    .unwrap();
    assert_eq!(files.len(), 2);
    let header = std::fs::read_to_string(out.join(format!("{}.h", s.stem()))).unwrap();
    assert!(
        header.contains(&s.path) && header.contains(&"ab".repeat(32)) && header.contains("v0003"),
        "{header}"
    );
    for e in &s.file.effects {
        assert!(header.contains(e.name()), "the header does not name {e}");
    }
    let cs = case(s);
    std::fs::write(out.join("driver.c"), &cs.driver).unwrap();
    // every operation in float: a stray double literal or function would promote
    let flags: &[&str] = if float {
        &["-O2", "-Wdouble-promotion"]
    } else {
        &["-O2"]
    };
    let got = compile_and_run(&out, &[format!("{}.c", s.stem())], flags);
    worst(&got, &cs.reference, &cs.smooth, float)
}

#[test]
fn the_c_export_evaluates_what_the_library_does_in_double_and_float() {
    if !which("cc") {
        println!("skipped: no `cc` on this machine to compile the C export");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (mut total, mut skipped_all) = (0, 0);
    let (mut max_d, mut max_f) = (0.0f64, 0.0f64);
    for s in models() {
        let (ed, nd, _) = run_c(dir.path(), &s, false);
        let (ef, nf, skipped) = run_c(dir.path(), &s, true);
        println!("{} {} {:?}: double max rel {ed:.2e} ({nd} values), float {ef:.2e} ({nf} values, {skipped} within rounding of a jump)", s.stem(), s.file.model, s.file.effects);
        assert!(ed < 1e-5, "{}: double {ed}", s.path);
        assert!(ef < 1e-3, "{}: float {ef}", s.path);
        // a jump is a point, not a stretch
        assert!(skipped * 50 <= nd, "{skipped} of {nd} values skipped");
        total += nd;
        skipped_all += skipped;
        max_d = max_d.max(ed);
        max_f = max_f.max(ef);
    }
    println!("all models: {total} values, max relative error double {max_d:.2e}, float {max_f:.2e} ({skipped_all} float values skipped at jumps)");
}

#[test]
fn two_models_of_one_kind_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let m = models();
    let e = export::export(
        &[m[0].clone(), m[1].clone()],
        dir.path(),
        Options {
            format: Format::C,
            float: false,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("second pump model"), "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn sigma_variants_compile_together_and_each_evaluates_its_shifted_parameters() {
    if !which("cc") {
        println!("skipped: no `cc` on this machine to compile the C export");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // the model of each kind and form with the most effects (the nominal test runs all;
    // the actuator's seven: every actuator effect)
    let all = models();
    let pick = [&all[0], &all[2], &all[3], &all[6]];
    assert_eq!(
        pick.map(|s| (s.file.kind.name(), s.file.effects.len())),
        [("pump", 7), ("pump", 0), ("actuator", 7), ("transient", 4)]
    );
    for (k, s) in pick.into_iter().enumerate() {
        // 1 % standard errors, correlated within the file
        let file = crate::band::with_covariance(s.file.clone(), 0.01, 20 + k as u64);
        let s = Source::new(s.path.clone(), file).unwrap();
        let out = dir.path().join(format!("{}-{k}", s.stem()));
        let opts = Options {
            format: Format::C,
            float: false,
        };
        let files =
            export::export_with(std::slice::from_ref(&s), &out, opts, Variants::Sigma).unwrap();
        let (u, axes) = variants::axes(&s).unwrap();
        shifts_reproduce_the_covariance(&u, &axes, &s);
        assert_eq!(files.len(), 2 + 4 * axes.len() + 1, "{}", s.path);
        let header = std::fs::read_to_string(out.join(format!("{}_variants.h", s.stem()))).unwrap();
        assert!(
            header.contains(&format!("_VARIANTS_COUNT {}", 2 * axes.len())),
            "{header}"
        );
        assert!(header.contains("principal axis"), "{header}");

        // one driver runs every variant: one kind's variants link into one program
        let (driver, reference, smooth, sources) = driver_of_every_variant(&s, &u, &axes);
        std::fs::write(out.join("driver.c"), driver).unwrap();
        // -O0: a few dozen files compile fast; the nominal test compiles with -O2
        let got = compile_and_run(&out, &sources, &["-O0"]);
        let (e, values, _) = worst(&got, &reference, &smooth, false);
        println!(
            "{} {} {:?}: {} variants, {values} values, max relative error {e:.2e}",
            s.stem(),
            s.file.model,
            s.file.effects,
            2 * axes.len()
        );
        // as the nominal export in double
        assert!(e < 1e-5, "{}: {e}", s.path);
    }
}

/// The shifts reproduce the covariance: `sum_k shift_k shift_k^T = C`.
fn shifts_reproduce_the_covariance(u: &Uncertain, axes: &[Axis], s: &Source) {
    let n = u.params.len();
    for i in 0..n {
        for j in 0..n {
            let sum: f64 = axes.iter().map(|a| a.shift[i] * a.shift[j]).sum();
            let scale = (u.covariance[i][i] * u.covariance[j][j]).sqrt();
            assert!(
                (sum - u.covariance[i][j]).abs() <= 1e-9 * scale,
                "{}: C[{i}][{j}]",
                s.path
            );
        }
    }
}

/// The C driver that evaluates every variant of `s` in one `main`, the library's values
/// of each variant's file with its parameters moved (each unlike the nominal's), which of
/// them are smooth, and the variants' sources to compile with it.
fn driver_of_every_variant(
    s: &Source,
    u: &Uncertain,
    axes: &[Axis],
) -> (String, Vec<f64>, Vec<bool>, Vec<String>) {
    let nominal = case(s).reference;
    let mut includes = format!("#include <stdio.h>\n#include \"{}_variants.h\"\n", s.stem());
    let (mut body, mut reference, mut smooth) = (String::new(), vec![], vec![]);
    let mut sources = vec![];
    for (a, axis) in axes.iter().enumerate() {
        for (plus, sign) in [(true, 1.0), (false, -1.0)] {
            // the library's evaluation of the file with each parameter moved, here
            let mut f = s.file.clone();
            for (p, d) in u.params.iter().zip(&axis.shift) {
                f.parameters.get_mut(&p.name).unwrap().value = p.value + sign * d;
            }
            let shifted = Source::new(s.path.clone(), f).unwrap();
            let stem = variants::stem(s, a, plus);
            let cs = case_as(&shifted, &stem);
            assert!(
                cs.reference
                    .iter()
                    .zip(&nominal)
                    .any(|(v, w)| (v - w).abs() > 1e-9 * w.abs()),
                "{stem} evaluates as the nominal"
            );
            body += &cs.block;
            reference.extend(cs.reference);
            smooth.extend(cs.smooth);
            sources.push(format!("{stem}.c"));
        }
    }
    includes += &format!("int main(void)\n{{\n{body}    return 0;\n}}\n");
    (includes, reference, smooth, sources)
}

/// Compile `driver.c` with `sources` in `out` (C99, pedantic, warnings as errors, and
/// `flags`), run it and read the values it prints.
fn compile_and_run(out: &Path, sources: &[String], flags: &[&str]) -> Vec<f64> {
    let o = Command::new("cc")
        .current_dir(out)
        .args(["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"])
        .args(flags)
        .args(["-o", "driver", "driver.c"])
        .args(sources)
        .arg("-lm")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "cc failed on {}:\n{}",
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

/// The ±1σ variants of a model with user effects (tests/export/user.rs has the model).
#[test]
fn sigma_variants_of_user_effects_link_together_and_each_shifts_the_effects_values() {
    if !which("cc") {
        println!("skipped: no `cc` on this machine to compile the C export");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let s = user::source(crate::band::with_covariance(
        user::actuator_with_user(),
        0.01,
        11,
    ));
    let out = dir.path().join("variants");
    let opts = Options {
        format: Format::C,
        float: false,
    };
    export::export_with(std::slice::from_ref(&s), &out, opts, Variants::Sigma).unwrap();
    let (u, axes) = variants::axes(&s).unwrap();
    let pt = [0.04, 0.02, 150e3, 150e3, 30.0, 0.0, 8e-4];
    let a = pt.map(|x| format!("{x:e}")).join(", ");
    let mut c = format!(
        "#include <stdio.h>\n#include \"{}_variants.h\"\nint main(void)\n{{\n",
        s.stem()
    );
    let (mut want, mut sources) = (vec![], vec![]);
    for (k, axis) in axes.iter().enumerate() {
        for (plus, sign) in [(true, 1.0), (false, -1.0)] {
            let stem = variants::stem(&s, k, plus);
            writeln!(c, "    printf(\"%.17g\\n\", {stem}_user_force({a}));").unwrap();
            let mut f = s.file.clone();
            for (p, d) in u.params.iter().zip(&axis.shift) {
                f.parameters.get_mut(&p.name).unwrap().value = p.value + sign * d;
            }
            want.push(user::terms(&f, &[pt]).0[0]);
            sources.push(format!("{stem}.c"));
        }
    }
    c += "    return 0;\n}\n";
    std::fs::write(out.join("driver.c"), c).unwrap();
    let o = Command::new("cc")
        .current_dir(&out)
        .args([
            "-std=c99",
            "-pedantic",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-O0",
            "-o",
            "driver",
            "driver.c",
        ])
        .args(&sources)
        .arg("-lm")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = Command::new(out.join("driver")).output().unwrap();
    let got: Vec<f64> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    let nominal = user::terms(&s.file, &[pt]).0[0];
    assert!(
        want.iter()
            .all(|w| (w - nominal).abs() > 1e-12 * nominal.abs()),
        "{want:?} {nominal}"
    );
    let e = user::rel(&got, &want, "variants");
    println!(
        "{} variants of {}: user force {e:.1e}",
        want.len(),
        s.stem()
    );
    assert!(e <= user::TOL, "{e}");
}
