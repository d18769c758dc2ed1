//! `sysid validate`: check the model files the controller and optimiser load.

use std::path::PathBuf;
use std::process::ExitCode;
use sysid::modelfile::matching::match_logs;
use sysid::modelfile::ModelFile;
use sysid::validate::{self, Failure, Limits};

/// Arguments of `sysid validate`.
#[derive(clap::Args)]
pub struct Args {
    /// the folder of model files (`<kind>/vNNNN.json` below it)
    #[arg(default_value = "fits")]
    pub fits_dir: PathBuf,
    /// refit from this data set with each file's recorded effects and check the parameters
    /// and RMSE hold; the data each file records are looked for in it (by path under it, or
    /// by sha256), not in the folder validate runs from
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// the lab's limits (default: FITS_DIR/limits.toml when it exists); they apply to the
    /// newest version of each kind, the one the robot loads (earlier versions are history)
    #[arg(long)]
    pub limits: Option<PathBuf>,
    /// only the newest version of each kind
    #[arg(long)]
    pub latest: bool,
}

/// Run `sysid validate`: exit 0 when every check holds, 1 when any fails (one line each).
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut files = validate::model_files(&args.fits_dir)?;
    let rigs = validate::rig_model_files(&args.fits_dir)?;
    if files.is_empty() && rigs.is_empty() {
        return Err(super::bad(format!(
            "{}: no model files (<kind>/vNNNN.json) to validate; give the folder that holds pump/, actuator/ or transient/ (e.g. fits)",
            args.fits_dir.display()
        )));
    }
    if args.latest {
        let mut last = std::collections::BTreeMap::new();
        for f in &files {
            last.insert(f.parent().map(|p| p.to_path_buf()), f.clone());
        }
        files = last.into_values().collect();
    }
    let limits_path = args
        .limits
        .clone()
        .or_else(|| Some(args.fits_dir.join("limits.toml")).filter(|p| p.is_file()));
    let limits = match &limits_path {
        Some(p) => Some(Limits::load(p)?),
        None => None,
    };
    let base = std::env::current_dir()?;
    let data = match &args.data {
        Some(d) => Some((d, sysid::dataset::Dataset::open(d)?)),
        None => None,
    };
    let newest: std::collections::BTreeMap<_, _> = files
        .iter()
        .map(|f| (f.parent().map(|p| p.to_path_buf()), f.clone()))
        .collect();
    let mut failures: Vec<Failure> = vec![];
    for f in &files {
        let m = match ModelFile::load(f) {
            Ok(m) => m,
            Err(e) => {
                failures.push(Failure {
                    file: f.clone(),
                    what: e.to_string(),
                });
                continue;
            }
        };
        failures.extend(validate::check_model(f, &m));
        let found = match &data {
            Some((_, ds)) => Some(match_logs(&m, &ds.root, ds.files(m.kind))?),
            None => None,
        };
        match (&data, &found) {
            (Some((d, _)), Some(found)) => {
                failures.extend(validate::check_data_in(f, &m, found, d));
            }
            _ => failures.extend(validate::check_data(f, &m, &base)),
        }
        if let Some(l) = limits.as_ref().filter(|_| newest.values().any(|n| n == f)) {
            failures.extend(validate::check_limits(f, &m, l));
        }
        if let (Some((d, _)), Some(found)) = (&data, &found) {
            failures.extend(super::refit::check_refit(f, &m, d, found)?);
        }
    }
    // rig models: each kind's model as a kind's file is checked, and the kinds' agreement
    let rigs = if args.latest {
        rigs.last().cloned().into_iter().collect()
    } else {
        rigs
    };
    for f in &rigs {
        match sysid::modelfile::rig::RigModelFile::load(f) {
            Ok(m) => failures.extend(validate::check_rig(f, &m)),
            Err(e) => failures.push(Failure {
                file: f.clone(),
                what: e.to_string(),
            }),
        }
    }
    let n_files = files.len() + rigs.len();
    use std::fmt::Write as _;
    let mut s = String::new();
    for fl in &failures {
        let _ = writeln!(s, "FAIL {}: {}", fl.file.display(), fl.what);
    }
    let code = if failures.is_empty() {
        let _ = writeln!(s, "ok: {n_files} model file(s) hold");
        ExitCode::SUCCESS
    } else {
        let _ = writeln!(
            s,
            "{} failure(s) in {n_files} model file(s)",
            failures.len()
        );
        ExitCode::from(1)
    };
    // The verdict stands even when nobody reads it to the end (`| head -1`).
    match super::print(&s) {
        Err(e) if !super::is_stdout_closed(&e) => Err(e),
        _ => Ok(code),
    }
}
