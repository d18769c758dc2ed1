//! `sysid history`: every version of a kind's model, its effects and parent, its error, and
//! the error waterfall.

use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::Dataset;
use sysid::diagnose::{Part, Subject};
use sysid::modelfile::{versions, ModelFile};
use sysid::report::history::{write_waterfall, Rung};
use sysid::stats;

/// Arguments of `sysid history`.
#[derive(clap::Args)]
pub struct Args {
    /// the folder of one kind's model files (fits/pump, fits/actuator, fits/transient), or
    /// of the rig's (fits/rig)
    pub dir: PathBuf,
    /// also evaluate every version on this data set (held-out RMSE: data a version was not
    /// fitted to); each version's per-log values are matched to its logs (`"unmatched"`
    /// in --json lists what matched nothing)
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// where the waterfall SVG goes
    #[arg(long, default_value = "reports")]
    pub out: PathBuf,
    /// print one JSON object instead of the table
    #[arg(long)]
    pub json: bool,
}

/// Run `sysid history`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let vs = versions(&args.dir)?;
    if vs.is_empty() {
        return Err(super::bad(format!(
            "{}: no model files (vNNNN.json); give a kind's folder (fits/pump, fits/actuator, fits/transient) or fit one first, e.g. `sysid fit-pump data/`",
            args.dir.display()
        )));
    }
    let is_rig = std::fs::read_to_string(&vs[0].1)
        .is_ok_and(|t| sysid::modelfile::rig::RigModelFile::is_rig(&t));
    if is_rig {
        return rig_history(&args, vs);
    }
    let models: Vec<(PathBuf, ModelFile)> = vs
        .into_iter()
        .map(|(_, p)| super::load_model(&p).map(|m| (p, m)))
        .collect::<Result<_, _>>()?;
    let kind = models[0].1.kind;
    if let Some((p, m)) = models.iter().find(|(_, m)| m.kind != kind) {
        return Err(super::bad(format!(
            "{}: a model file of kind {} among ones of kind {}; history takes one kind's folder (fits/{})",
            p.display(),
            m.kind.name(),
            kind.name(),
            kind.name()
        )));
    }
    let data = match &args.data {
        Some(d) => {
            let ds = Dataset::open(d)?;
            Some((super::diagnose::subject(kind, &ds)?, ds))
        }
        None => None,
    };
    let mut rows = vec![];
    let mut rungs = vec![];
    for (p, m) in &models {
        let (heldout, unmatched) = match &data {
            Some((s, ds)) => {
                let (m, unmatched) = super::matched(p, m, ds)?;
                let e = s.evaluate(&m, Part::All)?;
                (Some(stats::rmse(&e.force_residual)), Some(unmatched))
            }
            None => (None, None),
        };
        let effects = m.effects_label();
        rungs.push(Rung {
            label: format!("v{:04}", m.version),
            effects: effects.clone(),
            rmse: m.metrics.rmse.force_n,
            heldout,
        });
        rows.push(serde_json::json!({
            "model_file": p.display().to_string(),
            "version": m.version,
            "model": m.model,
            "effects": super::fit_output::effect_names(m),
            "parent": m.parent,
            "rmse": m.metrics.rmse,
            "noise_floor": m.metrics.noise_floor,
            "bic": m.metrics.bic,
            "heldout_rmse_force_n": heldout,
            "created": m.created,
        }));
        if let Some(u) = unmatched {
            rows.last_mut().expect("a row was pushed")["unmatched"] = serde_json::to_value(u)?;
        }
    }
    let noise = models
        .last()
        .map(|(_, m)| m.metrics.noise_floor.force_n)
        .unwrap_or(0.0);
    let svg = args.out.join(format!("{}-history.svg", kind.name()));
    write_waterfall(
        &svg,
        &format!("{} models: force RMSE per version", kind.name()),
        &rungs,
        noise,
    )?;
    if args.json {
        super::print_json(
            &serde_json::json!({"kind": kind.name(), "versions": rows, "waterfall": svg.display().to_string()}),
        )?;
    } else {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<8} {:<10} {:<40} {:<22} {:>10} {:>10} {:>14}",
            "version", "model", "effects", "parent", "RMSE (N)", "data (N)", "BIC"
        );
        for (r, (_, m)) in rungs.iter().zip(&models) {
            let parent = m
                .parent
                .as_deref()
                .map(|p| p.rsplit('/').next().unwrap_or(p).to_string())
                .unwrap_or_else(|| "-".into());
            let held = r
                .heldout
                .map(|h| format!("{h:.4}"))
                .unwrap_or_else(|| "-".into());
            let _ = writeln!(
                s,
                "{:<8} {:<10} {:<40} {:<22} {:>10.4} {:>10} {:>14.1}",
                r.label, m.model, r.effects, parent, r.rmse, held, m.metrics.bic
            );
        }
        let _ = writeln!(s, "noise floor {noise:.4} N; waterfall: {}", svg.display());
        super::print(&s)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The data set of `history fits/rig --data D` and a diagnosis subject for each kind of
/// the rig models that it holds logs of (by kind name); one that holds none of them is
/// bad input.
fn rig_data(
    d: &std::path::Path,
    rigs: &[(PathBuf, sysid::modelfile::rig::RigModelFile)],
) -> anyhow::Result<(
    Dataset,
    std::collections::BTreeMap<String, Box<dyn Subject>>,
)> {
    let ds = Dataset::open(d)?;
    let mut subjects = std::collections::BTreeMap::new();
    let kinds: std::collections::BTreeSet<&String> =
        rigs.iter().flat_map(|(_, r)| r.models.keys()).collect();
    for k in &kinds {
        let Some(kind) = sysid::dataset::Kind::from_name(k) else {
            continue;
        };
        if !ds.files(kind).is_empty() {
            subjects.insert(k.to_string(), super::diagnose::subject(kind, &ds)?);
        }
    }
    if subjects.is_empty() {
        return Err(super::bad(format!(
            "{}: no logs of the rig models' kinds ({}); give a data set with instron/pump, instron/actuator or transient logs",
            d.display(),
            kinds.iter().map(|k| k.as_str()).collect::<Vec<_>>().join(", ")
        )));
    }
    Ok((ds, subjects))
}

/// `sysid history fits/rig`: every version of the rig model, each kind's effects and
/// force RMSE against its floor (and with `--data`, on that data set, as a kind's
/// history evaluates each version: `heldout_rmse_force_n` and `unmatched` of each kind
/// in `--json`), the shared parameters' agreement, and one waterfall per kind
/// (`OUT/rig-KIND-history.svg`).
fn rig_history(args: &Args, vs: Vec<(u32, PathBuf)>) -> anyhow::Result<ExitCode> {
    use std::fmt::Write as _;
    let rigs: Vec<(PathBuf, sysid::modelfile::rig::RigModelFile)> = vs
        .into_iter()
        .map(|(_, p)| sysid::modelfile::rig::RigModelFile::load(&p).map(|m| (p, m)))
        .collect::<Result<_, _>>()?;
    let data = match &args.data {
        Some(d) => Some(rig_data(d, &rigs)?),
        None => None,
    };
    let mut rows = vec![];
    let mut s = String::new();
    let mut rungs: std::collections::BTreeMap<String, Vec<Rung>> = Default::default();
    let mut floors: std::collections::BTreeMap<String, f64> = Default::default();
    for (p, r) in &rigs {
        let mut kinds = serde_json::Map::new();
        let mut cells = vec![];
        for (kind, m) in &r.models {
            let (rmse, floor) = (m.metrics.rmse.force_n, m.metrics.noise_floor.force_n);
            // on the data set, where it holds this kind's logs, as a kind's history does
            let (heldout, unmatched) = match data
                .as_ref()
                .and_then(|(ds, subjects)| Some((ds, subjects.get(kind.as_str())?)))
            {
                Some((ds, subject)) => {
                    let path = PathBuf::from(format!("{}#{kind}", p.display()));
                    let (m, unmatched) = super::matched(&path, m, ds)?;
                    let e = subject.evaluate(&m, Part::All)?;
                    (Some(stats::rmse(&e.force_residual)), Some(unmatched))
                }
                None => (None, None),
            };
            let mut row = serde_json::json!({"effects": super::fit_output::effect_names(m), "rmse": m.metrics.rmse, "noise_floor": m.metrics.noise_floor});
            if data.is_some() {
                row["heldout_rmse_force_n"] = serde_json::json!(heldout);
                row["unmatched"] = serde_json::to_value(unmatched.unwrap_or_default())?;
            }
            kinds.insert(kind.clone(), row);
            let held = heldout.map_or(String::new(), |h| format!(", data {h:.4} N"));
            cells.push(format!(
                "{kind} [{}] {rmse:.4} N ({:.2}x{held})",
                m.effects_label(),
                rmse / floor
            ));
            rungs.entry(kind.clone()).or_default().push(Rung {
                label: format!("v{:04}", r.version),
                effects: m.effects_label(),
                rmse,
                heldout,
            });
            floors.insert(kind.clone(), floor);
        }
        let agree: Vec<String> = r
            .shared
            .iter()
            .map(|sp| {
                format!(
                    "{} {}",
                    sp.name,
                    if sp.agree { "agree" } else { "DISAGREE" }
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "v{:04}  parent {}  {}  shared: {}",
            r.version,
            r.parent
                .as_deref()
                .map(|p| p.rsplit('/').next().unwrap_or(p))
                .unwrap_or("-"),
            cells.join("; "),
            if agree.is_empty() {
                "-".into()
            } else {
                agree.join(", ")
            }
        );
        rows.push(serde_json::json!({
            "model_file": p.display().to_string(),
            "version": r.version,
            "parent": r.parent,
            "kinds": kinds,
            "shared": r.shared,
            "created": r.created,
        }));
    }
    let mut svgs = vec![];
    for (kind, rungs) in &rungs {
        let svg = args.out.join(format!("rig-{kind}-history.svg"));
        write_waterfall(
            &svg,
            &format!("rig, {kind} model: force RMSE per version"),
            rungs,
            floors[kind],
        )?;
        svgs.push(svg.display().to_string());
    }
    if args.json {
        super::print_json(
            &serde_json::json!({"kind": "rig", "versions": rows, "waterfalls": svgs}),
        )?;
    } else {
        let _ = writeln!(s, "waterfalls: {}", svgs.join(", "));
        super::print(&s)?;
    }
    Ok(ExitCode::SUCCESS)
}
