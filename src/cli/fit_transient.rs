//! `sysid fit-transient`: fit the valve-step ODE `k1 d'' + k2 d' + k3 d = s_v(t)`
//! (PHYSICS.md section 5, the paper's eqs. 7-8) jointly to every transient log and write a
//! new model file version.

use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::Kind;
use sysid::fit::actuator::start_values;
use sysid::fit::transient::{fit_transient, TransientOptions};

/// Arguments of `sysid fit-transient`.
#[derive(clap::Args)]
pub struct Args {
    /// the data set (a folder with rig.toml), or its transient folder
    pub path: PathBuf,
    /// effects to add, NAME,... (--help lists the catalogue's)
    #[arg(long, value_name = "LIST", default_value = "",
          long_help = super::catalogue::effects_help("effects to add, NAME,...", Kind::Transient))]
    pub effects: String,
    /// normalise each log by F_static(d_hold) of this actuator model file instead of its plateau
    #[arg(long = "static", value_name = "MODEL_FILE")]
    pub static_model: Option<PathBuf>,
    /// start from this model file's parameters, keep its effects, and record it as the parent
    #[arg(long, value_name = "MODEL_FILE")]
    pub from: Option<PathBuf>,
    /// add this effect to the parent's (`--from`) or to `--effects` (repeatable)
    #[arg(long, value_name = "NAME",
          long_help = super::catalogue::effects_help("add this effect to the parent's (`--from`) or to `--effects` (repeatable)", Kind::Transient))]
    pub add: Vec<String>,
    /// where model files go (`OUT/transient/vNNNN.json`)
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

/// Run `sysid fit-transient`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let _progress = super::progress::show(args.json);
    let parent = args
        .from
        .as_ref()
        .map(|p| super::load_model(p))
        .transpose()?;
    let effects = super::fit_output::lineage_effects(
        Kind::Transient,
        &args.effects,
        parent.as_ref(),
        &args.add,
    )?;
    let ds = super::open_with(&args.path, Kind::Transient, &args.flags)?;
    let logs = ds.transient_logs()?;
    let static_model = args
        .static_model
        .as_ref()
        .map(|p| super::load_model(p))
        .transpose()?;
    if let Some(m) = &static_model {
        if m.kind != Kind::Actuator {
            return Err(super::bad(format!(
                "--static {}: expected an actuator model file (fits/actuator/vNNNN.json), found a {} one",
                args.static_model.as_ref().unwrap().display(),
                m.kind.name()
            )));
        }
    }
    let start = parent.as_ref().map(start_values);
    let opts = TransientOptions {
        effects,
        static_model,
        static_path: args.static_model.clone(),
        start,
        loss: args.loss.loss()?,
        solver: args.solver.solver(Kind::Transient)?,
        intervals: args.intervals.method()?,
        ..Default::default()
    };
    let fit = fit_transient(&logs, &ds.rig, &opts).with_context(|| {
        let what = format!("fitting the transient ODE to {}", args.path.display());
        super::flagged::fit_context(&ds, Kind::Transient, what)
    })?;
    let from = args.from.as_deref();
    super::fit_output::finish(fit.model_file, from, &ds, &args.loss, &args.out, args.json)
}
