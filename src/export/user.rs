//! The user effects of a model file (`extra.user_effects`, from an effect file), ready to
//! be written into the exports: each effect's checked identifier, its parameters'
//! identifiers and fitted values, and its force and pressure terms as parsed trees
//! ([`Term`]). The code is written from the trees by [`super::formula`]; the C pieces
//! are here, MATLAB's and Python's in [`super::user_script`].
//!
//! Each effect becomes, in every language, two functions of the SI variables
//! `(d, d_dot, p_chamber_gauge, p_tank_gauge, t, stroke, area)` (m, m/s, Pa gauge, Pa
//! gauge, s, the stroke's index, m^2): its force term (N, the kind's convention) and its
//! pressure term (Pa, added to the tank-pressure reading), each 0 where the effect has
//! none. The formula's own variables are computed from them as the library does
//! ([`vars::sample`](crate::effect_file::vars::sample)): `d` mm, `v` = dd/dt mm/s, `P_c`
//! and `P_t` kPa, `t` s, `stroke`, `A` mm^2.
//!
//! States (issue 25, item 5): a state `s` of an effect (`ds/dt = rate`, `s(t_0) =
//! start`) is one more argument of the effect's term functions, after [`ARGS`], named
//! `s_<state>` (its value in the formula's own units), and becomes two more functions:
//! `user_<effect>_<state>_rate(ARGS, s_...)`, `ds/dt` per second from its rate tree, and
//! `user_<effect>_<state>_start(ARGS)`, its value at a log's first sample. The caller
//! integrates them (the exports keep no state outside the caller's variables, as the
//! transient's `_state`): [`super::user_states`] writes those functions and says how.

use super::formula::{self, ident, is_safe, Lang};
use crate::effect_file::formula::VARIABLES;
use crate::effect_file::record;
use crate::effect_file::syntax::Node;
use crate::modelfile::ModelFile;
use crate::units::{KPA, MM};
use crate::{Error, Result};

/// The longest effect name an export takes (identifiers built from it stay within 63).
pub const MAX_EFFECT: usize = 32;
/// The longest parameter name an export takes.
pub const MAX_PARAM: usize = 24;
/// The longest state name an export takes (`user_<effect>_<state>_start_`, MATLAB's
/// longest, stays within 63).
pub const MAX_STATE: usize = 16;

/// The SI arguments of a term function, in order.
pub const ARGS: [&str; 7] = [
    "d",
    "d_dot",
    "p_chamber_gauge",
    "p_tank_gauge",
    "t",
    "stroke",
    "area",
];

/// One user effect of a model, checked for writing.
#[derive(Debug, Clone)]
pub struct Term {
    /// its identifier: the effect's name with `-` written `_`
    pub ident: String,
    /// its parameters: declared name, value (the formula's units, as fitted)
    pub params: Vec<(String, f64)>,
    /// the force term, N
    pub force: Option<Node>,
    /// the tank-pressure term, kPa
    pub pressure: Option<Node>,
    /// its first-order states, in the record's order (alphabetical)
    pub states: Vec<State>,
    /// the effect file as recorded, safe in a comment ([`comment_safe`])
    pub file: String,
    /// the effect file's sha256, when the record holds one (64 hex digits)
    pub sha256: Option<String>,
}

/// A first-order state of a user effect, checked for writing: `ds/dt = rate`,
/// `s(t_0) = start`, both in the formula's own units.
#[derive(Debug, Clone)]
pub struct State {
    /// its name, a checked identifier ([`formula::ident`]), as the formulas read it
    pub name: String,
    /// `ds/dt`, per second, in the variables, the effect's parameters and its states
    pub rate: Node,
    /// its value at a log's first sample, in the variables and the effect's parameters
    pub start: Node,
}

/// The user effects of a model file, in the order it records them.
#[derive(Debug, Clone, Default)]
pub struct UserTerms {
    /// the effects
    pub terms: Vec<Term>,
}

/// `s` with every control character (a newline, a carriage return, ...) and Unicode line
/// or paragraph separator written as `<U+000A>`: one line of a comment stays one line.
pub fn comment_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() || c == '\u{2028}' || c == '\u{2029}' {
                format!("<U+{:04X}>", c as u32)
            } else {
                c.to_string()
            }
        })
        .collect()
}

impl UserTerms {
    /// The user effects `m` records, checked: every name a safe identifier
    /// ([`formula::ident`]), a state's name none of the variables' or the effect's
    /// parameters', and the identifiers of two effects (and of their parameters and
    /// states) apart. `path` names the model file in errors.
    pub fn of(m: &ModelFile, path: &str) -> Result<UserTerms> {
        let err = |message: String| Error::ModelFile {
            path: path.into(),
            message,
        };
        let records = record::records(m)?;
        if records.is_empty() {
            return Ok(UserTerms::default());
        }
        let fitted = record::fitted(m)?;
        let mut terms: Vec<Term> = vec![];
        let mut idents: Vec<String> = vec![];
        let mut state_idents: Vec<String> = vec![];
        for (k, ((e, values), r)) in fitted.iter().zip(&records).enumerate() {
            let at = format!("extra.user_effects[{k}]");
            let id = ident(&e.name, "effect", MAX_EFFECT).map_err(|m| err(format!("{at}: {m}")))?;
            let mut params = vec![];
            for (p, v) in e.params.iter().zip(values) {
                let pid = ident(&p.name, "parameter", MAX_PARAM)
                    .map_err(|m| err(format!("{at} ({id}): {m}")))?;
                idents.push(format!("u_{id}_{pid}"));
                params.push((p.name.clone(), *v));
            }
            let mut states = vec![];
            for st in &e.states {
                let sid = ident(&st.name, "state", MAX_STATE)
                    .map_err(|m| err(format!("{at} ({id}): {m}")))?;
                if VARIABLES.contains(&sid.as_str()) || params.iter().any(|(p, _)| *p == sid) {
                    return Err(err(format!("{at} ({id}): the state `{sid}` has the name of a variable or of one of the effect's parameters; rename it")));
                }
                state_idents.push(format!("{id}_{sid}"));
                states.push(State {
                    name: sid,
                    rate: st.rate.tree().clone(),
                    start: st.start.tree().clone(),
                });
            }
            if terms.iter().any(|t| t.ident == id) {
                return Err(err(format!("{at}: two user effects are both written `{id}`; rename one (its name with `-` as `_` must differ from the other's)")));
            }
            let sha = r.sha256.clone();
            let hex = sha.len() == 64 && sha.chars().all(|c| c.is_ascii_hexdigit());
            terms.push(Term {
                ident: id,
                params,
                force: e.force.as_ref().map(|f| f.tree().clone()),
                pressure: e.pressure.as_ref().map(|f| f.tree().clone()),
                states,
                file: comment_safe(&r.file),
                sha256: hex.then_some(sha),
            });
        }
        let mut sorted = idents.clone();
        sorted.sort();
        sorted.dedup();
        if sorted.len() != idents.len() {
            return Err(err("two user effects' parameters would be written under one identifier (u_<effect>_<parameter>); rename one".into()));
        }
        if let Some(bad) = idents.iter().find(|i| !is_safe(i)) {
            return Err(err(format!("the identifier `{bad}` is not safe to write")));
        }
        let mut sorted = state_idents.clone();
        sorted.sort();
        sorted.dedup();
        if sorted.len() != state_idents.len() {
            return Err(err("two user effects' states would be written under one identifier (user_<effect>_<state>_rate); rename one".into()));
        }
        let longest = state_idents.iter().map(|i| format!("user_{i}_start_"));
        if let Some(bad) = longest
            .chain(state_idents.iter().map(|i| format!("s_{i}")))
            .find(|i| !is_safe(i))
        {
            return Err(err(format!("the identifier `{bad}` is not safe to write")));
        }
        Ok(UserTerms { terms })
    }

    /// Whether the model holds no user effect.
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// Whether an effect has a state.
    pub fn has_states(&self) -> bool {
        self.terms.iter().any(|t| !t.states.is_empty())
    }

    /// Every state's argument of the sums and the model's force, `s_<effect>_<state>`, in
    /// the effects' order and each effect's, with whether a force term reads it.
    pub fn state_args(&self) -> Vec<(String, bool)> {
        self.terms
            .iter()
            .flat_map(|t| {
                t.states.iter().map(move |s| {
                    let read = t.force.as_ref().is_some_and(|f| t.reads(f, &s.name));
                    (format!("s_{}_{}", t.ident, s.name), read)
                })
            })
            .collect()
    }

    /// The states' arguments a force term reads: the model's force takes them
    /// ([`UserTerms::state_args`]).
    pub fn force_states(&self) -> Vec<String> {
        (self.state_args().into_iter())
            .filter_map(|(a, read)| read.then_some(a))
            .collect()
    }

    /// Whether a force term uses the variable `name`.
    pub fn force_uses(&self, name: &str) -> bool {
        self.terms.iter().any(|t| t.force_uses(name))
    }

    /// The provenance lines of the effects: identifier, terms, file, sha256.
    pub fn provenance(&self) -> Vec<String> {
        self.terms
            .iter()
            .map(|t| {
                let mut which = match (&t.force, &t.pressure) {
                    (Some(_), Some(_)) => "force and pressure terms",
                    (Some(_), None) => "force term",
                    _ => "pressure term",
                }
                .to_string();
                if !t.states.is_empty() {
                    let names: Vec<&str> = t.states.iter().map(|s| s.name.as_str()).collect();
                    which += &format!(", states {}", names.join(", "));
                }
                format!(
                    "user effect {} ({which}, written from the parsed formula) from the effect file {} (sha256 {})",
                    t.ident,
                    t.file,
                    t.sha256.as_deref().unwrap_or("not recorded")
                )
            })
            .collect()
    }
}

impl Term {
    /// Whether `name` is one of its parameters (a parameter shadows a constant, never a
    /// variable: the effect file refuses that clash).
    fn is_param(&self, name: &str) -> bool {
        self.params.iter().any(|(p, _)| p == name)
    }

    /// Whether its force term uses the variable `name` (a parameter of that name is not
    /// the variable).
    pub fn force_uses(&self, name: &str) -> bool {
        self.force
            .as_ref()
            .is_some_and(|f| f.names().iter().any(|(n, _)| n == name) && !self.is_param(name))
    }

    /// Whether `node` reads the name `name` (a parameter or a state).
    pub fn reads(&self, node: &Node, name: &str) -> bool {
        node.names().iter().any(|(n, _)| n == name)
    }

    /// Its states' arguments in its own functions, `s_<state>`, in order.
    pub fn state_args(&self) -> Vec<String> {
        self.states
            .iter()
            .map(|s| format!("s_{}", s.name))
            .collect()
    }

    /// The identifier of parameter `name` in `lang`, `prefix` the kind's for Python.
    pub fn param_code(&self, name: &str, lang: Lang, prefix: &str) -> Option<String> {
        let (p, _) = self.params.iter().find(|(p, _)| p == name)?;
        Some(match lang {
            Lang::C { .. } => format!("U_{}_{p}", self.ident),
            Lang::Matlab => format!("P.u_{}_{p}", self.ident),
            Lang::Python => format!("{prefix}_U_{}_{p}", self.ident),
        })
    }

    /// The code of one of its terms (or of a state's rate or start) in `lang`, and the
    /// formula variables it uses; a state is read as its argument `s_<state>`.
    pub fn code(&self, node: &Node, lang: Lang, prefix: &str) -> Result<(String, Vec<usize>)> {
        let used: Vec<usize> = (0..VARIABLES.len())
            .filter(|&i| {
                node.names()
                    .iter()
                    .any(|(n, _)| n == VARIABLES[i] && !self.is_param(n))
            })
            .collect();
        let var = |n: &str| {
            VARIABLES
                .iter()
                .position(|v| *v == n)
                .map(|i| LOCALS[i].to_string())
        };
        let param = |n: &str| {
            self.param_code(n, lang, prefix).or_else(|| {
                (self.states.iter())
                    .find(|s| s.name == n)
                    .map(|s| format!("s_{}", s.name))
            })
        };
        Ok((formula::emit(node, lang, &var, &param)?, used))
    }
}

/// The local names of the formula's variables ([`VARIABLES`], in its order), in the
/// generated code.
pub const LOCALS: [&str; 7] = [
    "d_mm", "v_mm_s", "P_c_kPa", "P_t_kPa", "t_s", "stroke_n", "A_mm2",
];

/// Each local of [`LOCALS`] from the SI arguments [`ARGS`]: the argument and the number
/// it is divided by (`None`: taken as it is), as [`vars::sample`] converts.
///
/// [`vars::sample`]: crate::effect_file::vars::sample
pub const FROM_SI: [(usize, Option<f64>); 7] = [
    (0, Some(MM)),
    (1, Some(MM)),
    (2, Some(KPA)),
    (3, Some(KPA)),
    (4, None),
    (5, None),
    (6, Some(MM * MM)),
];

/// `$REAL a, ...` of [`ARGS`] and then `states`: a C function's parameters.
pub(super) fn c_sig(states: &[String]) -> String {
    (ARGS.iter().map(|a| a.to_string()))
        .chain(states.iter().cloned())
        .map(|a| format!("$REAL {a}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The C declarations of the term functions (for the header), and of the states' rate
/// and start functions ([`super::user_states`]).
pub fn c_header(u: &UserTerms) -> String {
    let all: Vec<String> = u.state_args().into_iter().map(|(a, _)| a).collect();
    let sig = c_sig(&all);
    let mut h = String::from("\n/* user effects (the model file's extra.user_effects): each term is a function of\n   d m, d_dot m/s, p_chamber_gauge Pa, p_tank_gauge Pa, t s, stroke (0, 1, ...), area m^2 */\n");
    if u.has_states() {
        h += &super::user_states::c_doc();
    }
    h += &format!(
        "/** the user effects' force terms, summed, N */\n$REAL $STEM_user_force({sig});\n"
    );
    h += &format!("/** the user effects' tank-pressure terms, summed, Pa (added to the tank-pressure reading) */\n$REAL $STEM_user_pressure({sig});\n");
    for t in &u.terms {
        let sig = c_sig(&t.state_args());
        for (what, unit) in [("force", "N"), ("pressure", "Pa")] {
            h += &format!(
                "/** user effect {}: its {what} term, {unit} */\n$REAL $STEM_user_{}_{what}({sig});\n",
                t.ident, t.ident
            );
        }
        h += &super::user_states::c_declarations(t);
    }
    h
}

/// The body of a C function of [`ARGS`] and `states` (after its `{`): the formula's
/// variables from the SI arguments, `(void)` for what it does not read, and `return`
/// of `node` times `scale` (`None`: 0).
pub(super) fn c_body(
    t: &Term,
    node: Option<&Node>,
    lang: Lang,
    scale: Option<f64>,
    states: &[State],
) -> Result<String> {
    let mut body = String::new();
    let Some(n) = node else {
        let all: Vec<String> = states.iter().map(|s| format!("s_{}", s.name)).collect();
        return Ok(void_unused(&[], &all) + "    return L_(0.0);\n}\n\n");
    };
    let (code, used) = t.code(n, lang, "")?;
    for &i in &used {
        let (a, div) = FROM_SI[i];
        body += &match div {
            Some(x) => format!(
                "    const $REAL {} = {} / L_({});\n",
                LOCALS[i],
                ARGS[a],
                super::num(x)?
            ),
            None => format!("    const $REAL {} = {};\n", LOCALS[i], ARGS[a]),
        };
    }
    let args: Vec<usize> = used.iter().map(|&i| FROM_SI[i].0).collect();
    let unread: Vec<String> = (states.iter())
        .filter(|s| !t.reads(n, &s.name))
        .map(|s| format!("s_{}", s.name))
        .collect();
    body += &void_unused(&args, &unread);
    body += &match scale {
        Some(k) => format!("    return {code} * L_({});\n}}\n\n", super::num(k)?),
        None => format!("    return {code};\n}}\n\n"),
    };
    Ok(body)
}

/// The C definitions: the parameters' constants (`static const`), the terms, the states'
/// rates and starts, and the terms' sums; returns the constants' table lines and the
/// functions.
pub fn c_source(u: &UserTerms, float: bool) -> Result<(Vec<(String, f64, String)>, String)> {
    let lang = Lang::C { float };
    let mut consts = vec![];
    let mut body = String::new();
    for t in &u.terms {
        let sig = c_sig(&t.state_args());
        for (p, v) in &t.params {
            consts.push((
                t.param_code(p, lang, "").expect("its own parameter"),
                *v,
                format!(
                    "user effect {}, parameter {p} (the formula's units)",
                    t.ident
                ),
            ));
        }
        for (what, node, scale) in [
            ("force", &t.force, None),
            ("pressure", &t.pressure, Some(KPA)),
        ] {
            body += &format!(
                "/* user effect {}: its {what} term, written from the parsed formula */\n$REAL $STEM_user_{}_{what}({sig})\n{{\n",
                t.ident, t.ident
            );
            body += &c_body(t, node.as_ref(), lang, scale, &t.states)?;
        }
        body += &super::user_states::c_functions(t, lang)?;
    }
    let all: Vec<String> = u.state_args().into_iter().map(|(a, _)| a).collect();
    let sig = c_sig(&all);
    for what in ["force", "pressure"] {
        let sum: Vec<String> = u
            .terms
            .iter()
            .map(|t| {
                let call: Vec<String> = (ARGS.iter().map(|a| a.to_string()))
                    .chain(t.states.iter().map(|s| format!("s_{}_{}", t.ident, s.name)))
                    .collect();
                format!("$STEM_user_{}_{what}({})", t.ident, call.join(", "))
            })
            .collect();
        body += &format!(
            "$REAL $STEM_user_{what}({sig})\n{{\n    return {};\n}}\n\n",
            sum.join("\n        + ")
        );
    }
    if body.contains("user_sgn(") {
        body = format!("/* sgn(x) of the formulas: 1, -1, or 0 at 0 (as PumpModel's friction) */\nstatic $REAL user_sgn($REAL x)\n{{\n    return x > L_(0.0) ? L_(1.0) : (x < L_(0.0) ? -L_(1.0) : L_(0.0));\n}}\n\n{body}");
    }
    Ok((consts, body))
}

/// `(void)arg;` for every argument of [`ARGS`] not in `used`, and for each of `unread`
/// (no unused-parameter warning).
fn void_unused(used: &[usize], unread: &[String]) -> String {
    let unused: Vec<String> = (0..ARGS.len())
        .filter(|i| !used.contains(i))
        .map(|i| ARGS[i].to_string())
        .chain(unread.iter().cloned())
        .map(|a| format!("(void){a};"))
        .collect();
    if unused.is_empty() {
        String::new()
    } else {
        format!("    {}\n", unused.join(" "))
    }
}

/// The arguments a kind's force function takes beyond its catalogue ones, for the
/// variables of [`ARGS`] its force terms use that its inputs do not give: `t`, and
/// `stroke` for the pump (an actuator log is one stroke: 0).
pub fn extra_args(u: &UserTerms, pump: bool) -> Vec<&'static str> {
    let mut out = vec![];
    if u.force_uses("t") {
        out.push("t");
    }
    if pump && u.force_uses("stroke") {
        out.push("stroke");
    }
    out
}
