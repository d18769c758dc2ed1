//! The first-order states of user effects (issue 25, item 5) in the exports (item 8).
//!
//! A state `s` of effect `e` declares `ds/dt = rate(x, u, s)` and `s(t_0) = start(x_0,
//! u)` ([`crate::effect_file::UserState`]), `x` the formula's variables, `u` the
//! effect's parameters. Every export keeps no state of its own: the caller holds each
//! state's value, in the formula's own units, and passes it as one more argument, after
//! the SI arguments of [`ARGS`], of the effect's term functions and of its states' rate
//! functions, named `s_<state>` (the sums of the terms and the model's force take every
//! effect's states, named `s_<effect>_<state>`, in the effects' order and each effect's).
//! Each state becomes two more functions of the SI arguments, written from its parsed
//! trees as the terms are ([`super::formula`]):
//!
//! ```text
//! user_<effect>_<state>_rate(ARGS, s_<state>...)  = ds/dt, per second
//! user_<effect>_<state>_start(ARGS)               = s at a log's first sample
//! ```
//!
//! How to integrate them is said in every export ([`INTEGRATION`]): the library's fits
//! step a rate `r = a + b s` exactly over each sample step
//! ([`crate::fit::user_states`]), `s_1 = e^{bh} s_0 + a_0 h f1(bh) + (a_1 - a_0) h
//! f2(bh)`, exact for a rate linear in its state on inputs linear between samples.

use super::formula::Lang;
use super::user::{c_body, c_sig, Term, UserTerms, ARGS};
use super::user_script::{locals, matlab_handle, python_body, python_sig, with_states};
use crate::Result;

/// How the caller integrates the states, as lines of the exports' comments (no line
/// holds a comment's end or a quote).
pub const INTEGRATION: &str = "\
States: a user effect's state s, in its formula's own units, is an argument of the
effect's term and rate functions, s_<state> (s_<effect>_<state> in the sums and the
model's force, which take every effect's states in order). The caller holds and
integrates each: s = user_<effect>_<state>_start(x) at a log's first sample, then
ds/dt = user_<effect>_<state>_rate(x, states) per second, x the SI arguments at each
sample, P_t the model's tank pressure (a state lags the model, not a reading). sysid's
fits step a rate r = a + b s (b = dr/ds, a = r - b s) exactly over each sample step h,
a linear between the two samples and b their mean:
  s1 = E s0 + a0 h f1(b h) + (a1 - a0) h f2(b h),  E = exp(b h),
  f1(z) = (E - 1) / z,  f2(z) = (E - 1 - z) / z^2  (series near z = 0),
exact for a rate linear in its state, as a lag (P_t - s) / tau (b = -1 / tau; b is the
difference of two rate calls one unit of s apart); a rate not linear in its state is
linearised at the step's start, and the effect's other states enter at their values
there. An Euler or Runge-Kutta step of the controller's period approximates this.";

/// The header's block comment on the states.
pub fn c_doc() -> String {
    format!("/* {}\n*/\n", INTEGRATION.replace('\n', "\n   "))
}

/// The C declarations of an effect's states' rate and start functions.
pub fn c_declarations(t: &Term) -> String {
    let sig = c_sig(&t.state_args());
    let mut h = String::new();
    for st in &t.states {
        h += &format!(
            "/** user effect {e}, state {s}: ds/dt, its units per second */\n$REAL $STEM_user_{e}_{s}_rate({sig});\n/** user effect {e}, state {s}: its value at a log's first sample */\n$REAL $STEM_user_{e}_{s}_start({});\n",
            c_sig(&[]),
            e = t.ident,
            s = st.name
        );
    }
    h
}

/// The C definitions of an effect's states' rate and start functions.
pub fn c_functions(t: &Term, lang: Lang) -> Result<String> {
    let sig = c_sig(&t.state_args());
    let mut body = String::new();
    for st in &t.states {
        let (e, s) = (&t.ident, &st.name);
        body += &format!("/* user effect {e}, state {s}: ds/dt, per second, written from the parsed rate */\n$REAL $STEM_user_{e}_{s}_rate({sig})\n{{\n");
        body += &c_body(t, Some(&st.rate), lang, None, &t.states)?;
        body += &format!("/* user effect {e}, state {s}: its value at a log's first sample, written from the parsed start */\n$REAL $STEM_user_{e}_{s}_start({})\n{{\n", c_sig(&[]));
        body += &c_body(t, Some(&st.start), lang, None, &[])?;
    }
    Ok(body)
}

/// The MATLAB handles `m.user_<effect>_<state>_rate` and `_start` of an effect's states.
pub fn matlab_handles(t: &Term) -> String {
    let mut h = String::new();
    for st in &t.states {
        let name = format!("user_{}_{}", t.ident, st.name);
        h += &matlab_handle(&format!("{name}_rate"), &with_states(&t.state_args()));
        h += &matlab_handle(&format!("{name}_start"), &with_states(&[]));
    }
    h
}

/// The MATLAB local functions of an effect's states' rates and starts.
pub fn matlab_locals(t: &Term) -> Result<String> {
    let mut out = String::new();
    for st in &t.states {
        for (what, node, args, doc) in [
            ("rate", &st.rate, t.state_args(), "ds/dt, per second"),
            (
                "start",
                &st.start,
                vec![],
                "its value at a log's first sample",
            ),
        ] {
            let (code, used) = t.code(node, Lang::Matlab, "")?;
            out += &format!(
                "\nfunction y = user_{e}_{s}_{what}_(P, {})\n% user effect {e}, state {s}: {doc}, written from the parsed {what}\n{}y = {code};\nend\n",
                with_states(&args).join(", "),
                locals(&used, "", ";", " ./ ")?,
                e = t.ident,
                s = st.name
            );
        }
    }
    Ok(out)
}

/// The MATLAB usage lines of the states.
pub const MATLAB_USAGE: &str = "\
y = m.user_<effect>_<state>_rate(d, ..., area, s_<state>...)   ds/dt, per second
y = m.user_<effect>_<state>_start(d, ..., area)   the state at a log's first sample;
the terms take their effect's states after area, the sums every state (m.user_states)";

/// The MATLAB help lines on how to integrate the states.
pub fn matlab_usage() -> String {
    format!("{MATLAB_USAGE}\n{INTEGRATION}")
}

/// The Python functions of an effect's states, `<kind>_user_<effect>_<state>_rate` and
/// `_start`, on every backend.
pub fn python_functions(t: &Term, kind: &str, prefix: &str) -> Result<String> {
    let mut out = String::new();
    for st in &t.states {
        let (e, s) = (&t.ident, &st.name);
        out += &format!(
            "\n\ndef {kind}_user_{e}_{s}_rate{}:\n    \"\"\"User effect {e}, state {s}: ds/dt, its units per second (SI arguments, the\n    effect's states in its units), written from the parsed rate.\"\"\"\n",
            python_sig(&t.state_args())
        );
        out += &python_body(t, prefix, Some(&st.rate), None)?;
        out += &format!(
            "\n\ndef {kind}_user_{e}_{s}_start{}:\n    \"\"\"User effect {e}, state {s}: its value at a log's first sample (SI\n    arguments), written from the parsed start.\"\"\"\n",
            python_sig(&[])
        );
        out += &python_body(t, prefix, Some(&st.start), None)?;
    }
    Ok(out)
}

/// The module's docstring lines of a kind's states.
pub fn python_doc(u: &UserTerms, kind: &str) -> String {
    let mut d = String::new();
    for t in u.terms.iter().filter(|t| !t.states.is_empty()) {
        for st in &t.states {
            d += &format!(
                "  {kind}_user_{e}_{s}_rate(d, ..., area, {}), {kind}_user_{e}_{s}_start(d, ..., area)\n",
                t.state_args().join(", "),
                e = t.ident,
                s = st.name
            );
        }
    }
    let all: Vec<String> = u.state_args().into_iter().map(|(a, _)| a).collect();
    d += &format!(
        "  {kind}_user_force, {kind}_user_pressure take ({}, {})\n",
        ARGS.join(", "),
        all.join(", ")
    );
    for line in INTEGRATION.lines() {
        d += &format!("    {line}\n");
    }
    d
}

/// The Python model force `wrapper` (the pump's or the actuator's) taking the states its
/// force terms read as keywords `s_<effect>_<state>` (needed, as `t`, when a term reads
/// one), the other states' force terms at 0.
pub fn python_wrapper(u: &UserTerms, wrapper: &str) -> String {
    let read = u.force_states();
    if read.is_empty() {
        return wrapper.to_string();
    }
    let kw: String = read.iter().map(|a| format!("{a}=None, ")).collect();
    let pass: Vec<String> = (u.state_args().into_iter())
        .map(|(a, r)| {
            if r {
                format!("_user_arg({a}, \"{a}\")")
            } else {
                "0.0".into()
            }
        })
        .collect();
    let pass = pass.join(", ");
    wrapper
        .replacen("*, t=None, ", &format!("*, t=None, {kw}"), 1)
        .replacen(
            "pump_area(d, backend=backend), ",
            &format!("pump_area(d, backend=backend), {pass}, "),
            1,
        )
        .replacen("ACTUATOR_AREA,\n", &format!("ACTUATOR_AREA, {pass},\n"), 1)
        .replacen(
            "\"\"\"\n    o = _ops(backend)",
            " The states the force terms\n    read, s_<effect>_<state>, are keywords too.\"\"\"\n    o = _ops(backend)",
            1,
        )
}
