//! The user effects ([`super::user`]) in the MATLAB and Python exports: the parameters
//! (MATLAB `P.u_<effect>_<param>`, Python `<KIND>_U_<effect>_<param>`), each effect's
//! force and pressure terms as functions of the SI variables of [`ARGS`], and their sums.
//! MATLAB's functions are scalar local functions behind `each_` handles, written with
//! elementwise operators; Python's take every backend (`math`, `numpy`, `casadi`), with
//! `sgn` the export's `tanh(x / w)`, `w = width / 1e-3` in the formula's units (mm/s for
//! `sgn(v)`; `width = 0` the exact sign). An effect's states are more arguments after
//! [`ARGS`], its states' rates and starts more functions ([`super::user_states`]).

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

/// [`ARGS`] and then `states`.
pub(super) fn with_states(states: &[String]) -> Vec<String> {
    (ARGS.iter().map(|a| a.to_string()))
        .chain(states.iter().cloned())
        .collect()
}

/// The MATLAB handle `m.<name>` of the local function `<name>_(P, args...)`, elementwise.
pub(super) fn matlab_handle(name: &str, args: &[String]) -> String {
    let xs: Vec<String> = (1..=args.len()).map(|i| format!("x{i}")).collect();
    let (args, xs) = (args.join(", "), xs.join(", "));
    format!("m.{name} = @({args}) each_(@({xs}) {name}_(P, {xs}), {args});\n")
}

/// The MATLAB handles of the terms: `m.user_force`, `m.user_pressure` and each effect's,
/// and of the states' rates and starts.
pub fn matlab_handles(u: &UserTerms) -> String {
    let all: Vec<String> = u.state_args().into_iter().map(|(a, _)| a).collect();
    let mut h = matlab_handle("user_force", &with_states(&all))
        + &matlab_handle("user_pressure", &with_states(&all));
    for t in &u.terms {
        let args = with_states(&t.state_args());
        h += &matlab_handle(&format!("user_{}_force", t.ident), &args);
        h += &matlab_handle(&format!("user_{}_pressure", t.ident), &args);
        h += &super::user_states::matlab_handles(t);
    }
    let list: Vec<String> = u.terms.iter().map(|t| format!("'{}'", t.ident)).collect();
    h += &format!("m.user_effects = {{{}}};\n", list.join(", "));
    if u.has_states() {
        let list: Vec<String> = all.iter().map(|a| format!("'{a}'")).collect();
        h += &format!("m.user_states = {{{}}};\n", list.join(", "));
    }
    h
}

/// The MATLAB usage lines of the terms.
pub const MATLAB_USAGE: &str =
    "y = m.user_force(d, d_dot, p_chamber_gauge, p_tank_gauge, t, stroke, area)   the user effects' force terms, N\n\
     y = m.user_pressure(...)   their tank-pressure terms, Pa; m.user_<effect>_force, _pressure each one's";

/// The MATLAB local functions of the terms, the states' rates and starts, the terms'
/// sums and `real_`.
pub fn matlab_locals(u: &UserTerms) -> Result<String> {
    let mut out = String::from(
        "\nfunction y = real_(z)\n% a real value, NaN where MATLAB's is complex (the library's double is NaN there)\ny = real(z);\ny(imag(z) ~= 0) = NaN;\nend\n",
    );
    for t in &u.terms {
        let sig = format!("(P, {})", with_states(&t.state_args()).join(", "));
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
        out += &super::user_states::matlab_locals(t)?;
    }
    let all: Vec<String> = u.state_args().into_iter().map(|(a, _)| a).collect();
    let sig = format!("(P, {})", with_states(&all).join(", "));
    for what in ["force", "pressure"] {
        let sum: Vec<String> = u
            .terms
            .iter()
            .map(|t| {
                let own = t.states.iter().map(|s| format!("s_{}_{}", t.ident, s.name));
                let call = format!("(P, {})", with_states(&own.collect::<Vec<_>>()).join(", "));
                format!("user_{}_{what}_{call}", t.ident)
            })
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
pub(super) fn locals(used: &[usize], indent: &str, end: &str, div: &str) -> Result<String> {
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
    let force_states = u.force_states();
    let mut args = vec!["d", "d_dot", "p"];
    args.extend(&extra);
    args.extend(force_states.iter().map(|a| a.as_str()));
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
    // the states a force term reads are the force's last arguments; the others' are 0
    let fs_sig: String = force_states.iter().map(|a| format!(", {a}")).collect();
    let fs_pass: String = (0..force_states.len())
        .map(|j| format!(", {}", xs[3 + extra.len() + j]))
        .collect();
    let st_call: String = (u.state_args().into_iter())
        .map(|(a, read)| if read { format!(", {a}") } else { ", 0".into() })
        .collect();
    let local = local
        .replacen(
            "(P, d, d_dot, p, t, stroke)",
            &format!("(P, d, d_dot, p, t, stroke{fs_sig})"),
            1,
        )
        .replacen("area_(P, d));", &format!("area_(P, d){st_call});"), 1)
        .replacen("P.area);", &format!("P.area{st_call});"), 1);
    let handle = format!(
        "m.{name} = @({}) each_(@({}) user_model_force_(P, x1, x2, x3, {}, {}{fs_pass}), {});\n",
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
    let usage = if u.has_states() {
        format!("{usage}\n{}", super::user_states::matlab_usage())
    } else {
        usage
    };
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
    let mut out =
        format!("# --- user effects of the {kind} model (written from the parsed formulas) ---\n");
    for t in &u.terms {
        let sig = python_sig(&t.state_args());
        for (what, node, unit) in [("force", &t.force, "N"), ("pressure", &t.pressure, "Pa")] {
            out += &python_term(t, kind, &prefix, &sig, what, node.as_ref(), unit)?;
        }
        out += &super::user_states::python_functions(t, kind, &prefix)?;
    }
    let all: Vec<String> = u.state_args().into_iter().map(|(a, _)| a).collect();
    let sig = python_sig(&all);
    for (what, unit) in [("force", "N"), ("pressure", "Pa")] {
        let sum: Vec<String> = u
            .terms
            .iter()
            .map(|t| {
                let own = t.states.iter().map(|s| format!("s_{}_{}", t.ident, s.name));
                let args = with_states(&own.collect::<Vec<_>>()).join(", ");
                format!(
                    "{kind}_user_{}_{what}({args}, width=width, backend=backend)",
                    t.ident
                )
            })
            .collect();
        out += &format!(
            "\n\ndef {kind}_user_{what}{sig}:\n    \"\"\"The user effects' {what} terms, summed, {unit}.\"\"\"\n    return ({})\n",
            sum.join("\n            + ")
        );
    }
    Ok(out)
}

/// A Python function's parameters: [`ARGS`], `states`, and the keywords `width` and
/// `backend`.
pub(super) fn python_sig(states: &[String]) -> String {
    format!(
        "({}, *, width=SPEED_WIDTH, backend=\"math\")",
        with_states(states).join(", ")
    )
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
    let out = format!(
        "\n\ndef {kind}_user_{}_{what}{sig}:\n    \"\"\"User effect {}: its {what} term, {unit} (SI arguments; the formula reads mm, mm/s,\n    kPa, s, mm^2), written from the parsed formula.\"\"\"\n",
        t.ident, t.ident
    );
    let scale = (what == "pressure").then_some(KPA);
    Ok(out + &python_body(t, prefix, node, scale)?)
}

/// The body of a Python function of [`ARGS`] (and states): `node`'s value times `scale`,
/// or 0 (`node` none).
pub(super) fn python_body(
    t: &Term,
    prefix: &str,
    node: Option<&crate::effect_file::syntax::Node>,
    scale: Option<f64>,
) -> Result<String> {
    let Some(n) = node else {
        return Ok("    return 0.0 * d\n".into());
    };
    let mut out = String::new();
    let (code, used) = t.code(n, Lang::Python, prefix)?;
    out += "    o, u, w = _ops(backend), _user_ops(backend), width / 1e-3\n";
    for &i in &used {
        let (a, div) = FROM_SI[i];
        let arg = match ARGS[a] {
            x @ ("t" | "stroke") => format!("_user_arg({x}, \"{x}\")"),
            x => x.to_string(),
        };
        out += &match div {
            Some(x) => format!("    {} = {arg} / {}\n", LOCALS[i], num(x)?),
            None => format!("    {} = {arg}\n", LOCALS[i]),
        };
    }
    let ret = match scale {
        Some(k) => format!("{code} * {}", num(k)?),
        None => code,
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
    if u.has_states() {
        d += &super::user_states::python_doc(u, kind);
    }
    d
}
