//! `sysid inspect` on real exports and on a data set.

use crate::common::{assert_ok, fixture, sysid};

#[test]
fn inspect_json_names_channels_and_flags() {
    let out = sysid()
        .args(["inspect", "--json"])
        .arg(fixture("realworld/24Zack__Tensile_test_PE__first60.csv"))
        .output()
        .unwrap();
    assert_ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f = &v["files"][0];
    assert_eq!(f["rows"], 60);
    assert_eq!(f["delimiter"], ";");
    assert_eq!(f["decimal"], ",");
    assert_eq!(f["channels"][2]["quantity"], "force");
    assert_eq!(f["channels"][2]["first"], 5.0);
    assert_eq!(f["flags"][0]["kind"], "decimal-jump");
    assert_eq!(f["flags"][0]["line"], 57);
}

#[test]
fn inspect_folder_goes_on_past_bad_files_and_exits_2() {
    let out = sysid()
        .args(["inspect", "--json"])
        .arg(fixture("realworld"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let files = v["files"].as_array().unwrap();
    assert_eq!(files.len(), 15);
    let failed: Vec<_> = files
        .iter()
        .filter(|f| f.get("error").is_some_and(|e| !e.is_null()))
        .collect();
    assert_eq!(
        failed.len(),
        2,
        "the results table and the side-by-side export"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("results table") && stderr.contains("--specimen"),
        "{stderr}"
    );
}

#[test]
fn inspect_dataset_reads_every_kind_with_the_rigs_columns() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("instron/pump")).unwrap();
    std::fs::create_dir_all(root.join("transient")).unwrap();
    std::fs::write(
        root.join("rig.toml"),
        "[columns]\nforce = \"Response (Trigger)\"\n",
    )
    .unwrap();
    std::fs::write(
        root.join("instron/pump/a.csv"),
        "Time,Extension,Load,Tank pressure\n(s),(mm),(N),(kPa)\n0,1,2,3\n0.1,1,2,3\n",
    )
    .unwrap();
    std::fs::write(
        root.join("transient/b.csv"),
        "Time,Response (Trigger),Valve\n(s),(N),\n0,1,0\n0.001,2,1\n",
    )
    .unwrap();
    let out = sysid()
        .args(["inspect", "--json"])
        .arg(root)
        .output()
        .unwrap();
    assert_ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let files = v["files"].as_array().unwrap();
    assert_eq!(files.len(), 2);
    assert_eq!(files[0]["kind"], "pump");
    assert_eq!(files[0]["channels"][3]["quantity"], "pressure");
    assert_eq!(files[0]["channels"][3]["first"], 3.0);
    assert_eq!(files[1]["kind"], "transient");
    assert_eq!(files[1]["channels"][1]["quantity"], "force");
    std::fs::write(root.join("rig.toml"), "bogus = 1\n").unwrap();
    let out = sysid().args(["inspect"]).arg(root).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "a broken rig.toml is bad input");
    assert!(String::from_utf8_lossy(&out.stderr).contains("bogus"));
}
