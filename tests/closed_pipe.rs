//! A reader that closes stdout early ends the command quietly with 0, as ripgrep does
//! (issue 11), and an I/O error is said once.

use crate::common::{ok_in as ok, run_in, sysid};
use std::io::Read;
use std::path::Path;
use std::process::Stdio;

/// `sysid ARGS` with stdout read for `take` bytes (none: closed before it writes), then
/// closed: its exit code and stderr.
fn closed_early(args: &[&str], cwd: &Path, take: usize) -> (i32, String) {
    let mut child = sysid()
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    if take > 0 {
        let mut buf = vec![0u8; take];
        stdout.read_exact(&mut buf).unwrap();
    }
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_reader_that_closes_stdout_ends_the_command_quietly_with_0() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(
        &[
            "synth",
            "data",
            "--seed",
            "3",
            "--kinds",
            "pump,actuator",
            "--instron-hz",
            "20",
        ],
        d,
    );
    ok(&["fit-pump", "data", "--out", "fits"], d);
    // A folder of logs whose listing is far larger than a pipe's buffer (64 KiB), so the
    // writer is still writing when the reader leaves, as with `sysid inspect logs | head -1`.
    let logs = d.join("logs");
    std::fs::create_dir(&logs).unwrap();
    let one = std::fs::read_dir(d.join("data/instron/actuator"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "csv"))
        .unwrap();
    for i in 0..400 {
        std::fs::copy(&one, logs.join(format!("log{i:03}.csv"))).unwrap();
    }
    let listing = ok(&["inspect", "logs"], d);
    assert!(listing.len() > 4 * 65536, "{} bytes", listing.len());
    let (c, err) = closed_early(&["inspect", "logs"], d, 16);
    assert_eq!(c, 0, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("error"), "{err}");

    // Every table printer, its reader gone before the first line.
    for args in [
        vec!["inspect", "data"],
        vec!["inspect", "data", "--json"],
        vec!["synth", "again", "--kinds", "pump", "--instron-hz", "20"],
        vec!["fit-pump", "data", "--out", "fits"],
        vec!["fit-actuator", "data", "--out", "fits"],
        vec!["compare", "fits/pump/v0001.json", "data"],
        vec!["history", "fits/pump", "--out", "rep"],
        vec!["report", "fits/pump/v0001.json", "--out", "rep"],
        vec!["validate", "fits"],
        vec!["diagnose", "fits/pump/v0001.json", "data"],
        vec!["plan", "fits/actuator/v0001.json", "data"],
        vec!["export", "fits/pump/v0001.json", "--out", "ex"],
    ] {
        let (c, err) = closed_early(&args, d, 0);
        assert_eq!(c, 0, "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // A check that fails still says so through its exit code when nobody reads the lines.
    std::fs::write(d.join("fits/pump/v0001.json"), "{ not json").unwrap();
    let (c, err) = closed_early(&["validate", "fits"], d, 0);
    assert_eq!(c, 1, "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn an_io_error_is_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_in(dir.path(), &["report", "missing.json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("missing.json"), "{err}");
    // the library's `path: No such file or directory (os error 2)`, not a `caused by:` again
    assert_eq!(err.matches("(os error 2)").count(), 1, "{err}");
}
