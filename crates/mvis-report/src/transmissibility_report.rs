//! `transmissibility.csv` (DESIGN.md §7 contract), its `summary.json` block, and Bode plots.
//!
//! CSV columns, one row per (method, input, output, frequency):
//! `kind,method,input,output,frequency_hz,excitation_amplitude,magnitude,phase_deg,thd`,
//! then `settled` and, last, `stable`.

use std::fmt::Write as _;
use std::path::Path;

use mvis_analysis::transmissibility::{
    AmplitudePeak, Kind, Method, PairMetrics, Point, SensorOutput,
};
use mvis_model::transmissibility::output_name;
use serde::Serialize;

use crate::plot::{Chart, Series, render_svg};
use crate::{ReportError, write_atomic};

/// The contract header (DESIGN.md §7), then the columns mvis adds: `settled` (`true`, or
/// `false` for a stepped-sine point that did not settle within `max_windows` and for a
/// harmonic-balance point where Newton failed: that row's magnitude, phase and THD are
/// empty), and last `stable` (harmonic balance: `true` or `false` from the Floquet
/// multipliers; empty for the methods that do not tell).
pub const CSV_HEADER: &str = "kind,method,input,output,frequency_hz,excitation_amplitude,magnitude,phase_deg,thd,settled,stable";

/// The nine contract columns every transmissibility CSV starts with.
pub const CONTRACT_COLUMNS: [&str; 9] = [
    "kind",
    "method",
    "input",
    "output",
    "frequency_hz",
    "excitation_amplitude",
    "magnitude",
    "phase_deg",
    "thd",
];

/// Entries below this fraction of their column's largest magnitude (same kind, method,
/// input, amplitude and frequency) are structural zeros of the linear FRF (cross-coupling a
/// symmetry cancels): they are written as exactly 0 (magnitude, phase and THD), so that a
/// golden file carries no round-off.
pub const STRUCTURAL_ZERO: f64 = 1e-12;

/// A column's key: method, input, amplitude and frequency (the floats by their bits), and
/// the output's unit group: 0 for the six axes, 1 + the first index of the same sensor and
/// quantity for a sensor output (whose units differ from the axes' and from each other's).
type ColumnKey = (u8, usize, u64, u64, usize);

fn column_key(p: &Point, sensor_outputs: &[SensorOutput]) -> ColumnKey {
    let group = p
        .output
        .checked_sub(6)
        .and_then(|k| sensor_outputs.get(k))
        .and_then(|s| {
            sensor_outputs
                .iter()
                .position(|o| o.sensor == s.sensor && o.quantity == s.quantity)
        })
        .map_or(0, |i| i + 1);
    (
        p.method as u8,
        p.input,
        p.excitation_amplitude.to_bits(),
        p.frequency_hz.to_bits(),
        group,
    )
}

/// The column peaks: for each (method, input, amplitude, frequency) and unit group, the
/// largest |T| over the outputs.
fn column_peaks(
    points: &[Point],
    sensor_outputs: &[SensorOutput],
) -> std::collections::HashMap<ColumnKey, f64> {
    let mut peak = std::collections::HashMap::new();
    for p in points {
        let e = peak.entry(column_key(p, sensor_outputs)).or_insert(0.0f64);
        *e = e.max(p.value.norm());
    }
    peak
}

/// The numbers each point is written with (transmissibility.csv and the recordings alike):
/// `None` for a failed point (no value), exactly (0, 0, 0) for a structural zero (below
/// [`STRUCTURAL_ZERO`] of its column's peak: its phase and THD are round-off), else
/// (|T|, phase \[deg\], THD).
pub fn written_numbers(
    points: &[Point],
    sensor_outputs: &[SensorOutput],
) -> Vec<Option<(f64, f64, f64)>> {
    let peak = column_peaks(points, sensor_outputs);
    points
        .iter()
        .map(|p| {
            let col = peak[&column_key(p, sensor_outputs)];
            if !p.value.is_finite() {
                None
            } else if p.value.norm() < STRUCTURAL_ZERO * col {
                Some((0.0, 0.0, 0.0))
            } else {
                Some((p.value.norm(), p.value.arg().to_degrees(), p.thd))
            }
        })
        .collect()
}

/// The CSV text. `sensor_outputs` name the outputs from 6 on (`sensor:<name>:<quantity>`).
pub fn csv(points: &[Point], sensor_outputs: &[SensorOutput]) -> String {
    let written = written_numbers(points, sensor_outputs);
    let mut out = String::with_capacity(points.len() * 100);
    out.push_str(CSV_HEADER);
    out.push('\n');
    for (p, numbers) in points.iter().zip(&written) {
        let axes = p.kind.axes();
        let numbers = match numbers {
            // A failed point (settled = false): no number to read.
            None => ",,".to_string(),
            Some((m, phase, thd)) => format!("{m},{phase},{thd}"),
        };
        let stable = match p.stable {
            Some(true) => "true",
            Some(false) => "false",
            None => "",
        };
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{}",
            p.kind.as_str(),
            p.method.as_str(),
            axes[p.input],
            output_name(p.kind, sensor_outputs, p.output),
            p.frequency_hz,
            p.excitation_amplitude,
            numbers,
            p.settled,
            stable
        );
    }
    out
}

/// One pair's metrics in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct PairJson {
    /// linear | equivalent_linear | time_domain.
    pub method: &'static str,
    /// Excitation amplitude of the curve.
    pub excitation_amplitude: f64,
    /// Input axis name.
    pub input: &'static str,
    /// Output name: an axis, or `sensor:<name>:<quantity>`.
    pub output: String,
    /// Peak |T|.
    pub peak_magnitude: f64,
    /// Peak |T| \[dB\].
    pub peak_db: f64,
    /// Frequency of the peak \[Hz\].
    pub peak_frequency_hz: f64,
    /// 0 dB crossing above the peak \[Hz\] (diagonal pairs).
    pub corner_frequency_hz: Option<f64>,
    /// |T| \[dB\] at the requested frequencies.
    pub attenuation_db: Vec<AttenuationJson>,
    /// Slope over the last decade [dB/decade].
    pub high_frequency_slope_db_per_decade: Option<f64>,
    /// `refined` (peak, corner and attenuation found on the exact linear FRF) or `parabolic`
    /// (read off the sweep's frequencies: the peak is the vertex of the parabola through the
    /// grid maximum and its neighbours in ln f and dB, the corner and attenuation
    /// log-interpolated).
    pub resolution: &'static str,
}

/// |T| at one frequency.
#[derive(Clone, Debug, Serialize)]
pub struct AttenuationJson {
    /// \[Hz\].
    pub frequency_hz: f64,
    /// |T| \[dB\] (negative: attenuation).
    pub magnitude_db: Option<f64>,
}

/// One (method, amplitude, input, frequency) point of a sweep, for the lists of failed and
/// unstable points.
#[derive(Clone, Debug, Serialize)]
pub struct FailedJson {
    /// The method.
    pub method: &'static str,
    /// Excitation amplitude.
    pub excitation_amplitude: f64,
    /// Input axis name.
    pub input: &'static str,
    /// \[Hz\].
    pub frequency_hz: f64,
}

/// Where the largest THD is, in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ThdAtJson {
    /// The method.
    pub method: &'static str,
    /// Input axis name.
    pub input: &'static str,
    /// Output name (an axis, or `sensor:<name>:<quantity>`).
    pub output: String,
    /// \[Hz\].
    pub frequency_hz: f64,
    /// Excitation amplitude.
    pub excitation_amplitude: f64,
}

/// One level of an amplitude family in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct AmplitudeJson {
    /// The level (N, N·m for force; m, rad or m/s², rad/s² for motion).
    pub excitation_amplitude: f64,
    /// The method the peaks are read from (the most exact run: harmonic_balance,
    /// time_domain, equivalent_linear, linear).
    pub method: &'static str,
    /// Peak orifice Reynolds number of the method over the sweep at this level.
    pub peak_orifice_reynolds: Option<f64>,
    /// Peak c − 1 over the sweep at this level.
    pub peak_resistance_factor_minus_one: Option<f64>,
    /// `micro-vibration (linear regime)` or `nonlinear (entrance effect matters)`.
    pub regime: Option<&'static str>,
    /// The largest fluid-strut stroke over every input's peak, over the chamber length.
    pub peak_stroke_fraction: Option<f64>,
    /// Where the per-strut values come from.
    pub struts_from: &'static str,
    /// Per input axis: its diagonal pair's peak and the struts there.
    pub peaks: Vec<InputPeakJson>,
}

/// One input's diagonal-pair peak at one level.
#[derive(Clone, Debug, Serialize)]
pub struct InputPeakJson {
    /// Input axis (the pair is input → input).
    pub input: &'static str,
    /// Peak |T|: exact for harmonic balance (golden-section search with it between the grid
    /// neighbours of the grid's maximum), else the vertex of the parabola through the grid
    /// maximum and its neighbours (in ln f and dB).
    pub peak_magnitude: f64,
    /// Peak |T| \[dB\].
    pub peak_db: f64,
    /// Frequency of the peak \[Hz\].
    pub peak_frequency_hz: f64,
    /// Largest fluid-strut stroke at the peak over its chamber length.
    pub peak_stroke_fraction: Option<f64>,
    /// Each strut at the peak (empty where harmonic balance did not converge there).
    pub struts: Vec<StrutJson>,
}

/// One strut's describing function at a level's peak.
#[derive(Clone, Debug, Serialize)]
pub struct StrutJson {
    /// Strut index (0–5).
    pub strut: usize,
    /// Amplitude of the elongation's fundamental \[m\].
    pub elongation_amplitude_m: f64,
    /// k_eq = Re(f̂/δ̂), the parallel spring included \[N/m\].
    pub equivalent_stiffness_n_per_m: f64,
    /// c_eq = Im(f̂/δ̂)/ω \[N·s/m\].
    pub equivalent_damping_n_s_per_m: f64,
    /// Peak stroke over the chamber length (fluid struts).
    pub peak_stroke_fraction: Option<f64>,
    /// Peak orifice Reynolds number (fluid_entrance).
    pub peak_orifice_reynolds: Option<f64>,
    /// Peak c − 1 (fluid_entrance).
    pub peak_resistance_factor_minus_one: Option<f64>,
}

/// A stroke above this fraction of the chamber length leaves the small-stroke model
/// (V1 = V2 = V0): warned, as `mvis run` does.
pub const STROKE_WARNING_FRACTION: f64 = 0.2;

/// The fluid struts' regime of one method at one amplitude.
#[derive(Clone, Debug, Serialize)]
pub struct RegimeJson {
    /// equivalent_linear | time_domain.
    pub method: &'static str,
    /// Excitation amplitude.
    pub excitation_amplitude: f64,
    /// Peak orifice Reynolds number over the sweep.
    pub peak_orifice_reynolds: f64,
    /// Peak c − 1 over the sweep.
    pub peak_resistance_factor_minus_one: f64,
    /// Where the peak c − 1 occurred \[Hz\].
    pub at_frequency_hz: f64,
    /// `micro-vibration (linear regime)` or `nonlinear (entrance effect matters)`.
    pub regime: &'static str,
}

/// The transmissibility block of `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct TransmissibilitySummary {
    /// force | motion.
    pub kind: &'static str,
    /// Methods run.
    pub methods: Vec<&'static str>,
    /// Number of frequencies.
    pub frequencies: usize,
    /// What the amplitudes are: `force` (N, N·m: force transmissibility), `displacement`
    /// (m, rad) or `acceleration` (m/s², rad/s²; motion transmissibility).
    pub excitation: &'static str,
    /// Excitation amplitude (the first of `excitation_amplitudes`; null without points).
    pub excitation_amplitude: Option<f64>,
    /// Every excitation amplitude, ascending.
    pub excitation_amplitudes: Vec<f64>,
    /// Stepped-sine points that did not settle (marked `settled = false` in the CSV).
    pub unsettled_points: usize,
    /// (input, frequency) points without a finite value: harmonic balance where Newton did
    /// not converge (their CSV rows have `settled = false` and empty numbers).
    pub failed_points: Vec<FailedJson>,
    /// Harmonic-balance (input, frequency) points whose periodic solution is unstable
    /// (`stable = false` in the CSV).
    pub unstable_points: Vec<FailedJson>,
    /// Largest THD of the stepped sine over the pairs whose fundamental is within
    /// `thd_floor_db` of its column's largest (elsewhere THD divides round-off by round-off).
    pub max_thd: f64,
    /// The floor below the column peak under which THD is left out of `max_thd` \[dB\].
    pub thd_floor_db: f64,
    /// Where `max_thd` is (none when it is 0: no nonlinear method, or no distortion).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_thd_at: Option<ThdAtJson>,
    /// The largest predicted integrator error of a stepped-sine point \[dB\].
    pub max_integrator_error_db: Option<f64>,
    /// The fluid struts' regime per nonlinear method and amplitude.
    pub regime: Vec<RegimeJson>,
    /// Per amplitude: the peak, its frequency, the regime and each strut's equivalent
    /// stiffness and damping at the peak.
    pub amplitudes: Vec<AmplitudeJson>,
    /// Warnings (also printed).
    pub warnings: Vec<String>,
    /// Per pair.
    pub pairs: Vec<PairJson>,
}

/// THD is left out of `max_thd` below this floor of the column peak \[dB\].
pub const THD_FLOOR_DB: f64 = 40.0;

/// Builds the block. `peaks`: [`mvis_analysis::transmissibility::amplitude_peaks`] of the
/// points.
pub fn summary(
    kind: Kind,
    excitation: mvis_model::transmissibility::Excitation,
    points: &[Point],
    metrics: &[PairMetrics],
    peaks: &[AmplitudePeak],
    sensor_outputs: &[SensorOutput],
) -> TransmissibilitySummary {
    let axes = kind.axes();
    let mut methods: Vec<Method> = points.iter().map(|p| p.method).collect();
    methods.sort();
    methods.dedup();
    let mut freqs: Vec<u64> = points.iter().map(|p| p.frequency_hz.to_bits()).collect();
    freqs.sort();
    freqs.dedup();
    let peak = column_peaks(points, sensor_outputs);
    let floor = 10f64.powf(-THD_FLOOR_DB / 20.0);
    // The largest, and where it is (a user read an 18 % THD in a linear regime without
    // knowing it was a 40 dB-down cross-coupling's).
    let thd_max = points
        .iter()
        .filter(|p| p.value.norm() >= floor * peak[&column_key(p, sensor_outputs)])
        .filter(|p| p.thd > 0.0)
        .max_by(|a, b| a.thd.total_cmp(&b.thd));
    let max_thd = thd_max.map_or(0.0, |p| p.thd);
    let max_thd_at = thd_max.map(|p| ThdAtJson {
        method: p.method.as_str(),
        input: kind.axes()[p.input],
        output: output_name(kind, sensor_outputs, p.output),
        frequency_hz: p.frequency_hz,
        excitation_amplitude: p.excitation_amplitude,
    });
    // Stepped-sine points that ran out of windows keep their (flagged) numbers; points
    // without a finite value are failed points, listed below.
    let unsettled = points
        .iter()
        .filter(|p| !p.settled && p.value.is_finite())
        .count();
    let mut warnings = Vec::new();
    if unsettled > 0 {
        warnings.push(format!(
            "{unsettled} stepped-sine points did not settle within max_windows (raise transmissibility.max_windows); they are marked settled = false in transmissibility.csv"
        ));
    }
    let axes_of = kind.axes();
    let mut failed: Vec<FailedJson> = Vec::new();
    let mut unstable: Vec<FailedJson> = Vec::new();
    for p in points.iter().filter(|p| p.output == p.input) {
        let entry = || FailedJson {
            method: p.method.as_str(),
            excitation_amplitude: p.excitation_amplitude,
            input: axes_of[p.input],
            frequency_hz: p.frequency_hz,
        };
        if !p.value.is_finite() {
            failed.push(entry());
        }
        if p.stable == Some(false) {
            unstable.push(entry());
        }
    }
    if !failed.is_empty() {
        warnings.push(format!(
            "{} has no solution at {} (input, frequency) points (harmonic balance: Newton did not converge, from the linear start and with the frequency step from the previous point halved up to {} times; first: {} at {} Hz, amplitude {}); their rows in transmissibility.csv have settled = false and no magnitude",
            failed[0].method,
            failed.len(),
            mvis_analysis::transmissibility::MAX_STEP_HALVINGS,
            failed[0].input,
            failed[0].frequency_hz,
            failed[0].excitation_amplitude
        ));
    }
    if !unstable.is_empty() {
        warnings.push(format!(
            "harmonic balance found {} unstable periodic solutions (a Floquet multiplier outside the unit circle; first: {} at {} Hz): a time-domain run does not settle on them; they are marked stable = false",
            unstable.len(),
            unstable[0].input,
            unstable[0].frequency_hz
        ));
    }
    // Regime per (method, amplitude).
    let mut regime: Vec<RegimeJson> = Vec::new();
    for p in points {
        let Some((re, c)) = p.regime else {
            continue;
        };
        match regime.iter_mut().find(|r| {
            r.method == p.method.as_str() && r.excitation_amplitude == p.excitation_amplitude
        }) {
            Some(r) => {
                r.peak_orifice_reynolds = r.peak_orifice_reynolds.max(re);
                if c > r.peak_resistance_factor_minus_one {
                    r.peak_resistance_factor_minus_one = c;
                    r.at_frequency_hz = p.frequency_hz;
                }
            }
            None => regime.push(RegimeJson {
                method: p.method.as_str(),
                excitation_amplitude: p.excitation_amplitude,
                peak_orifice_reynolds: re,
                peak_resistance_factor_minus_one: c,
                at_frequency_hz: p.frequency_hz,
                regime: "",
            }),
        }
    }
    for r in &mut regime {
        r.regime = crate::run_report::regime_name(r.peak_resistance_factor_minus_one);
        if r.peak_orifice_reynolds > mvis_damper::entrance::LAMINAR_REYNOLDS_LIMIT {
            warnings.push(format!(
                "{} at amplitude {}: the orifice Reynolds number reaches {:.0}, above the laminar limit {}; R_h and the Langhaar law assume laminar flow",
                r.method,
                r.excitation_amplitude,
                r.peak_orifice_reynolds,
                mvis_damper::entrance::LAMINAR_REYNOLDS_LIMIT
            ));
        }
    }
    let db = |m: f64| 20.0 * m.max(1e-300).log10();
    let amplitudes: Vec<AmplitudeJson> = peaks
        .iter()
        .map(|p| {
            let inputs: Vec<InputPeakJson> = p
                .inputs
                .iter()
                .map(|ip| {
                    let struts: Vec<StrutJson> = ip
                        .struts
                        .iter()
                        .flatten()
                        .map(|s| StrutJson {
                            strut: s.strut,
                            elongation_amplitude_m: s.elongation_amplitude_m,
                            equivalent_stiffness_n_per_m: s.equivalent_stiffness_n_per_m,
                            equivalent_damping_n_s_per_m: s.equivalent_damping_n_s_per_m,
                            peak_stroke_fraction: s.peak_stroke_fraction,
                            peak_orifice_reynolds: s.peak_orifice_reynolds,
                            peak_resistance_factor_minus_one: s.peak_resistance_factor_minus_one,
                        })
                        .collect();
                    InputPeakJson {
                        input: axes[ip.input],
                        peak_magnitude: ip.peak_magnitude,
                        peak_db: db(ip.peak_magnitude),
                        peak_frequency_hz: ip.peak_frequency_hz,
                        peak_stroke_fraction: struts
                            .iter()
                            .filter_map(|s| s.peak_stroke_fraction)
                            .reduce(f64::max),
                        struts,
                    }
                })
                .collect();
            AmplitudeJson {
                excitation_amplitude: p.excitation_amplitude,
                method: p.method.as_str(),
                peak_orifice_reynolds: p.regime.map(|r| r.0),
                peak_resistance_factor_minus_one: p.regime.map(|r| r.1),
                regime: p.regime.map(|r| crate::run_report::regime_name(r.1)),
                peak_stroke_fraction: inputs
                    .iter()
                    .filter_map(|i| i.peak_stroke_fraction)
                    .reduce(f64::max),
                struts_from: "harmonic balance at each peak's input and frequency",
                peaks: inputs,
            }
        })
        .collect();
    for a in &amplitudes {
        for i in &a.peaks {
            if let Some(f) = i.peak_stroke_fraction.filter(|f| *f > 1.0) {
                warnings.push(format!(
                    "at amplitude {} ({} input): a fluid strut's stroke reaches {:.0} % of its chamber length at the {:.2} Hz peak: the piston would strike the chamber's end, so this level is outside the model (small strokes, V1 = V2 = V0) and its numbers are not physical",
                    a.excitation_amplitude,
                    i.input,
                    100.0 * f,
                    i.peak_frequency_hz
                ));
            } else if let Some(f) = i
                .peak_stroke_fraction
                .filter(|f| *f > STROKE_WARNING_FRACTION)
            {
                warnings.push(format!(
                    "at amplitude {} ({} input): a fluid strut's stroke reaches {:.0} % of its chamber length at the {:.2} Hz peak; the model assumes a small stroke (V1 = V2 = V0)",
                    a.excitation_amplitude,
                    i.input,
                    100.0 * f,
                    i.peak_frequency_hz
                ));
            }
            if i.struts.is_empty() {
                warnings.push(format!(
                    "at amplitude {} ({} input): harmonic balance did not converge at the {:.2} Hz peak, so summary.json has no per-strut equivalent stiffness and damping there",
                    a.excitation_amplitude, i.input, i.peak_frequency_hz
                ));
            }
        }
    }
    TransmissibilitySummary {
        amplitudes,
        kind: kind.as_str(),
        methods: methods.iter().map(|m| m.as_str()).collect(),
        frequencies: freqs.len(),
        // `excitation` is a motion key: a force excitation's amplitudes are forces (it read
        // `displacement`, the key's default).
        excitation: excitation.name_for(kind),
        excitation_amplitude: points
            .iter()
            .map(|p| p.excitation_amplitude)
            .reduce(f64::min),
        excitation_amplitudes: {
            let mut a: Vec<f64> = points.iter().map(|p| p.excitation_amplitude).collect();
            a.sort_by(f64::total_cmp);
            a.dedup();
            a
        },
        unsettled_points: unsettled,
        failed_points: failed,
        unstable_points: unstable,
        max_thd,
        thd_floor_db: THD_FLOOR_DB,
        max_thd_at,
        max_integrator_error_db: points
            .iter()
            .filter_map(|p| p.integrator_error_db)
            .reduce(f64::max),
        regime,
        warnings,
        pairs: metrics
            .iter()
            .map(|m| PairJson {
                method: m.method.as_str(),
                excitation_amplitude: m.excitation_amplitude,
                input: axes[m.input],
                output: output_name(kind, sensor_outputs, m.output),
                peak_magnitude: m.peak_magnitude,
                peak_db: 20.0 * m.peak_magnitude.max(1e-300).log10(),
                peak_frequency_hz: m.peak_frequency_hz,
                corner_frequency_hz: m.corner_frequency_hz,
                attenuation_db: m
                    .attenuation_db
                    .iter()
                    .map(|(f, d)| AttenuationJson {
                        frequency_hz: *f,
                        magnitude_db: *d,
                    })
                    .collect(),
                high_frequency_slope_db_per_decade: m.high_frequency_slope_db_per_decade,
                resolution: if m.refined { "refined" } else { "parabolic" },
            })
            .collect(),
    }
}

/// One curve: the points of a method, an amplitude and a pair, by frequency.
fn curve(points: &[Point], method: Method, amp: f64, input: usize, output: usize) -> Vec<&Point> {
    let mut c: Vec<&Point> = points
        .iter()
        .filter(|p| {
            p.method == method
                && p.excitation_amplitude == amp
                && p.input == input
                && p.output == output
        })
        .collect();
    c.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    c
}

/// The distinct amplitudes of the points, ascending.
fn amplitudes(points: &[Point]) -> Vec<f64> {
    let mut a: Vec<f64> = points.iter().map(|p| p.excitation_amplitude).collect();
    a.sort_by(f64::total_cmp);
    a.dedup();
    a
}

/// An empty Bode figure: the magnitude chart (`title`, |T| in dB) over the phase chart,
/// both over log frequency.
fn bode_charts(kind: Kind, title: String) -> [Chart; 2] {
    let unit = match kind {
        Kind::Force => "|T_F|",
        Kind::Motion => "|T_X|",
    };
    let mut mag = Chart::new(title, "frequency [Hz]", format!("{unit} [dB]"), Vec::new());
    let mut ph = Chart::new("phase", "frequency [Hz]", "phase [deg]", Vec::new());
    mag.log_x = true;
    ph.log_x = true;
    [mag, ph]
}

/// A method's curve style: linear solid, equivalent linear dashed, time domain circles,
/// harmonic balance squares (it was solid, like the linear curve it lies on away from the
/// resonance).
fn method_series(m: Method, label: String, pts: Vec<(f64, f64)>) -> Series {
    match m {
        Method::Linear => Series::solid(label, pts),
        Method::EquivalentLinear => Series::dashed(label, pts),
        Method::TimeDomain => Series::markers(label, pts),
        Method::HarmonicBalance => Series::squares(label, pts),
    }
}

/// The overview's magnitude and phase charts of `pairs` (input, output): a colour per pair
/// and a style per method ([`method_series`]), every method computed (it drew the first
/// method only), the nonlinear ones at the first amplitude of a family; harmonic balance's
/// unstable solutions marked with crosses; failed points (no value) left out.
fn overview(
    kind: Kind,
    points: &[Point],
    title: &str,
    pairs: &[(usize, usize)],
    sensor_outputs: &[SensorOutput],
    pair_label: impl Fn(usize, usize) -> String,
) -> [Chart; 2] {
    let mut methods: Vec<Method> = points.iter().map(|p| p.method).collect();
    methods.sort();
    methods.dedup();
    let amps = amplitudes(points);
    let a0 = amps.first().copied().unwrap_or(0.0);
    let family = amps.len() > 1;
    let [mut mag, mut ph] =
        bode_charts(kind, format!("{title}: {} transmissibility", kind.as_str()));
    if !sensor_outputs.is_empty() {
        mag.y_label = "|T| [dB]".to_string();
    }
    // Structural zeros are written as exactly 0 (−∞ dB): not drawn (they were, at round-off
    // level, −270 dB).
    let zeros: std::collections::HashSet<*const Point> = points
        .iter()
        .zip(written_numbers(points, sensor_outputs))
        .filter(|(_, w)| matches!(w, Some((m, _, _)) if *m == 0.0))
        .map(|(p, _)| p as *const Point)
        .collect();
    // With several methods the legend is a key: a line per pair in its colour, a grey entry
    // per method in its style (a pair × method legend had 18 entries over the curves).
    let keyed = methods.len() > 1;
    // Which kinds of mark ([`marks`]) the figure shows, for the key.
    let mut marked_any = [false; 2];
    for (k, &(j, o)) in pairs.iter().enumerate() {
        if keyed {
            for chart in [&mut mag, &mut ph] {
                chart
                    .series
                    .push(Series::solid(pair_label(j, o), Vec::new()).in_slot(k));
            }
        }
        for &m in &methods {
            let c: Vec<&Point> = curve(points, m, a0, j, o)
                .into_iter()
                .filter(|p| p.value.is_finite() && !zeros.contains(&(*p as *const Point)))
                .collect();
            if c.is_empty() {
                continue;
            }
            let label = if keyed {
                String::new()
            } else {
                pair_label(j, o)
            };
            mag.series
                .push(method_series(m, label.clone(), magnitude_db_points(&c)).in_slot(k));
            ph.series
                .push(method_series(m, label, phase_deg_points(&c)).in_slot(k));
            // Marked points, unlabelled: the key names them.
            for (i, (_, marked)) in marks(&c).into_iter().enumerate() {
                if !marked.is_empty() {
                    mag.series
                        .push(Series::crosses(String::new(), magnitude_db_points(&marked)));
                    ph.series
                        .push(Series::crosses(String::new(), phase_deg_points(&marked)));
                    marked_any[i] = true;
                }
            }
        }
    }
    for chart in [&mut mag, &mut ph] {
        if keyed {
            for &m in &methods {
                let label = if family && m != Method::Linear {
                    format!("{} at {a0} {}", m.as_str(), family_unit(kind))
                } else {
                    m.as_str().to_string()
                };
                chart
                    .series
                    .push(method_series(m, label, Vec::new()).grey());
            }
        }
        for (what, shown) in [UNSTABLE, UNSETTLED].into_iter().zip(marked_any) {
            if shown {
                chart.series.push(Series::crosses(what, Vec::new()));
            }
        }
    }
    [mag, ph]
}

/// The mark of harmonic balance's unstable periodic solution (a Floquet multiplier outside
/// the unit circle: a run does not settle on it).
const UNSTABLE: &str = "unstable (Floquet)";

/// The mark of a stepped sine's point that did not settle (transmissibility.csv's
/// `settled = false`: its last estimate is kept).
const UNSETTLED: &str = "did not settle (last estimate)";

/// The points of a curve the Bode figures mark with crosses, with what the mark says:
/// [`UNSTABLE`] solutions, and [`UNSETTLED`] points that have a value (a failed point has
/// none, and is not drawn).
fn marks<'a>(c: &[&'a Point]) -> [(&'static str, Vec<&'a Point>); 2] {
    [
        (
            UNSTABLE,
            c.iter()
                .copied()
                .filter(|p| p.stable == Some(false))
                .collect(),
        ),
        (
            UNSETTLED,
            c.iter()
                .copied()
                .filter(|p| !p.settled && p.value.is_finite())
                .collect(),
        ),
    ]
}

/// A curve's (frequency \[Hz\], 20·log10|T| \[dB\]) points; failed points (no value) left out.
fn magnitude_db_points(c: &[&Point]) -> Vec<(f64, f64)> {
    c.iter()
        .filter(|p| p.value.is_finite())
        .map(|p| (p.frequency_hz, 20.0 * p.value.norm().max(1e-300).log10()))
        .collect()
}

/// A curve's (frequency \[Hz\], phase \[deg\]) points; failed points (no value) left out.
fn phase_deg_points(c: &[&Point]) -> Vec<(f64, f64)> {
    c.iter()
        .filter(|p| p.value.is_finite())
        .map(|p| (p.frequency_hz, p.value.arg().to_degrees()))
        .collect()
}

/// The unit of an amplitude family's amplitudes.
fn family_unit(kind: Kind) -> &'static str {
    match kind {
        Kind::Force => "N or N·m",
        Kind::Motion => "m, rad, or m/s², rad/s² (acceleration levels)",
    }
}

/// Bode charts (magnitude in dB and phase in degrees over log frequency) of the diagonal
/// pairs: one figure per input axis with every method, plus an overview of all diagonal
/// pairs. Returns (file name, SVG).
pub fn bode_svgs(
    kind: Kind,
    points: &[Point],
    title: &str,
) -> Result<Vec<(String, String)>, ReportError> {
    let axes = kind.axes();
    let mut inputs: Vec<usize> = points.iter().map(|p| p.input).collect();
    inputs.sort();
    inputs.dedup();
    let mut methods: Vec<Method> = points.iter().map(|p| p.method).collect();
    methods.sort();
    methods.dedup();
    let mut out = Vec::new();
    // The diagonal pairs computed (`[transmissibility] outputs` may leave an input's own axis
    // out: no empty plot for it).
    let diagonal: Vec<usize> = inputs
        .iter()
        .copied()
        .filter(|&j| points.iter().any(|p| p.input == j && p.output == j))
        .collect();
    for &j in &diagonal {
        let [mut mag, mut ph] = bode_charts(
            kind,
            format!("{title}: {} {} → {}", kind.as_str(), axes[j], axes[j]),
        );
        let amps = amplitudes(points);
        for &m in &methods {
            // The linear FRF does not depend on the amplitude: one curve.
            let m_amps: &[f64] = if m == Method::Linear {
                &amps[..1]
            } else {
                &amps
            };
            for &a in m_amps {
                let c = curve(points, m, a, j, j);
                if c.is_empty() {
                    continue;
                }
                let label = if amps.len() > 1 && m != Method::Linear {
                    format!("{} @ {a}", m.as_str())
                } else {
                    m.as_str().to_string()
                };
                mag.series
                    .push(method_series(m, label.clone(), magnitude_db_points(&c)));
                ph.series
                    .push(method_series(m, label.clone(), phase_deg_points(&c)));
                for (what, marked) in marks(&c) {
                    if !marked.is_empty() {
                        let label = format!("{label}: {what}");
                        mag.series
                            .push(Series::crosses(label.clone(), magnitude_db_points(&marked)));
                        ph.series
                            .push(Series::crosses(label, phase_deg_points(&marked)));
                    }
                }
            }
        }
        out.push((
            format!("bode_{}_{}.svg", kind.as_str(), axes[j]),
            render_svg(&[mag, ph], 1000, 420)?,
        ));
    }
    if let Some(svg) = amplitude_family_svg(kind, points, title)? {
        out.push((format!("amplitude_family_{}.svg", kind.as_str()), svg));
    }
    // Overview: the diagonal pairs (magnitude).
    if !diagonal.is_empty() {
        let pairs: Vec<(usize, usize)> = diagonal.iter().map(|&j| (j, j)).collect();
        let [mag, _] = overview(kind, points, title, &pairs, &[], |j, o| {
            format!("{} → {}", axes[j], axes[o])
        });
        out.push((
            format!("bode_{}.svg", kind.as_str()),
            render_svg(&[mag], 1000, 520)?,
        ));
    }
    Ok(out)
}

/// An amplitude family's peaks: the largest |T| of each method's diagonal pair per input
/// against the amplitude, and the frequency of that peak (every method refined alike, by the
/// parabola through the grid maximum and its neighbours in ln f and dB). An input whose
/// curves repeat another's is drawn once. `None` for a single amplitude.
pub fn amplitude_family_svg(
    kind: Kind,
    points: &[Point],
    title: &str,
) -> Result<Option<String>, ReportError> {
    let amps = amplitudes(points);
    if amps.len() < 2 {
        return Ok(None);
    }
    let axes = kind.axes();
    let unit = family_unit(kind);
    let mut inputs: Vec<usize> = points.iter().map(|p| p.input).collect();
    inputs.sort();
    inputs.dedup();
    let mut methods: Vec<Method> = points.iter().map(|p| p.method).collect();
    methods.sort();
    methods.dedup();
    let mut peak = Chart::new(
        format!("{title}: peak |T| against amplitude (diagonal pairs)"),
        format!("excitation amplitude [{unit}]"),
        "peak |T| [dB]",
        Vec::new(),
    );
    let mut at = Chart::new(
        "frequency of the peak, against its value at the lowest amplitude",
        format!("excitation amplitude [{unit}]"),
        "peak frequency change [%]",
        Vec::new(),
    );
    peak.log_x = true;
    at.log_x = true;
    // Inputs whose curves repeat another's (a symmetric design's x and y) are drawn once.
    // (frequency, |T|) of one curve.
    type Curve = Vec<(f64, f64)>;
    let curves_of = |m: Method, j: usize| -> Vec<Curve> {
        amps.iter()
            .map(|&a| {
                curve(points, m, a, j, j)
                    .iter()
                    .filter(|p| p.value.is_finite())
                    .map(|p| (p.frequency_hz, p.value.norm()))
                    .collect()
            })
            .collect()
    };
    let same = |a: &[Curve], b: &[Curve]| {
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| {
                x.len() == y.len()
                    && x.iter()
                        .zip(y)
                        .all(|(p, q)| (p.1 - q.1).abs() <= 1e-9 * p.1.abs().max(q.1.abs()))
            })
    };
    let mut drawn: Vec<(usize, Vec<Curve>)> = Vec::new();
    for &j in &inputs {
        let c = curves_of(methods[methods.len() - 1], j);
        if !drawn.iter().any(|(_, d)| same(d, &c)) {
            drawn.push((j, c));
        }
    }
    for &m in &methods {
        for &(j, _) in &drawn {
            let mut pk = Vec::new();
            let mut fr = Vec::new();
            for (&a, c) in amps.iter().zip(curves_of(m, j)) {
                let (f, mag): (Vec<f64>, Vec<f64>) = c.into_iter().unzip();
                if let Some((fp, mp)) = mvis_analysis::transmissibility::parabolic_peak(&f, &mag) {
                    pk.push((a, 20.0 * mp.max(1e-300).log10()));
                    fr.push((a, fp));
                }
            }
            let f0 = fr.first().map_or(1.0, |p: &(f64, f64)| p.1);
            let fr: Vec<(f64, f64)> = fr
                .iter()
                .map(|&(a, f)| (a, 100.0 * (f / f0 - 1.0)))
                .collect();
            let label = format!("{} {} → {}", m.as_str(), axes[j], axes[j]);
            let series = |pts| match m {
                Method::Linear => Series::dashed(label.clone(), pts),
                _ => Series::solid(label.clone(), pts),
            };
            peak.series.push(series(pk));
            at.series.push(series(fr));
        }
    }
    peak.legend_lower_left = true;
    at.legend_lower_left = true;
    Ok(Some(render_svg(&[peak, at], 1000, 420)?))
}

/// `bode_<kind>_sensors.svg`: the magnitude of every sensor output per unit input (one
/// chart per sensor quantity, a curve per output and input; the first method and amplitude,
/// as the overview).
pub fn sensor_bode_svg(
    kind: Kind,
    points: &[Point],
    title: &str,
    sensor_outputs: &[SensorOutput],
) -> Result<String, ReportError> {
    let axes = kind.axes();
    let Some(m) = points.iter().map(|p| p.method).min() else {
        return Err(ReportError::Plot(
            "no transmissibility points to plot".into(),
        ));
    };
    let Some(&a0) = amplitudes(points).first() else {
        return Err(ReportError::Plot(
            "no transmissibility points to plot".into(),
        ));
    };
    let mut inputs: Vec<usize> = points.iter().map(|p| p.input).collect();
    inputs.sort();
    inputs.dedup();
    let input_unit = if kind == Kind::Force {
        "N or N·m"
    } else {
        "m or rad"
    };
    let mut charts = Vec::new();
    for q in mvis_hexapod::SensorQuantity::ALL {
        let mut chart = Chart::new(
            format!(
                "{title}: sensor {} per unit input ({})",
                q.as_str(),
                m.as_str()
            ),
            "frequency [Hz]",
            format!("|{}| [{} per {input_unit}]", q.as_str(), q.unit()),
            Vec::new(),
        );
        chart.log_x = true;
        chart.log_y = true;
        for (k, s) in sensor_outputs.iter().enumerate() {
            if s.quantity != q {
                continue;
            }
            for &j in &inputs {
                let c = curve(points, m, a0, j, 6 + k);
                let xy: Vec<(f64, f64)> = c
                    .iter()
                    .map(|p| (p.frequency_hz, p.value.norm()))
                    .filter(|p| p.1 > 0.0)
                    .collect();
                if !xy.is_empty() {
                    chart
                        .series
                        .push(Series::solid(format!("{} → {}", axes[j], s.label()), xy));
                }
            }
        }
        if !chart.series.is_empty() {
            charts.push(chart);
        }
    }
    if charts.is_empty() {
        return Err(ReportError::Plot("no sensor output to plot".into()));
    }
    render_svg(&charts, 1000, 380)
}

/// Writes `transmissibility.csv`, the Bode SVGs and `bode_<kind>.png` (the diagonal
/// overview, for the Rerun recording and reports) into `dir`; returns the PNG bytes.
pub fn write_transmissibility(
    dir: &Path,
    kind: Kind,
    points: &[Point],
    title: &str,
    sensor_outputs: &[SensorOutput],
) -> Result<Vec<u8>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    write_atomic(
        &dir.join("transmissibility.csv"),
        csv(points, sensor_outputs).as_bytes(),
    )?;
    for (name, svg) in bode_svgs(kind, points, title)? {
        write_atomic(&dir.join(name), svg.as_bytes())?;
    }
    if !sensor_outputs.is_empty() {
        write_atomic(
            &dir.join(format!("bode_{}_sensors.svg", kind.as_str())),
            sensor_bode_svg(kind, points, title, sensor_outputs)?.as_bytes(),
        )?;
    }
    let axes = kind.axes();
    let mut inputs: Vec<usize> = points.iter().map(|p| p.input).collect();
    inputs.sort();
    inputs.dedup();
    if points.is_empty() {
        return Err(ReportError::Plot(
            "no transmissibility points to plot".into(),
        ));
    }
    // The diagonal pairs; without any (outputs left them out), every pair computed.
    let mut pairs: Vec<(usize, usize)> = inputs
        .iter()
        .filter(|&&j| points.iter().any(|p| p.input == j && p.output == j))
        .map(|&j| (j, j))
        .collect();
    if pairs.is_empty() {
        pairs = points.iter().map(|p| (p.input, p.output)).collect();
        pairs.sort_unstable();
        pairs.dedup();
    }
    let [mag, ph] = overview(kind, points, title, &pairs, sensor_outputs, |j, o| {
        format!("{} → {}", axes[j], output_name(kind, sensor_outputs, o))
    });
    crate::plot::render_png(
        &[mag, ph],
        1000,
        420,
        &dir.join(format!("bode_{}.png", kind.as_str())),
    )
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::plot::{Colour, Style};
    use num_complex::Complex64;

    fn point(method: Method, value: Complex64, settled: bool, stable: Option<bool>) -> Point {
        Point {
            kind: Kind::Force,
            method,
            input: 0,
            output: 0,
            frequency_hz: 10.0,
            excitation_amplitude: 1.0,
            value,
            thd: if value.is_finite() { 0.01 } else { f64::NAN },
            settled,
            integrator_error_db: None,
            regime: None,
            stable,
        }
    }

    /// A failed harmonic-balance point is written without numbers and `settled = false`,
    /// listed and warned about in the summary, and `mvis compare` counts it as unsettled
    /// (a regression) rather than reading a value; `stable` is the last column.
    #[test]
    fn a_failed_harmonic_balance_point_has_no_numbers_and_fails_the_comparison() {
        let good = point(
            Method::HarmonicBalance,
            Complex64::new(0.5, 0.1),
            true,
            Some(true),
        );
        let failed = Point {
            frequency_hz: 20.0,
            ..point(
                Method::HarmonicBalance,
                Complex64::new(f64::NAN, f64::NAN),
                false,
                None,
            )
        };
        let text = csv(&[good, failed], &[]);
        let rows: Vec<&str> = text.lines().collect();
        assert!(rows[0].ends_with(",thd,settled,stable"));
        assert!(rows[1].ends_with(",true,true"), "{}", rows[1]);
        assert_eq!(
            rows[2], "force,harmonic_balance,fx,fx,20,1,,,,false,",
            "the failed row"
        );
        let s = summary(
            Kind::Force,
            Default::default(),
            &[good, failed],
            &[],
            &[],
            &[],
        );
        assert_eq!(s.failed_points.len(), 1);
        assert_eq!(s.failed_points[0].frequency_hz, 20.0);
        assert_eq!(
            s.unsettled_points, 0,
            "a failed HB point is not a stepped-sine one"
        );
        assert!(s.warnings.iter().any(|w| w.contains("did not converge")));
        let dir = tempfile::tempdir().unwrap();
        let golden = dir.path().join("golden.csv");
        let new = dir.path().join("new.csv");
        std::fs::write(
            &golden,
            csv(
                &[
                    good,
                    Point {
                        frequency_hz: 20.0,
                        ..good
                    },
                ],
                &[],
            ),
        )
        .unwrap();
        std::fs::write(&new, &text).unwrap();
        let c = crate::compare::compare(&golden, &new, &Default::default()).unwrap();
        assert_eq!(c.unsettled_count, 1);
        assert!(!c.pass);
        // An unstable solution in the new file is no steady response either.
        let unstable = Point {
            frequency_hz: 20.0,
            stable: Some(false),
            ..good
        };
        std::fs::write(&new, csv(&[good, unstable], &[])).unwrap();
        let c = crate::compare::compare(&golden, &new, &Default::default()).unwrap();
        assert_eq!(c.unsettled_count, 1);
        assert!(!c.pass);
        std::fs::write(
            &new,
            csv(&[good, unstable], &[]).replace(",false\n", ",maybe\n"),
        )
        .unwrap();
        let e = crate::compare::compare(&golden, &new, &Default::default()).unwrap_err();
        assert!(e.to_string().contains("stable `maybe`"), "{e}");
    }

    /// Harmonic balance's unstable periodic solutions are marked on the Bode figure (they
    /// were drawn on the solid curve like any other point), and only those.
    #[test]
    fn bode_figures_mark_unstable_harmonic_balance_points() {
        let pts: Vec<Point> = (0..5)
            .map(|k| Point {
                frequency_hz: 10.0 + k as f64,
                ..point(
                    Method::HarmonicBalance,
                    Complex64::new(1.0 + k as f64, 0.0),
                    true,
                    Some(k != 2 && k != 3),
                )
            })
            .collect();
        let figure = |pts: &[Point]| {
            bode_svgs(Kind::Force, pts, "t")
                .unwrap()
                .into_iter()
                .find(|(n, _)| n == "bode_force_fx.svg")
                .unwrap()
                .1
        };
        let svg = figure(&pts);
        assert_eq!(
            svg.matches("harmonic_balance: unstable (Floquet)").count(),
            2,
            "the legend of the magnitude and phase charts"
        );
        let stable: Vec<Point> = pts
            .iter()
            .map(|p| Point {
                stable: Some(true),
                ..*p
            })
            .collect();
        assert!(!figure(&stable).contains("unstable"));
        // The crosses are black and take no palette slot: the curves keep their colours
        // (as markers they took the next colour, and every later curve changed colour).
        let strokes = |svg: &str| -> std::collections::BTreeSet<String> {
            svg.split("stroke=\"")
                .skip(1)
                .filter_map(|t| t.split('"').next())
                .map(str::to_string)
                .collect()
        };
        let (with, without) = (strokes(&svg), strokes(&figure(&stable)));
        let added: Vec<&String> = with.difference(&without).collect();
        assert!(
            added.iter().all(|c| c.eq_ignore_ascii_case("#000000")),
            "{added:?}"
        );
        assert_eq!(svg.matches("<circle").count(), 0, "crosses, not circles");
    }

    /// Pins a review finding: a stepped sine's points that did not settle (their last
    /// estimate, `settled = false` in the CSV) were drawn as any other point. The figures
    /// mark them, and say so in the legend.
    #[test]
    fn points_that_did_not_settle_are_marked() {
        let pts: Vec<Point> = (0..4)
            .map(|k| Point {
                frequency_hz: 10.0 + k as f64,
                ..point(Method::TimeDomain, Complex64::new(1.0, 0.0), k != 1, None)
            })
            .collect();
        let [mag, _] = overview(Kind::Force, &pts, "t", &[(0, 0)], &[], |j, o| {
            format!("{j}{o}")
        });
        let crosses: Vec<&Series> = mag
            .series
            .iter()
            .filter(|s| s.style == Style::Crosses)
            .collect();
        assert_eq!(crosses.len(), 2, "the marks and their key: {crosses:?}");
        assert_eq!(crosses[0].points, [(11.0, 0.0)]);
        assert_eq!(crosses[1].label, UNSETTLED);
        let svg = bode_svgs(Kind::Force, &pts, "t")
            .unwrap()
            .into_iter()
            .find(|(n, _)| n == "bode_force_fx.svg")
            .unwrap()
            .1;
        assert_eq!(
            svg.matches(UNSETTLED).count(),
            2,
            "magnitude and phase legends"
        );
        let settled: Vec<Point> = pts
            .iter()
            .map(|p| Point {
                settled: true,
                ..*p
            })
            .collect();
        let [mag, _] = overview(Kind::Force, &settled, "t", &[(0, 0)], &[], |j, o| {
            format!("{j}{o}")
        });
        assert!(mag.series.iter().all(|s| s.style != Style::Crosses));
    }

    /// Pins a review finding: the overview (bode_force.svg, and bode_force.png, the image
    /// run.mcap's `/transmissibility/bode` and run.rrd show) drew the first method only, so a
    /// run's time-domain points were in no image a viewer shows. Each pair now has every
    /// method, in the pair's colour, a style per method.
    #[test]
    fn the_overview_draws_every_method_in_its_pairs_colour() {
        let mut pts = Vec::new();
        for (input, v) in [(0, 1.0), (2, 2.0)] {
            for (method, scale) in [(Method::Linear, 1.0), (Method::TimeDomain, 1.01)] {
                for k in 0..4 {
                    pts.push(Point {
                        input,
                        output: input,
                        frequency_hz: 10.0 + k as f64,
                        ..point(method, Complex64::new(v * scale, 0.0), true, None)
                    });
                }
            }
        }
        let [mag, ph] = overview(Kind::Force, &pts, "t", &[(0, 0), (2, 2)], &[], |j, o| {
            format!("{j}{o}")
        });
        let got: Vec<(String, Style, Colour, usize)> = mag
            .series
            .iter()
            .map(|s| (s.label.clone(), s.style, s.colour, s.points.len()))
            .collect();
        // The curves unlabelled in their pair's colour, a style per method; the legend a key:
        // a line per pair in its colour, a grey entry per method in its style.
        assert_eq!(
            got,
            [
                ("00".to_string(), Style::Solid, Colour::Slot(0), 0),
                (String::new(), Style::Solid, Colour::Slot(0), 4),
                (String::new(), Style::Markers, Colour::Slot(0), 4),
                ("22".to_string(), Style::Solid, Colour::Slot(1), 0),
                (String::new(), Style::Solid, Colour::Slot(1), 4),
                (String::new(), Style::Markers, Colour::Slot(1), 4),
                ("linear".to_string(), Style::Solid, Colour::Grey, 0),
                ("time_domain".to_string(), Style::Markers, Colour::Grey, 0),
            ]
        );
        assert_eq!(ph.series.len(), 8);
        // The values: the time-domain curve of fz is 20·log10(2.02) dB.
        assert!((mag.series[5].points[0].1 - 20.0 * 2.02f64.log10()).abs() < 1e-12);
        let svg = bode_svgs(Kind::Force, &pts, "t")
            .unwrap()
            .into_iter()
            .find(|(n, _)| n == "bode_force.svg")
            .unwrap()
            .1;
        for label in ["fx → fx", "fz → fz", "linear", "time_domain"] {
            assert!(svg.contains(label), "{label}");
        }
        // One method: the curves are labelled with their pairs, no key.
        let linear: Vec<Point> = pts
            .iter()
            .filter(|p| p.method == Method::Linear)
            .copied()
            .collect();
        let [mag, _] = overview(Kind::Force, &linear, "t", &[(0, 0)], &[], |j, o| {
            format!("{j}{o}")
        });
        assert_eq!(mag.series.len(), 1);
        assert_eq!(mag.series[0].label, "00");
        // A structural zero (below 1e-12 of its column's peak, written as 0) is not drawn.
        let mut with_zero = linear.clone();
        with_zero.push(Point {
            output: 1,
            value: Complex64::new(1e-15, 0.0),
            ..linear[0]
        });
        let [mag, _] = overview(Kind::Force, &with_zero, "t", &[(0, 1)], &[], |j, o| {
            format!("{j}{o}")
        });
        assert!(
            mag.series.iter().all(|s| s.points.is_empty()),
            "{:?}",
            mag.series
        );
        // A failed point (no value) is left out, not drawn at 1e-300.
        pts[0].value = Complex64::new(f64::NAN, f64::NAN);
        let [mag, _] = overview(Kind::Force, &pts, "t", &[(0, 0)], &[], |j, o| {
            format!("{j}{o}")
        });
        assert_eq!(mag.series[1].points.len(), 3);
    }
}
