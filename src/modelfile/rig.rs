//! Rig model files, `fits/rig/vNNNN.json`: one model of the whole rig from a joint fit of
//! every kind a data set holds. Each kind's model is a whole model file of its own
//! (`models.pump`, `models.actuator`, `models.transient`: what every command that reads a
//! kind's model reads), the parameters the kinds share are recorded once (`shared`, with
//! each kind's value fitted alone beside the joint one), and the lineage is the rig
//! file's own (`parent`). Written whole or not at all, never overwritten, as kind files
//! are ([`super::write_versioned`]).

use super::{now_rfc3339, ModelFile};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The schema name every rig model file carries.
pub const RIG_SCHEMA: &str = "sysid.rig-model";
/// The rig schema version this `sysid` writes and reads.
pub const RIG_SCHEMA_VERSION: u32 = 1;

/// A value with its standard error, in the parameter's unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// the value
    pub value: f64,
    /// its standard error
    #[serde(deserialize_with = "super::number_or_null")]
    pub stderr: f64,
}

/// A parameter that several kinds' logs measure (the tank volume `V_t`: pump and
/// actuator; the actuator `bore`: actuator and transient), once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SharedParam {
    /// the model files' name of it (`V_t`, `bore`)
    pub name: String,
    /// its unit (`mL`, `mm`)
    pub unit: String,
    /// the kinds whose models hold it
    pub kinds: Vec<String>,
    /// each kind's value fitted alone (kinds that cannot tell it alone are absent)
    pub alone: BTreeMap<String, Estimate>,
    /// the joint fit's value
    pub joint: Estimate,
    /// whether the kinds' alone values agree: `|a - b| <= 3 sqrt(se_a^2 + se_b^2)` for
    /// every pair (true with fewer than two)
    pub agree: bool,
    /// the largest pairwise difference in standard errors of the difference,
    /// `|a - b| / sqrt(se_a^2 + se_b^2)` (0 with fewer than two)
    pub sigmas: f64,
}

impl SharedParam {
    /// The comparison of `alone` ([`SharedParam::agree`], [`SharedParam::sigmas`]).
    pub fn compare(alone: &BTreeMap<String, Estimate>) -> (bool, f64) {
        let v: Vec<&Estimate> = alone.values().collect();
        let mut worst: f64 = 0.0;
        for (i, a) in v.iter().enumerate() {
            for b in &v[i + 1..] {
                let se = (a.stderr * a.stderr + b.stderr * b.stderr).sqrt();
                let d = (a.value - b.value).abs();
                worst = worst.max(if se > 0.0 { d / se } else { f64::INFINITY * d });
            }
        }
        (!(worst > AGREE_SIGMAS), worst)
    }
}

/// Two kinds' values of a shared parameter agree within this many standard errors of
/// their difference (a two-sided 0.3 % chance of a false alarm for a clean rig).
pub const AGREE_SIGMAS: f64 = 3.0;

/// One model of the whole rig (module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigModelFile {
    /// [`RIG_SCHEMA`]
    pub schema: String,
    /// [`RIG_SCHEMA_VERSION`]
    pub schema_version: u32,
    /// the version, `vNNNN` of its name
    pub version: u32,
    /// when it was written, RFC 3339 UTC
    pub created: String,
    /// the sysid that wrote it
    pub tool_version: String,
    /// the rig model it was started from, if any
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<String>,
    /// the shared parameters, once
    pub shared: Vec<SharedParam>,
    /// each kind's model, by kind name (`pump`, `actuator`, `transient`)
    pub models: BTreeMap<String, ModelFile>,
}

impl RigModelFile {
    /// A rig model of these kinds' models and shared parameters, not yet written.
    pub fn new(models: BTreeMap<String, ModelFile>, shared: Vec<SharedParam>) -> RigModelFile {
        RigModelFile {
            schema: RIG_SCHEMA.into(),
            schema_version: RIG_SCHEMA_VERSION,
            version: 0,
            created: now_rfc3339(),
            tool_version: crate::TOOL_VERSION.into(),
            parent: None,
            shared,
            models,
        }
    }

    /// Whether `text` is a rig model file's (its `schema`), without checking the rest.
    pub fn is_rig(text: &str) -> bool {
        serde_json::from_str::<serde_json::Value>(text)
            .ok()
            .and_then(|v| {
                v.get("schema")
                    .and_then(|s| s.as_str())
                    .map(|s| s == RIG_SCHEMA)
            })
            .unwrap_or(false)
    }

    /// Read a rig model file, checking its schema; errors name the file, line and column.
    pub fn load(path: &Path) -> Result<RigModelFile> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let bad = |m: String| Error::ModelFile {
            path: path.to_path_buf(),
            message: m,
        };
        if !Self::is_rig(&text) {
            return Err(bad(format!(
                "not a sysid rig model file (its schema is not \"{RIG_SCHEMA}\"); `sysid fit-rig` writes them"
            )));
        }
        let m: RigModelFile = serde_json::from_str(&text)
            .map_err(|e| bad(format!("line {}, column {}: {e}", e.line(), e.column())))?;
        if m.schema_version != RIG_SCHEMA_VERSION {
            return Err(bad(format!(
                "rig schema version {} is not one this sysid reads (version {RIG_SCHEMA_VERSION})",
                m.schema_version
            )));
        }
        Ok(m)
    }

    /// Write as the next free version in `fits_dir/rig/`, whole or not at all, never
    /// overwriting; each kind's model gets its `all_effects`. Returns the path written.
    pub fn write_new(&mut self, fits_dir: &Path) -> Result<PathBuf> {
        for m in self.models.values_mut() {
            m.all_effects = m.effect_entries();
        }
        let (path, version) = super::write_versioned(&fits_dir.join("rig"), |version| {
            self.version = version;
            serde_json::to_string_pretty(self).expect("rig model file serialises") + "\n"
        })?;
        self.version = version;
        Ok(path)
    }

    /// The shared parameter `name`, if recorded.
    pub fn shared(&self, name: &str) -> Option<&SharedParam> {
        self.shared.iter().find(|s| s.name == name)
    }
}
