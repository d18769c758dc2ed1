//! `sysid report`: SVG figures of a model against its data.

use std::path::PathBuf;
use std::process::ExitCode;
use sysid::dataset::Dataset;
use sysid::diagnose::Part;
use sysid::modelfile::ModelFile;

/// Arguments of `sysid report`.
#[derive(clap::Args, Clone)]
pub struct Args {
    /// the model file to report on (fits/<kind>/vNNNN.json)
    pub model_file: PathBuf,
    /// the data set to draw against (default: the data the model was fitted from, where
    /// the fit found it)
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// where the figures go
    #[arg(long, default_value = "reports")]
    pub out: PathBuf,
}

/// Run `sysid report`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    // a rig model: each kind's model in turn (`RIG#KIND`)
    if let Some(kinds) = super::rig_kinds(&args.model_file) {
        // each kind's figures in its own folder, OUT/KIND
        for model_file in kinds {
            let kind = model_file
                .to_string_lossy()
                .rsplit('#')
                .next()
                .unwrap_or("")
                .to_string();
            run(Args {
                model_file,
                out: args.out.join(kind),
                ..args.clone()
            })?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    let model = super::load_model(&args.model_file)?;
    let data = match &args.data {
        Some(d) => d.clone(),
        None => recorded_dataset(&model).ok_or_else(|| {
            super::bad(format!(
                "{}: the data set it was fitted from is not found (no rig.toml above its logs); pass --data DATASET",
                args.model_file.display()
            ))
        })?,
    };
    let mut ds = Dataset::open(&data)?;
    ds.flagged = model.flag_policy();
    let (model, _) = super::matched(&args.model_file, &model, &ds)?;
    let stem = format!("{}-v{:04}", model.kind.name(), model.version);
    let out = args.out.join(&stem);
    let mut files = sysid::report::write(&model, &ds, &out)?;
    if let Some(parent_path) = model
        .parent
        .as_deref()
        .map(PathBuf::from)
        .filter(|p| p.is_file())
    {
        let parent = super::load_model(&parent_path)?;
        let (parent, _) = super::matched(&parent_path, &parent, &ds)?;
        let subject = super::diagnose::subject(model.kind, &ds)?;
        let (me, them) = (
            subject.evaluate(&model, Part::All)?,
            subject.evaluate(&parent, Part::All)?,
        );
        let label = |m: &ModelFile| format!("v{:04}", m.version);
        files.push(sysid::report::lineage::write_parent_comparison(
            &label(&model),
            &me,
            &label(&parent),
            &them,
            &out,
        )?);
    }
    super::print(
        &files
            .iter()
            .map(|f| format!("{}\n", f.display()))
            .collect::<String>(),
    )?;
    // The page that shows every model of the fits folder this one belongs to.
    if let Some(fits) = args.model_file.parent().and_then(|k| k.parent()) {
        let index = sysid::report::index::write_index(&args.out, fits)?;
        super::print(&format!("{}\n", index.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The data set the model was fitted from: the root the file records when its first log
/// is there, else the folder holding `rig.toml` above its first file as recorded.
fn recorded_dataset(m: &ModelFile) -> Option<PathBuf> {
    let first = &m.data.first()?.path;
    if let Some(root) = m.data_root.as_deref().map(PathBuf::from) {
        if root.join(first).is_file() && root.join("rig.toml").is_file() {
            return Some(root);
        }
    }
    let first = PathBuf::from(first);
    let mut cur = first.parent();
    while let Some(d) = cur {
        if d.join("rig.toml").is_file() {
            return Some(d.to_path_buf());
        }
        cur = d.parent();
    }
    None
}
