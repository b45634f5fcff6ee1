//! `[simulation]`: its one table, its one resolver and its limits, shared by isolator and
//! disturbance scenarios.

use std::path::Path;

use serde::Deserialize;

use crate::ModelError;

/// `[simulation]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationTable {
    /// Step \[s\] (default: the recommended one, 200 steps per period of the highest mode).
    pub dt_s: Option<f64>,
    /// Duration \[s\] (default 1).
    pub duration_s: Option<f64>,
    /// CMG run: initial transient discarded before the spectra \[s\] (default 20 % of the run).
    pub settle_s: Option<f64>,
    /// CMG run: bands for the RMS table [[low, high], …] \[Hz\].
    pub rms_bands_hz: Option<Vec<[f64; 2]>>,
}

/// The validated `[simulation]` table: the one resolver of its keys (isolator and
/// disturbance scenarios alike).
#[derive(Clone, Debug, PartialEq)]
pub struct SimulationSettings {
    /// Requested step \[s\] (`None`: the run chooses).
    pub dt_s: Option<f64>,
    /// Duration \[s\] (default 1).
    pub duration_s: f64,
    /// Start of the analysed record \[s\] (default 20 % of the duration).
    pub settle_s: f64,
    /// RMS bands as given.
    pub rms_bands_hz: Option<Vec<[f64; 2]>>,
}

/// The longest run accepted \[s\].
pub const MAX_DURATION_S: f64 = 1e5;
/// The most steps a run with a given dt may take.
pub const MAX_STEPS: f64 = 1e10;

/// Validates `[simulation]`.
pub fn resolve_simulation(
    path: &Path,
    sim: &SimulationTable,
) -> Result<SimulationSettings, ModelError> {
    let bad = |field: &str, reason: String| {
        ModelError::invalid(path, format!("simulation.{field}"), reason)
    };
    if let Some(dt) = sim.dt_s
        && !(dt.is_finite() && dt > 0.0)
    {
        return Err(bad(
            "dt_s",
            format!("{dt} must be finite and strictly positive"),
        ));
    }
    let duration_s = sim.duration_s.unwrap_or(1.0);
    if !(duration_s.is_finite() && duration_s > 0.0) {
        return Err(bad(
            "duration_s",
            format!("{duration_s} must be finite and strictly positive"),
        ));
    }
    if duration_s > MAX_DURATION_S {
        return Err(bad(
            "duration_s",
            format!("{duration_s} s exceeds the {MAX_DURATION_S:e} s limit of one run"),
        ));
    }
    if let Some(dt) = sim.dt_s
        && duration_s / dt > MAX_STEPS
    {
        return Err(bad(
            "dt_s",
            format!(
                "{dt:e} s over duration_s = {duration_s} s is {:.3e} steps, more than the {MAX_STEPS:e} a run may take",
                duration_s / dt
            ),
        ));
    }
    let settle_s = sim.settle_s.unwrap_or(0.2 * duration_s);
    if !(settle_s.is_finite() && settle_s >= 0.0 && settle_s < duration_s) {
        return Err(bad(
            "settle_s",
            format!("{settle_s} must be in [0, duration_s = {duration_s})"),
        ));
    }
    if let Some(bands) = &sim.rms_bands_hz {
        if bands.is_empty() {
            return Err(bad(
                "rms_bands_hz",
                "is empty; leave it out for the default bands".into(),
            ));
        }
        for b in bands {
            if !(b[0].is_finite() && b[1].is_finite() && b[0] >= 0.0 && b[1] > b[0]) {
                return Err(bad(
                    "rms_bands_hz",
                    format!("band {b:?} must satisfy 0 ≤ low < high (finite)"),
                ));
            }
        }
    }
    Ok(SimulationSettings {
        dt_s: sim.dt_s,
        duration_s,
        settle_s,
        rms_bands_hz: sim.rms_bands_hz.clone(),
    })
}
