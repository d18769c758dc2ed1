//! Values a model file keeps per log (`nuisance`: `data/instron/actuator/actuator_01.csv:P_t0`;
//! `extra.f_ref_n`: by path), keyed by the path as the fit was given it. The same log may
//! be named otherwise later (`./data/...`, an absolute path, a path through a link):
//! it is the same log when the two paths name the same file from here.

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
pub fn per_log<'a, V>(
    map: &'a std::collections::BTreeMap<String, V>,
    log: &Path,
    name: &str,
) -> Option<&'a V> {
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
pub fn by_log<'a, V>(map: &'a std::collections::BTreeMap<String, V>, log: &Path) -> Option<&'a V> {
    map.get(&log.display().to_string())
        .or_else(|| map.iter().find(|(k, _)| same_log(k, log)).map(|(_, v)| v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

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
