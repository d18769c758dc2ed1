//! The user effects ([`super::user`]) in the MATLAB and Python exports: the parameters
//! (MATLAB `P.u_<effect>_<param>`, Python `<KIND>_U_<effect>_<param>`), each effect's
//! force and pressure terms as functions of the SI variables of [`ARGS`], and their sums.
//! MATLAB's functions are scalar local functions behind `each_` handles, written with
//! elementwise operators; Python's take every backend (`math`, `numpy`, `casadi`), with
//! `sgn` the export's `tanh(x / w)`, `w = width / 1e-3` in the formula's units (mm/s for
//! `sgn(v)`; `width = 0` the exact sign).

use super::formula::Lang;
use super::num;
use super::user::{Term, UserTerms, ARGS, FROM_SI, LOCALS};
use super::{Evaluator, Source};
use crate::units::KPA;
use crate::Result;

/// The MATLAB parameters of the user effects: `(field, value)` of `P`.
pub fn matlab_params(u: &UserTerms) -> Vec<(String, f64)> {
    u.terms
        .iter()
        .flat_map(|t| {
            t.params
                .iter()
                .map(|(p, v)| (format!("u_{}_{p}", t.ident), *v))
        })
        .collect()
}

/// The MATLAB handles of the terms: `m.user_force`, `m.user_pressure` and each effect's.
pub fn matlab_handles(u: &UserTerms) -> String {
    let args = ARGS.join(", ");
    let xs = "x1, x2, x3, x4, x5, x6, x7";
    let handle =
        |name: &str| format!("m.{name} = @({args}) each_(@({xs}) {name}_(P, {xs}), {args});\n");
    let mut h = handle("user_force") + &handle("user_pressure");
    for t in &u.terms {
        h += &handle(&format!("user_{}_force", t.ident));
        h += &handle(&format!("user_{}_pressure", t.ident));
    }
    let list: Vec<String> = u.terms.iter().map(|t| format!("'{}'", t.ident)).collect();
    h + &format!("m.user_effects = {{{}}};\n", list.join(", "))
}

/// The MATLAB usage lines of the terms.
pub const MATLAB_USAGE: &str =
    "y = m.user_force(d, d_dot, p_chamber_gauge, p_tank_gauge, t, stroke, area)   the user effects' force terms, N\n\
     y = m.user_pressure(...)   their tank-pressure terms, Pa; m.user_<effect>_force, _pressure each one's";

/// The MATLAB local functions of the terms, their sums and `real_`.
pub fn matlab_locals(u: &UserTerms) -> Result<String> {
    let sig = format!("(P, {})", ARGS.join(", "));
    let mut out = String::from(
        "\nfunction y = real_(z)\n% a real value, NaN where MATLAB's is complex (the library's double is NaN there)\ny = real(z);\ny(imag(z) ~= 0) = NaN;\nend\n",
    );
    for t in &u.terms {
        for (what, node, unit) in [("force", &t.force, "N"), ("pressure", &t.pressure, "Pa")] {
            out += &format!(
                "\nfunction y = user_{}_{what}_{sig}\n% user effect {}: its {what} term, {unit}, written from the parsed formula\n",
                t.ident, t.ident
            );
            match node {
                Some(n) => {
                    let (code, used) = t.code(n, Lang::Matlab, "")?;
                    out += &locals(&used, "", ";", " ./ ")?;
                    out += &match what {
                        "pressure" => format!("y = {code} .* {};\nend\n", num(KPA)?),
                        _ => format!("y = {code};\nend\n"),
                    };
                }
                None => out += "y = 0;\nend\n",
            }
        }
    }
    for what in ["force", "pressure"] {
        let call = format!("(P, {})", ARGS.join(", "));
        let sum: Vec<String> = u
            .terms
            .iter()
            .map(|t| format!("user_{}_{what}_{call}", t.ident))
            .collect();
        out += &format!(
            "\nfunction y = user_{what}_{sig}\ny = {};\nend\n",
            sum.join(" ...\n  + ")
        );
    }
    Ok(out)
}

/// The lines that compute the formula's variables `used` from the SI arguments:
/// `indent`, `NAME = ARG / SCALE` and `end` after each (`;` in MATLAB).
fn locals(used: &[usize], indent: &str, end: &str, div: &str) -> Result<String> {
    let mut out = String::new();
    for &i in used {
        let (a, scale) = FROM_SI[i];
        out += &match scale {
            Some(x) => format!("{indent}{} = {}{div}{}{end}\n", LOCALS[i], ARGS[a], num(x)?),
            None => format!("{indent}{} = {}{end}\n", LOCALS[i], ARGS[a]),
        };
    }
    Ok(out)
}

/// The MATLAB parts of a model with user effects: its parameters and the effects', the model's
/// force with the effects' force terms added where it is computed (the pump's `m.force`,
/// the actuator's `m.force_with_user`), and the terms' own handles
/// ([`super::user_script`]).
pub fn matlab_model(
    s: &Source,
    params: Vec<(&'static str, f64)>,
    handles: &str,
    body: &str,
    usage: &str,
) -> Result<(Vec<(String, f64)>, String, String, String)> {
    let u = &s.user;
    let pump = matches!(s.model, Evaluator::Pump(_));
    let extra = super::user::extra_args(u, pump);
    let mut args = vec!["d", "d_dot", "p"];
    args.extend(&extra);
    let xs: Vec<String> = (1..=args.len()).map(|i| format!("x{i}")).collect();
    let pass = |a: &str| {
        extra
            .iter()
            .position(|e| *e == a)
            .map_or("0".to_string(), |i| xs[3 + i].clone())
    };
    let (name, local) = if pump {
        ("force", "\nfunction F = user_model_force_(P, d, d_dot, p, t, stroke)\n% the catalogue model's force and the user effects' force terms, P_c the chamber's\n% gauge pressure compressing or at rest and 0 extending\npc = 0;\nif d_dot <= 0, pc = chamber_(P, d, p) - P.p0; end\nF = boyle_force_(P, d, d_dot, p) + user_force_(P, d, d_dot, pc, p, t, stroke, area_(P, d));\nend\n")
    } else {
        ("force_with_user", "\nfunction F = user_model_force_(P, d, d_dot, p, t, stroke)\n% F_static and the user effects' force terms, P_c = P_t the actuator's gauge pressure\npc = act_pressure_(P, d, P.p0 + p) - P.p0;\nF = act_force_(P, d, p) + user_force_(P, d, d_dot, pc, pc, t, stroke, P.area);\nend\n")
    };
    let handle = format!(
        "m.{name} = @({}) each_(@({}) user_model_force_(P, x1, x2, x3, {}, {}), {});\n",
        args.join(", "),
        xs.join(", "),
        pass("t"),
        pass("stroke"),
        args.join(", ")
    );
    let handles = if pump {
        let old =
            "m.force = @(d, d_dot, p) each_(@(a, b, c) boyle_force_(P, a, b, c), d, d_dot, p);\n";
        handles.replacen(old, &handle, 1)
    } else {
        format!("{handles}{handle}")
    };
    let mut all: Vec<(String, f64)> = params
        .into_iter()
        .map(|(n, v)| (n.to_string(), v))
        .collect();
    all.extend(matlab_params(u));
    // the pump's force now takes the user terms (and maybe more arguments): its new line below
    let usage: Vec<&str> = usage
        .lines()
        .filter(|l| !(pump && l.starts_with("F = m.force(")))
        .collect();
    let usage = format!(
        "{}\nF = m.{name}({})   with the user effects' force terms, N (dforce_dd: without)\n{MATLAB_USAGE}",
        usage.join("\n"),
        args.join(", ").replace(", p", if pump { ", p_tank_gauge" } else { ", p_t0_gauge" })
    );
    let body = format!("{body}{local}{}", matlab_locals(u)?);
    Ok((all, handles + &matlab_handles(u), body, usage))
}

/// The Python constants of the user effects: `(name, value, what)`, `kind` `PUMP` or
/// `ACTUATOR`.
pub fn python_consts(u: &UserTerms, kind: &str) -> Vec<(String, f64, String)> {
    u.terms
        .iter()
        .flat_map(|t| {
            t.params.iter().map(move |(p, v)| {
                (
                    t.param_code(p, Lang::Python, kind)
                        .expect("its own parameter"),
                    *v,
                    format!(
                        "user effect {}, parameter {p} (the formula's units)",
                        t.ident
                    ),
                )
            })
        })
        .collect()
}

/// The Python functions of the terms of a `kind` (`pump`, `actuator`) model:
/// `<kind>_user_<effect>_force`, `_pressure`, and the sums `<kind>_user_force`,
/// `<kind>_user_pressure`.
pub fn python_functions(u: &UserTerms, kind: &str) -> Result<String> {
    let prefix = kind.to_ascii_uppercase();
    let sig = format!(
        "({}, *, width=SPEED_WIDTH, backend=\"math\")",
        ARGS.join(", ")
    );
    let mut out =
        format!("# --- user effects of the {kind} model (written from the parsed formulas) ---\n");
    for t in &u.terms {
        for (what, node, unit) in [("force", &t.force, "N"), ("pressure", &t.pressure, "Pa")] {
            out += &python_term(t, kind, &prefix, &sig, what, node.as_ref(), unit)?;
        }
    }
    for (what, unit) in [("force", "N"), ("pressure", "Pa")] {
        let call = format!("({}, width=width, backend=backend)", ARGS.join(", "));
        let sum: Vec<String> = u
            .terms
            .iter()
            .map(|t| format!("{kind}_user_{}_{what}{call}", t.ident))
            .collect();
        out += &format!(
            "\n\ndef {kind}_user_{what}{sig}:\n    \"\"\"The user effects' {what} terms, summed, {unit}.\"\"\"\n    return ({})\n",
            sum.join("\n            + ")
        );
    }
    Ok(out)
}

fn python_term(
    t: &Term,
    kind: &str,
    prefix: &str,
    sig: &str,
    what: &str,
    node: Option<&crate::effect_file::syntax::Node>,
    unit: &str,
) -> Result<String> {
    let mut out = format!(
        "\n\ndef {kind}_user_{}_{what}{sig}:\n    \"\"\"User effect {}: its {what} term, {unit} (SI arguments; the formula reads mm, mm/s,\n    kPa, s, mm^2), written from the parsed formula.\"\"\"\n",
        t.ident, t.ident
    );
    let Some(n) = node else {
        return Ok(out + "    return 0.0 * d\n");
    };
    let (code, used) = t.code(n, Lang::Python, prefix)?;
    out += "    o, u, w = _ops(backend), _user_ops(backend), width / 1e-3\n";
    for &i in &used {
        let (a, scale) = FROM_SI[i];
        let arg = match ARGS[a] {
            x @ ("t" | "stroke") => format!("_user_arg({x}, \"{x}\")"),
            x => x.to_string(),
        };
        out += &match scale {
            Some(x) => format!("    {} = {arg} / {}\n", LOCALS[i], num(x)?),
            None => format!("    {} = {arg}\n", LOCALS[i]),
        };
    }
    let ret = match what {
        "pressure" => format!("{code} * {}", num(KPA)?),
        _ => code,
    };
    Ok(out + &format!("    return {ret}\n"))
}

/// The module's docstring lines of a kind's user functions.
pub fn python_doc(u: &UserTerms, kind: &str) -> String {
    let mut d = format!(
        "  {kind}_user_force(d, d_dot, p_chamber_gauge, p_tank_gauge, t, stroke, area)  user effects' force terms, N\n\
         \x20 {kind}_user_pressure(...)  their tank-pressure terms, Pa\n"
    );
    for t in &u.terms {
        d += &format!(
            "  {kind}_user_{}_force(...), {kind}_user_{}_pressure(...)\n",
            t.ident, t.ident
        );
    }
    d
}
