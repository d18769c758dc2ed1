//! The library's error type: every error says where it happened.

use std::path::PathBuf;

/// Everything the library can fail with. Reading errors name file, line and column.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A log could not be read: the message names file, line, column and what was expected.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// the file
        path: PathBuf,
        /// 1-based line number in the file (0 when the whole file is meant)
        line: usize,
        /// 1-based column (field) number (0 when the whole line is meant)
        column: usize,
        /// what was found and what was expected
        message: String,
    },
    /// A row of a typed log that a model cannot use (a pump length below zero, time that
    /// does not increase): names the file and the row's line.
    #[error("{path}:{line}: {message}")]
    Row {
        /// the file
        path: PathBuf,
        /// 1-based line number of the row
        line: usize,
        /// what is wrong and what to do
        message: String,
    },
    /// A formula (a user effect's term) that is NaN or infinite at a sample of a log:
    /// names the log and the sample's line, the effect, the values there and a guard.
    #[error("{path}:{line}: {message}")]
    Undefined {
        /// the log
        path: PathBuf,
        /// 1-based line number of the sample in the log
        line: usize,
        /// the effect, its term, the values at the sample and a guard for the term
        message: String,
    },
    /// A file that is not what was asked of it (a results table, a log without a needed channel).
    #[error("{path}: {message}")]
    File {
        /// the file
        path: PathBuf,
        /// what is wrong and what to do
        message: String,
    },
    /// `rig.toml` is missing, malformed, or names a key that does not exist.
    #[error("{path}: {message}")]
    Rig {
        /// the rig file
        path: PathBuf,
        /// the key and what is wrong with it
        message: String,
    },
    /// The data cannot support the fit asked for (no strokes, no pressure that rises, ...).
    #[error("{0}")]
    Data(String),
    /// A solver did not converge.
    #[error("the fit did not converge: {0}")]
    NoConvergence(String),
    /// A model file is malformed or of a schema this version does not read.
    #[error("{path}: {message}")]
    ModelFile {
        /// the model file
        path: PathBuf,
        /// what is wrong
        message: String,
    },
    /// An I/O error on a named file.
    #[error("{path}: {source}")]
    Io {
        /// the file
        path: PathBuf,
        /// the underlying error
        source: std::io::Error,
    },
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
    /// Whether this error is the user's input (exit code 2) rather than a failed check.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, Error::NoConvergence(_))
    }
}

/// The library's result type.
pub type Result<T> = std::result::Result<T, Error>;
