//! `sysid fit-pump`: fit the Boyle-law or the stage-wise pump model to pump logs and
//! write a new model file version.

use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::Kind;
use sysid::fit::pump::{fit_pump, PumpFitOptions, PumpModelKind, Start};

/// The long help's lead of `--add` on the fit commands that take user effects.
pub const ADD_LEAD: &str = "add this effect to the parent's (`--from`) or to `--effects` (repeatable): a catalogue effect, or a user effect of the effect file (--effect-file)";

/// Arguments of `sysid fit-pump`.
#[derive(clap::Args)]
pub struct Args {
    /// the data set (a folder with rig.toml), or a folder of pump logs below one
    pub path: PathBuf,
    /// which model: `boyle` (PHYSICS.md section 3) or `stagewise` (the paper's eq. 4)
    #[arg(long, default_value = "boyle")]
    pub model: String,
    /// effects to add to the boyle model, NAME,... (--help lists the catalogue's)
    #[arg(long, value_name = "LIST", default_value = "",
          long_help = super::catalogue::effects_help("effects to add to the boyle model, NAME,...", Kind::Pump))]
    pub effects: String,
    /// start from this model file's parameters, keep its effects, and record it as the parent
    #[arg(long, value_name = "MODEL_FILE")]
    pub from: Option<PathBuf>,
    /// add this effect to the parent's (`--from`) or to `--effects` (repeatable): a
    /// catalogue effect or a user effect of the effect file
    #[arg(long, value_name = "NAME",
          long_help = super::catalogue::effects_help(ADD_LEAD, Kind::Pump))]
    pub add: Vec<String>,
    #[command(flatten)]
    pub effect_file: super::effect_file::EffectFileArg,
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
    #[command(flatten)]
    pub solver: super::solver::SolverArg,
    #[command(flatten)]
    pub intervals: super::intervals::IntervalsArg,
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
    let request = super::effect_file::Request {
        path: &args.path,
        effects: &args.effects,
        from: args.from.as_deref(),
        add: &args.add,
        effect_file: &args.effect_file,
        flags: &args.flags,
    };
    let lineage = super::effect_file::Lineage::resolve(Kind::Pump, &request)?;
    let (parent, ds, effects) = (&lineage.parent, &lineage.ds, lineage.effects.clone());
    if model == PumpModelKind::Stagewise && !effects.is_empty() {
        let names: Vec<&str> = effects.iter().map(|e| e.name()).collect();
        return Err(super::bad(format!(
            "--model stagewise takes no catalogue effects (it is the paper's polynomials), and --effects, --add or --from's model ask for {}; use --model boyle, or leave the effects out",
            names.join(", ")
        )));
    }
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
            solver: args.solver.solver(Kind::Pump)?,
            intervals: args.intervals.method()?,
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
    let user = lineage.user();
    let file = if user.is_empty() {
        file
    } else {
        let subject = sysid::diagnose::pump::PumpSubject::new(logs, ds.rig.clone());
        super::effect_file::fit(&subject, file, &user, lineage.found.as_ref())?
    };
    super::fit_output::finish(file, None, &ds, &args.loss, &args.out, args.json)
}
