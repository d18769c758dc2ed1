//! `sysid fit-actuator`: fit the quasi-static actuator force curve (PHYSICS.md section 4,
//! the paper's eq. 6) to every actuator log at once and write a new model file version.

use std::process::ExitCode;
use sysid::identify::KindOptions;

/// Arguments of `sysid fit-actuator`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub fit: super::fit_args::FitArgs<super::fit_args::Actuator>,
}

/// Run `sysid fit-actuator`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let what = "the quasi-static actuator model";
    super::fit_args::run(&args.fit, KindOptions::Actuator, what)
}
