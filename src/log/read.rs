//! The reader: bytes -> [`Log`]. (Being written; see the module docs.)

use super::{Log, ReadOptions};
use crate::Result;
use std::path::Path;

/// Read one log file. Errors name file, line and column and what was expected.
pub fn read_log(path: &Path, opts: &ReadOptions) -> Result<Log> {
    let bytes = std::fs::read(path).map_err(|e| crate::Error::io(path, e))?;
    read_bytes(&bytes, path, opts)
}

/// Read a log from bytes; `path` is used in messages and kept in the [`Log`].
pub fn read_bytes(bytes: &[u8], path: &Path, opts: &ReadOptions) -> Result<Log> {
    let _ = (bytes, opts);
    Err(crate::Error::File { path: path.to_path_buf(), message: "reader not written yet".into() })
}
