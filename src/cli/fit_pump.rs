//! `sysid fit-pump`: fit the Boyle-law or the stage-wise pump model to pump logs and
//! write a new model file version.

use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::{Dataset, Kind};
use sysid::fit::pump::{fit_pump, PumpFitOptions, PumpModelKind, Start};
use sysid::model::Effect;
use sysid::modelfile::ModelFile;

/// Arguments of `sysid fit-pump`.
#[derive(clap::Args)]
pub struct Args {
    /// the data set (a folder with rig.toml), or a folder of pump logs below one
    pub path: PathBuf,
    /// which model: `boyle` (PHYSICS.md section 3) or `stagewise` (the paper's eq. 4)
    #[arg(long, default_value = "boyle")]
    pub model: String,
    /// effects to add to the boyle model, NAME,... (seal-friction, viscous-friction,
    /// dead-volume, valve-cracking, polytropic, leak)
    #[arg(long, value_name = "LIST", default_value = "")]
    pub effects: String,
    /// start from this model file's parameters and record it as the parent
    #[arg(long, value_name = "MODEL_FILE")]
    pub from: Option<PathBuf>,
    /// where model files go (`OUT/pump/vNNNN.json`)
    #[arg(long, default_value = "fits")]
    pub out: PathBuf,
    /// print the result as one JSON object
    #[arg(long)]
    pub json: bool,
}

/// Run `sysid fit-pump`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let bad = |m: String| sysid::Error::Data(m);
    let model = PumpModelKind::from_name(&args.model).ok_or_else(|| {
        bad(format!(
            "--model `{}`: expected `boyle` or `stagewise`",
            args.model
        ))
    })?;
    let effects = Effect::parse_list(&args.effects, Kind::Pump)
        .map_err(|e| bad(format!("--effects: {e}")))?;
    let ds = Dataset::open(&args.path)?;
    if ds.pump.is_empty() {
        return Err(bad(format!(
            "{}: no pump logs (expected log files in {}/instron/pump)",
            args.path.display(),
            ds.root.display()
        ))
        .into());
    }
    let logs = ds.pump_logs()?;
    let start = match &args.from {
        Some(p) => Some(Start::from_model_file(&ModelFile::load(p)?, Some(p))),
        None => None,
    };
    let fit = fit_pump(
        &logs,
        &ds.rig,
        &PumpFitOptions {
            model,
            effects,
            start,
        },
    )
    .with_context(|| {
        format!(
            "fitting the {} pump model to {}",
            model.name(),
            args.path.display()
        )
    })?;
    let mut file = fit.to_model_file()?;
    let path = file.write_new(&args.out)?;
    super::fit_output::print_fit(&path, &file, args.json);
    Ok(ExitCode::SUCCESS)
}
