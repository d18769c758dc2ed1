//! `sysid export --format python` from the command line: the module records each model
//! file's path and SHA-256, and a stage-wise pump is refused with nothing written.

use crate::export::model_file as file;
use crate::export_python::model_files;
use sysid::dataset::Kind;
use sysid::modelfile::Param;

#[test]
fn the_cli_writes_the_module_with_the_files_sha256_and_refuses_the_stagewise_pump() {
    let dir = tempfile::tempdir().unwrap();
    let fits = dir.path().join("fits");
    let (mut all, _, _) = model_files();
    let paths: Vec<_> = all
        .iter_mut()
        .map(|m| m.write_new(&fits).unwrap())
        .collect();
    let out = dir.path().join("py");
    let o = crate::common::sysid()
        .arg("export")
        .args(&paths)
        .args(["--format", "python", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("sysid_model.py")).unwrap();
    for p in &paths {
        let sha = sysid::modelfile::sha256_hex(&std::fs::read(p).unwrap());
        assert!(
            text.contains(&sha) && text.contains(&p.display().to_string()),
            "{}",
            p.display()
        );
    }
    assert!(String::from_utf8_lossy(&o.stdout).contains("sysid_model.py"));

    // the stage-wise knee is a scan: refused, naming the file, and nothing written
    let mut sw = file(
        Kind::Pump,
        "stagewise",
        vec![],
        &[("l2", 50.0, "mm"), ("l1", 56.0, "mm")],
    );
    for n in ["m1", "b1", "m2", "b2", "c1", "c2", "c3", "c4", "c5", "c6"] {
        sw.parameters.insert(
            n.into(),
            Param {
                value: 1.0,
                stderr: 0.0,
                unit: "",
            }
            .into(),
        );
    }
    let sw_path = sw.write_new(&dir.path().join("sw")).unwrap();
    let refused = dir.path().join("refused");
    let o = crate::common::sysid()
        .arg("export")
        .arg(&sw_path)
        .arg(&paths[1])
        .args(["--format", "python", "--out"])
        .arg(&refused)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&sw_path.display().to_string()) && err.contains("stage-wise"),
        "{err}"
    );
    assert!(!refused.join("sysid_model.py").exists());
}
