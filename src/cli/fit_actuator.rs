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
    let parent = args
        .from
        .as_ref()
        .map(|p| super::load_model(p))
        .transpose()?;
    let user_lineage = parent
        .as_ref()
        .is_some_and(|m| !sysid::effect_file::record::names(m).is_empty());
    // the data set is opened first only when an effect file may be needed, so that a bad
    // --effects or --add name is refused before the logs are read
    let (ds, found) = if super::effect_file::wants_user(&args.add)
        || user_lineage
        || args.effect_file.effect_file.is_some()
    {
        let ds = super::open_with(&args.path, Kind::Actuator, &args.flags)?;
        let found = args.effect_file.find(&ds)?;
        (Some(ds), found)
    } else {
        (None, None)
    };
    let (add, user_add) = super::effect_file::split_add(Kind::Actuator, &args.add, found.as_ref())?;
    let effects =
        super::fit_output::lineage_effects(Kind::Actuator, &args.effects, parent.as_ref(), &add)?;
    let user = super::effect_file::lineage(parent.as_ref(), &user_add, found.as_ref())?;
    let ds = match ds {
        Some(ds) => ds,
        None => super::open_with(&args.path, Kind::Actuator, &args.flags)?,
    };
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
    let file = if user.is_empty() {
        fit.model_file
    } else {
        let subject = sysid::diagnose::actuator::ActuatorSubject::new(logs, ds.rig.clone());
        super::effect_file::fit(&subject, fit.model_file, &user, found.as_ref())?
    };
    let from = args.from.as_deref();
    super::fit_output::finish(file, from, &ds, &args.loss, &args.out, args.json)
}
