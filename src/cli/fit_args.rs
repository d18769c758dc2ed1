//! The arguments every `fit-*` command shares, and the run they share: resolve the
//! lineage (`--from`, `--effects`, `--add`, the effect file), fit through the library's
//! one entry (`sysid::identify::fit`), write the model file and print it.

use anyhow::Context;
use std::marker::PhantomData;
use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::Kind;
use sysid::fit::pump::PumpModelKind;
use sysid::identify::{FitRequest, KindOptions, UserEffects};

/// The long help's lead of `--add` on the fit commands.
const ADD_LEAD: &str = "add this effect to the parent's (`--from`) or to `--effects` (repeatable): a catalogue effect, or a user effect of the effect file (--effect-file)";

/// What a `fit-*` command's shared flags say that depends on its kind.
pub trait FitKind: Clone + Send + Sync + 'static {
    /// the kind of logs fitted
    const KIND: Kind;
    /// the help of the data-set argument
    const PATH_HELP: &'static str;
    /// the help of `--effects`
    const EFFECTS_HELP: &'static str;
}

/// `fit-pump`'s kind.
#[derive(Clone)]
pub struct Pump;
impl FitKind for Pump {
    const KIND: Kind = Kind::Pump;
    const PATH_HELP: &'static str =
        "the data set (a folder with rig.toml), or a folder of pump logs below one";
    const EFFECTS_HELP: &'static str =
        "effects to add to the boyle model, NAME,...: catalogue effects or user effects of the effect file (--effect-file); given, they replace --from's";
}

/// `fit-actuator`'s kind.
#[derive(Clone)]
pub struct Actuator;
impl FitKind for Actuator {
    const KIND: Kind = Kind::Actuator;
    const PATH_HELP: &'static str =
        "the data set (a folder with rig.toml), or its instron/actuator folder";
    const EFFECTS_HELP: &'static str =
        "effects to add, NAME,...: catalogue effects or user effects of the effect file (--effect-file); given, they replace --from's";
}

/// `fit-transient`'s kind.
#[derive(Clone)]
pub struct Transient;
impl FitKind for Transient {
    const KIND: Kind = Kind::Transient;
    const PATH_HELP: &'static str =
        "the data set (a folder with rig.toml), or its transient folder";
    const EFFECTS_HELP: &'static str =
        "effects to add, NAME,...: catalogue effects or user effects of the effect file (--effect-file); given, they replace --from's";
}

/// The flags of every `fit-*` command, flattened into each one's own.
#[derive(clap::Args)]
pub struct FitArgs<K: FitKind> {
    #[arg(help = K::PATH_HELP)]
    pub path: PathBuf,
    #[arg(long, value_name = "LIST", default_value = "", help = K::EFFECTS_HELP,
          long_help = super::catalogue::effects_help(K::EFFECTS_HELP, K::KIND))]
    pub effects: String,
    /// start from this model file's parameters (and from the rig's nominal ones, keeping the clearly lower optimum), keep its effects, and record it as the parent
    #[arg(long, value_name = "MODEL_FILE")]
    pub from: Option<PathBuf>,
    /// add this effect to the parent's (`--from`) or to `--effects` (repeatable): a
    /// catalogue effect or a user effect of the effect file
    #[arg(long, value_name = "NAME",
          long_help = super::catalogue::effects_help(ADD_LEAD, K::KIND))]
    pub add: Vec<String>,
    #[command(flatten)]
    pub effect_file: super::effect_file::EffectFileArg,
    #[arg(long, default_value = "fits",
          help = format!("where model files go (`OUT/{}/vNNNN.json`)", K::KIND.name()))]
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
    #[arg(skip)]
    kind: PhantomData<K>,
}

/// Run a `fit-*` command: resolve its lineage, fit with the kind's `options` through
/// `sysid::identify::fit`, write the next model file version and print it. `what` says
/// what is fitted, for the error's context.
pub fn run<K: FitKind>(
    args: &FitArgs<K>,
    options: KindOptions,
    what: &str,
) -> anyhow::Result<ExitCode> {
    let _progress = super::progress::show(args.json);
    let lineage = super::effect_file::Lineage::resolve(args)?;
    let ds = &lineage.ds;
    if let (KindOptions::Pump(PumpModelKind::Stagewise), false) =
        (&options, lineage.effects.is_empty())
    {
        let names: Vec<&str> = lineage.effects.iter().map(|e| e.name()).collect();
        return Err(super::bad(format!(
            "--model stagewise takes no catalogue effects (it is the paper's polynomials), and --effects, --add or --from's model ask for {}; use --model boyle, or leave the effects out",
            names.join(", ")
        )));
    }
    let user = lineage.user();
    let request = FitRequest {
        effects: lineage.effects.clone(),
        parent: args.from.as_deref().zip(lineage.parent.as_ref()),
        user: lineage.found.as_ref().map(|f| UserEffects {
            effects: &user,
            file: &f.file,
            label: &f.label,
        }),
        loss: args.loss.loss()?,
        solver: Some(args.solver.solver(K::KIND)?),
        intervals: args.intervals.method()?,
        options,
    };
    let file = sysid::identify::fit(K::KIND, ds, &request).with_context(|| {
        let what = format!("fitting {what} to {}", args.path.display());
        super::flagged::fit_context(ds, K::KIND, what)
    })?;
    super::fit_output::finish(file, &args.loss, &args.out, args.json)
}
