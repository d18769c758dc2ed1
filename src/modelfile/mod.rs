//! Versioned model files, `fits/<kind>/vNNNN.json` (FORMATS.md "What sysid writes").
//!
//! A file is written whole or not at all (written to a temporary file, synced, then
//! hard-linked to its name, which fails rather than overwrite), and a version is never
//! overwritten: two fits at once get two versions.

use crate::dataset::{Excluded, FlagPolicy, Kind};
use crate::effect::Effect;
use crate::log::FlagKind;
use crate::rig::RawRig;
use crate::{Error, Result};

mod bounds;
pub mod effects;
pub mod extra;
pub mod matching;
pub mod per_log;
pub mod rig;
pub mod uncertainty;
pub mod user_effects;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The schema name every model file carries.
pub const SCHEMA: &str = "sysid.model";
/// The schema version this `sysid` writes and reads.
pub const SCHEMA_VERSION: u32 = 1;

/// A parameter as files and `--json` show it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// value, in `unit`
    pub value: f64,
    /// standard error, in `unit` (from the Jacobian at the optimum, scaled by the residual variance)
    pub stderr: f64,
    /// the unit (`mL`, `mm`, `N`, ...; "" when dimensionless)
    pub unit: &'static str,
}

/// Parameter covariance, in file units.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Covariance {
    /// parameter names, the order of rows and columns
    pub names: Vec<String>,
    /// the matrix (`null` where not finite)
    #[serde(deserialize_with = "matrix_or_null")]
    pub matrix: Vec<Vec<f64>>,
}

fn number_or_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn matrix_or_null<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Vec<Vec<f64>>, D::Error> {
    let m = Vec::<Vec<Option<f64>>>::deserialize(d)?;
    Ok(m.into_iter()
        .map(|r| r.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
        .collect())
}

/// Force and pressure figures; pressure is absent for models that do not predict it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Channels {
    /// force, N
    pub force_n: f64,
    /// tank pressure, kPa
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub pressure_kpa: Option<f64>,
}

/// Residual summary of one regime (pump: stage 1, transition, ...; actuator: a pressure; ...).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegimeSummary {
    /// regime name
    pub name: String,
    /// samples in it
    pub n: usize,
    /// RMS force residual, N
    pub rmse_force_n: f64,
    /// mean force residual (measured minus model), N: a bias shows here
    pub mean_force_n: f64,
}

/// A fit's metrics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// RMS residuals
    pub rmse: Channels,
    /// noise floors estimated from the data
    pub noise_floor: Channels,
    /// `chi^2 + k ln N` (PHYSICS.md section 7)
    pub bic: f64,
    /// chi^2 (residuals divided by their channel's noise floor)
    pub chi2: f64,
    /// scored samples N
    pub n_samples: usize,
    /// free parameters k, nuisance parameters included
    pub n_params: usize,
    /// per regime
    #[serde(default)]
    pub regimes: Vec<RegimeSummary>,
    /// per file (name = file path)
    #[serde(default)]
    pub files: Vec<RegimeSummary>,
    /// solver's termination and evaluation count
    #[serde(default)]
    pub solver: String,
}

/// One data file a model was fitted from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DataRef {
    /// its path under the data set's root (`instron/pump/pump_01.csv`,
    /// [`per_log::record_under_root`]); files written before keep the path as the fit was
    /// given it, relative to the folder it ran in
    pub path: String,
    /// sha256 of the bytes, hex
    pub sha256: String,
    /// data rows read
    pub rows: usize,
}

impl DataRef {
    /// Hash a file and record it.
    pub fn of(path: &Path, rows: usize) -> Result<DataRef> {
        Ok(DataRef {
            path: path.display().to_string(),
            sha256: sha256_file(path)?,
            rows,
        })
    }

    /// [`DataRef::of`] each `(path, rows)`, as many files at once as there are cores
    /// ([`crate::par::map`]);
    /// with `missing_ok`, a path that is not a file (a log built in memory) gets an empty
    /// hash rather than an error. The error reported is the first file's, in order.
    pub fn of_all(files: &[(PathBuf, usize)], missing_ok: bool) -> Result<Vec<DataRef>> {
        let one = |(p, rows): &(PathBuf, usize)| {
            if missing_ok && !p.is_file() {
                return Ok(DataRef {
                    path: p.display().to_string(),
                    sha256: String::new(),
                    rows: *rows,
                });
            }
            DataRef::of(p, *rows)
        };
        crate::par::map(files, one).into_iter().collect()
    }
}

/// Hex sha256 of a file's bytes, read a piece at a time (no copy of the whole file).
pub fn sha256_file(path: &Path) -> Result<String> {
    use sha2::Digest;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut hasher = sha2::Sha256::new();
    std::io::copy(
        &mut std::io::BufReader::with_capacity(1 << 18, file),
        &mut hasher,
    )
    .map_err(|e| Error::io(path, e))?;
    Ok(hex(&hasher.finalize()))
}

/// Lower-case hex of bytes.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Hex sha256 of bytes.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    hex(&sha2::Sha256::digest(bytes))
}

/// A model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    /// always [`SCHEMA`]
    pub schema: String,
    /// the schema version, [`SCHEMA_VERSION`] when written by this `sysid`
    pub schema_version: u32,
    /// pump, actuator or transient
    pub kind: Kind,
    /// which model of that kind (`boyle`, `stagewise`, `quasi-static`, `ode2`)
    pub model: String,
    /// the catalogue's effects included, by their stable names
    pub effects: Vec<Effect>,
    /// every effect included, the catalogue's and the user's, each marked with its source
    /// ([`effects::EffectEntry`]); written with every file, empty in files written before
    #[serde(default)]
    pub all_effects: Vec<effects::EffectEntry>,
    /// the model's parameters, by PHYSICS.md name
    pub parameters: BTreeMap<String, ParamOwned>,
    /// per-log nuisance parameters (initial tank pressures, ...), by `file:name`
    #[serde(default)]
    pub nuisance: BTreeMap<String, ParamOwned>,
    /// covariance of the parameters (file units)
    pub covariance: Covariance,
    /// metrics
    pub metrics: Metrics,
    /// the data it was fitted from
    pub data: Vec<DataRef>,
    /// the data set's root when the fit ran, resolved: where `validate` and `report` look
    /// for the data without `--data` (absent in files written before)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data_root: Option<String>,
    /// the rig, as its `rig.toml` says
    pub rig: RawRig,
    /// `sysid` version that wrote it
    pub tool_version: String,
    /// when, RFC 3339 UTC
    pub created: String,
    /// the model file this was refitted from
    #[serde(default)]
    pub parent: Option<String>,
    /// this file's version number (the NNNN of vNNNN.json); set when written
    #[serde(default)]
    pub version: u32,
    /// anything model-specific (derived figures such as omega_n and zeta, per-stroke knees)
    #[serde(default)]
    pub extra: serde_json::Value,
    /// the flagged rows the fit left out, per file and stretch
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub excluded: Vec<Excluded>,
    /// the flag kinds whose rows were left out; `None` (files before this field) is the
    /// default policy, an empty list `--keep-flagged`
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exclude_flags: Option<Vec<FlagKind>>,
    /// the loss the fit minimised, when not the sum of squares (`huber`, `soft-l1`)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss: Option<String>,
    /// how sure each parameter is: 95 % intervals, the correlation matrix, confounding
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<uncertainty::Uncertainty>,
}

/// [`Param`] with an owned unit, as read back from a file. JSON has no NaN: a value or
/// standard error that was not finite is written as `null` and read back as NaN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamOwned {
    /// value, in `unit`
    #[serde(deserialize_with = "number_or_null")]
    pub value: f64,
    /// standard error, in `unit`
    #[serde(deserialize_with = "number_or_null")]
    pub stderr: f64,
    /// unit
    pub unit: String,
}

impl From<Param> for ParamOwned {
    fn from(p: Param) -> Self {
        ParamOwned {
            value: p.value,
            stderr: p.stderr,
            unit: p.unit.to_string(),
        }
    }
}

impl ModelFile {
    /// A new model file of this kind and model with the envelope filled in.
    pub fn new(kind: Kind, model: &str, effects: Vec<Effect>, rig: RawRig) -> ModelFile {
        ModelFile {
            schema: SCHEMA.into(),
            schema_version: SCHEMA_VERSION,
            kind,
            model: model.into(),
            effects,
            all_effects: vec![],
            parameters: BTreeMap::new(),
            nuisance: BTreeMap::new(),
            covariance: Covariance::default(),
            metrics: Metrics::default(),
            data: vec![],
            data_root: None,
            rig,
            tool_version: crate::TOOL_VERSION.into(),
            created: now_rfc3339(),
            parent: None,
            version: 0,
            extra: serde_json::Value::Null,
            excluded: vec![],
            exclude_flags: None,
            loss: None,
            uncertainty: None,
        }
    }

    /// The loss the fit minimised (squares for files that name none).
    pub fn fit_loss(&self) -> crate::stats::Loss {
        self.loss
            .as_deref()
            .and_then(crate::stats::Loss::from_name)
            .unwrap_or_default()
    }

    /// The flag policy the fit used, to refit or compare under the same one.
    pub fn flag_policy(&self) -> FlagPolicy {
        match &self.exclude_flags {
            None => FlagPolicy::default(),
            Some(kinds) => FlagPolicy {
                exclude: kinds.clone(),
            },
        }
    }

    /// The effects for people: `"seal-friction, leak"`, or `"baseline"` when there are none.
    pub fn effects_label(&self) -> String {
        let mut names: Vec<String> = self.effects.iter().map(|e| e.name().to_string()).collect();
        names.extend(user_effects::names(self));
        if names.is_empty() {
            "baseline".to_string()
        } else {
            names.join(", ")
        }
    }

    /// A parameter's value in file units, if present.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.parameters.get(name).map(|p| p.value)
    }

    /// Read a model file, checking its schema name and version.
    pub fn load(path: &Path) -> Result<ModelFile> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parse the text of a model file, checking its schema name and version; `path` is
    /// used in messages. What [`ModelFile::load`] does once the file is read (and what the
    /// `model_file` fuzz target drives).
    pub fn parse(text: &str, path: &Path) -> Result<ModelFile> {
        let bad = |m: String| Error::ModelFile {
            path: path.to_path_buf(),
            message: m,
        };
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| bad(format!("line {}, column {}: {e}", e.line(), e.column())))?;
        let schema = v.get("schema").and_then(|s| s.as_str()).unwrap_or("");
        if schema != SCHEMA {
            return Err(bad(format!(
                "not a sysid model file (schema \"{schema}\", expected \"{SCHEMA}\")"
            )));
        }
        let ver = v
            .get("schema_version")
            .and_then(|s| s.as_u64())
            .unwrap_or(0);
        if ver as u32 > SCHEMA_VERSION {
            return Err(bad(format!(
                "schema version {ver} is newer than this sysid reads (version {SCHEMA_VERSION}); upgrade sysid"
            )));
        }
        if ver as u32 != SCHEMA_VERSION {
            return Err(bad(format!(
                "schema version {ver} is not one this sysid reads (version {SCHEMA_VERSION})"
            )));
        }
        // parsed again from the text, not from `v`, so that a bad field's error says where
        serde_json::from_str(text)
            .map_err(|e| bad(format!("line {}, column {}: {e}", e.line(), e.column())))
    }

    /// Write as the next free version in `fits_dir/<kind>/`, whole or not at all, never
    /// overwriting, with `all_effects` listed from `effects` and `extra.user_effects`.
    /// Returns the path written and sets `self.version`.
    pub fn write_new(&mut self, fits_dir: &Path) -> Result<PathBuf> {
        let dir = fits_dir.join(self.kind.name());
        self.all_effects = self.effect_entries();
        let (path, version) = write_versioned(&dir, |version| {
            self.version = version;
            serde_json::to_string_pretty(self).expect("model file serialises") + "\n"
        })?;
        self.version = version;
        Ok(path)
    }
}

/// Write the text `text_of(version)` as `dir/vNNNN.json` at the next free version, whole
/// or not at all and never overwriting (a temporary file, synced, then hard-linked to
/// its name; a version taken meanwhile moves it to the next). Returns the path and the
/// version.
pub(crate) fn write_versioned(
    dir: &Path,
    mut text_of: impl FnMut(u32) -> String,
) -> Result<(PathBuf, u32)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let tmp = dir.join(format!(".tmp-{}-{}", std::process::id(), unique()));
    let mut version = next_version(dir)?;
    loop {
        let text = text_of(version);
        {
            let mut f = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
            f.write_all(text.as_bytes())
                .map_err(|e| Error::io(&tmp, e))?;
            f.sync_all().map_err(|e| Error::io(&tmp, e))?;
        }
        let target = dir.join(format!("v{version:04}.json"));
        match std::fs::hard_link(&tmp, &target) {
            Ok(()) => {
                let _ = std::fs::remove_file(&tmp);
                return Ok((target, version));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                version += 1;
            }
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                return Err(Error::io(&target, e));
            }
        }
    }
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    t ^ N
        .fetch_add(1, Ordering::Relaxed)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

/// The versions present in a kind's folder, ascending.
pub fn versions(dir: &Path) -> Result<Vec<(u32, PathBuf)>> {
    let mut out = vec![];
    if !dir.is_dir() {
        return Ok(out);
    }
    for e in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let p = e.map_err(|e| Error::io(dir, e))?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if let Some(n) = name
            .strip_prefix('v')
            .and_then(|r| r.strip_suffix(".json"))
            .and_then(|n| n.parse::<u32>().ok())
        {
            out.push((n, p));
        }
    }
    out.sort();
    Ok(out)
}

fn next_version(dir: &Path) -> Result<u32> {
    Ok(versions(dir)?.last().map(|(n, _)| n + 1).unwrap_or(1))
}

/// Now as RFC 3339 UTC (`2026-12-15T03:47:50Z`).
pub fn now_rfc3339() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // civil-from-days (Howard Hinnant's algorithm)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests;
