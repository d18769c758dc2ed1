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
//! States (issue 25, item 5, not built yet): a state of an effect will be one more
//! argument of its term functions, after [`ARGS`], and a `user_<effect>_<state>_rate`
//! function of the same arguments written from its `rate` tree as the terms are here,
//! which the caller integrates (the exports keep no state outside the caller's structs,
//! as the transient's `_state`); [`Term`] gains the states' identifiers and trees, and
//! [`UserTerms::of`] checks their names as it checks the parameters'.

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
    /// the effect file as recorded, safe in a comment ([`comment_safe`])
    pub file: String,
    /// the effect file's sha256, when the record holds one (64 hex digits)
    pub sha256: Option<String>,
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
    /// ([`formula::ident`]) and the identifiers of two effects apart. `path` names the
    /// model file in errors.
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
        Ok(UserTerms { terms })
    }

    /// Whether the model holds no user effect.
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// Whether a force term uses the variable `name`.
    pub fn force_uses(&self, name: &str) -> bool {
        self.terms.iter().any(|t| {
            t.force
                .as_ref()
                .is_some_and(|f| f.names().iter().any(|(n, _)| n == name) && !t.is_param(name))
        })
    }

    /// The provenance lines of the effects: identifier, terms, file, sha256.
    pub fn provenance(&self) -> Vec<String> {
        self.terms
            .iter()
            .map(|t| {
                let which = match (&t.force, &t.pressure) {
                    (Some(_), Some(_)) => "force and pressure terms",
                    (Some(_), None) => "force term",
                    _ => "pressure term",
                };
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

    /// The identifier of parameter `name` in `lang`, `prefix` the kind's for Python.
    pub fn param_code(&self, name: &str, lang: Lang, prefix: &str) -> Option<String> {
        let (p, _) = self.params.iter().find(|(p, _)| p == name)?;
        Some(match lang {
            Lang::C { .. } => format!("U_{}_{p}", self.ident),
            Lang::Matlab => format!("P.u_{}_{p}", self.ident),
            Lang::Python => format!("{prefix}_U_{}_{p}", self.ident),
        })
    }

    /// The code of one of its terms in `lang`, and the formula variables it uses.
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
        let param = |n: &str| self.param_code(n, lang, prefix);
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

/// The C declarations of the term functions (for the header).
pub fn c_header(u: &UserTerms) -> String {
    let sig = ARGS.map(|a| format!("$REAL {a}")).join(", ");
    let mut h = String::from("\n/* user effects (the model file's extra.user_effects): each term is a function of\n   d m, d_dot m/s, p_chamber_gauge Pa, p_tank_gauge Pa, t s, stroke (0, 1, ...), area m^2 */\n");
    h += &format!(
        "/** the user effects' force terms, summed, N */\n$REAL $STEM_user_force({sig});\n"
    );
    h += &format!("/** the user effects' tank-pressure terms, summed, Pa (added to the tank-pressure reading) */\n$REAL $STEM_user_pressure({sig});\n");
    for t in &u.terms {
        for (what, unit) in [("force", "N"), ("pressure", "Pa")] {
            h += &format!(
                "/** user effect {}: its {what} term, {unit} */\n$REAL $STEM_user_{}_{what}({sig});\n",
                t.ident, t.ident
            );
        }
    }
    h
}

/// The C definitions: the parameters' constants (`static const`), the terms and their
/// sums; returns the constants' table lines and the functions.
pub fn c_source(u: &UserTerms, float: bool) -> Result<(Vec<(String, f64, String)>, String)> {
    let lang = Lang::C { float };
    let sig = ARGS.map(|a| format!("$REAL {a}")).join(", ");
    let mut consts = vec![];
    let mut body = String::new();
    for t in &u.terms {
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
            match node {
                Some(n) => {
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
                    body += &void_unused(&args);
                    body += &match scale {
                        Some(k) => format!("    return {code} * L_({});\n}}\n\n", super::num(k)?),
                        None => format!("    return {code};\n}}\n\n"),
                    };
                }
                None => {
                    body += &void_unused(&[]);
                    body += "    return L_(0.0);\n}\n\n";
                }
            }
        }
    }
    for what in ["force", "pressure"] {
        let call = ARGS.join(", ");
        let sum: Vec<String> = u
            .terms
            .iter()
            .map(|t| format!("$STEM_user_{}_{what}({call})", t.ident))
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

/// `(void)arg;` for every argument of [`ARGS`] not in `used` (no unused-parameter
/// warning).
fn void_unused(used: &[usize]) -> String {
    let unused: Vec<String> = (0..ARGS.len())
        .filter(|i| !used.contains(i))
        .map(|i| format!("(void){};", ARGS[i]))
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
