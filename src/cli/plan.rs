//! `sysid plan`: which test to run next, scored by the information it adds.

use super::bad;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use sysid::model::Effect;
use sysid::modelfile::ModelFile;
use sysid::plan::{plan, Candidate, Criterion, Plan, PlanOptions};

/// Arguments of `sysid plan`.
#[derive(clap::Args)]
#[command(
    after_help = "Each candidate test is simulated with the model (noise off) and scored by the \
Fisher information it adds to the model file's covariance, with the noise floors the model file records. \
Write the best test with --plan-out and play it with `sysid synth OUT --plan FILE` to check the prediction."
)]
pub struct Args {
    /// the model file (fits/<kind>/vNNNN.json), or a rig model (fits/rig/vNNNN.json:
    /// each kind in turn, and which kind's test tightens each shared parameter)
    pub model_file: PathBuf,
    /// a data set whose own tests (speeds, pressures, sampling rate) join the candidates
    pub dataset: Option<PathBuf>,
    /// how many candidates to show
    #[arg(long, default_value_t = 3)]
    pub top: usize,
    /// ranking: d-optimal (ln det gain of the information) or confounded (variance removed
    /// along the most confounded direction)
    #[arg(long, value_name = "C", default_value = "d-optimal")]
    pub criterion: String,
    /// effects still in question, NAME,... (KIND.NAME,... for a rig model): simulated at
    /// the catalogue's nominal magnitude (--help lists the catalogue)
    #[arg(long, value_name = "LIST",
          long_help = super::catalogue::all_effects_help("effects still in question, NAME,... of the model file's kind (KIND.NAME,... for a rig model): simulated at the catalogue's nominal magnitude"))]
    pub effects: Option<String>,
    /// write the best test as a test plan `sysid synth --plan` reads (a new file; for a
    /// rig model each kind's best to FILE_KIND.EXT)
    #[arg(long, value_name = "FILE")]
    pub plan_out: Option<PathBuf>,
    /// print one JSON object instead of sentences
    #[arg(long)]
    pub json: bool,
}

/// The options of `args` for a model of `kind`, its effects in question `effects`.
pub(super) fn options_with(args: &Args, effects: Vec<Effect>) -> anyhow::Result<PlanOptions> {
    let criterion = match args.criterion.as_str() {
        "d-optimal" => Criterion::DOptimal,
        "confounded" => Criterion::Confounded,
        other => {
            return Err(bad(format!(
                "--criterion: `{other}`; use d-optimal or confounded"
            )))
        }
    };
    if args.top == 0 {
        return Err(bad("--top: expected at least 1".into()));
    }
    Ok(PlanOptions {
        criterion,
        effects,
        top: args.top,
    })
}

/// The options of `args` for `model`: its `--effects` of the model's kind.
fn options(args: &Args, model: &ModelFile) -> anyhow::Result<PlanOptions> {
    let effects = match &args.effects {
        Some(list) => {
            Effect::parse_list(list, model.kind).map_err(|e| bad(format!("--effects: {e}")))?
        }
        None => Vec::new(),
    };
    options_with(args, effects)
}

/// `--plan-out`, refused when it exists.
pub(super) fn new_file(p: &Path) -> anyhow::Result<()> {
    if p.exists() {
        return Err(bad(format!(
            "--plan-out: {} exists; name a new file",
            p.display()
        )));
    }
    Ok(())
}

/// Run `sysid plan`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if super::rig_kinds(&args.model_file).is_some() {
        return super::plan_rig::run(&args);
    }
    let model = super::load_model(&args.model_file)?;
    let opts = options(&args, &model)?;
    if let Some(p) = &args.plan_out {
        new_file(p)?;
    }
    let ds = match &args.dataset {
        Some(d) => {
            let ds = sysid::dataset::Dataset::open(d)?;
            if ds.files(model.kind).is_empty() {
                return Err(bad(format!(
                    "{}: no {} logs (expected log files in {}/{}); give the data set the model was fitted to, or none",
                    d.display(),
                    model.kind.name(),
                    ds.root.display(),
                    model.kind.subdir()
                )));
            }
            Some(ds)
        }
        None => None,
    };
    let result = plan(&model, ds.as_ref(), &opts)?;
    if let (Some(p), Some(best)) = (&args.plan_out, result.candidates.first()) {
        std::fs::write(p, best.test.to_json())
            .map_err(|e| bad(format!("--plan-out: cannot write {}: {e}", p.display())))?;
    }
    if args.json {
        super::print_json(&json(&args.model_file, &result))?;
    } else {
        super::print(&text(&args.model_file, args.plan_out.as_deref(), &result))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn candidate_json(c: &Candidate) -> serde_json::Value {
    serde_json::json!({
        "test": c.test,
        "score": c.score,
        "stderr_after": c.stderr_after,
        "meaning": c.meaning,
        "stderr_before": c.stderr_before,
        "units": c.units,
        "d_gain": c.d_gain,
        "confounded_gain": c.confounded_gain,
        "ambiguities": c.ambiguities.iter().map(|a| serde_json::json!({
            "parameters": a.parameters,
            "rho_before": a.rho_before,
            "rho_after": a.rho_after,
        })).collect::<Vec<_>>(),
    })
}

/// The `--json` object of one model's plan (`model_file` the model file's path).
pub fn json(model_file: &Path, p: &Plan) -> serde_json::Value {
    serde_json::json!({
        "candidates": p.candidates.iter().map(candidate_json).collect::<Vec<_>>(),
        "model_file": model_file.display().to_string(),
        "criterion": p.criterion.name(),
        "effects": p.effects.iter().map(|e| e.name()).collect::<Vec<_>>(),
        "evaluated": p.evaluated,
    })
}

/// One model's plan in sentences (`plan_out`: where the best test was written).
pub fn text(model_file: &Path, plan_out: Option<&Path>, p: &Plan) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} candidate tests scored ({}), the best {}:",
        model_file.display(),
        p.evaluated,
        p.criterion.name(),
        p.candidates.len()
    );
    for (i, c) in p.candidates.iter().enumerate() {
        let _ = writeln!(s, "\n{}. {}", i + 1, c.meaning);
        let _ = writeln!(s, "   score {:.3}; standard errors now -> after:", c.score);
        for (name, after) in &c.stderr_after {
            let _ = writeln!(
                s,
                "     {name:<8} {:>12.4e} -> {after:>12.4e} {}",
                c.stderr_before[name], c.units[name]
            );
        }
    }
    if let Some(out) = plan_out {
        let _ = writeln!(
            s,
            "\nwrote the best test to {}: `sysid synth OUT --plan {}` plays it",
            out.display(),
            out.display()
        );
    }
    s
}
