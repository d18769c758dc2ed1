//! Refit a model file from a data set with its recorded effects (for `validate --data`).

use std::path::Path;
use sysid::modelfile::ModelFile;
use sysid::validate::Failure;

/// Refit `m` on `data` and compare; one failure per parameter or metric that moved.
pub fn check_refit(path: &Path, m: &ModelFile, data: &Path) -> anyhow::Result<Vec<Failure>> {
    let _ = (m, data);
    Ok(vec![Failure { file: path.to_path_buf(), what: "refit check not available yet".into() }])
}
