//! `--effect-file` and a data set's `effects.toml`: which `--add` names are user effects,
//! and fitting them beside a `fit-*` command's model.

use std::path::{Path, PathBuf};
use sysid::dataset::{Dataset, Kind};
use sysid::diagnose::Subject;
use sysid::effect_file::{self, record, EffectFile, UserEffect};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;

/// The `--effect-file` flag every command that fits takes.
#[derive(clap::Args, Default)]
pub struct EffectFileArg {
    /// user-defined effects (TOML: [effects.NAME] with kinds, force and params); default:
    /// the data set's effects.toml, when it has one
    #[arg(long, value_name = "FILE")]
    pub effect_file: Option<PathBuf>,
}

/// The effect file, as found, and how model files record where it is.
pub struct Found {
    /// the file, checked
    pub file: EffectFile,
    /// the path model files record: as given with `--effect-file`, else `effects.toml`
    /// (relative to the data set)
    pub label: String,
}

impl EffectFileArg {
    /// `--effect-file`, else the data set's `effects.toml`, else none.
    pub fn find(&self, ds: &Dataset) -> anyhow::Result<Option<Found>> {
        if let Some(p) = &self.effect_file {
            return Ok(Some(Found {
                file: EffectFile::load(p)?,
                label: p.display().to_string(),
            }));
        }
        let p = ds.root.join(effect_file::FILE_NAME);
        if p.is_file() {
            return Ok(Some(Found {
                file: EffectFile::load(&p)?,
                label: effect_file::FILE_NAME.to_string(),
            }));
        }
        Ok(None)
    }
}

/// Split `--add` names into the catalogue's and the user effects' (those `found` declares);
/// a name in neither is an error that lists both.
pub fn split_add(
    kind: Kind,
    add: &[String],
    found: Option<&Found>,
) -> anyhow::Result<(Vec<String>, Vec<String>)> {
    let (mut cat, mut user) = (vec![], vec![]);
    for a in add
        .iter()
        .flat_map(|a| a.split(','))
        .map(str::trim)
        .filter(|a| !a.is_empty())
    {
        match found.and_then(|f| f.file.get(a)) {
            Some(e) if !e.kinds.contains(&kind) => {
                return Err(super::bad(format!(
                    "--add {a}: the user effect in {} applies to {} logs, not {}",
                    found.map_or(String::new(), |f| f.file.path.display().to_string()),
                    e.kinds
                        .iter()
                        .map(|k| k.name())
                        .collect::<Vec<_>>()
                        .join(", "),
                    kind.name()
                )))
            }
            Some(_) if user.iter().any(|u| u == a) => {
                return Err(super::bad(format!("--add {a}: given twice")))
            }
            Some(_) => user.push(a.to_string()),
            None if Effect::from_name(a).is_none() && found.is_some() => {
                let f = found.expect("checked");
                return Err(super::bad(format!(
                    "--add {a}: unknown effect; {} effects are: {}; the user effects of {} are: {}",
                    kind.name(),
                    Effect::names_for(kind).join(", "),
                    f.file.path.display(),
                    f.file.names_for(kind).join(", ")
                )));
            }
            None => cat.push(a.to_string()),
        }
    }
    Ok((cat, user))
}

/// Whether any `--add` name is not in the catalogue (so an effect file is needed).
pub fn wants_user(add: &[String]) -> bool {
    add.iter()
        .flat_map(|a| a.split(','))
        .map(str::trim)
        .any(|a| !a.is_empty() && Effect::from_name(a).is_none())
}

/// The user effects of a fit: the parent's (`--from`), then the `--add`ed ones, each
/// looked up in the effect file.
pub fn lineage<'f>(
    parent: Option<&ModelFile>,
    add: &[String],
    found: Option<&'f Found>,
) -> anyhow::Result<Vec<&'f UserEffect>> {
    let mut names = parent.map(record::names).unwrap_or_default();
    for a in add {
        if names.contains(a) {
            return Err(super::bad(format!(
                "--add {a}: the model already has it (user effects: {})",
                names.join(", ")
            )));
        }
        names.push(a.clone());
    }
    names
        .iter()
        .map(|n| {
            found.and_then(|f| f.file.get(n)).ok_or_else(|| {
                super::bad(format!(
                    "the parent's user effect `{n}` is in no effect file: give the one it came from with --effect-file or put it in the data set as {}",
                    effect_file::FILE_NAME
                ))
            })
        })
        .collect()
}

/// Fit `user` effects beside `base` on `subject`, recording the effect file as `found` says.
pub fn fit(
    subject: &dyn Subject,
    base: ModelFile,
    user: &[&UserEffect],
    found: Option<&Found>,
) -> anyhow::Result<ModelFile> {
    let Some(f) = found.filter(|_| !user.is_empty()) else {
        return Ok(base);
    };
    Ok(effect_file::fit::fit_user_effects(
        subject, &base, user, &f.file, &f.label,
    )?)
}

/// The effect file a model file's user effects came from, found again for a refit on `data`.
pub fn for_refit(m: &ModelFile, data: &Path) -> anyhow::Result<Option<Found>> {
    let recs = record::records(m)?;
    Ok(record::find_file(m, data)?.map(|file| Found {
        file,
        label: recs[0].file.clone(),
    }))
}
