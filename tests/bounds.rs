//! A fit never writes a model file that `validate` would reject for its parameters (found
//! by the soak, docs/RELIABILITY.md): seal friction added to logs without it fits a
//! little below zero on some seeds, and then nothing is written and the message says why.

use crate::common::sysid;

#[test]
fn a_fit_outside_the_physical_range_writes_nothing_and_one_inside_validates() {
    let tmp = tempfile::tempdir().unwrap();
    let (mut refused, mut written) = (0, 0);
    for seed in ["1", "2", "5", "3"] {
        let set = tmp.path().join(format!("set{seed}"));
        let out = sysid()
            .arg("synth")
            .arg(&set)
            .args(["--kinds", "pump", "--seed", seed, "--pump-target", "120"])
            .output()
            .unwrap();
        assert!(out.status.success());
        let fits = tmp.path().join(format!("fits{seed}"));
        let out = sysid()
            .args(["fit-pump", "--effects", "seal-friction", "--out"])
            .arg(&fits)
            .arg(&set)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        match out.status.code() {
            Some(1) => {
                refused += 1;
                assert!(
                    err.contains("F_c") && err.contains("no model file was written"),
                    "{err}"
                );
                assert!(
                    !fits.join("pump").exists(),
                    "seed {seed}: a file was written"
                );
            }
            Some(0) => {
                written += 1;
                let v = sysid().arg("validate").arg(&fits).output().unwrap();
                assert!(
                    v.status.success(),
                    "seed {seed}: {}",
                    String::from_utf8_lossy(&v.stdout)
                );
            }
            other => panic!("seed {seed}: exit {other:?}: {err}"),
        }
    }
    // F_c of absent friction scatters about 0: both outcomes occur over these seeds
    assert!(
        refused > 0 && written > 0,
        "{refused} refused, {written} written"
    );
}
