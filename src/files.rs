//! Files written whole or not at all: the bytes go to a temporary file beside the target,
//! which is then renamed over it, so a reader sees the old file or the new one, never half.
//! (Model files, which are never overwritten, have their own `ModelFile::write_new`.)

use crate::{Error, Result};
use std::path::Path;

/// Write `bytes` to `path` through a temporary file and a rename, so a reader never sees half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
