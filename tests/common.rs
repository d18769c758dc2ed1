//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The `sysid` binary built for these tests.
pub fn sysid() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_sysid"))
}

/// A fixture under `tests/data/`.
pub fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// Assert that a finished `sysid` run exited 0, showing its exit code and stderr if not.
pub fn assert_ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}
