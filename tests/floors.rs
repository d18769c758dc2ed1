//! The library's modules stand on floors (docs/ARCHITECTURE.md): a module uses its own
//! floor and the floors below it, never one above. This reads every `crate::` path in
//! `src/` (comments aside) and fails on any that runs up a floor.

use std::path::Path;

/// The floors of docs/ARCHITECTURE.md, lowest first. `synth` stands beside them: it may
/// use floors 0 to 3, and `plan` and tests use it.
const FLOORS: &[(&str, u8)] = &[
    ("units", 0),
    ("error", 0),
    ("progress", 0),
    ("stats", 0),
    ("effect", 0),
    ("files", 0),
    ("par", 0),
    ("log", 1),
    ("rig", 1),
    ("dataset", 1),
    ("segment", 2),
    ("modelfile", 2),
    ("model", 3),
    ("effect_file", 3),
    ("synth", 3),
    ("fit", 4),
    ("diagnose", 5),
    ("plan", 5),
    ("validate", 5),
    ("identify", 6),
    ("report", 6),
    ("export", 6),
];

fn floor(module: &str) -> Option<u8> {
    FLOORS.iter().find(|(m, _)| *m == module).map(|(_, f)| *f)
}

/// The modules a line names as `crate::<module>`.
fn named(line: &str) -> Vec<&str> {
    line.match_indices("crate::")
        .map(|(i, _)| {
            let rest = &line[i + "crate::".len()..];
            let end = rest
                .find(|c: char| !(c.is_ascii_lowercase() || c == '_'))
                .unwrap_or(rest.len());
            &rest[..end]
        })
        .collect()
}

fn files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Upward uses in one file of module `top`, as `file:line: top -> module`.
fn upward(path: &Path, top: &str) -> Vec<String> {
    let Some(own) = floor(top) else {
        return vec![];
    };
    let text = std::fs::read_to_string(path).unwrap();
    let mut in_tests = false;
    let mut out = vec![];
    for (n, line) in text.lines().enumerate() {
        in_tests |= line.contains("#[cfg(test)]");
        if line.trim_start().starts_with("//") {
            continue;
        }
        for m in named(line) {
            // unit tests may simulate data with the rig simulator
            if m == "synth" && in_tests {
                continue;
            }
            if let Some(f) = floor(m).filter(|f| *f > own) {
                out.push(format!(
                    "{}:{}: {top} (floor {own}) -> {m} (floor {f})",
                    path.display(),
                    n + 1
                ));
            }
        }
    }
    out
}

#[test]
fn no_import_runs_up_a_floor() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut all = vec![];
    files(&src, &mut all);
    let mut bad = vec![];
    for p in &all {
        let rel = p.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let top = first.trim_end_matches(".rs");
        bad.extend(upward(p, top));
    }
    assert!(all.len() > 100, "the walk found only {} files", all.len());
    assert!(
        bad.is_empty(),
        "imports that run up a floor:\n{}",
        bad.join("\n")
    );
}

#[test]
fn every_library_module_has_a_floor() {
    let lib =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let modules: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';'))
        .collect();
    assert!(modules.len() > 10);
    for m in modules {
        assert!(
            floor(m).is_some(),
            "module `{m}` has no floor in this test or in docs/ARCHITECTURE.md"
        );
    }
}

#[test]
fn the_scanner_sees_an_upward_use() {
    // a floor-2 module naming the fitter (floor 4) is caught, a comment is not
    let dir = std::env::temp_dir().join(format!("sysid-floors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("x.rs");
    std::fs::write(
        &p,
        "// crate::fit in a comment\nuse crate::fit::Start;\nuse crate::stats::rmse;\n",
    )
    .unwrap();
    let found = upward(&p, "segment");
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(
        found[0].ends_with(":2: segment (floor 2) -> fit (floor 4)"),
        "{found:?}"
    );
}
