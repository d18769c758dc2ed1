//! `sysid diagnose`: where a model fails and which physical effect is missing.

use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::{Dataset, Excluded, Kind};
use sysid::diagnose::{self, Diagnosis, Subject};
use sysid::modelfile::ModelFile;

/// Arguments of `sysid diagnose`.
#[derive(clap::Args)]
pub struct Args {
    /// the model file to diagnose (fits/<kind>/vNNNN.json, or a rig model fits/rig/vNNNN.json)
    pub model_file: PathBuf,
    /// the data set to diagnose it on
    pub dataset: PathBuf,
    #[command(flatten)]
    pub flags: super::flagged::FlagArgs,
    #[command(flatten)]
    pub effect_file: super::effect_file::EffectFileArg,
    /// print one JSON object instead of the readable report
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub solver: super::solver::SolverArg,
}

/// The diagnosis subject for a model's kind, over a data set.
pub fn subject(kind: Kind, ds: &Dataset) -> anyhow::Result<Box<dyn Subject>> {
    Ok(subject_and_excluded(kind, ds)?.0)
}

/// [`subject`] and the flagged rows its logs left out.
pub fn subject_and_excluded(
    kind: Kind,
    ds: &Dataset,
) -> anyhow::Result<(Box<dyn Subject>, Vec<Excluded>)> {
    subject_with(kind, ds, sysid::fit::Solver::default_for(kind))
}

/// [`subject_and_excluded`], its candidates fitted with `solver`.
pub fn subject_with(
    kind: Kind,
    ds: &Dataset,
    solver: sysid::fit::Solver,
) -> anyhow::Result<(Box<dyn Subject>, Vec<Excluded>)> {
    Ok(sysid::identify::subject(kind, ds, solver)?)
}

/// Run `sysid diagnose`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let is_rig = std::fs::read_to_string(&args.model_file)
        .is_ok_and(|t| sysid::modelfile::rig::RigModelFile::is_rig(&t));
    if is_rig {
        return super::diagnose_rig::run(args);
    }
    let _progress = super::progress::show(args.json);
    let model = super::load_model(&args.model_file)?;
    let ds = super::open_with(&args.dataset, model.kind, &args.flags)?;
    let (model, unmatched) = super::matched(&args.model_file, &model, &ds)?;
    let registry = user_registry(&model, &args, &ds)?;
    eprintln!(
        "diagnosing {} on {} {} log(s): fitting every candidate effect ...",
        args.model_file.display(),
        ds.files(model.kind).len(),
        model.kind.name()
    );
    let started = std::time::Instant::now();
    let (subj, excluded) = subject_with(model.kind, &ds, args.solver.solver(model.kind)?)?;
    let d = diagnose::engine::diagnose_with(subj.as_ref(), &model, &registry)?;
    eprintln!("done in {:.2} s", started.elapsed().as_secs_f64());
    if args.json {
        let mut v = to_json(&args.model_file, &model, &d);
        v["excluded"] = serde_json::to_value(&excluded)?;
        v["unmatched"] = serde_json::to_value(&unmatched)?;
        v["confounded"] = serde_json::to_value(sysid::fit::uncertainty::confounded(&model))?;
        super::print_json(&v)?;
    } else {
        super::print(
            &(table(&args.model_file, &model, &d)
                + &super::fit_output::confounded_text(&sysid::fit::uncertainty::confounded(
                    &model,
                ))
                + &super::flagged::excluded_table(&excluded)),
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The effect file's user effects, as candidates of the kinds they apply to (the
/// registry keeps each to its kinds); the diagnosis of a rig model registers them too.
pub fn user_registry(
    model: &ModelFile,
    args: &Args,
    ds: &Dataset,
) -> anyhow::Result<diagnose::custom::Registry> {
    let _ = model;
    let mut registry = diagnose::custom::Registry::new();
    if let Some(found) = args.effect_file.find(ds)? {
        for e in &found.file.effects {
            registry.register_user(e.clone(), &found.file, &found.label);
        }
    }
    Ok(registry)
}

pub fn to_json(path: &std::path::Path, m: &ModelFile, d: &Diagnosis) -> serde_json::Value {
    let candidates: Vec<serde_json::Value> = d
        .candidates
        .iter()
        .map(|c| {
            serde_json::json!({
                "effect": c.effect,
                "rmse": c.rmse,
                "delta_bic": if c.delta_bic.is_finite() { serde_json::json!(c.delta_bic) } else { serde_json::Value::Null },
                "heldout": c.heldout,
                "parameters": c.parameters,
                "evidence": c.evidence,
                "earns": c.earns,
                "why_not": c.why_not,
            })
        })
        .collect();
    serde_json::json!({
        "model_file": path.display().to_string(),
        "kind": m.kind.name(),
        "effects": super::fit_output::effect_names(m),
        "rmse": d.rmse,
        "noise_floor": d.noise_floor,
        "bic": d.bic,
        "heldout": d.heldout,
        "analysis": d.analysis,
        "candidates": candidates,
        "recommended": d.recommended,
        "verdict": d.verdict,
        "outliers": d.outliers.samples,
        "outliers_share_of_excess": d.outliers.share_of_excess,
        "signature": d.signature,
    })
}

fn table(path: &std::path::Path, m: &ModelFile, d: &Diagnosis) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let names = super::fit_output::effect_names(m);
    let effects = if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    };
    let _ = writeln!(
        s,
        "{} ({} model `{}`, effects: {effects})",
        path.display(),
        m.kind.name(),
        m.model
    );
    let _ = write!(
        s,
        "  RMSE force {:.4} N against a noise floor of {:.4} N",
        d.rmse.force_n, d.noise_floor.force_n
    );
    if let (Some(p), Some(f)) = (d.rmse.pressure_kpa, d.noise_floor.pressure_kpa) {
        let _ = write!(s, "; tank pressure {p:.4} kPa against {f:.4} kPa");
    }
    let _ = writeln!(s);
    let a = &d.analysis;
    let _ = writeln!(
        s,
        "  residual: {} ({:.0} % of {} lags outside the white band ±{:.3}, largest {:.3})",
        if a.whiteness.white {
            "white"
        } else {
            "not white"
        },
        100.0 * a.whiteness.outside_fraction,
        a.whiteness.lags,
        a.whiteness.band,
        a.whiteness.max_abs
    );
    for c in &a.correlations {
        let mark = if c.r.abs() > 2.0 * c.band { "  <-" } else { "" };
        let _ = writeln!(
            s,
            "    correlation with {:<34} r = {:+.3}{mark}",
            c.variable, c.r
        );
    }
    for p in &a.peaks {
        let _ = writeln!(
            s,
            "    spectral peak at {:.1} Hz, {:.0} x the median power",
            p.freq_hz, p.prominence
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  {:<20} {:>10} {:>12} {:>10}  parameters",
        "candidate", "RMSE (N)", "dBIC", "held-out"
    );
    for c in &d.candidates {
        let params: Vec<String> = c
            .parameters
            .iter()
            .map(|(k, p)| format!("{k} = {:.4} ± {:.2e} {}", p.value, p.stderr, p.unit))
            .collect();
        let held = c
            .heldout
            .map(|h| format!("{h:.3}"))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            s,
            "  {:<20} {:>10.4} {:>12.1} {:>10}  {}",
            c.effect,
            c.rmse.force_n,
            c.delta_bic,
            held,
            params.join(", ")
        );
        let _ = writeln!(s, "      {}", c.evidence);
        if let Some(w) = &c.why_not {
            let _ = writeln!(s, "      not recommended: {w}");
        }
    }
    signature_block(&mut s, &d.signature);
    let _ = writeln!(s);
    let _ = writeln!(s, "  verdict: {}", d.verdict);
    if let Some(e) = &d.recommended {
        let _ = writeln!(
            s,
            "  next: sysid fit-{} DATASET --from {} --add {e}",
            m.kind.name(),
            path.display()
        );
    }
    s
}

/// The "signature" block: the excess per channel and each claimed term in a line.
fn signature_block(s: &mut String, sig: &diagnose::Signature) {
    use std::fmt::Write;
    let _ = writeln!(s);
    let _ = write!(
        s,
        "  signature: excess over the noise floor {:.4} N",
        sig.channel_excess.force_n
    );
    if let Some(p) = sig.channel_excess.pressure_kpa {
        let _ = write!(s, ", {p:.4} kPa");
    }
    if sig.terms.is_empty() {
        let _ = writeln!(s, "; no term claims it");
        return;
    }
    let _ = writeln!(s);
    for t in &sig.terms {
        let _ = writeln!(
            s,
            "    {:<9} {:<12} {:+.4e} ± {:.1e} {:<14} {:>3.0} % of the excess",
            t.channel,
            t.term,
            t.coefficient,
            t.stderr,
            t.unit,
            100.0 * t.share
        );
        let _ = writeln!(s, "      {}", t.meaning);
    }
}
