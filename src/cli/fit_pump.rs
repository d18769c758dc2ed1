//! `sysid fit-pump`: fit the Boyle-law or the stage-wise pump model to pump logs and
//! write a new model file version.

use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::Kind;
use sysid::fit::pump::{fit_pump, PumpFitOptions, PumpModelKind, Start};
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
    /// dead-volume, valve-cracking, polytropic, leak, load-cell-offset)
    #[arg(long, value_name = "LIST", default_value = "")]
    pub effects: String,
    /// start from this model file's parameters, keep its effects, and record it as the parent
    #[arg(long, value_name = "MODEL_FILE")]
    pub from: Option<PathBuf>,
    /// add this effect to the parent's (`--from`) or to `--effects` (repeatable)
    #[arg(long, value_name = "NAME")]
    pub add: Vec<String>,
    /// where model files go (`OUT/pump/vNNNN.json`)
    #[arg(long, default_value = "fits")]
    pub out: PathBuf,
    /// print the result as one JSON object
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub flags: super::flagged::FlagArgs,
    #[command(flatten)]
    pub loss: super::loss::LossArg,
}

/// Run `sysid fit-pump`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let _progress = super::progress::show(args.json);
    let bad = |m: String| sysid::Error::Data(m);
    let model = PumpModelKind::from_name(&args.model).ok_or_else(|| {
        bad(format!(
            "--model `{}`: expected `boyle` or `stagewise`",
            args.model
        ))
    })?;
    let parent = args.from.as_ref().map(|p| ModelFile::load(p)).transpose()?;
    let effects =
        super::fit_output::lineage_effects(Kind::Pump, &args.effects, parent.as_ref(), &args.add)?;
    let ds = super::open_with(&args.path, Kind::Pump, &args.flags)?;
    let logs = ds.pump_logs()?;
    let start = match (&args.from, &parent) {
        (Some(p), Some(m)) => Some(Start::from_model_file(m, Some(p))),
        _ => None,
    };
    let fit = fit_pump(
        &logs,
        &ds.rig,
        &PumpFitOptions {
            model,
            effects,
            start,
            loss: args.loss.loss()?,
            ..Default::default()
        },
    )
    .with_context(|| {
        let what = format!(
            "fitting the {} pump model to {}",
            model.name(),
            args.path.display()
        );
        super::flagged::fit_context(&ds, Kind::Pump, what)
    })?;
    // the pump's parent travels through the library (its `Start`)
    let file = fit.to_model_file()?;
    super::fit_output::finish(file, None, &ds, &args.loss, &args.out, args.json)
}
