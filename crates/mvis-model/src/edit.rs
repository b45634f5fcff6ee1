//! Scenario edits by dotted key, the way a study or a script varies a design:
//! `strut.damper.orifice_diameter_m = 9e-4` on the base scenario's text, validated by the
//! same schema as a file.
//!
//! A key is a dotted path into the TOML (`strut.damper.kinematic_viscosity_cst`,
//! `simulation.duration_s`). `strut.override.N.<field>` addresses the `[[strut.override]]`
//! entry whose `index = N` (strut N, 0–5), created when absent. Missing tables are created. A
//! key the schema does not know is bad input naming the key; a value the schema rejects is
//! reported as for a file. An integer key given an integral float (a study's value) stays an
//! integer.

use std::path::Path;

use crate::ModelError;

/// The scenario text with `values` set, validated as an isolator scenario (relative paths in
/// it resolve against `path`, the base scenario's file). Returns the edited text and the
/// validated scenario. An error of the edited scenario carries no line and column (they
/// would be the rewritten text's); one of the base text as read keeps its own.
pub fn with_values(
    path: &Path,
    text: &str,
    values: &[(&str, toml::Value)],
) -> Result<(String, crate::IsolatorScenario), ModelError> {
    let mut doc = parse(path, text)?;
    let pristine = doc.clone();
    for (key, value) in values {
        set(path, &mut doc, key, value.clone())?;
    }
    match validate(path, &doc, values) {
        // A key the base scenario leaves out has no type to keep: a whole float given to
        // an integer key of the schema is retried as an integer (the first error stands if
        // the retry fails too).
        Err(first @ ModelError::Parse { .. })
            if first.to_string().contains("floating point")
                && values
                    .iter()
                    .any(|(_, v)| v.as_float().is_some_and(|f| f.fract() == 0.0)) =>
        {
            let mut doc = pristine;
            for (key, value) in values {
                let value = match value {
                    toml::Value::Float(f) if f.fract() == 0.0 && f.abs() < 9e15 => {
                        toml::Value::Integer(*f as i64)
                    }
                    v => v.clone(),
                };
                set(path, &mut doc, key, value)?;
            }
            validate(path, &doc, values).map_err(|_| first)
        }
        other => other,
    }
}

/// Checks that `key` can be set in the scenario `text` (of file `path`): a dotted key whose
/// tables exist or can be created, a valid `strut.override.N`, and a scalar at its end (not
/// a table, an array or an override's `index`). The schema itself is checked by
/// [`with_values`].
pub fn check_key(path: &Path, text: &str, key: &str) -> Result<(), ModelError> {
    let mut doc = parse(path, text)?;
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() >= 4 && parts[0] == "strut" && parts[1] == "override" && parts[3] == "index" {
        return Err(ModelError::invalid(
            path,
            key,
            "an override's index names its strut and cannot be varied",
        ));
    }
    set(path, &mut doc, key, toml::Value::Float(0.0))
}

/// The scenario text as a TOML table (a parse error names the file).
fn parse(path: &Path, text: &str) -> Result<toml::Table, ModelError> {
    text.parse()
        .map_err(|e: toml::de::Error| ModelError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })
}

fn validate(
    path: &Path,
    doc: &toml::Table,
    values: &[(&str, toml::Value)],
) -> Result<(String, crate::IsolatorScenario), ModelError> {
    let edited = toml::to_string(doc).map_err(|e| {
        ModelError::invalid(
            path,
            "edit",
            format!("the edited scenario cannot be written: {e}"),
        )
    })?;
    match crate::IsolatorScenario::from_toml(path, &edited).map_err(unlocated) {
        Ok(sc) => Ok((edited, sc)),
        Err(ModelError::Parse { message, .. }) if message.contains("unknown field") => {
            let key = values
                .iter()
                .map(|(k, _)| *k)
                .find(|k| {
                    let last = k.rsplit('.').next().unwrap_or(k);
                    message.contains(&format!("`{last}`"))
                })
                .unwrap_or("edit");
            Err(ModelError::invalid(
                path,
                key,
                format!(
                    "is not a key of the scenario schema (docs/scenario.md): {}",
                    message.lines().last().unwrap_or_default()
                ),
            ))
        }
        Err(e) => Err(e),
    }
}

/// An error of the rewritten text without its location: its line and column (and a parser's
/// snippet) are that text's, comments gone, not the file's ("line 39" for a key on line 34).
/// The reason, and a parser's `field:` note, stay.
fn unlocated(e: ModelError) -> ModelError {
    match e {
        ModelError::Invalid {
            path,
            field,
            reason,
            ..
        } => ModelError::Invalid {
            path,
            field,
            reason,
            location: None,
        },
        ModelError::Parse { path, message } => ModelError::Parse {
            path,
            message: message
                .lines()
                .filter(|l| {
                    let t = l.trim_start();
                    !(t.starts_with("TOML parse error at line")
                        || t.starts_with('|')
                        || t.split_once(" |")
                            .is_some_and(|(n, _)| n.trim().chars().all(|c| c.is_ascii_digit())))
                })
                .collect::<Vec<_>>()
                .join("\n"),
        },
        e => e,
    }
}

/// Sets one dotted key in `doc`.
fn set(
    path: &Path,
    doc: &mut toml::Table,
    key: &str,
    value: toml::Value,
) -> Result<(), ModelError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(ModelError::invalid(
            path,
            key,
            "is not a dotted key (empty segment)",
        ));
    }
    // An override's damper replaces the whole [strut.damper] table (the schema's rule), so
    // a single damper field of one strut starts from a copy of the base damper.
    let base_damper = doc.get("strut").and_then(|s| s.get("damper")).cloned();
    let mut table = doc;
    let mut k = 0;
    while k + 1 < parts.len() {
        let name = parts[k];
        // strut.override.N: the override entry of strut N.
        if name == "override" && k >= 1 && parts[k - 1] == "strut" && k + 2 < parts.len() {
            let index: i64 = parts[k + 1].parse().map_err(|_| {
                ModelError::invalid(
                    path,
                    key,
                    format!(
                        "{:?} is not a strut index (0 to 5) after strut.override",
                        parts[k + 1]
                    ),
                )
            })?;
            if !(0..=5).contains(&index) {
                return Err(ModelError::invalid(
                    path,
                    key,
                    format!("{index} is not a strut index (0 to 5)"),
                ));
            }
            let list = table
                .entry("override")
                .or_insert_with(|| toml::Value::Array(Vec::new()));
            let toml::Value::Array(list) = list else {
                return Err(ModelError::invalid(
                    path,
                    key,
                    "strut.override is not a list of tables",
                ));
            };
            let pos = list
                .iter()
                .position(|e| e.get("index").and_then(toml::Value::as_integer) == Some(index));
            let pos = match pos {
                Some(p) => p,
                None => {
                    let mut t = toml::Table::new();
                    t.insert("index".into(), toml::Value::Integer(index));
                    list.push(toml::Value::Table(t));
                    list.len() - 1
                }
            };
            let toml::Value::Table(t) = &mut list[pos] else {
                return Err(ModelError::invalid(
                    path,
                    key,
                    "strut.override holds a non-table",
                ));
            };
            if parts.get(k + 2) == Some(&"damper")
                && !t.contains_key("damper")
                && let Some(d) = &base_damper
            {
                t.insert("damper".into(), d.clone());
            }
            table = t;
            k += 2;
            continue;
        }
        let entry = table
            .entry(name)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(t) = entry else {
            return Err(ModelError::invalid(
                path,
                key,
                format!("{name:?} is a value, not a table, in the scenario"),
            ));
        };
        table = t;
        k += 1;
    }
    let last = parts[parts.len() - 1];
    if let Some(existing @ (toml::Value::Table(_) | toml::Value::Array(_))) = table.get(last) {
        return Err(ModelError::invalid(
            path,
            key,
            format!(
                "is {} of the scenario, not a number: a study varies one scalar key",
                if existing.is_table() {
                    "a table"
                } else {
                    "an array"
                }
            ),
        ));
    }
    let value = match (table.get(last), value) {
        // A study's values are floats: an integer key keeps its type when the value is whole.
        (Some(toml::Value::Integer(_)), toml::Value::Float(f))
            if f.fract() == 0.0 && f.abs() < 9e15 =>
        {
            toml::Value::Integer(f as i64)
        }
        (_, v) => v,
    };
    table.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn default_scenario() -> (std::path::PathBuf, String) {
        let path = std::env::var_os("CARGO_MANIFEST_DIR")
            .map_or_else(
                || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
                std::path::PathBuf::from,
            )
            .join("../../scenarios/default.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        (path, text)
    }

    fn law_damper(sc: &crate::IsolatorScenario, i: usize) -> mvis_damper::DamperParams {
        match sc.isolator.struts[i].law {
            mvis_hexapod::DamperLaw::FluidEntrance(p) | mvis_hexapod::DamperLaw::FluidLinear(p) => {
                p
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_dotted_key_changes_that_parameter_and_nothing_else() {
        let (path, text) = default_scenario();
        let base = crate::IsolatorScenario::from_toml(&path, &text).unwrap();
        let (_, sc) = with_values(
            &path,
            &text,
            &[("strut.damper.orifice_diameter_m", toml::Value::Float(9e-4))],
        )
        .unwrap();
        for i in 0..6 {
            let (a, b) = (law_damper(&base, i), law_damper(&sc, i));
            assert_eq!(b.orifice_diameter_m, 9e-4);
            assert_eq!(
                mvis_damper::DamperParams {
                    orifice_diameter_m: a.orifice_diameter_m,
                    ..b
                },
                a
            );
        }
        assert_eq!(sc.isolator.payload, base.isolator.payload);
        assert_eq!(sc.duration_s, base.duration_s);
    }

    #[test]
    fn an_override_key_addresses_one_strut_and_is_created_when_absent() {
        let (path, text) = default_scenario();
        let (edited, sc) = with_values(
            &path,
            &text,
            &[(
                "strut.override.2.damper.kinematic_viscosity_cst",
                toml::Value::Float(500.0),
            )],
        )
        .unwrap();
        assert!(edited.contains("[[strut.override]]"), "{edited}");
        for i in 0..6 {
            let nu = law_damper(&sc, i).kinematic_viscosity_cst;
            assert_eq!(nu, if i == 2 { 500.0 } else { 1000.0 }, "strut {i}");
        }
    }

    #[test]
    fn an_integer_key_keeps_its_type_and_a_missing_table_is_created() {
        let (path, text) = default_scenario();
        let (_, sc) = with_values(
            &path,
            &text,
            &[
                ("transmissibility.points", toml::Value::Float(12.0)),
                ("recording.exaggeration", toml::Value::Float(5.0)),
            ],
        )
        .unwrap();
        assert_eq!(sc.transmissibility.unwrap().frequencies_hz.len(), 12);
        assert_eq!(sc.recording.exaggeration, Some(5.0));
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named_errors() {
        let (path, text) = default_scenario();
        let e = with_values(
            &path,
            &text,
            &[("strut.damper.orifice_diameter_mm", toml::Value::Float(1.0))],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("strut.damper.orifice_diameter_mm") && e.contains("not a key"),
            "{e}"
        );
        let e = with_values(
            &path,
            &text,
            &[(
                "strut.damper.kinematic_viscosity_cst",
                toml::Value::Float(-5.0),
            )],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("kinematic_viscosity_cst"), "{e}");
        let e = with_values(&path, &text, &[("strut.override.7.law", "dashpot".into())])
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a strut index"), "{e}");
        let e = with_values(&path, &text, &[("title.x", toml::Value::Float(1.0))])
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a table"), "{e}");
    }
}
