//! User-defined effects in a file (issue 9, part 4): `effects.toml` in a data set, or a
//! file given with `--effect-file`, declares effects that the catalogue
//! ([`crate::effect::Effect`]) does not hold, each an expression of the physical variables
//! of PHYSICS.md ([`formula::VARIABLES`]) and of its own parameters, compiled once by
//! `exmex` (no Rust to write). An effect adds its `force` term to the measured force, in
//! the kind's own convention (pump: compressive positive; actuator: pushing positive), N,
//! and its optional `pressure` term to the measured tank pressure, kPa:
//! `F_meas = F_model + force(x, u)`, `P_t,meas = P_t,model + pressure(x, u)`.
//!
//! ```toml
//! [effects.pressure-friction]
//! kinds = ["pump"]
//! force = "-(F0 + k_p * P_c) * sgn(v)"
//! [effects.pressure-friction.params]
//! F0  = { unit = "N",     start = 0.5, min = 0.0,  max = 50.0 }
//! k_p = { unit = "N/kPa", start = 0.0, min = -1.0, max = 1.0 }
//! ```

pub mod formula;
pub mod record;
pub mod states;
pub mod syntax;
pub mod vars;

use crate::dataset::Kind;
use crate::effect::Effect;
use crate::{Error, Result};
use formula::{Formula, FUNCTIONS, VARIABLES};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// One parameter of a custom effect, in the units it is reported in.
#[derive(Debug, Clone, PartialEq)]
pub struct CustomParam {
    /// name (`F_off`)
    pub name: String,
    /// unit (`N`)
    pub unit: String,
    /// smallest physical value
    pub lower: f64,
    /// largest physical value
    pub upper: f64,
    /// where the fit starts
    pub start: f64,
}

/// The name of the effect file a data set may hold in its root folder.
pub const FILE_NAME: &str = "effects.toml";

/// The kinds a user effect may apply to. Pump and actuator logs give every variable; a
/// transient effect may use only those a valve step gives ([`vars::TRANSIENT`]: `d`,
/// `v` = 0, `P_t`, `t`, `A`) and has a `force` term only (the transient scores force).
pub const KINDS: [Kind; 3] = [Kind::Pump, Kind::Actuator, Kind::Transient];

/// One effect of the file, checked and compiled.
#[derive(Debug, Clone)]
pub struct UserEffect {
    /// its name (`pressure-friction`), as `--add`, model files and `diagnose` show it
    pub name: String,
    /// the kinds of test it applies to
    pub kinds: Vec<Kind>,
    /// the extra force, N, in the kind's convention (none: the effect acts on the
    /// pressure only)
    pub force: Option<Formula>,
    /// the extra tank pressure, kPa gauge, added to the measured pressure channel
    pub pressure: Option<Formula>,
    /// its parameters, in file order of names (alphabetical)
    pub params: Vec<CustomParam>,
    /// its first-order states (alphabetical), integrated along each log
    /// ([`crate::fit::user_states`]); every formula of the effect is compiled over the
    /// names `params ++ states`, so a formula's argument slice is `[u..., s...]`
    pub states: Vec<UserState>,
}

/// A first-order state of a user effect: `ds/dt = rate(x, u, s)`, `s(t_0) = start(x_0, u)`.
#[derive(Debug, Clone)]
pub struct UserState {
    /// its name, as the effect's formulas use it
    pub name: String,
    /// `ds/dt`, per second, in the variables, the effect's parameters and its states
    pub rate: Formula,
    /// its value at a log's first sample, in the variables and the effect's parameters
    pub start: Formula,
}

impl UserEffect {
    /// The names every formula of the effect is compiled over: its parameters, then its
    /// states.
    pub fn names(&self) -> Vec<String> {
        (self.params.iter().map(|p| p.name.clone()))
            .chain(self.states.iter().map(|s| s.name.clone()))
            .collect()
    }
}

/// A checked effect file.
#[derive(Debug, Clone)]
pub struct EffectFile {
    /// where it was read
    pub path: PathBuf,
    /// sha256 of its bytes, hex
    pub sha256: String,
    /// its effects, by name
    pub effects: Vec<UserEffect>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(default)]
    effects: BTreeMap<String, RawEffect>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEffect {
    kinds: Vec<Spanned<String>>,
    #[serde(default)]
    force: Option<Spanned<String>>,
    #[serde(default)]
    pressure: Option<Spanned<String>>,
    #[serde(default)]
    params: BTreeMap<String, Spanned<RawParam>>,
    #[serde(default)]
    states: BTreeMap<String, Spanned<RawState>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawState {
    rate: Spanned<String>,
    start: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParam {
    unit: String,
    start: f64,
    min: f64,
    max: f64,
}

/// 1-based line and column of byte `at` in `text`.
fn line_col(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

struct Checker<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Checker<'_> {
    fn at(&self, byte: usize, message: String) -> Error {
        let (line, column) = line_col(self.text, byte);
        Error::Parse {
            path: self.path.to_path_buf(),
            line,
            column,
            message,
        }
    }

    /// Where `[effects.NAME]` (or its first key) is declared.
    fn effect_at(&self, name: &str) -> usize {
        [format!("[effects.{name}]"), format!("effects.{name}")]
            .iter()
            .find_map(|h| self.text.find(h.as_str()))
            .unwrap_or(0)
    }

    fn effect(&self, name: &str, raw: RawEffect) -> Result<UserEffect> {
        let here = self.effect_at(name);
        if let Some(e) = Effect::from_name(name) {
            return Err(self.at(here, format!(
                "effect `{name}`, {}: the name clashes with the catalogue's effect `{e}`; give the user effect a name of its own (the catalogue: {})",
                terms_text(&raw),
                Effect::ALL.iter().map(|e| e.name()).collect::<Vec<_>>().join(", ")
            )));
        }
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(self.at(
                here,
                format!("effect `{name}`: a name holds letters, digits, `-` and `_` only"),
            ));
        }
        let mut kinds = vec![];
        for k in &raw.kinds {
            let kind = Kind::ALL
                .into_iter()
                .find(|x| x.name() == k.get_ref())
                .filter(|x| KINDS.contains(x));
            match kind {
                Some(kind) if !kinds.contains(&kind) => kinds.push(kind),
                Some(_) => {}
                None => {
                    return Err(self.at(
                        k.span().start,
                        format!(
                            "effect `{name}`: kind `{}` is not one a user effect applies to ({})",
                            k.get_ref(),
                            KINDS.map(|k| k.name()).join(", ")
                        ),
                    ))
                }
            }
        }
        if kinds.is_empty() {
            return Err(self.at(here, format!("effect `{name}`: `kinds` is empty; say which tests it applies to, e.g. kinds = [\"pump\"]")));
        }
        let mut params = vec![];
        for (p, spec) in &raw.params {
            let at = spec.span().start;
            let s = spec.get_ref();
            let clash = VARIABLES.contains(&p.as_str()) || FUNCTIONS.contains(&p.as_str());
            if clash {
                return Err(self.at(at, format!("effect `{name}`: parameter `{p}` clashes with a variable or function of the same name ({}; {}); rename it", VARIABLES.join(", "), FUNCTIONS.join(", "))));
            }
            if !(s.min.is_finite()
                && s.max.is_finite()
                && s.min < s.max
                && s.start >= s.min
                && s.start <= s.max)
            {
                return Err(self.at(at, format!("effect `{name}`: parameter `{p}` needs finite min < max with start between them (min {}, start {}, max {})", s.min, s.start, s.max)));
            }
            params.push(CustomParam {
                name: p.clone(),
                unit: s.unit.clone(),
                lower: s.min,
                upper: s.max,
                start: s.start,
            });
        }
        let mut names: Vec<String> = params.iter().map(|p| p.name.clone()).collect();
        for (s, spec) in &raw.states {
            let at = spec.span().start;
            let clash = VARIABLES.contains(&s.as_str())
                || FUNCTIONS.contains(&s.as_str())
                || names.contains(s);
            if clash {
                return Err(self.at(at, format!("effect `{name}`: state `{s}` clashes with a variable, function or parameter of the same name ({}; {}); rename it", VARIABLES.join(", "), FUNCTIONS.join(", "))));
            }
            if !s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                || s.starts_with(|c: char| c.is_ascii_digit())
            {
                return Err(self.at(at, format!("effect `{name}`: state `{s}`: a state's name holds letters, digits and `_`, and starts with a letter")));
            }
        }
        let n_params = names.len();
        names.extend(raw.states.keys().cloned());
        let mut states = vec![];
        for (s, spec) in &raw.states {
            let key = format!("states.{s}.rate");
            let rate = self.formula(name, &key, Some(&spec.get_ref().rate), &names)?;
            // a start is a value at the first sample: no state has one before it
            let key = format!("states.{s}.start");
            let start =
                self.formula(name, &key, Some(&spec.get_ref().start), &names[..n_params])?;
            states.push(UserState {
                name: s.clone(),
                rate: rate.expect("given"),
                start: start.expect("given"),
            });
        }
        if raw.force.is_none() && raw.pressure.is_none() {
            return Err(self.at(here, format!("effect `{name}` has neither a `force` nor a `pressure` term; give it at least one, e.g. force = \"-F0 * sgn(v)\"")));
        }
        let force = self.formula(name, "force", raw.force.as_ref(), &names)?;
        let pressure = self.formula(name, "pressure", raw.pressure.as_ref(), &names)?;
        if kinds.contains(&Kind::Transient) {
            self.transient_terms(name, &raw, force.as_ref())?;
        }
        let uses = |k: usize| {
            force.as_ref().is_some_and(|f| f.uses_param(k))
                || pressure.as_ref().is_some_and(|f| f.uses_param(k))
                || states
                    .iter()
                    .any(|s| s.rate.uses_param(k) || s.start.uses_param(k))
        };
        if let Some(k) = (0..n_params).find(|&k| !uses(k)) {
            let at = raw.params[&names[k]].span().start;
            return Err(self.at(at, format!(
                "effect `{name}`: parameter `{}` is declared but {} does not use it; a parameter the terms ignore cannot be fitted: remove it or use it",
                names[k],
                terms_text(&raw)
            )));
        }
        // a state no term reads changes nothing
        let reads = |k: usize| {
            force.as_ref().is_some_and(|f| f.uses_param(k))
                || pressure.as_ref().is_some_and(|f| f.uses_param(k))
                || (states.iter().enumerate())
                    .any(|(j, s)| j + n_params != k && s.rate.uses_param(k))
        };
        if let Some(k) = (n_params..names.len()).find(|&k| !reads(k)) {
            let at = raw.states[&names[k]].span().start;
            return Err(self.at(at, format!(
                "effect `{name}`: state `{}` is declared but {} does not use it; use it in a term, e.g. pressure = \"{} - P_t\"",
                names[k],
                terms_text(&raw),
                names[k]
            )));
        }
        Ok(UserEffect {
            name: name.to_string(),
            kinds,
            force,
            pressure,
            params,
            states,
        })
    }

    /// A transient effect has no `pressure` term and its `force` uses only the variables
    /// a valve step gives ([`vars::unavailable`]); otherwise the error points at the term
    /// or at the variable in it.
    fn transient_terms(&self, name: &str, raw: &RawEffect, force: Option<&Formula>) -> Result<()> {
        if let Some(p) = &raw.pressure {
            return Err(self.at(p.span().start, format!(
                "effect `{name}`, pressure = \"{}\": a transient effect takes a `force` term only (the transient scores the force, not the tank pressure); drop \"transient\" from its kinds or the pressure term",
                p.get_ref()
            )));
        }
        if let Some((s, spec)) = raw.states.iter().next() {
            return Err(self.at(spec.span().start, format!(
                "effect `{name}`: state `{s}`: transient fits take no states yet; drop \"transient\" from its kinds"
            )));
        }
        let (Some(f), Some(raw_f)) = (force, &raw.force) else {
            return Ok(());
        };
        let Some(var) = vars::unavailable(Kind::Transient, |v| f.uses_var(v)) else {
            return Ok(());
        };
        let expr = raw_f.get_ref();
        let at = raw_f.span().start + 1 + find_name(expr, var).unwrap_or(0);
        Err(self.at(at, format!(
            "effect `{name}`, force = \"{expr}\": the variable `{var}` is not one a transient log gives (it has {}); drop \"transient\" from its kinds or write the term without `{var}`",
            VARIABLES
                .iter()
                .zip(vars::TRANSIENT)
                .filter(|(_, ok)| *ok)
                .map(|(v, _)| *v)
                .collect::<Vec<_>>()
                .join(", ")
        )))
    }

    /// Compile the term `key = "..."` of effect `name`, if given; errors point at the
    /// character of the expression where it fails.
    fn formula(
        &self,
        name: &str,
        key: &str,
        raw: Option<&Spanned<String>>,
        names: &[String],
    ) -> Result<Option<Formula>> {
        let Some(raw) = raw else {
            return Ok(None);
        };
        let expr = raw.get_ref();
        // the expression's first character: one past the opening quote
        let start = raw.span().start + 1;
        Formula::compile(expr, names).map(Some).map_err(|e| {
            self.at(
                start + e.offset,
                format!("effect `{name}`, {key} = \"{expr}\": {}", e.message),
            )
        })
    }
}

/// The byte offset in `expr` of the name `name` standing alone (not inside a longer name).
fn find_name(expr: &str, name: &str) -> Option<usize> {
    let word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    expr.match_indices(name).map(|(i, _)| i).find(|&i| {
        let before = expr[..i].chars().next_back().is_none_or(|c| !word(c));
        let after = expr[i + name.len()..]
            .chars()
            .next()
            .is_none_or(|c| !word(c));
        before && after
    })
}

/// `force = "..."` and/or `pressure = "..."` of a raw effect, for messages.
fn terms_text(raw: &RawEffect) -> String {
    [("force", &raw.force), ("pressure", &raw.pressure)]
        .iter()
        .filter_map(|(k, v)| v.as_ref().map(|v| format!("{k} = \"{}\"", v.get_ref())))
        .collect::<Vec<_>>()
        .join(" and ")
}

impl EffectFile {
    /// Read and check an effect file.
    pub fn load(path: &Path) -> Result<EffectFile> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let text = String::from_utf8(bytes).map_err(|_| Error::File {
            path: path.to_path_buf(),
            message: "not UTF-8 text".into(),
        })?;
        Self::parse(&text, path)
    }

    /// Parse and check the text of an effect file; `path` is used in messages.
    pub fn parse(text: &str, path: &Path) -> Result<EffectFile> {
        let ck = Checker { path, text };
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let at = e.span().map_or(0, |s| s.start);
            ck.at(at, e.message().to_string())
        })?;
        let effects = raw
            .effects
            .into_iter()
            .map(|(name, e)| ck.effect(&name, e))
            .collect::<Result<Vec<_>>>()?;
        Ok(EffectFile {
            path: path.to_path_buf(),
            sha256: crate::modelfile::sha256_hex(text.as_bytes()),
            effects,
        })
    }

    /// The effect called `name`.
    pub fn get(&self, name: &str) -> Option<&UserEffect> {
        self.effects.iter().find(|e| e.name == name)
    }

    /// The names of the effects that apply to `kind`.
    pub fn names_for(&self, kind: Kind) -> Vec<&str> {
        self.effects
            .iter()
            .filter(|e| e.kinds.contains(&kind))
            .map(|e| e.name.as_str())
            .collect()
    }
}

#[cfg(test)]
mod tests;
