//! The `[transmissibility]` section.
//!
//! ```toml
//! [transmissibility]
//! kind = "force"                         # force (fixed base) | motion (prescribed base)
//! methods = ["linear", "time_domain"]    # linear | equivalent_linear | time_domain | harmonic_balance
//! # harmonics = 5                        # harmonic_balance: harmonics 1…H of the excitation
//! start_hz = 1.0                         # or frequencies_hz = [1.0, 2.0, …]
//! stop_hz = 1000.0
//! points = 50
//! spacing = "log"                        # log (default) | linear
//! inputs = ["fx", "fy", "fz", "mx", "my", "mz"]   # default all six; x … rz for motion
//! # outputs = ["fz", "sensor:imu:acceleration_z"] # default the six axes; a [[sensor]]'s
//! #   acceleration_x|y|z [m/s²], angular_rate_x|y|z [rad/s] or jitter_x|y|z [rad] (base axes)
//! excitation_amplitude = 1.0             # N or N·m (force); m or rad (motion)
//! # excitation = "acceleration"          # motion only: amplitudes in m/s² or rad/s²
//! # or excitation_amplitudes = [1.0, 10.0]   # an amplitude family: every method at each
//! reference_point_m = [0.0, 0.0, 0.1]    # payload frame; default the payload COM
//! attenuation_frequencies_hz = [100.0]   # reported in summary.json
//! ```

use std::path::Path;

use serde::Deserialize;

use mvis_hexapod::{Sensor, SensorBody, SensorQuantity};

use crate::ModelError;

/// Force or motion transmissibility (`[transmissibility] kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Wrench → base reaction wrench.
    Force,
    /// Base motion → payload motion.
    Motion,
}

impl Kind {
    /// `force` | `motion`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Force => "force",
            Self::Motion => "motion",
        }
    }

    /// Axis names of inputs and outputs.
    pub fn axes(self) -> [&'static str; 6] {
        match self {
            Self::Force => ["fx", "fy", "fz", "mx", "my", "mz"],
            Self::Motion => ["x", "y", "z", "rx", "ry", "rz"],
        }
    }
}

/// How a point is computed (`[transmissibility] methods`; declared in the order they run).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Linearised at u = 0.
    Linear,
    /// fluid_entrance struts with R at the fixed point of their orifice-speed amplitudes.
    EquivalentLinear,
    /// Nonlinear stepped sine.
    TimeDomain,
    /// Harmonic balance of the nonlinear struts (`harmonics` harmonics, Floquet stability).
    HarmonicBalance,
}

impl Method {
    /// `linear` | `equivalent_linear` | `time_domain` | `harmonic_balance`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::EquivalentLinear => "equivalent_linear",
            Self::TimeDomain => "time_domain",
            Self::HarmonicBalance => "harmonic_balance",
        }
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The spacing of a generated frequency grid (`[transmissibility] spacing`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    /// Logarithmic (the default).
    Log,
    /// Linear.
    Linear,
}

/// How a motion transmissibility's base amplitude is specified (`[transmissibility]
/// excitation`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Excitation {
    /// The amplitude is a displacement [m or rad], the same at every frequency (the
    /// default).
    #[default]
    Displacement,
    /// The amplitude is an acceleration [m/s² or rad/s²] at every frequency, as sine
    /// qualification levels are specified: the displacement is a/ω².
    Acceleration,
}

impl Excitation {
    /// The name in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Excitation::Displacement => "displacement",
            Excitation::Acceleration => "acceleration",
        }
    }

    /// What the amplitudes of a `kind` sweep are, as summary.json, run.mcap and `mvis check`
    /// say it: `force` for a force sweep (N, N·m: `excitation` is a motion key), else
    /// `displacement` or `acceleration`.
    pub fn name_for(self, kind: Kind) -> &'static str {
        match kind {
            Kind::Force => "force",
            Kind::Motion => self.as_str(),
        }
    }
}

/// `[transmissibility]` as written.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransmissibilityTable {
    /// force | motion.
    pub kind: Option<Kind>,
    /// Methods.
    pub methods: Option<Vec<Method>>,
    /// Explicit frequencies \[Hz\].
    pub frequencies_hz: Option<Vec<f64>>,
    /// Grid start \[Hz\].
    pub start_hz: Option<f64>,
    /// Grid stop \[Hz\].
    pub stop_hz: Option<f64>,
    /// Grid points.
    pub points: Option<usize>,
    /// log | linear.
    pub spacing: Option<Spacing>,
    /// Input axes by name.
    pub inputs: Option<Vec<String>>,
    /// Outputs: axes by name, or `sensor:<name>:<quantity>` (default the six axes).
    pub outputs: Option<Vec<String>>,
    /// Excitation amplitude per input [N, N·m, m or rad].
    pub excitation_amplitude: Option<f64>,
    /// Several amplitudes (an amplitude family), instead of `excitation_amplitude`.
    pub excitation_amplitudes: Option<Vec<f64>>,
    /// displacement | acceleration (motion only).
    pub excitation: Option<Excitation>,
    /// Reference point, payload frame \[m\].
    pub reference_point_m: Option<[f64; 3]>,
    /// Frequencies for the attenuation table \[Hz\].
    pub attenuation_frequencies_hz: Option<Vec<f64>>,
    /// Stepped sine: settle tolerance (default 1e-5).
    pub settle_tolerance: Option<f64>,
    /// Stepped sine: minimum steps per period (default 400).
    pub min_steps_per_cycle: Option<usize>,
    /// Stepped sine: cycles per DFT window (default 2).
    pub window_cycles: Option<usize>,
    /// Stepped sine: maximum windows (default 400).
    pub max_windows: Option<usize>,
    /// Harmonic balance: harmonics of the excitation frequency kept (default 5).
    pub harmonics: Option<usize>,
}

/// A validated transmissibility request.
#[derive(Clone, Debug, PartialEq)]
pub struct TransmissibilityRequest {
    /// Force or motion.
    pub kind: Kind,
    /// Methods, in the order linear, equivalent_linear, time_domain, harmonic_balance.
    pub methods: Vec<Method>,
    /// The first method as written in `methods` (a study's metrics come from it).
    pub first_method: Method,
    /// Frequencies \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// Where the grid came from: `frequencies_hz` as given (true) or generated from
    /// `start_hz`, `stop_hz` and `points` (false); errors about the grid name that key.
    pub frequencies_given: bool,
    /// Input axes 0–5.
    pub inputs: Vec<usize>,
    /// The output axes 0–5 kept (default all six, in order).
    pub outputs: Vec<usize>,
    /// The sensor outputs, in the order written: output index 6 + their position.
    pub sensor_outputs: Vec<SensorOutput>,
    /// The first amplitude (`excitation_amplitudes[0]`).
    pub excitation_amplitude: f64,
    /// Every amplitude, ascending: each method runs at each.
    pub excitation_amplitudes: Vec<f64>,
    /// What the amplitudes are: displacements, or accelerations (motion only).
    pub excitation: Excitation,
    /// Reference point (None: the payload COM).
    pub reference_point_m: Option<[f64; 3]>,
    /// Attenuation frequencies \[Hz\].
    pub attenuation_frequencies_hz: Vec<f64>,
    /// Settle tolerance.
    pub settle_tolerance: f64,
    /// Minimum steps per period.
    pub min_steps_per_cycle: usize,
    /// Cycles per window.
    pub window_cycles: usize,
    /// Maximum windows.
    pub max_windows: usize,
    /// Harmonic balance: harmonics 1…H kept in every state.
    pub harmonics: usize,
}

/// A sensor's quantity along one base axis, as a transmissibility output
/// (`sensor:<name>:<quantity>_<axis>`).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorOutput {
    /// The sensor's name.
    pub sensor: String,
    /// Its point, payload frame \[m\] (transmissibility outputs are payload sensors: a
    /// transmissibility's base is fixed or prescribed).
    pub point_m: [f64; 3],
    /// acceleration | angular_rate | jitter.
    pub quantity: SensorQuantity,
    /// 0, 1, 2 for x, y, z (base axes).
    pub axis: usize,
}

impl SensorOutput {
    /// `sensor:<name>:<quantity>_<axis>`, as written in `outputs` and in the CSV's
    /// `output` column.
    pub fn label(&self) -> String {
        format!(
            "sensor:{}:{}_{}",
            self.sensor,
            self.quantity.as_str(),
            ["x", "y", "z"][self.axis.min(2)]
        )
    }
}

/// The name of output `o` of a request of `kind`: an axis for o < 6, else the sensor
/// output `o − 6`.
pub fn output_name(kind: Kind, sensor_outputs: &[SensorOutput], o: usize) -> String {
    match kind.axes().get(o) {
        Some(a) => (*a).to_string(),
        None => sensor_outputs
            .get(o - 6)
            .map_or_else(|| format!("output{o}"), SensorOutput::label),
    }
}

/// The unit of output `o` per unit input (`N/N`-style, for legends and headers).
pub fn output_unit(kind: Kind, sensor_outputs: &[SensorOutput], o: usize) -> &'static str {
    match sensor_outputs.get(o.wrapping_sub(6)) {
        Some(s) if o >= 6 => s.quantity.unit(),
        _ => match (kind, o % 6 < 3) {
            (Kind::Force, true) => "N",
            (Kind::Force, false) => "N·m",
            (Kind::Motion, true) => "m",
            (Kind::Motion, false) => "rad",
        },
    }
}

/// Validates `[transmissibility] outputs` against the request's kind and methods and the
/// scenario's sensors: (the axes kept, the sensor outputs).
pub fn resolve_outputs(
    path: &Path,
    t: &TransmissibilityTable,
    kind: Kind,
    methods: &[Method],
    sensors: &[Sensor],
) -> Result<(Vec<usize>, Vec<SensorOutput>), ModelError> {
    let Some(names) = &t.outputs else {
        return Ok(((0..6).collect(), Vec::new()));
    };
    let axes = kind.axes();
    if names.is_empty() {
        return Err(invalid(
            path,
            "outputs",
            format!(
                "is empty; name at least one output ({}, or sensor:<name>:<quantity>), or leave it out for the six axes",
                axes.join(", ")
            ),
        ));
    }
    let quantities: Vec<String> = SensorQuantity::ALL
        .iter()
        .flat_map(|q| ["x", "y", "z"].map(|a| format!("{}_{a}", q.as_str())))
        .collect();
    let (mut kept, mut sensor_outputs) = (Vec::new(), Vec::<SensorOutput>::new());
    for (k, n) in names.iter().enumerate() {
        let field = format!("outputs[{k}]");
        if let Some(i) = axes.iter().position(|a| a == n) {
            if kept.contains(&i) {
                return Err(invalid(path, &field, format!("{n:?} is listed twice")));
            }
            kept.push(i);
            continue;
        }
        let Some(rest) = n.strip_prefix("sensor:") else {
            return Err(invalid(
                path,
                &field,
                format!(
                    "unknown output {n:?} for kind = \"{kind}\"; expected one of {}, or sensor:<name>:<quantity> with quantity one of {}",
                    axes.join(", "),
                    quantities.join(", ")
                ),
            ));
        };
        let Some((name, quantity)) = rest.split_once(':') else {
            return Err(invalid(
                path,
                &field,
                format!(
                    "{n:?}: a sensor output is sensor:<name>:<quantity>, for example sensor:imu:acceleration_z"
                ),
            ));
        };
        let Some(sensor) = sensors.iter().find(|s| s.name == name) else {
            let known: Vec<&str> = sensors.iter().map(|s| s.name.as_str()).collect();
            return Err(invalid(
                path,
                &field,
                if known.is_empty() {
                    format!("{n:?}: unknown sensor {name:?}: the scenario has no [[sensor]]")
                } else {
                    format!(
                        "{n:?}: unknown sensor {name:?}; the scenario's sensors are {}",
                        known.join(", ")
                    )
                },
            ));
        };
        let Some(qi) = quantities.iter().position(|q| q == quantity) else {
            return Err(invalid(
                path,
                &field,
                format!(
                    "{n:?}: unknown quantity {quantity:?}; expected one of {}",
                    quantities.join(", ")
                ),
            ));
        };
        if sensor.body != SensorBody::Payload {
            return Err(invalid(
                path,
                &field,
                format!(
                    "{n:?}: sensor {name:?} is on the base, which a transmissibility holds fixed or prescribes: it would read nothing or the input; use a payload sensor"
                ),
            ));
        }
        if let Some(m) = methods
            .iter()
            .find(|m| matches!(m, Method::EquivalentLinear | Method::HarmonicBalance))
        {
            return Err(invalid(
                path,
                &field,
                format!(
                    "{n:?}: sensor outputs are computed by the linear and time_domain methods, and methods also has {:?}; drop it or the sensor outputs",
                    m.as_str()
                ),
            ));
        }
        let out = SensorOutput {
            sensor: sensor.name.clone(),
            point_m: sensor.point_m.into(),
            quantity: SensorQuantity::ALL[qi / 3],
            axis: qi % 3,
        };
        if sensor_outputs.contains(&out) {
            return Err(invalid(path, &field, format!("{n:?} is listed twice")));
        }
        sensor_outputs.push(out);
    }
    kept.sort_unstable();
    Ok((kept, sensor_outputs))
}

/// The accepted excitation amplitudes, in any of their units: below, the struts' flows
/// underflow; above, the nonlinear methods overflow (and no isolator sees such a level).
pub const AMPLITUDE_RANGE: (f64, f64) = (1e-20, 1e9);

/// `harmonics` when not given.
pub const HARMONICS_DEFAULT: usize = 5;
/// The largest accepted `harmonics`.
pub const HARMONICS_LIMIT: usize = 31;

/// A validation error about `transmissibility.{field}`.
fn invalid(path: &Path, field: &str, reason: impl Into<String>) -> ModelError {
    ModelError::invalid(path, format!("transmissibility.{field}"), reason)
}

/// Validates `[transmissibility]`.
pub fn resolve(
    path: &Path,
    t: &TransmissibilityTable,
    sensors: &[Sensor],
) -> Result<TransmissibilityRequest, ModelError> {
    let kind = t.kind.unwrap_or(Kind::Force);
    let axes = kind.axes();
    let mut methods = t.methods.clone().unwrap_or_else(|| vec![Method::Linear]);
    if methods.is_empty() {
        return Err(invalid(path, "methods", "needs at least one method"));
    }
    let first_method = methods[0];
    methods.sort();
    methods.dedup();
    let frequencies_hz = match (&t.frequencies_hz, t.start_hz, t.stop_hz, t.points) {
        (Some(f), None, None, None) => f.clone(),
        (None, Some(a), Some(b), Some(n)) => {
            if !(a.is_finite() && a > 0.0 && b.is_finite() && b > a) {
                return Err(invalid(
                    path,
                    "start_hz",
                    format!("need 0 < start_hz ({a}) < stop_hz ({b})"),
                ));
            }
            if !(2..=100_000).contains(&n) {
                return Err(invalid(
                    path,
                    "points",
                    format!("{n} must be in 2..=100000"),
                ));
            }
            let log = t.spacing.unwrap_or(Spacing::Log) == Spacing::Log;
            (0..n)
                .map(|k| {
                    let u = k as f64 / (n - 1) as f64;
                    if log {
                        a * (b / a).powf(u)
                    } else {
                        a + (b - a) * u
                    }
                })
                .collect()
        }
        (None, None, None, None) => {
            return Err(invalid(
                path,
                "frequencies_hz",
                "give frequencies_hz, or start_hz, stop_hz and points",
            ));
        }
        _ => {
            return Err(invalid(
                path,
                "frequencies_hz",
                "give either frequencies_hz or all of start_hz, stop_hz and points, not a mix",
            ));
        }
    };
    if frequencies_hz.is_empty() || frequencies_hz.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
        return Err(invalid(
            path,
            "frequencies_hz",
            "frequencies must be finite and strictly positive",
        ));
    }
    {
        let mut sorted = frequencies_hz.clone();
        sorted.sort_by(f64::total_cmp);
        if let Some(w) = sorted.windows(2).find(|w| w[1] - w[0] <= 1e-9 * w[1]) {
            return Err(invalid(
                path,
                "frequencies_hz",
                format!(
                    "{} Hz is listed twice (each frequency once: a repeated one writes duplicate rows)",
                    w[0]
                ),
            ));
        }
    }
    let (f_lo, f_hi) = frequencies_hz
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &f| (a.min(f), b.max(f)));
    let inputs = match &t.inputs {
        None => (0..6).collect(),
        Some(names) => {
            let mut v = Vec::new();
            for n in names {
                let i = axes.iter().position(|a| a == n).ok_or_else(|| {
                    invalid(
                        path,
                        "inputs",
                        format!(
                            "unknown axis {n:?} for kind = \"{kind}\"; expected {}",
                            axes.join(", ")
                        ),
                    )
                })?;
                if !v.contains(&i) {
                    v.push(i);
                }
            }
            if v.is_empty() {
                return Err(invalid(
                    path,
                    "inputs",
                    format!(
                        "is empty; name at least one input axis ({})",
                        axes.join(", ")
                    ),
                ));
            }
            v
        }
    };
    let excitation = t.excitation.unwrap_or_default();
    if excitation == Excitation::Acceleration && kind != Kind::Motion {
        return Err(invalid(
            path,
            "excitation",
            "\"acceleration\" specifies a base motion: it needs kind = \"motion\"",
        ));
    }
    let default_amp = match (kind, excitation) {
        (Kind::Force, _) => 1.0,
        (Kind::Motion, Excitation::Displacement) => 1e-6,
        // 1e-3 m/s² (≈ 0.1 mg): micro-vibration level.
        (Kind::Motion, Excitation::Acceleration) => 1e-3,
    };
    let mut amps: Vec<f64> = match (&t.excitation_amplitude, &t.excitation_amplitudes) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                path,
                "excitation_amplitudes",
                "give excitation_amplitude or excitation_amplitudes, not both",
            ));
        }
        (Some(a), None) => vec![*a],
        (None, Some(v)) => v.clone(),
        (None, None) => vec![default_amp],
    };
    let field = if t.excitation_amplitudes.is_some() {
        "excitation_amplitudes"
    } else {
        "excitation_amplitude"
    };
    if amps.is_empty() {
        return Err(invalid(
            path,
            field,
            "is empty; give at least one amplitude",
        ));
    }
    if let Some(a) = amps.iter().find(|a| !(a.is_finite() && **a > 0.0)) {
        return Err(invalid(
            path,
            field,
            format!("{a} must be finite and strictly positive"),
        ));
    }
    if let Some(a) = amps
        .iter()
        .find(|a| !(AMPLITUDE_RANGE.0..=AMPLITUDE_RANGE.1).contains(*a))
    {
        return Err(invalid(
            path,
            field,
            format!(
                "{a:e} is outside {:e} to {:e} (N, N·m, m, rad, m/s² or rad/s²): no isolator level, and beyond the range the nonlinear methods' numbers hold (a unit slip?)",
                AMPLITUDE_RANGE.0, AMPLITUDE_RANGE.1
            ),
        ));
    }
    amps.sort_by(f64::total_cmp);
    if let Some(w) = amps.windows(2).find(|w| w[1] - w[0] <= 1e-9 * w[1]) {
        return Err(invalid(path, field, format!("{} is listed twice", w[0])));
    }
    let amp = amps[0];
    let att = t.attenuation_frequencies_hz.clone().unwrap_or_else(|| {
        // The default, 100 Hz (a CMG's spin line), where the sweep covers it.
        if (f_lo..=f_hi).contains(&100.0) {
            vec![100.0]
        } else {
            Vec::new()
        }
    });
    if att.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
        return Err(invalid(
            path,
            "attenuation_frequencies_hz",
            "frequencies must be finite and strictly positive",
        ));
    }
    if let Some(f) = att.iter().find(|f| **f < f_lo || **f > f_hi) {
        return Err(invalid(
            path,
            "attenuation_frequencies_hz",
            format!(
                "{f} Hz is outside the sweep ({f_lo} to {f_hi} Hz): |T| there would be an extrapolation; widen the sweep or drop the frequency"
            ),
        ));
    }
    let settle_tolerance = t.settle_tolerance.unwrap_or(1e-5);
    if !(settle_tolerance.is_finite() && settle_tolerance > 0.0) {
        return Err(invalid(
            path,
            "settle_tolerance",
            "must be finite and strictly positive",
        ));
    }
    let min_steps_per_cycle = t.min_steps_per_cycle.unwrap_or(400);
    if min_steps_per_cycle < 20 {
        return Err(invalid(
            path,
            "min_steps_per_cycle",
            format!("{min_steps_per_cycle} is below 20"),
        ));
    }
    let harmonics = t.harmonics.unwrap_or(HARMONICS_DEFAULT);
    if !(1..=HARMONICS_LIMIT).contains(&harmonics) {
        return Err(invalid(
            path,
            "harmonics",
            format!("{harmonics} must be in 1..={HARMONICS_LIMIT}"),
        ));
    }
    let (outputs, sensor_outputs) = resolve_outputs(path, t, kind, &methods, sensors)?;
    Ok(TransmissibilityRequest {
        outputs,
        sensor_outputs,
        harmonics,
        kind,
        methods,
        first_method,
        frequencies_given: t.frequencies_hz.is_some(),
        frequencies_hz,
        inputs,
        excitation_amplitude: amp,
        excitation_amplitudes: amps,
        excitation,
        reference_point_m: t.reference_point_m,
        attenuation_frequencies_hz: att,
        settle_tolerance,
        min_steps_per_cycle,
        window_cycles: t.window_cycles.unwrap_or(2).max(1),
        max_windows: t.max_windows.unwrap_or(400).max(2),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod excitation_tests {
    use super::*;

    #[test]
    fn an_acceleration_level_needs_a_motion_transmissibility() {
        let t: TransmissibilityTable =
            toml::from_str("kind = \"force\"\nexcitation = \"acceleration\"\nstart_hz = 1.0\nstop_hz = 10.0\npoints = 5\n")
                .unwrap();
        let e = resolve(Path::new("s.toml"), &t, &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("transmissibility.excitation") && e.contains("kind = \"motion\""),
            "{e}"
        );
        let t: TransmissibilityTable =
            toml::from_str("kind = \"motion\"\nexcitation = \"acceleration\"\nstart_hz = 1.0\nstop_hz = 10.0\npoints = 5\n")
                .unwrap();
        let r = resolve(Path::new("s.toml"), &t, &[]).unwrap();
        assert_eq!(r.excitation, Excitation::Acceleration);
        assert_eq!(r.excitation_amplitude, 1e-3);
    }

    /// Amplitudes beyond any isolator level (where the nonlinear methods' numbers overflow or
    /// underflow: the bug a review found at 1e300 N and 5e-324 N) are bad input, naming the
    /// key.
    #[test]
    fn amplitudes_outside_the_numerics_range_are_rejected() {
        for (amps, ok) in [
            ("[1e-20, 1e9]", true),
            ("[1e10]", false),
            ("[5e-324]", false),
        ] {
            let t: TransmissibilityTable = toml::from_str(&format!(
                "excitation_amplitudes = {amps}\nstart_hz = 1.0\nstop_hz = 10.0\npoints = 5\n"
            ))
            .unwrap();
            let r = resolve(Path::new("s.toml"), &t, &[]);
            assert_eq!(r.is_ok(), ok, "{amps}: {r:?}");
            if let Err(e) = r {
                let e = e.to_string();
                assert!(
                    e.contains("transmissibility.excitation_amplitudes") && e.contains("outside"),
                    "{e}"
                );
            }
        }
    }
}
