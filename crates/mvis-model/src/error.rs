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

/// Reads a scenario file's text (an unreadable file is [`ModelError::Io`]).
pub(crate) fn read_text(path: &Path) -> Result<String, ModelError> {
    std::fs::read_to_string(path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })
}

impl ModelError {
    /// An unlocated validation error about `field` of `path` (located later, from the TOML
    /// spans, by [`Self::located`]): the one constructor every resolver uses.
    pub fn invalid(path: &Path, field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid {
            path: path.to_path_buf(),
            field: field.into(),
            reason: reason.into(),
            location: None,
        }
    }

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
        // Located at its first line, like every other scenario error.
        return ModelError::Invalid {
            path: path.to_path_buf(),
            field: "scenario".into(),
            reason: match expected {
                ScenarioKind::Isolator => "the file is empty (an isolator scenario needs at least [payload], [hexapod] and [strut]; `mvis init` writes a starter)",
                ScenarioKind::Damper => "the file is empty (a damper scenario needs a [damper] table and at least one [[case]])",
            }
            .into(),
            location: Some(crate::locate::Location { line: 1, column: 1 }),
        };
    } else if let Ok(t) = text.parse::<toml::Table>() {
        let damper = t.contains_key("damper") || t.contains_key("case");
        let isolator = ["payload", "hexapod", "strut"]
            .iter()
            .any(|k| t.contains_key(*k));
        match expected {
            ScenarioKind::Isolator if damper && !isolator => message.push_str(
                "\nhint: this is a damper scenario ([damper] and [[case]] tables): use `mvis damper`",
            ),
            ScenarioKind::Isolator if !damper && !isolator && t.contains_key("disturbance") => {
                message.push_str(
                    "\nhint: this is a disturbance scenario (a [disturbance] without [payload], [hexapod] and [strut]): `mvis disturbance` evaluates it; this command needs an isolator scenario",
                )
            }
            ScenarioKind::Damper if isolator && !damper => message.push_str(
                "\nhint: this is an isolator scenario: use `mvis run`, `modes`, `transmissibility` or `check`",
            ),
            _ => {}
        }
    }
    name_the_field(&mut message, text, e);
    ModelError::Parse {
        path: path.to_path_buf(),
        message,
    }
}

/// Appends `field: <path>` to a parser message about a bad value (unknown variant, wrong
/// type); an unknown key is its own name already.
pub(crate) fn name_the_field(message: &mut String, text: &str, e: &toml::de::Error) {
    if !message.contains("unknown field")
        && let Some(field) = e.span().and_then(|span| field_at(text, span.start))
    {
        message.push_str(&format!("\nfield: {field}"));
    }
}

/// The dotted TOML path of the key whose line holds byte `offset` (`strut.law`,
/// `strut.override[1].law`), from the nearest table header above it; `None` off a key line.
fn field_at(text: &str, offset: usize) -> Option<String> {
    let before = text.get(..offset)?;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next()?;
    let (key, _) = line.split_once('=')?;
    let key = key.trim().trim_matches('"');
    if key.is_empty() || key.starts_with('#') || key.starts_with('[') {
        return None;
    }
    let mut table = String::new();
    let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
    for l in before[..line_start].lines() {
        let l = l.trim();
        if let Some(name) = l
            .strip_prefix("[[")
            .and_then(|r| r.split_once("]]"))
            .map(|(n, _)| n.trim())
        {
            let n = counts.entry(name.to_string()).or_insert(0);
            table = format!("{name}[{n}]");
            *n += 1;
        } else if let Some(name) = l
            .strip_prefix('[')
            .and_then(|r| r.split_once(']'))
            .map(|(n, _)| n.trim())
        {
            table = name.to_string();
        }
    }
    Some(if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    })
}
