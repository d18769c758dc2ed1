//! The actuator report's figures.

use crate::dataset::Dataset;
use crate::modelfile::ModelFile;
use crate::Result;
use std::path::{Path, PathBuf};

/// Draw the actuator figures for `model` against `data` into `out_dir`; returns the files written.
pub fn write(model: &ModelFile, data: &Dataset, out_dir: &Path) -> Result<Vec<PathBuf>> {
    let _ = (model, data, out_dir);
    Err(crate::Error::Data("the actuator report is not written yet".into()))
}
