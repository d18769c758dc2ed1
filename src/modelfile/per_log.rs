//! Values a model file keeps per log (`nuisance`: `instron/actuator/actuator_01.csv:P_t0`;
//! `extra.f_ref_n`: by path), keyed by the log's path under the data set's root
//! ([`record_under_root`], when the fit is written). Before a lookup, [`for_dataset`]
//! matches the records to the logs of the data set at hand ([`super::matching`]) and keys
//! the values by the logs' paths as given, so [`per_log`] and [`by_log`] find them by
//! spelling. Files written before keep the paths as the fit was given them; a log named
//! otherwise later (`./data/...`, an absolute path, a path through a link) is the same
//! log when the two paths name the same file from here ([`same_log`]).

use super::extra::Extra;
use super::matching::{self, Matching, Unmatched};
use super::ModelFile;
use crate::dataset::Dataset;
use crate::Result;
use std::collections::BTreeMap;
use std::path::Path;

/// Whether `key_path` (as a model file recorded it) and `log` name the same file: the
/// same spelling, or both resolving to one file (`std::fs::canonicalize`).
pub fn same_log(key_path: &str, log: &Path) -> bool {
    if Path::new(key_path) == log {
        return true;
    }
    match (std::fs::canonicalize(key_path), std::fs::canonicalize(log)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The value of `name` for `log` in a map keyed `path:name`: the exact key, else the key
/// whose path names the same file ([`same_log`]).
pub fn per_log<'a, V>(map: &'a BTreeMap<String, V>, log: &Path, name: &str) -> Option<&'a V> {
    if let Some(v) = map.get(&format!("{}:{name}", log.display())) {
        return Some(v);
    }
    map.iter()
        .find(|(k, _)| {
            k.strip_suffix(name)
                .and_then(|k| k.strip_suffix(':'))
                .is_some_and(|p| same_log(p, log))
        })
        .map(|(_, v)| v)
}

/// The value for `log` in a map keyed by path: the exact key, else the key that names
/// the same file ([`same_log`]).
pub fn by_log<'a, V>(map: &'a BTreeMap<String, V>, log: &Path) -> Option<&'a V> {
    map.get(&log.display().to_string())
        .or_else(|| map.iter().find(|(k, _)| same_log(k, log)).map(|(_, v)| v))
}

/// `m` ready for lookups by the logs of its kind in `ds`: its per-log values keyed by the
/// logs' paths as given ([`keyed_by_logs`]), and what matched nothing. The list is empty
/// when `m` keeps no per-log values: then nothing is looked up by log.
pub fn for_dataset(m: &ModelFile, ds: &Dataset) -> Result<(ModelFile, Vec<Unmatched>)> {
    let found = matching::match_logs(m, &ds.root, ds.files(m.kind))?;
    let keyed = keyed_by_logs(m, &found)?;
    let unmatched = if matching::keeps_values(m) {
        found.unmatched
    } else {
        vec![]
    };
    Ok((keyed, unmatched))
}

/// A copy of `m` with every matched record's path replaced by its log's path as given
/// (in `data`, the per-log values, the per-file metrics, the left-out rows, the pump's
/// strokes), and without the per-log values of a record that matched nothing: no log
/// finds them, not even one that names the record's path from here but holds other bytes.
pub fn keyed_by_logs(m: &ModelFile, found: &Matching) -> Result<ModelFile> {
    let to: BTreeMap<&str, String> = found
        .pairs
        .iter()
        .map(|(r, l)| (r.as_str(), l.display().to_string()))
        .collect();
    let mut out = m.clone();
    rename_paths(&mut out, |p| to.get(p).cloned())?;
    let logs: std::collections::BTreeSet<&String> = to.values().collect();
    out.nuisance.retain(|k, _| {
        k.rsplit_once(':')
            .is_some_and(|(p, _)| logs.contains(&p.to_string()))
    });
    if let Extra::Transient(mut e) = out.typed_extra()? {
        if !(e.f_ref_n.is_empty() && e.p_t0_kpa.is_empty() && e.plateau_n.is_empty()) {
            for map in [&mut e.f_ref_n, &mut e.p_t0_kpa, &mut e.plateau_n] {
                map.retain(|k, _| logs.contains(k));
            }
            out.set_extra(&Extra::Transient(e));
        }
    }
    Ok(out)
}

/// Record every path of `m` that lies under `root` by its path under it
/// ([`matching::under_root`]: `instron/pump/pump_01.csv`), and `root` itself, resolved, as
/// [`ModelFile::data_root`]. What a fit does before its model file is written, so the
/// file's answers do not depend on the folder the fit ran in.
pub fn record_under_root(m: &mut ModelFile, root: &Path) -> Result<()> {
    rename_paths(m, |p| matching::under_root(root, Path::new(p)))?;
    let here = if root.as_os_str().is_empty() {
        Path::new(".")
    } else {
        root
    };
    m.data_root = here.canonicalize().ok().map(|r| r.display().to_string());
    Ok(())
}

/// Rename in place each path `m` names a log by that `rename` maps to a new one: `data`,
/// the `nuisance` keys (`path:name`), the transient's per-log maps, the pump's strokes,
/// the per-file metrics and the left-out rows. A renamed key wins over a kept one of the
/// same spelling.
pub fn rename_paths(m: &mut ModelFile, rename: impl Fn(&str) -> Option<String>) -> Result<()> {
    for d in &mut m.data {
        if let Some(n) = rename(&d.path) {
            d.path = n;
        }
    }
    m.nuisance = renamed_keys(std::mem::take(&mut m.nuisance), |k| {
        let (p, name) = k.rsplit_once(':')?;
        rename(p).map(|n| format!("{n}:{name}"))
    });
    for f in &mut m.metrics.files {
        if let Some(n) = rename(&f.name) {
            f.name = n;
        }
    }
    for x in &mut m.excluded {
        if let Some(n) = rename(&x.path) {
            x.path = n;
        }
    }
    match m.typed_extra()? {
        Extra::Transient(mut e)
            if !e.f_ref_n.is_empty() || !e.p_t0_kpa.is_empty() || !e.plateau_n.is_empty() =>
        {
            for map in [&mut e.f_ref_n, &mut e.p_t0_kpa, &mut e.plateau_n] {
                *map = renamed_keys(std::mem::take(map), |k| rename(k));
            }
            m.set_extra(&Extra::Transient(e));
        }
        Extra::Pump(mut e) => {
            if let Some(serde_json::Value::Array(strokes)) = e.strokes.as_mut() {
                for s in strokes {
                    let new = s.get("file").and_then(|f| f.as_str()).and_then(&rename);
                    if let Some(n) = new {
                        s["file"] = n.into();
                    }
                }
                m.set_extra(&Extra::Pump(e));
            }
        }
        _ => {}
    }
    Ok(())
}

/// `map` with each key that `rename` maps renamed; renamed keys are inserted last, so one
/// wins over a kept key of its spelling.
fn renamed_keys<V>(
    map: BTreeMap<String, V>,
    rename: impl Fn(&str) -> Option<String>,
) -> BTreeMap<String, V> {
    let mut kept = BTreeMap::new();
    let mut moved = vec![];
    for (k, v) in map {
        match rename(&k) {
            Some(n) => moved.push((n, v)),
            None => {
                kept.insert(k, v);
            }
        }
    }
    kept.extend(moved);
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_named_otherwise_finds_its_value_and_another_log_does_not() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("instron");
        std::fs::create_dir_all(&sub).unwrap();
        for f in ["a.csv", "b.csv"] {
            std::fs::write(sub.join(f), "x").unwrap();
        }
        let a = sub.join("a.csv");
        let mut m = BTreeMap::new();
        m.insert(format!("{}:P_t0", a.display()), 1.0);
        // the same file through `..` and `.`
        let other = dir.path().join("instron/../instron/./a.csv");
        assert_eq!(per_log(&m, &other, "P_t0"), Some(&1.0));
        assert_eq!(per_log(&m, &other, "t_c"), None);
        assert_eq!(per_log(&m, &sub.join("b.csv"), "P_t0"), None);
        // a file that does not exist matches only its own spelling
        assert_eq!(per_log(&m, Path::new("nowhere/a.csv"), "P_t0"), None);
    }
}
