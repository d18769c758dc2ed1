//! `sysid export`: model files as C99 for the controller, MATLAB functions for
//! Simulink and optimisers, or a Python module for trajectory optimisers (CasADi).

use std::path::PathBuf;
use std::process::ExitCode;
use sysid::export::{self, Format, Options, Source};

/// Arguments of `sysid export`.
#[derive(clap::Args)]
pub struct Args {
    /// the model files to export (fits/<kind>/vNNNN.json, or a rig model fits/rig/vNNNN.json
    /// for every kind in it), at most one of each kind; a
    /// boyle pump's or an actuator's user effects are written into the code too
    #[arg(required = true)]
    pub model_files: Vec<PathBuf>,
    /// `c` (a header and a source per model), `matlab` (a function file per model) or
    /// `python` (one module, sysid_model.py, with math, numpy and CasADi backends)
    #[arg(long, default_value = "c")]
    pub format: String,
    /// where the files go (created if needed)
    #[arg(long)]
    pub out: PathBuf,
    /// C: evaluate in float instead of double
    #[arg(long)]
    pub float: bool,
    /// C: `sigma` also writes each model shifted by ±1σ along each principal axis of its
    /// parameters' covariance (sysid_<kind>_pc<k>_plus/_minus, listed in
    /// sysid_<kind>_variants.h), for robust-control studies; `none` the nominal only
    #[arg(long, default_value = "none")]
    pub variants: String,
}

/// Run `sysid export`: prints the files written, one a line.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let format = Format::from_name(&args.format).ok_or_else(|| {
        sysid::Error::Data(format!(
            "unknown --format `{}`; use c, matlab or python",
            args.format
        ))
    })?;
    let variants = export::Variants::from_name(&args.variants).ok_or_else(|| {
        sysid::Error::Data(format!(
            "unknown --variants `{}`; use none or sigma",
            args.variants
        ))
    })?;
    // a rig model file stands for each kind's model in it, and adds its own file
    let mut sources = vec![];
    let mut rigs = vec![];
    for p in &args.model_files {
        let is_rig = std::fs::read_to_string(p)
            .is_ok_and(|t| sysid::modelfile::rig::RigModelFile::is_rig(&t));
        if is_rig {
            let (rig, kinds) = export::rig::sources(p)?;
            let n = sources.len();
            sources.extend(kinds);
            rigs.push((p.display().to_string(), rig, n..sources.len()));
        } else {
            super::load_model(p)?;
            sources.push(Source::load(p)?);
        }
    }
    for f in export::export_with(
        &sources,
        &args.out,
        Options {
            format,
            float: args.float,
        },
        variants,
    )? {
        super::print(&format!("{}\n", f.display()))?;
    }
    for (label, rig, range) in &rigs {
        if let Some((name, text)) =
            export::rig::render(label, rig, &sources[range.clone()], format)?
        {
            let path = args.out.join(name);
            sysid::files::write_atomic(&path, text.as_bytes())?;
            super::print(&format!("{}\n", path.display()))?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
