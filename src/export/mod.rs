//! Exports of fitted models for the robot: C99 for the TI C2000 controller ([`c`]),
//! MATLAB function files for Simulink and MATLAB optimisers ([`matlab`]), and a Python
//! module a trajectory optimiser can differentiate ([`python`]: math, numpy, CasADi).
//!
//! Both evaluate exactly what the library evaluates, with the same formulas and
//! branches: the pump force of [`PumpModel`] (`boyle` and
//! `stagewise`), the quasi-static actuator force of
//! [`ActuatorModel`], and the transient `delta(t)` of
//! [`TransientModel`] stepped at a fixed sample
//! time. The APIs are SI: m, m/s, Pa gauge, N, s. A fitted `load-cell-offset` is left
//! out, with a comment saying so: it is the test rig's sensor reading off, not a force the
//! robot's controller should add.
//!
//! Each model file becomes `sysid_<kind>.h` + `sysid_<kind>.c` (C) or `sysid_<kind>.m`
//! (MATLAB); Python writes one module, `sysid_model.py`, for all of them. So one call
//! exports at most one model of each kind. Every file is written whole or not at all.
//! The C export can add ±1σ variants of each model for robust-control studies
//! ([`variants`]).
//!
//! A boyle pump, an actuator or a transient model that holds user effects (an effect
//! file's formulas, `extra.user_effects`) gets each effect's force and pressure terms
//! written from the parsed formula ([`formula`], [`user`], [`user_script`]), and the
//! model's force with the force terms added where it is computed (the transient's
//! `F = F_scale delta + T`, [`user_transient`]). Nothing of the effect file reaches the
//! code but numbers and checked identifiers ([`formula::ident`]: an effect's `-` as `_`,
//! any other non-identifier refused); its path, sha256 and units reach comments only,
//! on one line ([`user::comment_safe`]). States of user effects (issue 25, item 5) are
//! arguments and functions of [`user::Term`], integrated by the caller ([`user_states`]).

pub mod c;
pub mod formula;
pub mod matlab;
pub mod python;
pub mod rig;
pub mod user;
pub mod user_script;
pub mod user_states;
pub mod user_transient;
pub mod variants;

use crate::dataset::Kind;
use crate::model::actuator::ActuatorModel;
use crate::model::pump::PumpModel;
use crate::model::transient::TransientModel;
use crate::modelfile::ModelFile;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// The target language of an export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// a C99 header and source per model
    C,
    /// a MATLAB function file per model
    Matlab,
    /// one Python module for all the models (math, numpy and CasADi backends)
    Python,
}

impl Format {
    /// Parse `c`, `matlab` or `python`.
    pub fn from_name(name: &str) -> Option<Format> {
        match name.trim().to_ascii_lowercase().as_str() {
            "c" => Some(Format::C),
            "matlab" | "m" => Some(Format::Matlab),
            "python" | "py" => Some(Format::Python),
            _ => None,
        }
    }
}

/// A loaded model, ready to be written out.
#[derive(Debug, Clone)]
pub enum Evaluator {
    /// a pump model
    Pump(PumpModel),
    /// an actuator model
    Actuator(ActuatorModel),
    /// a transient model
    Transient(TransientModel),
}

/// A model file with the path it was read from (the exports name it) and its evaluator.
#[derive(Debug, Clone)]
pub struct Source {
    /// the model file's path, as given
    pub path: String,
    /// the file
    pub file: ModelFile,
    /// what the file evaluates to
    pub model: Evaluator,
    /// hex sha256 of the model file's bytes (read from disk), or of the JSON `sysid` would
    /// write for it (built in memory)
    pub sha256: String,
    /// the model's user effects, checked for writing (none: the catalogue's only)
    pub user: user::UserTerms,
}

impl Source {
    /// Load a model file from disk.
    pub fn load(path: &Path) -> Result<Source> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let mut s = Source::new(path.display().to_string(), ModelFile::load(path)?)?;
        s.sha256 = crate::modelfile::sha256_hex(&bytes);
        Ok(s)
    }

    /// From a model file already in memory; `path` is what the exports say it came from.
    pub fn new(path: String, file: ModelFile) -> Result<Source> {
        let user = user::UserTerms::of(&file, &path)?;
        let model = match file.kind {
            Kind::Pump => Evaluator::Pump(PumpModel::from_model_file(&file)?),
            Kind::Actuator => Evaluator::Actuator(ActuatorModel::from_model_file(&file)?),
            Kind::Transient => Evaluator::Transient(TransientModel::from_model_file(&file)?),
        };
        if !user.is_empty() {
            match &model {
                Evaluator::Pump(PumpModel::Stagewise(_)) => {
                    return Err(Error::ModelFile {
                        path: path.into(),
                        message: format!(
                            "the {} model `{}` has user effects, which the exports write into boyle pump, actuator and transient models only; export a boyle pump model",
                            file.kind.name(),
                            file.model
                        ),
                    })
                }
                Evaluator::Transient(_) => user_transient::check(&user, &path)?,
                Evaluator::Pump(PumpModel::Boyle { .. }) | Evaluator::Actuator(_) => {}
            }
        }
        let json = serde_json::to_string_pretty(&file).expect("model file serialises") + "\n";
        Ok(Source {
            sha256: crate::modelfile::sha256_hex(json.as_bytes()),
            path,
            file,
            model,
            user,
        })
    }

    /// The stem of the exported files, `sysid_<kind>`.
    pub fn stem(&self) -> String {
        format!("sysid_{}", self.file.kind.name())
    }
}

/// Options of an export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// C, MATLAB or Python
    pub format: Format,
    /// C: evaluate in `float` instead of `double` (ignored for MATLAB and Python)
    pub float: bool,
}

/// Which parameter sets an export writes besides the nominal one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Variants {
    /// the nominal model only
    #[default]
    None,
    /// C only: also the model shifted by ±1σ along each principal axis of its
    /// parameters' covariance ([`variants`])
    Sigma,
}

impl Variants {
    /// Parse `none` or `sigma`.
    pub fn from_name(name: &str) -> Option<Variants> {
        match name.trim().to_ascii_lowercase().as_str() {
            "none" => Some(Variants::None),
            "sigma" => Some(Variants::Sigma),
            _ => None,
        }
    }
}

/// Write the exports of `sources` into `out_dir` (created if needed); returns the files
/// written. Refuses two models of one kind (their files would share a name).
pub fn export(sources: &[Source], out_dir: &Path, opts: Options) -> Result<Vec<PathBuf>> {
    export_with(sources, out_dir, opts, Variants::None)
}

/// [`export`], with the `variants` asked for. Every file is rendered before any is
/// written, so a model that has no covariance to shift along writes nothing.
pub fn export_with(
    sources: &[Source],
    out_dir: &Path,
    opts: Options,
    variants: Variants,
) -> Result<Vec<PathBuf>> {
    if variants == Variants::Sigma && opts.format != Format::C {
        return Err(Error::Data(
            "--variants sigma is written for --format c only; export the variants as C, or leave --variants off".into(),
        ));
    }
    let mut kinds = vec![];
    for s in sources {
        if kinds.contains(&s.file.kind) {
            return Err(Error::ModelFile {
                path: s.path.clone().into(),
                message: format!(
                    "a second {} model in one export; the files are named by kind (sysid_{}.*): export it into another --out folder",
                    s.file.kind.name(),
                    s.file.kind.name()
                ),
            });
        }
        kinds.push(s.file.kind);
    }
    let mut rendered = vec![];
    if opts.format == Format::Python {
        rendered.push(python::render(sources)?);
    }
    for s in sources {
        match opts.format {
            Format::C => rendered.extend(c::render(s, opts.float)?),
            Format::Matlab => rendered.push(matlab::render(s)?),
            Format::Python => {}
        }
        if variants == Variants::Sigma {
            rendered.extend(variants::render(s, opts.float)?);
        }
    }
    let mut written = vec![];
    for (name, text) in rendered {
        let path = out_dir.join(name);
        crate::files::write_atomic(&path, text.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}

/// The file's description for a comment block: path, version, model, effects, the data
/// and its sha256, and the parameters in file units with their standard errors.
pub(crate) fn provenance(s: &Source) -> Vec<String> {
    let f = &s.file;
    let mut out = vec![
        format!("model file: {}", s.path),
        format!(
            "kind {}, model {}, version v{:04}, schema {} v{}",
            f.kind.name(),
            f.model,
            f.version,
            f.schema,
            f.schema_version
        ),
        format!(
            "effects: {}",
            if f.effects.is_empty() {
                "none (baseline)".to_string()
            } else {
                f.effects
                    .iter()
                    .map(|e| e.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        ),
        format!(
            "written by sysid {} at {}{}",
            f.tool_version,
            f.created,
            f.parent
                .as_ref()
                .map(|p| format!(", refitted from {p}"))
                .unwrap_or_default()
        ),
    ];
    // the rig's sensor defects, not forces on the robot: a tare error (model::offset) and
    // transducers that trail the force and pressure (model::lag); each kind's own
    // parameters (the transient's F_off and tau_F alone)
    for (effect, does) in [
        (crate::model::Effect::LoadCellOffset, "offsets"),
        (crate::model::Effect::SensorLag, "delays"),
    ] {
        if f.effects.contains(&effect) {
            let names: Vec<&str> = effect.params(f.kind).iter().map(|p| p.name).collect();
            out.push(format!(
                "{} ({}) is left out: it {does} the rig's sensor readings, not the robot's force",
                effect.name(),
                names.join(", ")
            ));
        }
    }
    if f.data.is_empty() {
        out.push("data: none recorded".into());
    }
    for d in &f.data {
        out.push(format!(
            "data: {} ({} rows) sha256 {}",
            d.path, d.rows, d.sha256
        ));
    }
    out.extend(s.user.provenance());
    out.push("parameters (file units, value +- standard error):".into());
    for (name, p) in &f.parameters {
        out.push(format!("  {name} = {} +- {} {}", p.value, p.stderr, p.unit));
    }
    if !f.nuisance.is_empty() {
        out.push(format!(
            "per-log parameters: {} (see the model file)",
            f.nuisance.len()
        ));
    }
    // a path, a name or a unit with a newline in it must not end a comment's line
    out.iter().map(|l| user::comment_safe(l)).collect()
}

/// A finite number as a C / MATLAB / Python literal that reads back to the same f64.
pub(crate) fn num(v: f64) -> Result<String> {
    if !v.is_finite() {
        return Err(Error::Data(format!(
            "cannot export the non-finite value {v}"
        )));
    }
    // `{:e}` is the shortest representation that round-trips
    Ok(format!("{v:e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_round_trip_and_refuse_non_finite() {
        for v in [0.0, -0.0, 1.0, 101_325.0, 1.0 / 3.0, -2.5e-300, f64::MAX] {
            let s = num(v).unwrap();
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
        }
        assert!(num(f64::NAN).is_err() && num(f64::INFINITY).is_err());
    }

    #[test]
    fn formats_parse() {
        assert_eq!(Format::from_name("C"), Some(Format::C));
        assert_eq!(Format::from_name("matlab"), Some(Format::Matlab));
        assert_eq!(Format::from_name("python"), Some(Format::Python));
        assert_eq!(Format::from_name("fortran"), None);
    }
}
