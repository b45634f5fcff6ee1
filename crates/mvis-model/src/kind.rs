//! Which kind of scenario a file is, by one explicit rule on its top-level tables:
//!
//! | kind | its tables | also allowed |
//! |---|---|---|
//! | damper (`mvis damper`) | `[damper]`, `[[case]]`, `[time_domain]` | `title`, `description` |
//! | isolator (`mvis run`, `modes`, `transmissibility`, `disturbance`, `check`) | `[payload]`, `[hexapod]`, `[strut]`, `[base]`, `[transmissibility]`, `[recording]`, `[[sensor]]` | `[disturbance]`, `[simulation]`, `title`, `description` |
//! | disturbance (`mvis disturbance`, `check`) | `[disturbance]` (or `[simulation]`) with none of the isolator tables | `title`, `description` |
//!
//! A file with tables of two kinds is rejected, naming both; a table that belongs to no kind
//! is rejected by the kind's own schema (unknown key, with its line and column).

use std::path::Path;

use crate::ModelError;

/// The kinds of scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScenarioKind {
    /// A single damper and harmonic cases.
    Damper,
    /// An isolator: payload, hexapod, struts (and optionally a disturbance).
    Isolator,
    /// A disturbance alone.
    Disturbance,
}

impl ScenarioKind {
    /// `damper`, `isolator`, `disturbance`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Damper => "damper",
            Self::Isolator => "isolator",
            Self::Disturbance => "disturbance",
        }
    }
}

/// Top-level tables that make a file a damper scenario.
pub const DAMPER_TABLES: [&str; 3] = ["damper", "case", "time_domain"];
/// Top-level tables that make a file an isolator scenario.
pub const ISOLATOR_TABLES: [&str; 7] = [
    "payload",
    "hexapod",
    "strut",
    "base",
    "transmissibility",
    "recording",
    "sensor",
];

/// The kind of the scenario text by the rule above. A file that is not valid TOML, or has
/// none of the tables, is taken as an isolator scenario (whose parser then reports the
/// problem); a file with tables of two kinds is an error.
pub fn kind_of(path: &Path, text: &str) -> Result<ScenarioKind, ModelError> {
    let Ok(table) = text.parse::<toml::Table>() else {
        return Ok(ScenarioKind::Isolator);
    };
    if let Some(title) = table.get("title").and_then(|v| v.as_str())
        && title.chars().any(char::is_control)
    {
        // A title reaches terminals and SVG files, where control characters inject escapes
        // or make the XML invalid.
        return Err(ModelError::Invalid {
            path: path.to_path_buf(),
            field: "title".into(),
            reason:
                "contains control characters (escapes, NUL, tabs or newlines); use printable text"
                    .into(),
            location: crate::locate::locate(text, "title"),
        });
    }
    if let Some((field, location, literal)) = crate::locate::first_non_finite(text) {
        return Err(ModelError::Invalid {
            path: path.to_path_buf(),
            field,
            reason: format!("{literal} is not a finite number (NaN and infinities are rejected)"),
            location: Some(location),
        });
    }
    if let Some((field, location, reason)) = crate::locate::first_wrong_shape(text) {
        return Err(ModelError::Invalid {
            path: path.to_path_buf(),
            field,
            reason,
            location: Some(location),
        });
    }
    let present = |names: &[&str]| -> Vec<String> {
        names
            .iter()
            .filter(|k| table.contains_key(**k))
            .map(|k| format!("[{k}]"))
            .collect()
    };
    let damper = present(&DAMPER_TABLES);
    let isolator = present(&ISOLATOR_TABLES);
    let disturbance = present(&["disturbance", "simulation"]);
    let other_kind = !(isolator.is_empty() && disturbance.is_empty());
    if !damper.is_empty() && other_kind {
        let other: Vec<String> = isolator.into_iter().chain(disturbance).collect();
        return Err(ModelError::Invalid {
            path: path.to_path_buf(),
            field: damper[0].trim_matches(['[', ']']).to_string(),
            reason: format!(
                "the file mixes a damper scenario's tables ({}) with an isolator or disturbance scenario's ({}); a scenario file is one kind: a damper scenario (`mvis damper`) has only [damper], [[case]] and [time_domain]",
                damper.join(", "),
                other.join(", ")
            ),
            location: None,
        }
        .located(path, text));
    }
    Ok(if !damper.is_empty() {
        ScenarioKind::Damper
    } else if !isolator.is_empty() {
        ScenarioKind::Isolator
    } else if table.contains_key("disturbance") || table.contains_key("simulation") {
        ScenarioKind::Disturbance
    } else {
        ScenarioKind::Isolator
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;

    /// The top-level keys a schema accepts, from serde's own "expected one of" list for an
    /// unknown key (so the list cannot drift from the schema).
    fn schema_keys<T: serde::de::DeserializeOwned + std::fmt::Debug>() -> BTreeSet<String> {
        let e = toml::from_str::<T>("zzz_not_a_key = 1")
            .unwrap_err()
            .to_string();
        let list = e.split("expected one of").nth(1).unwrap_or_default();
        list.split(',')
            .map(|k| k.trim().trim_matches('`').to_string())
            .filter(|k| !k.is_empty())
            .collect()
    }

    fn set(names: &[&str]) -> BTreeSet<String> {
        names.iter().map(|s| (*s).to_string()).collect()
    }

    /// Pins a review finding: `mvis disturbance` accepted a top-level `[analysis]` that no
    /// schema knows. The kind rule's tables are exactly each schema's tables.
    #[test]
    fn the_kind_rule_knows_exactly_the_tables_of_each_schema() {
        let common = set(&["title", "description"]);
        let mut isolator = set(&ISOLATOR_TABLES);
        isolator.extend(set(&["disturbance", "simulation"]));
        isolator.extend(common.clone());
        assert_eq!(
            schema_keys::<crate::isolator_scenario::IsolatorScenarioFile>(),
            isolator
        );
        let mut damper = set(&DAMPER_TABLES);
        damper.extend(common.clone());
        assert_eq!(
            schema_keys::<crate::damper_scenario::DamperScenarioFile>(),
            damper
        );
        let mut disturbance = set(&["disturbance", "simulation"]);
        disturbance.extend(common);
        assert_eq!(
            schema_keys::<crate::disturbance_scenario::DisturbanceFile>(),
            disturbance
        );
    }
}
