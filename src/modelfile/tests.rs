//! The model file's round trip, versions and refusals.

use super::*;

#[test]
fn versions_are_never_overwritten_and_files_load_back() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = ModelFile::new(Kind::Pump, "boyle", vec![], RawRig::default());
    a.parameters.insert(
        "V_t".into(),
        Param {
            value: 200.0,
            stderr: 1.0,
            unit: "mL",
        }
        .into(),
    );
    let p1 = a.write_new(dir.path()).unwrap();
    let p2 = a.clone().write_new(dir.path()).unwrap();
    assert_ne!(p1, p2);
    assert!(p1.ends_with("pump/v0001.json") && p2.ends_with("pump/v0002.json"));
    let back = ModelFile::load(&p1).unwrap();
    assert_eq!(back.value("V_t"), Some(200.0));
    assert_eq!(back.version, 1);
    // no temporary files left behind
    assert_eq!(
        std::fs::read_dir(dir.path().join("pump")).unwrap().count(),
        2
    );
}

#[test]
fn concurrent_writers_get_distinct_versions() {
    let dir = tempfile::tempdir().unwrap();
    let paths: Vec<PathBuf> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..8)
            .map(|_| {
                s.spawn(|| {
                    ModelFile::new(Kind::Transient, "ode2", vec![], RawRig::default())
                        .write_new(dir.path())
                        .unwrap()
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut names: Vec<_> = paths
        .iter()
        .map(|p| p.file_name().unwrap().to_owned())
        .collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), 8);
}

#[test]
fn a_newer_schema_is_refused_with_the_version_this_reads() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = ModelFile::new(Kind::Pump, "boyle", vec![], RawRig::default());
    a.schema_version = 99;
    let p = a.write_new(dir.path()).unwrap();
    let e = ModelFile::load(&p).unwrap_err().to_string();
    assert!(e.contains("99") && e.contains("version 1"), "{e}");
}

#[test]
fn a_bad_field_is_named_with_its_line() {
    let mut text = serde_json::to_string_pretty(&ModelFile::new(
        Kind::Pump,
        "boyle",
        vec![],
        RawRig::default(),
    ))
    .unwrap();
    text = text.replace("\"version\": 0", "\"version\": \"seven\"");
    let line = text.lines().position(|l| l.contains("seven")).unwrap() + 1;
    let e = ModelFile::parse(&text, Path::new("f/v0001.json"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(&format!("f/v0001.json: line {line}, column ")),
        "{e}"
    );
}

#[test]
fn rfc3339_looks_right() {
    let s = now_rfc3339();
    assert_eq!(s.len(), 20);
    assert!(s.starts_with("20") && s.ends_with('Z'));
}
