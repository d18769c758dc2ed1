//! `sysid fit-pump`.

use std::process::ExitCode;

/// Arguments of `sysid fit-pump`.
#[derive(clap::Args)]
pub struct Args {
    /// input path
    pub path: std::path::PathBuf,
}

/// Run `sysid fit-pump`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let _ = args;
    anyhow::bail!("not written yet")
}
