//! The NIST StRD nonlinear regression suite (tests/data/nist-strd/, PROVENANCE.md there):
//! 27 problems, each from NIST's two starts, solved by the one solver the fits use
//! ([`sysid::fit::solve`], [`Solver::Lm`], default options but
//! [`SolveOptions::polish`]) on the path a user effect
//! takes: NIST's model line written mechanically in the effect language (`exp[..]` ->
//! `exp(..)`, `**` -> `^`, `arctan` -> `atan`, `x` -> `t`), compiled by
//! [`Formula::compile`] and fitted as a [`FormulaProblem`] (exmex's partials, streamed
//! normal equations).
//!
//! Scored as NIST scores it: the log relative error of each parameter against its
//! certified value, `LRE = -log10(|b - c| / |c|)` (at most the 11 digits NIST certifies),
//! and a run's score is its worst parameter's. Issue 25 asks that every one of the 54 runs
//! reach 4 correct digits and at least 50 reach 6 (MINPACK: 53 and 47, scipy's `trf` 52
//! and 49); the test asserts both ([`SHORT_OF_4`] is empty). The MINPACK port runs
//! through the same problem for comparison, not asserted.

use std::path::Path;
use sysid::effect_file::formula::{Formula, Vars, VARIABLES};
use sysid::fit::formula_problem::FormulaProblem;
use sysid::fit::{solve, SolveOptions, Solver};

/// One NIST StRD problem as its file gives it.
struct Nist {
    name: String,
    /// the model's right-hand side as NIST writes it, `+ e` taken off
    model: String,
    /// whether the response is `log[y]` (Nelson)
    log_response: bool,
    /// the value of `pi` where the file defines it (Roszman1), else pi to f64 precision
    pi: f64,
    /// names of the predictors, in the data's column order after `y`
    predictors: Vec<String>,
    starts: [Vec<f64>; 2],
    certified: Vec<f64>,
    /// the parameter count the header declares (`N Parameters`)
    declared: usize,
    /// the certified residual sum of squares
    rss: f64,
    /// rows of `y, predictors...`
    data: Vec<Vec<f64>>,
}

fn number(s: &str, file: &str, line: usize) -> f64 {
    s.parse()
        .unwrap_or_else(|_| panic!("{file}:{line}: `{s}` is not a number"))
}

/// `(a, b)` of a header line `... (lines a to b)`.
fn line_range(text: &str, what: &str) -> (usize, usize) {
    let l = text
        .lines()
        .find(|l| l.trim_start().starts_with(what) && l.contains("(lines"))
        .unwrap_or_else(|| panic!("no `{what} (lines a to b)` line"));
    let inner = &l[l.find("(lines").unwrap() + 6..l.rfind(')').unwrap()];
    let mut w = inner.split_whitespace();
    let a = w.next().unwrap().parse().unwrap();
    assert_eq!(w.next(), Some("to"), "{l}");
    (a, w.next().unwrap().parse().unwrap())
}

/// Read a NIST StRD `.dat` file: the model (from the line after `N Parameters` to the
/// starting values' heading), the parameter lines `bj = start1 start2 certified sd`, and
/// the data lines the header names, their columns named by the line before them.
fn read_nist(path: &Path) -> Nist {
    let text = std::fs::read_to_string(path).unwrap();
    let file = path.file_name().unwrap().to_string_lossy().to_string();
    let lines: Vec<&str> = text.lines().collect();
    let params_at = lines
        .iter()
        .position(|l| l.contains("Parameters (b"))
        .unwrap_or_else(|| panic!("{file}: no `Parameters (b..)` line"));
    let declared = number(
        lines[params_at].split_whitespace().next().unwrap_or(""),
        &file,
        params_at + 1,
    ) as usize;
    let rss_line = lines
        .iter()
        .position(|l| l.starts_with("Residual Sum of Squares:"))
        .unwrap_or_else(|| panic!("{file}: no residual sum of squares"));
    let rss = number(
        lines[rss_line].split(':').nth(1).unwrap().trim(),
        &file,
        rss_line + 1,
    );
    let mut model = String::new();
    let mut pi = std::f64::consts::PI;
    let mut i = params_at + 1;
    while !lines[i].to_ascii_lowercase().contains("starting values") {
        let l = lines[i].trim();
        if let Some(v) = l.strip_prefix("pi =") {
            pi = number(v.trim(), &file, i + 1);
        } else if !l.is_empty() {
            model.push_str(l);
            model.push(' ');
        }
        i += 1;
    }
    let (lhs, rhs) = model
        .split_once('=')
        .unwrap_or_else(|| panic!("{file}: model `{model}` has no `=`"));
    let rhs = rhs.trim_end();
    let rhs = rhs
        .strip_suffix('e')
        .and_then(|r| r.trim_end().strip_suffix('+'))
        .unwrap_or_else(|| panic!("{file}: model `{rhs}` does not end in `+ e`"));
    let log_response = match lhs.trim() {
        "y" => false,
        "log[y]" => true,
        other => panic!("{file}: response `{other}`"),
    };
    let mut starts = [vec![], vec![]];
    let mut certified = vec![];
    for (n, l) in lines.iter().enumerate().skip(i) {
        let Some((b, rest)) = l.trim().split_once(" =") else {
            continue;
        };
        if b != format!("b{}", certified.len() + 1) {
            continue;
        }
        let v: Vec<f64> = rest
            .split_whitespace()
            .map(|s| number(s, &file, n + 1))
            .collect();
        assert_eq!(v.len(), 4, "{file}:{}: `{l}`", n + 1);
        starts[0].push(v[0]);
        starts[1].push(v[1]);
        certified.push(v[2]);
    }
    let (a, b) = line_range(&text, "Data");
    let names: Vec<String> = lines[a - 2]
        .trim()
        .strip_prefix("Data:")
        .unwrap_or_else(|| panic!("{file}:{}: no `Data:` names", a - 1))
        .split_whitespace()
        .map(str::to_string)
        .collect();
    assert_eq!(names[0], "y", "{file}: the response column");
    let data: Vec<Vec<f64>> = (a..=b)
        .map(|n| {
            let row: Vec<f64> = lines[n - 1]
                .split_whitespace()
                .map(|s| number(s, &file, n))
                .collect();
            assert_eq!(row.len(), names.len(), "{file}:{n}");
            row
        })
        .collect();
    Nist {
        name: file.trim_end_matches(".dat").to_string(),
        model: rhs.trim().to_string(),
        log_response,
        pi,
        predictors: names[1..].to_vec(),
        starts,
        certified,
        declared,
        rss,
        data,
    }
}

/// The language's variable each predictor is bound to: `x` (or `x1`) to `t`, `x2` to `d`.
const BOUND: [&str; 2] = ["t", "d"];

/// Replace every whole identifier of `text` that `map` names.
fn rename(text: &str, map: &[(&str, String)]) -> String {
    let mut out = String::new();
    let mut word = String::new();
    let flush = |word: &mut String, out: &mut String| {
        match map.iter().find(|(from, _)| *from == word.as_str()) {
            Some((_, to)) => out.push_str(to),
            None => out.push_str(word),
        }
        word.clear();
    };
    for c in text.chars() {
        // a digit continues a name (`b1`) but also a number (`0.5`): both are words here
        if c.is_alphanumeric() || c == '_' || (c == '.' && !word.is_empty()) {
            word.push(c);
        } else {
            flush(&mut word, &mut out);
            out.push(c);
        }
    }
    flush(&mut word, &mut out);
    out
}

/// NIST's model in the effect language, mechanically: `exp[..]` -> `exp(..)`, `**` ->
/// `^`, `arctan` -> `atan`, `pi` -> its value as a plain decimal, the predictors to
/// [`BOUND`]'s variables.
fn translate(p: &Nist) -> String {
    let text = p
        .model
        .replace("**", "^")
        .replace('[', "(")
        .replace(']', ")");
    let mut map = vec![("arctan", "atan".to_string()), ("pi", format!("{}", p.pi))];
    for (x, v) in p.predictors.iter().zip(BOUND) {
        map.push((x.as_str(), v.to_string()));
    }
    rename(&text, &map)
}

/// Where the language reads `-a^b` as `(-a)^b` (its parser before issue 25 item 2), the
/// one such spelling NIST uses, a minus before a bracket raised to a power (Gauss1-3's
/// `-(x-b4)**2`), written `-((x-b4)^2)` as NIST means it; otherwise the text unchanged.
fn as_nist_means(text: String) -> String {
    let minus_binds_first = Formula::compile("-t^2", &[])
        .unwrap()
        .eval(&at(&[2.0]), &[])
        > 0.0;
    if !minus_binds_first {
        return text;
    }
    let b: Vec<char> = text.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < b.len() {
        let prev = out.trim_end().chars().next_back();
        let unary = matches!(prev, None | Some('(' | ',' | '^' | '*' | '/'));
        if b[i] == '-' && unary && b.get(i + 1) == Some(&'(') {
            let mut depth = 0;
            let mut j = i + 1;
            while j < b.len() {
                depth += match b[j] {
                    '(' => 1,
                    ')' => -1,
                    _ => 0,
                };
                if depth == 0 {
                    break;
                }
                j += 1;
            }
            if b.get(j + 1) == Some(&'^') {
                // the exponent: a number or a name
                let mut e = j + 2;
                while e < b.len() && (b[e].is_alphanumeric() || b[e] == '.' || b[e] == '_') {
                    e += 1;
                }
                let group: String = b[i + 1..e].iter().collect();
                out.push_str(&format!("-({group})"));
                i = e;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

/// The variables of one sample with the predictors bound as [`BOUND`] says.
fn at(x: &[f64]) -> Vars {
    let mut v: Vars = [0.0; 7];
    for (value, name) in x.iter().zip(BOUND) {
        v[VARIABLES.iter().position(|n| *n == name).unwrap()] = *value;
    }
    v
}

/// NIST's log relative error of `b` against `c`, at most the 11 digits certified.
fn lre(b: f64, c: f64) -> f64 {
    if !b.is_finite() {
        return 0.0;
    }
    if b == c {
        return 11.0;
    }
    (-((b - c).abs() / c.abs()).log10()).clamp(0.0, 11.0)
}

/// One run: the worst parameter's LRE, the evaluations and why the solver stopped.
struct Run {
    lre: f64,
    /// the LRE of the residual sum of squares
    rss_lre: f64,
    params: Vec<f64>,
    evaluations: usize,
    termination: String,
}

fn run(p: &Nist, formula: &Formula, start: &[f64], solver: Solver) -> Run {
    let vars: Vec<Vars> = p.data.iter().map(|r| at(&r[1..])).collect();
    let y: Vec<f64> = p
        .data
        .iter()
        .map(|r| if p.log_response { r[0].ln() } else { r[0] })
        .collect();
    let problem = FormulaProblem::new(formula, p.certified.len(), &vars, &y).unwrap();
    let opts = SolveOptions {
        solver,
        polish: true,
        ..SolveOptions::default()
    };
    match solve(&problem, start, &opts) {
        Ok(fit) => Run {
            rss_lre: lre(fit.chi2, p.rss),
            params: fit.params.clone(),
            lre: fit
                .params
                .iter()
                .zip(&p.certified)
                .map(|(b, c)| lre(*b, *c))
                .fold(f64::INFINITY, f64::min),
            evaluations: fit.evaluations,
            termination: fit.termination,
        },
        Err(e) => Run {
            lre: 0.0,
            rss_lre: 0.0,
            params: vec![],
            evaluations: 0,
            termination: e.to_string(),
        },
    }
}

fn problems() -> Vec<Nist> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nist-strd");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "dat"))
        .collect();
    files.sort();
    files.iter().map(|f| read_nist(f)).collect()
}

#[test]
fn the_files_read_as_nist_describes_them() {
    let all = problems();
    assert_eq!(all.len(), 27);
    for p in &all {
        let k = p.certified.len();
        assert_eq!(
            k, p.declared,
            "{}: parameter lines against the header",
            p.name
        );
        assert!(p.rss > 0.0, "{}", p.name);
        assert!(p.starts.iter().all(|s| s.len() == k), "{}", p.name);
        assert!(p.data.len() > k, "{}", p.name);
    }
    let eckerle = all.iter().find(|p| p.name == "Eckerle4").unwrap();
    assert_eq!(
        translate(eckerle),
        "(b1/b2) * exp(-0.5*((t-b3)/b2)^2)",
        "the mechanical translation"
    );
}

/// `-0.5*y^2` is `(-0.5)*(y^2)` whichever way the language binds a unary minus: Eckerle4's
/// formula as translated gives the model's value at its certified parameters.
#[test]
fn eckerle4_as_translated_is_the_model() {
    let all = problems();
    let p = all.iter().find(|p| p.name == "Eckerle4").unwrap();
    let names: Vec<String> = (1..=3).map(|j| format!("b{j}")).collect();
    let f = Formula::compile(&translate(p), &names).unwrap();
    let b = &p.certified;
    for x in [430.0, 451.5, 470.0] {
        let want = (b[0] / b[1]) * (-0.5 * ((x - b[2]) / b[1]).powi(2)).exp();
        let got = f.eval(&at(&[x]), b);
        assert!(
            (got - want).abs() <= 1e-15 * want.abs().max(1e-300),
            "{x}: {got} vs {want}"
        );
    }
}

/// The runs not yet at 4 digits: none (issue 25's target). MGH10 from NIST's first start
/// was one until the restart became MINPACK's `lmder` trust region (`fit/lm/trust.rs`):
/// the free steps slide down the valley `b1 exp(b2 / (x + b3))` with `b1 -> 0`,
/// `b2, b3 -> inf` and lose patience, and the restart climbs out of it. A run listed
/// here would be excused the 4 digits; the test fails when a listed one reaches them.
const SHORT_OF_4: &[(&str, usize)] = &[];

#[test]
fn the_solver_meets_the_nist_reference_suite() {
    let mut table = vec![];
    let (mut lm4, mut lm6, mut mp4, mut mp6) = (0, 0, 0, 0);
    for p in problems() {
        let names: Vec<String> = (1..=p.certified.len()).map(|j| format!("b{j}")).collect();
        let text = as_nist_means(translate(&p));
        let formula =
            Formula::compile(&text, &names).unwrap_or_else(|e| panic!("{}: {text}: {e:?}", p.name));
        for (s, start) in p.starts.iter().enumerate() {
            let lm = run(&p, &formula, start, Solver::Lm);
            let mp = run(&p, &formula, start, Solver::Minpack);
            lm4 += usize::from(lm.lre >= 4.0);
            lm6 += usize::from(lm.lre >= 6.0);
            mp4 += usize::from(mp.lre >= 4.0);
            mp6 += usize::from(mp.lre >= 6.0);
            table.push((p.name.clone(), s + 1, lm, mp));
        }
    }
    println!(
        "{:<9} {:>5} {:>6} {:>6} {:>6} {:<38} {:>7} {:>6}",
        "problem", "start", "LRE", "RSS", "evals", "lm stopped", "MINPACK", "evals"
    );
    for (name, s, lm, mp) in &table {
        println!(
            "{name:<9} {s:>5} {:>6.2} {:>6.2} {:>6} {:<38} {:>7.2} {:>6}",
            lm.lre, lm.rss_lre, lm.evaluations, lm.termination, mp.lre, mp.evaluations
        );
        if lm.lre < 6.0 {
            println!("          at {:?}", lm.params);
        }
    }
    println!("lm: {lm4}/54 reach 4 digits, {lm6}/54 reach 6; MINPACK {mp4}/54 and {mp6}/54");
    let short: Vec<String> = table
        .iter()
        .filter(|(n, s, lm, _)| lm.lre < 4.0 && !SHORT_OF_4.contains(&(n.as_str(), *s)))
        .map(|(n, s, lm, _)| format!("{n} from start {s}: {:.2} ({})", lm.lre, lm.termination))
        .collect();
    assert!(
        short.is_empty(),
        "runs short of 4 digits:\n{}",
        short.join("\n")
    );
    assert_eq!(lm4, 54, "every run at 4 digits");
    assert!(lm6 >= 50, "only {lm6} of 54 runs reach 6 digits");
    let reached: Vec<_> = table
        .iter()
        .filter(|(n, s, lm, _)| lm.lre >= 4.0 && SHORT_OF_4.contains(&(n.as_str(), *s)))
        .map(|(n, s, _, _)| format!("{n} from start {s}"))
        .collect();
    assert!(
        reached.is_empty(),
        "now reach 4 digits, take them off SHORT_OF_4: {reached:?}"
    );
}
