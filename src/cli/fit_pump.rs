//! `sysid fit-pump`: fit the Boyle-law or the stage-wise pump model to pump logs and
//! write a new model file version.

use std::process::ExitCode;
use sysid::fit::pump::PumpModelKind;
use sysid::identify::KindOptions;

/// Arguments of `sysid fit-pump`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub fit: super::fit_args::FitArgs<super::fit_args::Pump>,
    /// which model: `boyle` (PHYSICS.md section 3) or `stagewise` (the paper's eq. 4)
    #[arg(long, default_value = "boyle")]
    pub model: String,
}

/// Run `sysid fit-pump`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let model = PumpModelKind::from_name(&args.model).ok_or_else(|| {
        sysid::Error::Data(format!(
            "--model `{}`: expected `boyle` or `stagewise`",
            args.model
        ))
    })?;
    let what = format!("the {} pump model", model.name());
    super::fit_args::run(&args.fit, KindOptions::Pump(model), &what)
}
