//! SVG fit reports drawn with plotters. [`figure`] holds the one chart type every report
//! uses (lines and dots over labelled axes, shaded bands beneath); [`band`] puts the
//! model's 95 % band on the force figures; the per-kind modules lay out their figures.

pub mod band;
pub mod figure;
pub mod history;
pub mod index;
pub mod lineage;

pub use figure::{Figure, Series, Style};
pub mod actuator;
pub mod pump;
pub mod transient;

/// Draw the figures of `model`'s kind against `data` into `out_dir` ([`pump::write`],
/// [`actuator::write`], [`transient::write`]); returns the files written.
pub fn write(
    model: &crate::modelfile::ModelFile,
    data: &crate::dataset::Dataset,
    out_dir: &std::path::Path,
) -> crate::Result<Vec<std::path::PathBuf>> {
    use crate::dataset::Kind;
    match model.kind {
        Kind::Pump => pump::write(model, data, out_dir),
        Kind::Actuator => actuator::write(model, data, out_dir),
        Kind::Transient => transient::write(model, data, out_dir),
    }
}
