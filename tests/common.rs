//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Output;

/// The `sysid` binary built for these tests.
pub fn sysid() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_sysid"))
}

/// Run `sysid ARGS` in `cwd` to its end.
pub fn run_in(cwd: &Path, args: &[&str]) -> Output {
    sysid().args(args).current_dir(cwd).output().unwrap()
}

/// A fixture under `tests/data/`.
pub fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// Assert that a finished `sysid` run exited 0, showing its exit code and stderr if not.
pub fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Whether a finished `sysid` run exited `code` with every fragment of `says` in its
/// stdout or stderr, and without a panic; if not, what it did instead.
pub fn exited(out: &Output, code: i32, says: &[&str]) -> Result<(), String> {
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let got = out.status.code().unwrap_or(-1);
    let missing: Vec<&str> = says.iter().copied().filter(|s| !text.contains(s)).collect();
    if got == code && missing.is_empty() && !text.contains("panicked") {
        Ok(())
    } else {
        Err(format!(
            "exit {got} (want {code}), want {missing:?} in:\n{text}"
        ))
    }
}

/// Assert [`exited`]: exit `code`, every fragment of `says` in the output, no panic.
pub fn assert_exit(out: &Output, code: i32, says: &[&str]) {
    if let Err(e) = exited(out, code, says) {
        panic!("{e}");
    }
}

/// `sysid ARGS` in `cwd`, which must exit 0: its stdout.
pub fn ok_in(args: &[&str], cwd: &Path) -> String {
    let out = run_in(cwd, args);
    assert_ok(&out);
    String::from_utf8_lossy(&out.stdout).into_owned()
}
