//! `[[sensor]]`: points on the payload or on a free bus whose acceleration, angular rate and
//! jitter `mvis run` reports, and that `[transmissibility] outputs` may name.
//!
//! ```toml
//! [[sensor]]
//! name = "star_tracker"      # letters, digits, _ and -; unique
//! body = "base"              # payload | base (base needs base.kind = "free")
//! point_m = [0.3, 0.0, -0.2] # in that body's frame [m]
//! ```

use std::path::Path;

use mvis_hexapod::{BaseKind, Sensor, SensorBody};
use nalgebra::Vector3;
use serde::Deserialize;

use crate::ModelError;

/// `body` as written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorBodyName {
    /// The isolated payload.
    Payload,
    /// The base (a free bus).
    Base,
}

/// One `[[sensor]]` as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorTable {
    /// Name.
    pub name: String,
    /// payload | base.
    pub body: SensorBodyName,
    /// The point in that body's frame \[m\].
    pub point_m: [f64; 3],
}

/// The most sensors a scenario may have (each adds 18 spectra to a run).
pub const MAX_SENSORS: usize = 32;

/// Validates the `[[sensor]]` entries against the base.
pub fn resolve_sensors(
    path: &Path,
    tables: &[SensorTable],
    base: &BaseKind,
) -> Result<Vec<Sensor>, ModelError> {
    if tables.len() > MAX_SENSORS {
        return Err(ModelError::invalid(
            path,
            format!("sensor[{MAX_SENSORS}]"),
            format!(
                "{} sensors: at most {MAX_SENSORS} (each adds 18 spectra to a run)",
                tables.len()
            ),
        ));
    }
    let mut out: Vec<Sensor> = Vec::with_capacity(tables.len());
    for (i, t) in tables.iter().enumerate() {
        let at = |key: &str| format!("sensor[{i}].{key}");
        let n = &t.name;
        if n.is_empty()
            || n.len() > 64
            || !n
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            let shown: String = n.chars().take(80).collect();
            let more = if n.chars().count() > 80 { "…" } else { "" };
            return Err(ModelError::invalid(
                path,
                at("name"),
                format!(
                    "{shown:?}{more} ({} characters): a sensor name is 1–64 letters, digits, '_' or '-' (it names MCAP topics, CSV columns and `sensor:<name>:<quantity>` outputs)",
                    n.chars().count()
                ),
            ));
        }
        if n.starts_with("rigid_") {
            return Err(ModelError::invalid(
                path,
                at("name"),
                format!(
                    "{n:?}: the prefix \"rigid_\" is reserved (sensors.csv names the rigid mount's columns rigid_<name>_…, which this name would collide with)"
                ),
            ));
        }
        if let Some(j) = out.iter().position(|s| s.name == *n) {
            return Err(ModelError::invalid(
                path,
                at("name"),
                format!("{n:?} is already the name of sensor[{j}]; names are unique"),
            ));
        }
        let body = match t.body {
            SensorBodyName::Payload => SensorBody::Payload,
            SensorBodyName::Base => {
                if !matches!(base, BaseKind::Free(_)) {
                    let kind = match base {
                        BaseKind::Fixed => "fixed",
                        BaseKind::Prescribed => "prescribed",
                        BaseKind::Free(_) => "free",
                    };
                    return Err(ModelError::invalid(
                        path,
                        at("body"),
                        format!(
                            "\"base\" needs a free bus (base.kind = \"free\"), but base.kind = {kind:?}: a fixed base does not move, and a prescribed one moves only as its input; put the sensor on the payload, or model the bus"
                        ),
                    ));
                }
                SensorBody::Base
            }
        };
        if let Some(v) = t
            .point_m
            .iter()
            .find(|v| !(v.is_finite() && v.abs() <= 1e3))
        {
            return Err(ModelError::invalid(
                path,
                at("point_m"),
                format!("{v} must be finite and within ±1000 m of the body's origin"),
            ));
        }
        out.push(Sensor {
            name: n.clone(),
            body,
            point_m: Vector3::from(t.point_m),
        });
    }
    Ok(out)
}
