//! `--effect-file` and a data set's `effects.toml`: which `--effects` and `--add` names
//! are user effects, and fitting them beside a `fit-*` command's model.

use std::path::{Path, PathBuf};
use sysid::dataset::{Dataset, Kind};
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

/// A fit's lineage, resolved: the parent, the data set, the effect file found, the
/// catalogue effects to fit and the user effects (`--effects`' when it is given, else the
/// parent's; then the `--add`ed ones).
pub struct Lineage {
    /// the `--from` model file
    pub parent: Option<ModelFile>,
    /// the data set, opened
    pub ds: Dataset,
    /// the effect file, when one is needed and found
    pub found: Option<Found>,
    /// the catalogue effects of the new model
    pub effects: Vec<Effect>,
    /// the user effects' names, each in `found`
    user: Vec<String>,
}

impl Lineage {
    /// Resolve `r` for its kind. The data set is opened first only when an effect file may
    /// be needed, so that a bad `--effects` or `--add` name is refused before the logs are
    /// read; every user effect named is found in the effect file or refused. `--effects`,
    /// when given, lists the model's effects, catalogue and user alike, in place of the
    /// parent's (its parameters still start the fit).
    pub fn resolve<K: super::fit_args::FitKind>(
        r: &super::fit_args::FitArgs<K>,
    ) -> anyhow::Result<Lineage> {
        let kind = K::KIND;
        let parent = r.from.as_deref().map(super::load_model).transpose()?;
        let user_lineage = parent
            .as_ref()
            .is_some_and(|m| !record::names(m).is_empty());
        let listed = std::slice::from_ref(&r.effects);
        let (ds, found) = if wants_user(&r.add)
            || wants_user(listed)
            || user_lineage
            || r.effect_file.effect_file.is_some()
        {
            let ds = super::open_with(&r.path, kind, &r.flags)?;
            let found = r.effect_file.find(&ds)?;
            (Some(ds), found)
        } else {
            (None, None)
        };
        let (add, user_add) = split_names("--add", kind, &r.add, found.as_ref())?;
        let (cat, user_listed) = split_names("--effects", kind, listed, found.as_ref())?;
        let given = !r.effects.trim().is_empty();
        let effects = if given && cat.is_empty() {
            // user effects only: no catalogue effect of the parent's, which is still
            // checked for its kind
            let other_kind = parent.as_ref().filter(|p| p.kind != kind);
            sysid::identify::catalogue_effects(kind, "", other_kind, &add)?
        } else {
            sysid::identify::catalogue_effects(kind, &cat.join(","), parent.as_ref(), &add)?
        };
        let user_parent = parent.as_ref().filter(|_| !given);
        let user_names: Vec<String> = user_listed.into_iter().chain(user_add).collect();
        let user = lineage(user_parent, &user_names, found.as_ref())?
            .into_iter()
            .map(|e| e.name.clone())
            .collect();
        let ds = match ds {
            Some(ds) => ds,
            None => super::open_with(&r.path, kind, &r.flags)?,
        };
        Ok(Lineage {
            parent,
            ds,
            found,
            effects,
            user,
        })
    }

    /// The user effects, from the effect file.
    pub fn user(&self) -> Vec<&UserEffect> {
        let file = self.found.as_ref().map(|f| &f.file);
        self.user
            .iter()
            .filter_map(|n| file.and_then(|f| f.get(n)))
            .collect()
    }
}

/// Split the effect names of `flag` (`--effects` or `--add`, each value `NAME,...`) into
/// the catalogue's and the user effects' (those `found` declares); a name in neither is an
/// error that lists both.
pub fn split_names(
    flag: &str,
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
                    "{flag} {a}: the user effect in {} applies to {} logs, not {}",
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
                return Err(super::bad(format!("{flag} {a}: given twice")))
            }
            Some(_) => user.push(a.to_string()),
            None if Effect::from_name(a).is_none() && found.is_some() => {
                let f = found.expect("checked");
                return Err(super::bad(format!(
                    "{flag} {a}: unknown effect; {} effects are: {}; the user effects of {} are: {}",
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

/// Whether any `--effects` or `--add` name is not in the catalogue (so an effect file is
/// needed).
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

/// The effect file a model file's user effects came from, found again for a refit on `data`.
pub fn for_refit(m: &ModelFile, data: &Path) -> anyhow::Result<Option<Found>> {
    let recs = record::records(m)?;
    Ok(record::find_file(m, data)?.map(|file| Found {
        file,
        label: recs[0].file.clone(),
    }))
}
