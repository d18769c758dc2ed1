//! Inputs the fuzzers found or that guard what they found (`tests/data/fuzz/<target>/`,
//! provenance in its PROVENANCE.md), replayed through the same checks as the fuzz targets
//! in `fuzz/fuzz_targets/`: an error names the file, a success is consistent.

use crate::common::fixture;
use std::path::{Path, PathBuf};
use sysid::log::{read_bytes, ReadOptions};
use sysid::modelfile::ModelFile;
use sysid::rig::Rig;

/// The files of one target's folder, sorted; at least one, so a lost folder fails.
fn inputs(target: &str) -> Vec<PathBuf> {
    let dir = fixture(&format!("fuzz/{target}"));
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    out.sort();
    assert!(!out.is_empty(), "{}: no inputs", dir.display());
    out
}

#[test]
fn read_log_inputs_read_or_fail_naming_the_file() {
    for f in inputs("read_log") {
        let bytes = std::fs::read(&f).unwrap();
        match read_bytes(&bytes, Path::new("fuzz.csv"), &ReadOptions::default()) {
            Ok(log) => {
                assert_eq!(log.row_lines.len(), log.rows, "{}", f.display());
                assert!(log.channels.iter().all(|c| c.values.len() == log.rows));
            }
            Err(e) => assert!(
                e.to_string().starts_with("fuzz.csv:"),
                "{}: {e}",
                f.display()
            ),
        }
    }
}

#[test]
fn rig_toml_inputs_check_or_fail_naming_the_file() {
    let path = Path::new("fuzz/rig.toml");
    for f in inputs("rig_toml") {
        let text = std::fs::read_to_string(&f).unwrap();
        match Rig::parse(&text, path) {
            Ok(rig) => assert_eq!(Rig::parse(&rig.to_toml(), path).unwrap(), rig),
            Err(e) => assert!(
                e.to_string().starts_with("fuzz/rig.toml: "),
                "{}: {e}",
                f.display()
            ),
        }
    }
}

#[test]
fn model_file_inputs_load_or_fail_naming_the_file() {
    let path = Path::new("fuzz/v0001.json");
    for f in inputs("model_file") {
        let text = std::fs::read_to_string(&f).unwrap();
        match ModelFile::parse(&text, path) {
            Ok(m) => {
                let _ = sysid::validate::check_model(path, &m);
                if let Ok(s) = sysid::export::Source::new(path.display().to_string(), m) {
                    let _ = sysid::export::c::render(&s, false);
                    let _ = sysid::export::matlab::render(&s);
                }
            }
            Err(e) => assert!(
                e.to_string().starts_with("fuzz/v0001.json: "),
                "{}: {e}",
                f.display()
            ),
        }
    }
}

fn rig_error(name: &str) -> String {
    let text = std::fs::read_to_string(fixture(&format!("fuzz/rig_toml/{name}"))).unwrap();
    Rig::parse(&text, Path::new("r/rig.toml"))
        .unwrap_err()
        .to_string()
}

#[test]
fn rig_errors_say_where_in_characters_not_bytes() {
    // `[tänk]`: the bad key starts at the third character (byte 3 is inside the `ä`)
    let e = rig_error("non-ascii-table.toml");
    assert!(e.starts_with("r/rig.toml: line 1, column 3: "), "{e}");
    let e = rig_error("transition-reversed.toml");
    assert!(
        e.contains("`pump.transition_mm`") && e.contains("[60, 50]"),
        "{e}"
    );
    let e = rig_error("nan-after-unicode.toml");
    assert!(
        e.contains("`ambient.pressure_kpa`") && e.contains("NaN"),
        "{e}"
    );
}

#[test]
fn read_log_errors_name_line_and_column() {
    let read = |name: &str, specimen: Option<usize>| {
        let bytes = std::fs::read(fixture(&format!("fuzz/read_log/{name}"))).unwrap();
        let opts = ReadOptions {
            specimen,
            ..Default::default()
        };
        read_bytes(&bytes, Path::new("f.csv"), &opts)
    };
    let e = read("cp1252-decimal-comma-huge.csv", None)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("f.csv:5:2: ") && e.contains("\"Weg\""), "{e}");
    let e = read("names-and-units-no-data.csv", None)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("f.csv:2:0: no data rows"), "{e}");
    let e = read("two-specimens.csv", None).unwrap_err().to_string();
    assert!(e.contains("2 specimens side by side"), "{e}");
    assert_eq!(read("two-specimens.csv", Some(2)).unwrap().rows, 2);
}

#[test]
fn model_file_faults_are_caught_at_load_or_by_validate() {
    let load = |name: &str| {
        let text = std::fs::read_to_string(fixture(&format!("fuzz/model_file/{name}"))).unwrap();
        ModelFile::parse(&text, Path::new("m.json"))
    };
    let e = load("schema-version-2.json").unwrap_err().to_string();
    assert!(e.contains("schema version 2 is newer"), "{e}");
    let e = load("truncated.json").unwrap_err().to_string();
    assert!(e.starts_with("m.json: line "), "{e}");
    let checks = |name: &str| -> Vec<String> {
        let m = load(name).unwrap();
        sysid::validate::check_model(Path::new("m.json"), &m)
            .into_iter()
            .map(|f| f.what)
            .collect()
    };
    assert!(checks("null-value.json")
        .iter()
        .any(|w| w.contains("not finite")));
    assert!(checks("no-parameters.json")
        .iter()
        .any(|w| w == "has no parameters"));
}
