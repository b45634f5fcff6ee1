use std::path::PathBuf;

use thiserror::Error;

/// Why a scenario could not be turned into a model. Every variant names the file; the
/// validation variant also names the field (as a TOML path) and the reason.
#[derive(Debug, Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid TOML or does not match the schema (unknown key, wrong type,
    /// missing field). The message carries line, column and the offending key.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A value is well-formed but not physical.
    #[error("{path}: {field}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The field as a TOML path, e.g. `case[2] ("table4_50hz").orifice_diameter_m`.
        field: String,
        /// Why it is rejected.
        reason: String,
    },
}
