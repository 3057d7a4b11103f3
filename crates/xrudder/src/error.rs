//! Errors of the std library: every one names the file, the key and what is wrong.

use std::path::{Path, PathBuf};

/// An error reading or checking an input file (vehicle or scenario).
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read.
    #[error("{file}: cannot read the file: {error}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The operating-system error.
        error: std::io::Error,
    },
    /// The file is not valid TOML, or a key is missing, unknown or of the wrong type.
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's message (it names the key and the line).
        message: String,
    },
    /// A key has a value that is out of range or inconsistent.
    #[error("{file}: key `{key}`: {reason}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The key, as a dotted TOML path.
        key: String,
        /// What is wrong with it.
        reason: String,
    },
}

impl InputError {
    /// An [`InputError::Invalid`] for `file`, `key`, `reason`.
    pub fn invalid(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> Self {
        InputError::Invalid {
            file: file.to_path_buf(),
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Any error of the std library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input file.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A design step failed (Riccati, controllability, ...).
    #[error("{context}: {error}")]
    Design {
        /// Which design (e.g. "vertical-plane LQR").
        context: String,
        /// The underlying error.
        error: crate::linalg::DesignError,
    },
    /// A numerical step other than design failed (trim, calibration, linearisation).
    #[error("{0}")]
    Numerical(String),
    /// Writing an output failed.
    #[error("{file}: cannot write: {error}")]
    Output {
        /// The file.
        file: PathBuf,
        /// The operating-system error.
        error: std::io::Error,
    },
    /// The caller asked the work to stop before it finished (the Python module's Ctrl-C):
    /// nothing of it is returned.
    #[error("stopped before the end")]
    Stopped,
    /// An output directory's list of outputs (`outputs.json`) cannot be used, or an output
    /// path is not a plain relative path: nothing is written or removed on a guess.
    #[error("{file}: {reason}")]
    Outputs {
        /// The list (or the output concerned).
        file: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// Result alias of the std library.
pub type Result<T> = std::result::Result<T, Error>;
