//! The user effects of a transient model in the exports (issue 25, item 8).
//!
//! A user effect whose kinds hold `transient` adds its force term to the force the valve
//! step gives, as the transient fit models each log's reading
//! ([`crate::fit::transient`], load-cell offset and lag aside, which the exports leave
//! out):
//!
//! ```text
//! F(t) = F_scale delta(t) + T(x(t), u)
//! ```
//!
//! `delta` the exported step evaluator's output, `F_scale` the force the step settles to
//! (`F_static(d)` of an actuator model, or a log's plateau less the terms' mean there),
//! and `T` the effects' force terms ([`super::user`]) in the variables a valve step gives
//! ([`vars::TRANSIENT`]): the held displacement `d`, `v = 0` (the tester holds the
//! actuator), the tank's gauge pressure before the step `P_t`, the log's time `t` and the
//! piston area `A`. The exported force takes `delta`, `F_scale` and `p_t0_gauge`, then
//! `d`, `t` and `area` where a force term uses them (Python: keywords), and passes `P_c`
//! and `stroke`, which a transient log does not give, as 0.
//!
//! Refused, naming the effect and what to do: a `pressure` term (the transient scores
//! the force only), a state (transient fits take none), and a force term that uses `P_c`
//! or `stroke`: the effect file refuses each for a transient effect, so only an edited
//! model file holds one.
//!
//! [`vars::TRANSIENT`]: crate::effect_file::vars::TRANSIENT

use super::user::UserTerms;
use super::user_script::{matlab_handles, matlab_locals, matlab_params, MATLAB_USAGE};
use super::Source;
use crate::dataset::Kind;
use crate::effect_file::vars;
use crate::{Error, Result};

/// The variables of a transient force term that are arguments of the exported force
/// beyond `delta`, `f_scale` and `p_t0_gauge` (`P_t`), in order: the formula's name and
/// the argument's.
const EXTRA: [(&str, &str); 3] = [("d", "d"), ("t", "t"), ("A", "area")];

/// Refuse the user effects of a transient model that the transient does not evaluate:
/// a `pressure` term, a state, a force term in `P_c` or `stroke`. `path` names the model
/// file.
pub fn check(u: &UserTerms, path: &str) -> Result<()> {
    let err = |message: String| Error::ModelFile {
        path: path.into(),
        message,
    };
    for t in &u.terms {
        let e = &t.ident;
        if t.pressure.is_some() {
            return Err(err(format!("the transient model's user effect `{e}` has a pressure term, which the transient does not evaluate (it models the force only); refit the transient without it, or give the effect a force term only")));
        }
        if !t.states.is_empty() {
            return Err(err(format!("the transient model's user effect `{e}` has states, which transient fits take none of; refit the transient without it, or drop the effect's states")));
        }
        if let Some(var) = vars::unavailable(Kind::Transient, |v| t.force_uses(v)) {
            return Err(err(format!("the transient model's user effect `{e}` uses the variable `{var}`, which a transient log does not give (it gives d, v = 0, P_t, t and A); refit the transient with the term written without `{var}`")));
        }
    }
    Ok(())
}

/// The arguments of the exported force after `delta, f_scale, p_t0_gauge`: `d`, `t`,
/// `area`, those a force term uses.
pub fn extra_args(u: &UserTerms) -> Vec<&'static str> {
    (EXTRA.iter())
        .filter(|(var, _)| u.force_uses(var))
        .map(|(_, arg)| *arg)
        .collect()
}

/// The seven arguments of the user terms' sum (`user::ARGS`) from the exported force's:
/// `d`, `d_dot = 0`, `p_chamber_gauge = 0`, `p_tank_gauge = p_t0_gauge`, `t`, `stroke =
/// 0`, `area`, with `zero` for an argument the force does not take; `arg` writes one
/// that it takes.
fn term_args(u: &UserTerms, zero: &str, arg: &dyn Fn(&str) -> String) -> String {
    let extra = extra_args(u);
    let given = |a: &str| {
        if extra.contains(&a) {
            arg(a)
        } else {
            zero.to_string()
        }
    };
    [
        given("d"),
        zero.into(),
        zero.into(),
        "p_t0_gauge".into(),
        given("t"),
        zero.into(),
        given("area"),
    ]
    .join(", ")
}

/// The API text of the C and MATLAB exports on the transient's user effects.
pub const DOC: &str = "User effects: each effect's force term is a function of
(d, d_dot, p_chamber_gauge, p_tank_gauge, t, stroke, area) in SI (m, m/s, Pa gauge, Pa gauge,
s, the stroke's index, m^2), written from the parsed formula (which reads mm, mm/s, kPa, s,
mm^2), N; the pressure term is 0 (the transient models the force only). The transient's
force adds them to the step's as sysid's transient fit models a log's reading:
F = f_scale delta + user_force(d, 0, 0, p_t0_gauge, t, 0, area), with f_scale the force the
step settles to (F_static(d) of an actuator model; for a plateau-normalised fit the log's
plateau less the terms' mean over the last 15 % of its rows after the valve edge), d the
held displacement, v = 0, t the log's time (s, the clock the fit read, not the time since
the valve command) and area the piston area; it takes d, t and area only where a force term
uses them.";

/// The C declaration (header) and definition (source) of the transient's force with the
/// user terms, `$STEM_force(delta, f_scale, p_t0_gauge[, d][, t][, area])`.
pub fn c_force(u: &UserTerms) -> (String, String) {
    let extra = extra_args(u);
    let sig: String = extra.iter().map(|a| format!(", $REAL {a}")).collect();
    let decl = format!("/** f_scale delta + the user effects' force terms at (d, v = 0, P_t = p_t0_gauge, t, A = area), N:\n    the force the transient fit models (delta from $STEM_step, f_scale N; takes{}) */\n$REAL $STEM_force($REAL delta, $REAL f_scale, $REAL p_t0_gauge{sig});\n", if extra.is_empty() { " no more".to_string() } else { format!(" {}", extra.join(", ")) });
    let def = format!(
        "/* the step's force f_scale delta and the user effects' force terms, as sysid's transient\n   fit models a log's reading: d held, v = 0, P_t the tank's gauge pressure before the\n   step, P_c and stroke not given (0) */\n$REAL $STEM_force($REAL delta, $REAL f_scale, $REAL p_t0_gauge{sig})\n{{\n    return f_scale * delta\n        + $STEM_user_force({});\n}}\n",
        term_args(u, "L_(0.0)", &|a| a.to_string())
    );
    (decl, def)
}

/// A MATLAB model file's parts: its parameters `(field of P, value)`, the handles, the
/// local functions and the usage lines.
pub type MatlabModel = (Vec<(String, f64)>, String, String, String);

/// The MATLAB parts of a transient model with user effects: its parameters and the
/// effects', its handles with `m.force(delta, f_scale, p_t0_gauge[, d][, t][, area])`
/// and the terms' own, the local functions, and the usage lines.
pub fn matlab_model(
    s: &Source,
    params: Vec<(&'static str, f64)>,
    handles: &str,
    body: &str,
    usage: &str,
) -> Result<MatlabModel> {
    let u = &s.user;
    let extra = extra_args(u);
    let mut args = vec!["delta", "f_scale", "p"];
    args.extend(&extra);
    let xs: Vec<String> = (1..=args.len()).map(|i| format!("x{i}")).collect();
    let handle = format!(
        "m.force = @({}) each_(@({}) tr_force_(P, {}), {});\n",
        args.join(", "),
        xs.join(", "),
        xs.join(", "),
        args.join(", ")
    );
    let local = format!(
        "\nfunction F = tr_force_(P, delta, f_scale, p_t0_gauge{})\n% the step's force f_scale delta and the user effects' force terms: d held, v = 0,\n% P_t the tank's gauge pressure before the step, P_c and stroke not given (0)\nF = f_scale * delta + user_force_(P, {});\nend\n",
        extra.iter().map(|a| format!(", {a}")).collect::<String>(),
        term_args(u, "0", &|a| a.to_string())
    );
    let mut all: Vec<(String, f64)> = (params.into_iter())
        .map(|(n, v)| (n.to_string(), v))
        .collect();
    all.extend(matlab_params(u));
    let usage = format!(
        "{usage}\nF = m.force(delta, f_scale, p_t0_gauge{})   f_scale delta + the user effects' force terms, N\n{MATLAB_USAGE}",
        extra.iter().map(|a| format!(", {a}")).collect::<String>()
    );
    let body = format!("{body}{local}{}", matlab_locals(u)?);
    Ok((
        all,
        format!("{handles}{handle}{}", matlab_handles(u)),
        body,
        usage,
    ))
}

/// The Python `transient_force(delta, f_scale, p_t0_gauge, *, d=None, t=None, area=None)`:
/// the step's force and the user terms (`transient_user_force`); a keyword a term uses
/// must be given.
pub fn python_force(u: &UserTerms) -> String {
    let call = term_args(u, "0.0", &|a| format!("_user_arg({a}, \"{a}\")"));
    format!(
        r#"def transient_force(delta, f_scale, p_t0_gauge, *, d=None, t=None, area=None,
                    width=SPEED_WIDTH, backend="math"):
    """The step's force f_scale * delta and the user effects' force terms
    (transient_user_force), N, as sysid's transient fit models a log's reading: d the
    held displacement (m), v = 0, P_t = p_t0_gauge (Pa gauge, before the step), t the
    log's time (s), A = area (m^2); P_c and stroke are not given (0). d, t and area are
    needed where a term uses them ({})."""
    return (f_scale * delta
            + transient_user_force({call},
                                   width=width, backend=backend))
"#,
        match extra_args(u).join(", ") {
            a if a.is_empty() => "here none".to_string(),
            a => format!("here {a}"),
        }
    )
}

/// The module's docstring line of the transient's force with the user terms.
pub fn python_doc() -> &'static str {
    "  transient_force(delta, f_scale, p_t0_gauge, *, d, t, area)  f_scale delta + user force terms, N\n"
}
