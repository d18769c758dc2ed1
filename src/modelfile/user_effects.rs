//! User effects as a model file records them, in `extra.user_effects`: the formula, its
//! parameters' units, bounds and starts, the effect file it came from and that file's
//! sha256. The fitted values sit in the model file's `parameters` under their declared
//! names. Compiling a record back into an effect is [`crate::effect_file::record`]'s.

use super::ModelFile;
use crate::dataset::Kind;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The key of `extra` that holds the records.
pub const KEY: &str = "user_effects";

/// One parameter's declaration, as the effect file gave it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamDecl {
    /// unit
    pub unit: String,
    /// where the fit starts
    pub start: f64,
    /// smallest physical value
    pub min: f64,
    /// largest physical value
    pub max: f64,
}

/// One state's declaration, as the effect file gave it: `ds/dt = rate`, `s(t_0) = start`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateDecl {
    /// its rate, per second
    pub rate: String,
    /// its value at a log's first sample
    pub start: String,
}

/// A user effect as a model file records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// the effect's name
    pub name: String,
    /// the kinds it applies to
    pub kinds: Vec<Kind>,
    /// the force term, N (none: the effect acts on the pressure only)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<String>,
    /// the tank-pressure term, kPa
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure: Option<String>,
    /// its parameters' declarations
    pub params: BTreeMap<String, ParamDecl>,
    /// its states' declarations (none: the effect has no state)
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub states: BTreeMap<String, StateDecl>,
    /// the effect file, as found (relative to the data set when it is the data set's own)
    pub file: String,
    /// sha256 of the effect file's bytes, hex
    pub sha256: String,
}

/// The user effects a model file records (none for files without them).
pub fn records(m: &ModelFile) -> Result<Vec<Record>> {
    match m.extra.get(KEY) {
        None | Some(serde_json::Value::Null) => Ok(vec![]),
        Some(v) => serde_json::from_value(v.clone()).map_err(|e| Error::ModelFile {
            path: PathBuf::from(format!("model file v{:04}", m.version)),
            message: format!("extra.{KEY}: {e}"),
        }),
    }
}

/// The names of the user effects `m` records.
pub fn names(m: &ModelFile) -> Vec<String> {
    records(m)
        .unwrap_or_default()
        .into_iter()
        .map(|r| r.name)
        .collect()
}
