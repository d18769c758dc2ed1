//! `sysid fit-actuator`: fit the quasi-static actuator force curve (PHYSICS.md section 4,
//! the paper's eq. 6) to every actuator log at once and write a new model file version.

use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::Kind;
use sysid::fit::actuator::{fit_actuator, start_values, ActuatorOptions};

/// Arguments of `sysid fit-actuator`.
#[derive(clap::Args)]
pub struct Args {
    /// the data set (a folder with rig.toml), or its instron/actuator folder
    pub path: PathBuf,
    /// effects to add, NAME,... (--help lists the catalogue's)
    #[arg(long, value_name = "LIST", default_value = "",
          long_help = super::catalogue::effects_help("effects to add, NAME,...", Kind::Actuator))]
    pub effects: String,
    /// start from this model file's parameters, keep its effects, and record it as the parent
    #[arg(long, value_name = "MODEL_FILE")]
    pub from: Option<PathBuf>,
    /// add this effect to the parent's (`--from`) or to `--effects` (repeatable): a
    /// catalogue effect or a user effect of the effect file
    #[arg(long, value_name = "NAME",
          long_help = super::catalogue::effects_help(super::fit_pump::ADD_LEAD, Kind::Actuator))]
    pub add: Vec<String>,
    #[command(flatten)]
    pub effect_file: super::effect_file::EffectFileArg,
    /// where model files go (`OUT/actuator/vNNNN.json`)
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

/// Run `sysid fit-actuator`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let _progress = super::progress::show(args.json);
    let request = super::effect_file::Request {
        path: &args.path,
        effects: &args.effects,
        from: args.from.as_deref(),
        add: &args.add,
        effect_file: &args.effect_file,
        flags: &args.flags,
    };
    let lineage = super::effect_file::Lineage::resolve(Kind::Actuator, &request)?;
    let (parent, ds, effects) = (&lineage.parent, &lineage.ds, lineage.effects.clone());
    let logs = ds.actuator_logs()?;
    let start = parent.as_ref().map(start_values);
    let fit = fit_actuator(
        &logs,
        &ds.rig,
        &ActuatorOptions {
            effects,
            start,
            loss: args.loss.loss()?,
            solver: args.solver.solver(Kind::Actuator)?,
            intervals: args.intervals.method()?,
            ..Default::default()
        },
    )
    .with_context(|| {
        let what = format!(
            "fitting the quasi-static actuator model to {}",
            args.path.display()
        );
        super::flagged::fit_context(&ds, Kind::Actuator, what)
    })?;
    let user = lineage.user();
    let file = if user.is_empty() {
        fit.model_file
    } else {
        let subject = sysid::diagnose::actuator::ActuatorSubject::new(logs, ds.rig.clone());
        super::effect_file::fit(&subject, fit.model_file, &user, lineage.found.as_ref())?
    };
    let from = args.from.as_deref();
    super::fit_output::finish(file, from, &ds, &args.loss, &args.out, args.json)
}
