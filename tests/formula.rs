//! The formula language of effect files and `synth` terms (issue 25, item 2), end to end:
//! `-x^2` is `-(x^2)`, `^` is right-associative, `1e-9` is a number, and a term that is
//! NaN or infinite at a sample is refused (exit 2) naming where, the values there and a
//! guard, by `synth`, `fit-pump --add` and `diagnose` alike.

use crate::common::{assert_exit, assert_ok, run_in};
use std::path::Path;

fn synth(dir: &Path, out: &str, more: &[&str]) -> std::process::Output {
    let mut args = vec![
        "synth",
        out,
        "--kinds",
        "pump",
        "--instron-hz",
        "10",
        "--seed",
        "5",
    ];
    args.extend_from_slice(more);
    run_in(dir, &args)
}

/// The pump logs of a data set, as written.
fn logs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.join("instron/pump"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    out.sort();
    out
}

#[test]
fn synth_reads_powers_signs_and_literals_as_mathematics_does() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // -2^2 = -4 (not +4), 2^3^2 = 2^9 = 512 (not 64), 1e-3 a number: -4 + 0.512 = -3.488;
    // the same seed with the value written out must give the same logs byte for byte
    assert_ok(&synth(dir, "a", &["--force-term", "-2^2 + 2^3^2 * 1e-3"]));
    assert_ok(&synth(dir, "b", &["--force-term", "-3.488"]));
    assert_ok(&synth(dir, "c", &["--force-term", "4 + 64 * 1e-3"]));
    let (a, b, c) = (
        logs(&dir.join("a")),
        logs(&dir.join("b")),
        logs(&dir.join("c")),
    );
    assert!(!a.is_empty());
    assert!(a == b, "-2^2 + 2^3^2 * 1e-3 did not simulate as -3.488");
    assert!(a != c, "the term had no effect on the logs");
}

#[test]
fn synth_refuses_a_term_undefined_at_a_sample_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // the chamber starts at 0 kPa gauge: sqrt(P_c - 50) is NaN from the first sample
    let out = synth(dir, "f", &["--force-term", "0.1 * sqrt(P_c - 50)"]);
    assert_exit(
        &out,
        2,
        &[
            "--force-term \"0.1 * sqrt(P_c - 50)\"",
            "instron/pump/pump_01.csv at t = ",
            "P_c = ",
            "`P_c - 50` = -",
            "sqrt(max(P_c - 50, 0))",
        ],
    );
    assert!(!dir.join("f").exists(), "a refused term wrote a data set");
    // the first log's tank starts at 0 kPa gauge: ln(P_t) is -inf there
    let out = synth(dir, "p", &["--pressure-term", "ln(P_t)"]);
    assert_exit(
        &out,
        2,
        &[
            "--pressure-term \"ln(P_t)\"",
            "pump_01.csv",
            "-inf",
            "ln(max(P_t, 1e-9))",
        ],
    );
    assert!(!dir.join("p").exists(), "a refused term wrote a data set");
    // a parse error names the token and its column, in plain words
    let out = synth(dir, "s", &["--force-term", "2 * * v"]);
    assert_exit(&out, 2, &["--force-term", "`*` at character 5"]);
}

/// An effect whose force is NaN wherever the length is below `d0` (50 mm at the start,
/// inside every stroke).
const ROOT: &str = r#"[effects.root]
kinds = ["pump"]
force = "c * sqrt(d - d0)"
[effects.root.params]
c  = { unit = "N/mm^0.5", start = 0.1, min = -5.0, max = 5.0 }
d0 = { unit = "mm",       start = 50.0, min = 0.0, max = 100.0 }
"#;

#[test]
fn fit_and_diagnose_refuse_a_user_term_undefined_at_a_sample() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    assert_ok(&synth(dir, "d", &[]));
    assert_ok(&run_in(dir, &["fit-pump", "d", "--out", "f"]));
    std::fs::write(dir.join("root.toml"), ROOT).unwrap();
    let says = [
        "d/instron/pump/pump_0",
        ".csv:",
        "the force term is NaN at this sample (t = ",
        "user effect `root`, force = \"c * sqrt(d - d0)\"",
        "d0 = 50",
        "`d - d0` = -",
        "sqrt(max(d - d0, 0))",
    ];
    let fit = [
        "fit-pump",
        "d",
        "--from",
        "f/pump/v0001.json",
        "--effect-file",
        "root.toml",
        "--add",
        "root",
        "--out",
        "f",
    ];
    assert_exit(&run_in(dir, &fit), 2, &says);
    assert!(!dir.join("f/pump/v0002.json").exists());
    let diagnose = [
        "diagnose",
        "f/pump/v0001.json",
        "d",
        "--effect-file",
        "root.toml",
    ];
    assert_exit(&run_in(dir, &diagnose), 2, &says);
}
