//! `sysid fit-transient`.

use std::process::ExitCode;

/// Arguments of `sysid fit-transient`.
#[derive(clap::Args)]
pub struct Args {
    /// input path
    pub path: std::path::PathBuf,
}

/// Run `sysid fit-transient`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let _ = args;
    anyhow::bail!("not written yet")
}
