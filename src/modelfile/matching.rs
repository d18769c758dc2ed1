//! Which of a model file's records each log of a data set is (issue 26). A model file
//! records each log by its path under the data set's root and the sha256 of its bytes
//! (`data`), and keys its per-log values (`nuisance`, a transient's `extra.f_ref_n`) by
//! that path. A log is its record when it has the record's path under the data set and
//! the record's bytes; else when it has the record's bytes under another name. So a data
//! set moved, copied or mounted elsewhere still matches, a renamed log is still found, and
//! the answer does not depend on the folder the command runs from.
//!
//! Files written before paths were recorded under the root keep the path as the fit was
//! given it (`data/instron/pump/pump_01.csv`, relative to the folder the fit ran in): such
//! a record names a log when it ends with the log's path under the data set, or names the
//! same file from here ([`super::per_log::same_log`]), and the bytes agree.
//!
//! What matches nothing is [`Unmatched`]: the library returns it, the command line warns
//! and lists it (`"unmatched"` in `--json`). Its values are never silently put to another
//! log.

use super::per_log::same_log;
use super::{sha256_file, ModelFile};
use crate::Result;
use std::path::{Component, Path, PathBuf};

/// Which side of the match an [`Unmatched`] path is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// a log the model file records, which no log of the data set is
    Record,
    /// a log of the data set, which no record of the model file is
    Log,
}

/// A record that no log of the data set is, or a log that no record is.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Unmatched {
    /// `record` or `log`
    pub side: Side,
    /// the record's path as the model file has it, or the log's path as given
    pub path: String,
    /// for a record: the log that has its path under the data set but other bytes
    /// (changed since the fit, or another data set's)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub changed: Option<String>,
    /// what follows, in a sentence
    pub meaning: String,
}

/// A model file's records matched to a data set's logs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Matching {
    /// each matched record's path as the model file has it, and its log's path as given
    pub pairs: Vec<(String, PathBuf)>,
    /// the records and the logs that matched nothing, records first
    pub unmatched: Vec<Unmatched>,
}

/// One record: a path the model file names a log by, and that log's sha256 ("" when the
/// file does not say).
#[derive(Debug, Clone)]
struct Record {
    path: String,
    sha256: String,
}

/// The logs `m` names: its `data`, then any path its per-log values name that `data`
/// does not list.
fn records(m: &ModelFile) -> Vec<Record> {
    let mut out: Vec<Record> = m
        .data
        .iter()
        .map(|d| Record {
            path: d.path.clone(),
            sha256: d.sha256.clone(),
        })
        .collect();
    for p in value_paths(m) {
        if !out.iter().any(|r| r.path == p) {
            out.push(Record {
                path: p,
                sha256: String::new(),
            });
        }
    }
    out
}

/// The paths `m`'s per-log values are keyed by, with the names of the values.
fn values(m: &ModelFile) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = m
        .nuisance
        .keys()
        .filter_map(|k| k.rsplit_once(':'))
        .map(|(p, name)| (p.to_string(), name.to_string()))
        .collect();
    if let Ok(e) = m.transient_extra() {
        out.extend(e.f_ref_n.keys().map(|p| (p.clone(), "F_ref".to_string())));
    }
    out
}

fn value_paths(m: &ModelFile) -> Vec<String> {
    let mut out: Vec<String> = values(m).into_iter().map(|(p, _)| p).collect();
    out.dedup();
    out
}

/// The names of the values `m` keeps for the log recorded as `path` (all its per-log
/// values' names when `path` is None), `, `-joined; "none" when it keeps none.
fn names(m: &ModelFile, path: Option<&str>) -> String {
    let mut n: Vec<String> = values(m)
        .into_iter()
        .filter(|(p, _)| path.is_none_or(|x| x == p))
        .map(|(_, n)| n)
        .collect();
    n.sort();
    n.dedup();
    if n.is_empty() {
        "none".into()
    } else {
        n.join(", ")
    }
}

/// Whether `m` keeps any value per log: when it keeps none, nothing is looked up by log.
pub fn keeps_values(m: &ModelFile) -> bool {
    !values(m).is_empty()
}

/// `log`'s path under `root`, `/`-separated (`instron/pump/pump_01.csv`): by its
/// spelling when `log` is spelled below `root` (as [`crate::dataset::Dataset`] lists its
/// logs), else through both resolved; None when it is not below it.
pub fn under_root(root: &Path, log: &Path) -> Option<String> {
    let rest = match log.strip_prefix(root) {
        Ok(r) => r.to_path_buf(),
        Err(_) => {
            let (r, l) = (root.canonicalize().ok()?, log.canonicalize().ok()?);
            l.strip_prefix(&r).ok()?.to_path_buf()
        }
    };
    let mut parts = vec![];
    for c in rest.components() {
        match c {
            Component::Normal(s) => parts.push(s.to_str()?.to_string()),
            Component::CurDir => {}
            _ => return None,
        }
    }
    (!parts.is_empty()).then(|| parts.join("/"))
}

/// Whether a record's `path` names the log at `rel` under the data set (`log` as given):
/// the same path under the root, a path as an older fit was given it that ends with it,
/// or a path that names the same file from here.
fn names_log(path: &str, rel: Option<&str>, log: &Path) -> bool {
    let p = path.replace('\\', "/");
    rel.is_some_and(|rel| p == rel || p.ends_with(&format!("/{rel}"))) || same_log(path, log)
}

/// The first 12 hex digits of a sha256 and `...`, for sentences ("none recorded" for none).
fn short(sha: &str) -> String {
    if sha.is_empty() {
        "none recorded".into()
    } else {
        format!("{}...", &sha[..sha.len().min(12)])
    }
}

/// Match `m`'s records to `logs`, the logs of the data set at `root` (paths as given):
/// first each log to the record with its path under the data set and its bytes, then each
/// log left to a record left with its bytes (a renamed log). Every log is hashed (as many
/// at once as there are cores); a log that cannot be read is an error naming it.
pub fn match_logs(m: &ModelFile, root: &Path, logs: &[PathBuf]) -> Result<Matching> {
    let recs = records(m);
    let hashes = crate::par::map(logs, |p| sha256_file(p))
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
    let bytes_agree = |r: &Record, j: usize| r.sha256.is_empty() || r.sha256 == hashes[j];
    let mut claimed: Vec<Option<usize>> = vec![None; recs.len()];
    let mut changed: Vec<Option<usize>> = vec![None; recs.len()];
    let mut found = vec![false; logs.len()];
    for (j, log) in logs.iter().enumerate() {
        let rel = under_root(root, log);
        for (i, r) in recs.iter().enumerate() {
            if claimed[i].is_some() || !names_log(&r.path, rel.as_deref(), log) {
                continue;
            }
            if bytes_agree(r, j) {
                claimed[i] = Some(j);
                found[j] = true;
                break;
            }
            changed[i] = Some(j);
        }
    }
    for j in 0..logs.len() {
        if found[j] {
            continue;
        }
        if let Some(i) = (0..recs.len()).find(|&i| {
            claimed[i].is_none() && !recs[i].sha256.is_empty() && recs[i].sha256 == hashes[j]
        }) {
            claimed[i] = Some(j);
            found[j] = true;
        }
    }
    let mut out = Matching::default();
    for (i, r) in recs.iter().enumerate() {
        match claimed[i] {
            Some(j) => out.pairs.push((r.path.clone(), logs[j].clone())),
            None => out.unmatched.push(unmatched_record(
                m,
                r,
                changed[i].map(|j| (&logs[j], hashes[j].as_str())),
            )),
        }
    }
    for (j, log) in logs.iter().enumerate().filter(|(j, _)| !found[*j]) {
        out.unmatched.push(Unmatched {
            side: Side::Log,
            path: log.display().to_string(),
            changed: None,
            meaning: format!(
                "no record of the model file is this log (by its path under the data set with its bytes, or by its bytes, sha256 {}): its per-log values ({}) are estimated from its own readings",
                short(&hashes[j]),
                names(m, None)
            ),
        });
    }
    Ok(out)
}

fn unmatched_record(m: &ModelFile, r: &Record, changed: Option<(&PathBuf, &str)>) -> Unmatched {
    let values = names(m, Some(&r.path));
    let meaning = match changed {
        Some((log, sha)) => format!(
            "{} has its path under the data set but other bytes (sha256 {}, recorded {}): it changed since the fit, or is another data set's; the model file's values for it ({values}) are not used",
            log.display(),
            short(sha),
            short(&r.sha256)
        ),
        None => format!(
            "no log of the data set is this record (by its path under the data set with its bytes, or by its bytes, sha256 {}): the model file's values for it ({values}) are not used",
            short(&r.sha256)
        ),
    };
    Unmatched {
        side: Side::Record,
        path: r.path.clone(),
        changed: changed.map(|(l, _)| l.display().to_string()),
        meaning,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Kind;
    use crate::modelfile::{DataRef, ParamOwned};
    use crate::rig::RawRig;

    /// A data set at `root` with logs `a.csv` and `b.csv` of distinct bytes, and a model
    /// file recording them as `prefix` + `instron/actuator/NAME`, with a `P_t0` each.
    fn setup(root: &Path, prefix: &str) -> (ModelFile, Vec<PathBuf>) {
        let dir = root.join("instron/actuator");
        std::fs::create_dir_all(&dir).unwrap();
        let mut m = ModelFile::new(Kind::Actuator, "quasi-static", vec![], RawRig::default());
        let mut logs = vec![];
        for (name, text) in [("a.csv", "1\n"), ("b.csv", "2\n")] {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            let mut d = DataRef::of(&p, 1).unwrap();
            d.path = format!("{prefix}instron/actuator/{name}");
            m.nuisance.insert(
                format!("{}:P_t0", d.path),
                ParamOwned {
                    value: 100.0,
                    stderr: 1.0,
                    unit: "kPa".into(),
                },
            );
            m.data.push(d);
            logs.push(p);
        }
        (m, logs)
    }

    #[test]
    fn a_moved_data_set_and_an_older_files_paths_match_by_path_under_the_root() {
        let tmp = tempfile::tempdir().unwrap();
        for prefix in ["", "data/", "/somewhere/else/data/"] {
            let root = tmp.path().join(format!("set{}", prefix.len()));
            let (m, logs) = setup(&root, prefix);
            let found = match_logs(&m, &root, &logs).unwrap();
            assert!(found.unmatched.is_empty(), "{prefix}: {found:?}");
            assert_eq!(found.pairs.len(), 2);
            for ((rec, log), want) in found.pairs.iter().zip(&logs) {
                assert_eq!(log, want);
                assert!(rec.ends_with(log.file_name().unwrap().to_str().unwrap()));
            }
        }
    }

    #[test]
    fn a_renamed_log_matches_by_its_bytes_and_a_changed_one_matches_nothing() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path();
        let (m, logs) = setup(root, "");
        let renamed = root.join("instron/actuator/z.csv");
        std::fs::rename(&logs[0], &renamed).unwrap();
        std::fs::write(&logs[1], "2\n3\n").unwrap();
        let found = match_logs(&m, root, &[logs[1].clone(), renamed.clone()]).unwrap();
        assert_eq!(
            found.pairs,
            vec![("instron/actuator/a.csv".to_string(), renamed)]
        );
        let u = &found.unmatched;
        assert_eq!(u.len(), 2, "{u:?}");
        assert_eq!(
            (u[0].side, u[0].path.as_str()),
            (Side::Record, "instron/actuator/b.csv")
        );
        assert_eq!(
            u[0].changed.as_deref(),
            Some(logs[1].display().to_string().as_str())
        );
        assert!(u[0].meaning.contains("P_t0"), "{}", u[0].meaning);
        assert_eq!(u[1].side, Side::Log);
        assert_eq!(u[1].path, logs[1].display().to_string());
    }

    #[test]
    fn a_log_below_the_root_is_named_by_its_path_under_it() {
        let r = Path::new("cases/act");
        assert_eq!(
            under_root(r, Path::new("cases/act/instron/pump/p.csv")).as_deref(),
            Some("instron/pump/p.csv")
        );
        assert_eq!(
            under_root(Path::new(""), Path::new("transient/t.csv")).as_deref(),
            Some("transient/t.csv")
        );
        assert_eq!(
            under_root(Path::new("."), Path::new("./transient/t.csv")).as_deref(),
            Some("transient/t.csv")
        );
        assert_eq!(under_root(r, Path::new("elsewhere/p.csv")), None);
    }
}
