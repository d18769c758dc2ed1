//! A model's residuals beside its parent's: the figure that shows what an added effect
//! took out of the error (issue 5).

use super::figure::{thin, Figure, Series};
use crate::diagnose::Evaluation;
use crate::stats;
use crate::Result;
use std::path::{Path, PathBuf};

/// Draw the force residual of `model` and of its `parent` against sample time (files laid
/// end to end) into `out_dir/residual-vs-parent.svg`.
pub fn write_parent_comparison(
    label: &str,
    model: &Evaluation,
    parent_label: &str,
    parent: &Evaluation,
    out_dir: &Path,
) -> Result<PathBuf> {
    let series = |e: &Evaluation| -> Vec<(f64, f64)> {
        let mut offset = 0.0;
        let mut last_file = usize::MAX;
        let mut last_t = 0.0;
        let mut pts = Vec::with_capacity(e.time.len());
        for i in 0..e.time.len() {
            if e.file[i] != last_file {
                if last_file != usize::MAX {
                    offset += last_t;
                }
                last_file = e.file[i];
            }
            last_t = e.time[i];
            pts.push((offset + e.time[i], e.force_residual[i]));
        }
        thin(pts, 6000)
    };
    let fig = Figure::new(
        format!("force residual: {label} against its parent {parent_label}"),
        "time, files laid end to end (s)",
        "measured - model (N)",
    )
    .with(Series::dots(
        format!(
            "{parent_label} (RMSE {:.4} N)",
            stats::rmse(&parent.force_residual)
        ),
        series(parent),
        4,
    ))
    .with(Series::dots(
        format!("{label} (RMSE {:.4} N)", stats::rmse(&model.force_residual)),
        series(model),
        1,
    ));
    let mut fig = fig;
    fig.hlines.push((
        model.force_noise,
        format!("+noise floor {:.4} N", model.force_noise),
    ));
    fig.hlines.push((-model.force_noise, "-noise floor".into()));
    let path = out_dir.join("residual-vs-parent.svg");
    fig.write(&path)?;
    Ok(path)
}
