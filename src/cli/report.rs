//! `sysid report`.

use std::process::ExitCode;

/// Arguments of `sysid report`.
#[derive(clap::Args)]
pub struct Args {
    /// input path
    pub path: std::path::PathBuf,
}

/// Run `sysid report`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let _ = args;
    anyhow::bail!("not written yet")
}
