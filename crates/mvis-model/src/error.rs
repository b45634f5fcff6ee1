use std::path::{Path, PathBuf};

use crate::locate::{Location, locate};

use thiserror::Error;

/// Why a scenario could not be turned into a model. Every variant names the file; the
/// validation variant also names the field (as a TOML path) and the reason.
#[derive(Debug, Error)]
pub enum ModelError {
    /// The file could not be read.
    /// (The OS error is the source, shown once by the error chain.)
    #[error("{path}: cannot read")]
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
    /// A value is well-formed but not physical. Displayed as `file:line:column: field:
    /// reason` when the field could be located in the scenario text.
    #[error("{path}{}: {field}: {reason}", at(location))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The field as a TOML path, e.g. `case[2] ("table4_50hz").orifice_diameter_m`.
        field: String,
        /// Why it is rejected.
        reason: String,
        /// Where the field (or the table that should hold it) is in the file.
        location: Option<Location>,
    },
}

fn at(location: &Option<Location>) -> String {
    location.map(|l| format!(":{l}")).unwrap_or_default()
}

impl ModelError {
    /// Fills in the line and column of an [`Invalid`](Self::Invalid) error about the scenario
    /// file `path` whose text is `text`, from the TOML parser's spans. Errors about other
    /// files (a URDF, a harmonic table) and errors already located are returned unchanged.
    pub fn located(self, path: &Path, text: &str) -> Self {
        match self {
            ModelError::Invalid {
                path: p,
                field,
                reason,
                location: None,
            } if p == path => {
                let location = locate(text, &field);
                ModelError::Invalid {
                    path: p,
                    field,
                    reason,
                    location,
                }
            }
            other => other,
        }
    }
}

/// Which kind of scenario a command expected (for hints on parse errors).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ScenarioKind {
    Damper,
    Isolator,
}

/// A parse error with the parser's message (line and column), and a hint when the file is
/// empty or is the other kind of scenario.
pub(crate) fn parse_error(
    path: &Path,
    text: &str,
    e: &toml::de::Error,
    expected: ScenarioKind,
) -> ModelError {
    let mut message = e.to_string().trim_end().to_string();
    if text.trim().is_empty() {
        message = match expected {
            ScenarioKind::Isolator => "the file is empty (an isolator scenario needs at least [payload], [hexapod] and [strut]; `mvis init` writes a starter)",
            ScenarioKind::Damper => "the file is empty (a damper scenario needs a [damper] table and at least one [[case]])",
        }
        .into();
    } else if let Ok(t) = text.parse::<toml::Table>() {
        let damper = t.contains_key("damper") || t.contains_key("case");
        let isolator = ["payload", "hexapod", "strut"]
            .iter()
            .any(|k| t.contains_key(*k));
        match expected {
            ScenarioKind::Isolator if damper && !isolator => message.push_str(
                "\nhint: this is a damper scenario ([damper] and [[case]] tables): use `mvis damper`",
            ),
            ScenarioKind::Damper if isolator && !damper => message.push_str(
                "\nhint: this is an isolator scenario: use `mvis run`, `modes`, `transmissibility` or `check`",
            ),
            _ => {}
        }
    }
    ModelError::Parse {
        path: path.to_path_buf(),
        message,
    }
}
