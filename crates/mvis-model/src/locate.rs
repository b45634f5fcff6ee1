//! Where a field path points in a scenario's text: line and column from the TOML parser's
//! spans, so that validation errors (not only syntax errors) point into the file.
//!
//! Field paths are those of [`ModelError::Invalid`](crate::ModelError::Invalid):
//! dot-separated keys, array elements as `key[i]`, optionally followed by a display label in
//! parentheses (`case[2] ("table4_50hz").orifice_diameter_m`). The walk goes as deep as the
//! file allows: a missing key is reported at the table that should hold it.

use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// A 1-based line and column (in characters) in a text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// Line, from 1.
    pub line: usize,
    /// Column in characters, from 1.
    pub column: usize,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// One step of a field path.
#[derive(Debug, PartialEq)]
enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

/// Splits a field path into keys and indices, dropping parenthesised labels. The delimiters
/// are ASCII, so scanning bytes never splits a character.
fn segments(field: &str) -> Vec<Segment<'_>> {
    let bytes = field.as_bytes();
    let mut out = Vec::new();
    fn flush<'a>(out: &mut Vec<Segment<'a>>, key: &'a str) {
        let k = key.trim();
        if !k.is_empty() {
            out.push(Segment::Key(k));
        }
    }
    let (mut i, mut key_start) = (0, 0);
    while i < bytes.len() {
        match bytes[i] {
            b'.' => {
                flush(&mut out, &field[key_start..i]);
                key_start = i + 1;
            }
            b'[' => {
                flush(&mut out, &field[key_start..i]);
                let Some(close) = field[i..].find(']').map(|j| i + j) else {
                    return out;
                };
                let Ok(n) = field[i + 1..close].trim().parse() else {
                    return out;
                };
                out.push(Segment::Index(n));
                i = close;
                key_start = close + 1;
            }
            b'(' => {
                flush(&mut out, &field[key_start..i]);
                // Skip the label: up to the ')' outside a quoted string (with escapes).
                let mut in_str = false;
                i += 1;
                while i < bytes.len() && (in_str || bytes[i] != b')') {
                    match bytes[i] {
                        b'\\' if in_str => i += 1,
                        b'"' => in_str = !in_str,
                        _ => {}
                    }
                    i += 1;
                }
                key_start = (i + 1).min(bytes.len());
            }
            _ => {}
        }
        i += 1;
    }
    flush(&mut out, &field[key_start.min(bytes.len())..]);
    out
}

/// The location in `text` that `field` points at, if the text parses and the path's first
/// key is in it.
pub fn locate(text: &str, field: &str) -> Option<Location> {
    let root = DeTable::parse(text).ok()?;
    let mut span: Option<std::ops::Range<usize>> = None;
    let mut current: Option<&DeValue<'_>> = None;
    let root_table = root.get_ref();
    for seg in segments(field) {
        let next: Option<&Spanned<DeValue<'_>>> = match (seg, current) {
            (Segment::Key(k), None) => find(root_table, k),
            (Segment::Key(k), Some(DeValue::Table(t))) => find(t, k),
            (Segment::Index(n), Some(DeValue::Array(a))) => a.get(n),
            _ => None,
        };
        let Some(v) = next else { break };
        span = Some(v.span());
        current = Some(v.get_ref());
    }
    span.map(|s| offset_to_location(text, s.start))
}

/// The first float in `text` that is not finite (`nan`, `inf`, or a literal such as `1e400`
/// that overflows): its field path, location and literal. One check at the TOML boundary for
/// every numeric key of every scenario kind. The walk is iterative, so no nesting depth can
/// overflow the stack.
pub fn first_non_finite(text: &str) -> Option<(String, Location, String)> {
    let root = DeTable::parse(text).ok()?;
    let mut found: Option<(usize, String, String)> = None;
    let mut stack: Vec<(String, &DeValue<'_>, usize)> = Vec::new();
    for (k, v) in root.get_ref().iter() {
        stack.push((k.get_ref().to_string(), v.get_ref(), v.span().start));
    }
    while let Some((path, value, start)) = stack.pop() {
        match value {
            DeValue::Float(f) => {
                let literal = f.as_str();
                if !literal.parse::<f64>().is_ok_and(f64::is_finite)
                    && found.as_ref().is_none_or(|(s, _, _)| start < *s)
                {
                    found = Some((start, path, literal.to_string()));
                }
            }
            DeValue::Table(t) => {
                for (k, v) in t.iter() {
                    stack.push((
                        format!("{path}.{}", k.get_ref()),
                        v.get_ref(),
                        v.span().start,
                    ));
                }
            }
            DeValue::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    stack.push((format!("{path}[{i}]"), v.get_ref(), v.span().start));
                }
            }
            _ => {}
        }
    }
    found.map(|(start, path, literal)| (path, offset_to_location(text, start), literal))
}

/// The fixed-size array keys of the scenario schemas and their shapes (0: any length). serde
/// reads a `[f64; 3]` from the first three elements of a longer TOML array and drops the rest
/// silently (a review found `point_m = [1, 2, 3, 4]` and `com_m` with four values accepted),
/// so the lengths are checked here, at the TOML boundary, for every scenario kind.
pub const ARRAY_SHAPES: [(&str, &[usize]); 15] = [
    ("com_m", &[3]),
    ("point_m", &[3]),
    ("center_m", &[3]),
    ("spin_axis", &[3]),
    ("axis", &[3]),
    ("force_n", &[3]),
    ("torque_n_m", &[3]),
    ("box_size_m", &[3]),
    ("reference_point_m", &[3]),
    ("inertia_kg_m2", &[3, 3]),
    ("base_anchors_m", &[0, 3]),
    ("payload_anchors_m", &[0, 3]),
    ("rms_bands_hz", &[0, 2]),
    ("rate_profile", &[0, 2]),
    ("band_hz", &[2]),
];

/// The first array in `text` under a key of [`ARRAY_SHAPES`] whose length is not its shape's:
/// its field path, location and the reason.
pub fn first_wrong_shape(text: &str) -> Option<(String, Location, String)> {
    let root = DeTable::parse(text).ok()?;
    let mut found: Option<(usize, String, String)> = None;
    let mut stack: Vec<(String, &str, &DeValue<'_>)> = Vec::new();
    for (k, v) in root.get_ref().iter() {
        stack.push((k.get_ref().to_string(), k.get_ref(), v.get_ref()));
    }
    // Checks `value` (an array) against `shape`; the first wrong level's (path suffix,
    // offset, reason).
    fn check(
        value: &Spanned<DeValue<'_>>,
        shape: &[usize],
        at: String,
    ) -> Option<(usize, String, String)> {
        let (Some(&n), DeValue::Array(a)) = (shape.first(), value.get_ref()) else {
            return None;
        };
        if n > 0 && a.len() != n {
            return Some((
                value.span().start,
                at,
                format!("has {} elements, expected {n}", a.len()),
            ));
        }
        a.iter()
            .enumerate()
            .find_map(|(i, v)| check(v, &shape[1..], format!("{at}[{i}]")))
    }
    while let Some((path, key, value)) = stack.pop() {
        match value {
            DeValue::Table(t) => {
                for (k, v) in t.iter() {
                    let (kn, vv) = (k.get_ref(), v);
                    if let Some((_, shape)) = ARRAY_SHAPES.iter().find(|(name, _)| *name == *kn) {
                        if let Some((start, at, reason)) = check(vv, shape, format!("{path}.{kn}"))
                            && found.as_ref().is_none_or(|(s, _, _)| start < *s)
                        {
                            found = Some((start, at, reason));
                        }
                        continue;
                    }
                    stack.push((format!("{path}.{kn}"), kn, vv.get_ref()));
                }
            }
            DeValue::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    stack.push((format!("{path}[{i}]"), key, v.get_ref()));
                }
            }
            _ => {}
        }
    }
    found.map(|(start, path, reason)| (path, offset_to_location(text, start), reason))
}

fn find<'a, 'i>(t: &'a DeTable<'i>, key: &str) -> Option<&'a Spanned<DeValue<'i>>> {
    t.iter().find(|(k, _)| k.get_ref() == key).map(|(_, v)| v)
}

/// 1-based line and character column of a byte offset.
pub(crate) fn offset_to_location(text: &str, offset: usize) -> Location {
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    Location {
        line,
        column: before[line_start..].chars().count() + 1,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn field_paths_split_into_keys_and_indices() {
        assert_eq!(
            segments(r#"case[2] ("t.4 \"x\" (50 Hz)").orifice_diameter_m"#),
            vec![
                Segment::Key("case"),
                Segment::Index(2),
                Segment::Key("orifice_diameter_m")
            ]
        );
        assert_eq!(
            segments("disturbance.harmonic[1].kind"),
            vec![
                Segment::Key("disturbance"),
                Segment::Key("harmonic"),
                Segment::Index(1),
                Segment::Key("kind")
            ]
        );
        assert_eq!(segments("damper"), vec![Segment::Key("damper")]);
    }

    #[test]
    fn values_are_located_by_line_and_column() {
        let text = "title = \"t\"\n[damper]\npiston_diameter_m = 0.025\n  density_kg_m3 = -1.0\n\n[[case]]\nname = \"a\"\n[[case]]\nname = \"b\"\namplitude_m = 2e-3\n";
        assert_eq!(
            locate(text, "damper.density_kg_m3"),
            Some(Location {
                line: 4,
                column: 19
            })
        );
        assert_eq!(
            locate(text, r#"case[1] ("b").amplitude_m"#),
            Some(Location {
                line: 10,
                column: 15
            })
        );
        // A key that is not there: the table that should hold it.
        let missing = locate(text, "case[0].amplitude_m").unwrap();
        assert!((6..=7).contains(&missing.line), "{missing:?}");
        assert_eq!(locate(text, "nothing.here"), None);
        assert_eq!(locate("not = [toml", "not"), None);
    }

    #[test]
    fn the_first_non_finite_float_is_found_with_its_path() {
        let text = "a = 1.0\n[t]\nx = [1.0, [2.0, nan]]\ny = -inf\n[[c]]\nz = 1e400\n";
        let (path, loc, literal) = first_non_finite(text).unwrap();
        assert_eq!((path.as_str(), loc.line, loc.column), ("t.x[1][1]", 3, 17));
        assert_eq!(literal, "nan");
        let (path, _, _) = first_non_finite("[[c]]\nz = 1e400\n").unwrap();
        assert_eq!(path, "c[0].z");
        assert_eq!(first_non_finite("a = 1.0\nb = [1e300]\n"), None);
    }

    /// Review finding: serde read `point_m = [1, 2, 3, 4]` as [1, 2, 3], silently.
    #[test]
    fn a_fixed_size_array_of_another_length_is_found() {
        let ok = "[payload]\ncom_m = [0.0, 0.0, 0.1]\ninertia_kg_m2 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n[simulation]\nrms_bands_hz = [[1.0, 10.0], [10.0, 100.0], [100.0, 1000.0]]\n[[sensor]]\npoint_m = [1.0, 2.0, 3.0]\n";
        assert_eq!(first_wrong_shape(ok), None);
        let (path, loc, reason) = first_wrong_shape(
            "[[sensor]]\nname = \"a\"\n[[sensor]]\npoint_m = [1.0, 2.0, 3.0, 4.0]\n",
        )
        .unwrap();
        assert_eq!(
            (path.as_str(), loc.line, loc.column),
            ("sensor[1].point_m", 4, 11)
        );
        assert_eq!(reason, "has 4 elements, expected 3");
        let (path, _, reason) = first_wrong_shape(
            "[payload]\ninertia_kg_m2 = [[1.0, 0.0, 0.0], [0.0, 1.0], [0.0, 0.0, 1.0]]\n",
        )
        .unwrap();
        assert_eq!(
            (path.as_str(), reason.as_str()),
            ("payload.inertia_kg_m2[1]", "has 2 elements, expected 3")
        );
        let (path, _, _) =
            first_wrong_shape("[simulation]\nrms_bands_hz = [[1.0, 10.0, 20.0]]\n").unwrap();
        assert_eq!(path, "simulation.rms_bands_hz[0]");
        // The earliest in the file wins.
        let (path, _, _) =
            first_wrong_shape("[a]\ncom_m = [1.0]\n[b]\ncenter_m = [1.0, 2.0]\n").unwrap();
        assert_eq!(path, "a.com_m");
    }

    #[test]
    fn columns_count_characters_not_bytes() {
        let text = "title = \"Ω\" ; x\n";
        assert_eq!(offset_to_location(text, text.find(';').unwrap()).column, 13);
    }
}
