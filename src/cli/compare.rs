//! `sysid compare`: a model against measurements, per file and per regime.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use sysid::diagnose::compare::{compare, Comparison, GroupFit};
use sysid::diagnose::table::{ResidualTable, TableFormat};
use sysid::diagnose::Part;
use sysid::modelfile::ModelFile;

/// Arguments of `sysid compare`.
#[derive(clap::Args, Clone)]
pub struct Args {
    /// the model file (fits/<kind>/vNNNN.json)
    pub model_file: PathBuf,
    /// the data set to compare it with (it may never have seen it)
    pub dataset: PathBuf,
    /// length of the stretch searched for the worst fit, s
    #[arg(long, default_value_t = 1.0)]
    pub window: f64,
    /// also write the residual table, one row per sample (file, line, t, d, v, regime,
    /// measured and modelled force and pressure, residuals), to FILE: `.csv`, or
    /// `.parquet` when sysid is built with `--features polars`. An existing FILE is
    /// replaced (the table is derived output). Columns: docs/FORMATS.md
    #[arg(long, value_name = "FILE")]
    pub residuals: Option<PathBuf>,
    #[command(flatten)]
    pub flags: super::flagged::FlagArgs,
    /// print one JSON object instead of tables
    #[arg(long)]
    pub json: bool,
}

/// Run `sysid compare`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    // a rig model: each kind's model in turn (`RIG#KIND`)
    if let Some(kinds) = super::rig_kinds(&args.model_file) {
        // each kind's residual table beside the others, FILE_KIND.EXT
        for model_file in kinds {
            let kind = model_file
                .to_string_lossy()
                .rsplit('#')
                .next()
                .unwrap_or("")
                .to_string();
            let residuals = args.residuals.as_ref().map(|p| kind_path(p, &kind));
            run(Args {
                model_file,
                residuals,
                ..args.clone()
            })?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    if !(args.window.is_finite() && args.window > 0.0) {
        return Err(super::bad(format!(
            "--window: expected a positive length in seconds, found {}",
            args.window
        )));
    }
    if let Some(path) = &args.residuals {
        TableFormat::of(path)?;
    }
    let _progress = super::progress::show(args.json);
    let model = super::load_model(&args.model_file)?;
    let ds = super::open_with(&args.dataset, model.kind, &args.flags)?;
    let (model, unmatched) = super::matched(&args.model_file, &model, &ds)?;
    let (subject, excluded) = super::diagnose::subject_and_excluded(model.kind, &ds)?;
    let e = subject.evaluate(&model, Part::All)?;
    let window = ((args.window / e.dt).round() as usize).max(2);
    let c = compare(&e, window);
    let outliers = sysid::diagnose::outliers::find(&e);
    let written = match &args.residuals {
        Some(path) => {
            let mut t = ResidualTable::new(model.kind, &e);
            for (name, values) in sysid::diagnose::signature::terms::terms(&e) {
                t.append(&name, values)?;
            }
            t.write(path)?;
            format!(
                "\n  residuals: {} rows written to {}\n",
                t.rows(),
                path.display()
            )
        }
        None => String::new(),
    };
    if args.json {
        let mut v = serde_json::to_value(&c)?;
        v["model_file"] = serde_json::json!(args.model_file.display().to_string());
        v["kind"] = serde_json::json!(model.kind.name());
        v["excluded"] = serde_json::to_value(&excluded)?;
        v["unmatched"] = serde_json::to_value(&unmatched)?;
        v["outliers"] = serde_json::to_value(&outliers.samples)?;
        v["outliers_share_of_excess"] = serde_json::json!(outliers.share_of_excess);
        v["confounded"] = serde_json::to_value(sysid::fit::uncertainty::confounded(&model))?;
        super::print_json(&v)?;
    } else {
        super::print(
            &(table(&args.model_file, &model, &c)
                + &outlier_table(&outliers)
                + &super::fit_output::confounded_text(&sysid::fit::uncertainty::confounded(
                    &model,
                ))
                + &super::flagged::excluded_table(&excluded)
                + &written),
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The outliers for people: the sentence, then up to 20 samples.
fn outlier_table(o: &sysid::diagnose::outliers::Outliers) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    if o.samples.is_empty() {
        return s;
    }
    let _ = writeln!(
        s,
        "\n  isolated outliers (residual out of the robust noise): {} carrying {:.0} % of the excess",
        o.samples.len(),
        100.0 * o.share_of_excess
    );
    for x in o.samples.iter().take(20) {
        let unit = if x.channel == "force" { "N" } else { "kPa" };
        let _ = writeln!(
            s,
            "    {}:{} {} {:+.3} {unit}",
            x.path, x.line, x.channel, x.residual
        );
    }
    if o.samples.len() > 20 {
        let _ = writeln!(
            s,
            "    ... {} more (--json lists them all)",
            o.samples.len() - 20
        );
    }
    s
}

fn row(s: &mut String, g: &GroupFit) {
    use std::fmt::Write;
    let p = g
        .rmse_pressure_kpa
        .map(|p| format!("{p:.4}"))
        .unwrap_or_else(|| "-".into());
    let _ = writeln!(
        s,
        "  {:<44} {:>8} {:>10.4} {:>8.2} {:>10.4} {:>8.2} {:>10}",
        g.name, g.n, g.rmse_force_n, g.fit_percent, g.mean_residual_n, g.rmse_over_noise, p
    );
}

fn table(path: &std::path::Path, m: &ModelFile, c: &Comparison) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} ({} model `{}`) against the data",
        path.display(),
        m.kind.name(),
        m.model
    );
    let _ = writeln!(
        s,
        "  noise floor: force {:.4} N{}",
        c.noise_floor_force_n,
        c.noise_floor_pressure_kpa
            .map(|p| format!(", tank pressure {p:.4} kPa"))
            .unwrap_or_default()
    );
    let head = format!(
        "  {:<44} {:>8} {:>10} {:>8} {:>10} {:>8} {:>10}",
        "", "samples", "RMSE (N)", "fit %", "mean (N)", "x noise", "P (kPa)"
    );
    let _ = writeln!(s, "\n{head}");
    row(&mut s, &c.overall);
    let _ = writeln!(s, "  per file");
    for g in &c.files {
        row(&mut s, g);
    }
    let _ = writeln!(s, "  per regime");
    for g in &c.regimes {
        row(&mut s, g);
    }
    if let Some(w) = &c.worst {
        let _ = writeln!(
            s,
            "\n  worst stretch: {} from {:.2} s to {:.2} s, RMSE {:.4} N: {}",
            w.file, w.t_start, w.t_end, w.rmse_force_n, w.what
        );
    }
    s
}

/// A file of one kind of a rig: `FILE_KIND.EXT` (`compare --residuals`, `plan --plan-out`).
pub(super) fn kind_path(p: &Path, kind: &str) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = p
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    p.with_file_name(format!("{stem}_{kind}{ext}"))
}
