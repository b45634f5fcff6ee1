//! `transmissibility.csv` (DESIGN.md §7 contract), its `summary.json` block, and Bode plots.
//!
//! CSV columns, one row per (method, input, output, frequency):
//! `kind,method,input,output,frequency_hz,excitation_amplitude,magnitude,phase_deg,thd`.

use std::fmt::Write as _;
use std::path::Path;

use mvis_analysis::transmissibility::{Kind, Method, PairMetrics, Point};
use serde::Serialize;

use crate::plot::{Chart, Series, render_svg};
use crate::{ReportError, write_atomic};

/// The contract header (DESIGN.md §7), then the columns mvis adds: `settled` (`true`, or
/// `false` for a stepped-sine point that did not settle within `max_windows`).
pub const CSV_HEADER: &str =
    "kind,method,input,output,frequency_hz,excitation_amplitude,magnitude,phase_deg,thd,settled";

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

/// A column's key: method, input, amplitude and frequency (the floats by their bits).
type ColumnKey = (u8, usize, u64, u64);

fn column_key(p: &Point) -> ColumnKey {
    (
        p.method as u8,
        p.input,
        p.excitation_amplitude.to_bits(),
        p.frequency_hz.to_bits(),
    )
}

/// The column peaks: for each (method, input, amplitude, frequency), the largest |T| over
/// the outputs.
fn column_peaks(points: &[Point]) -> std::collections::HashMap<ColumnKey, f64> {
    let mut peak = std::collections::HashMap::new();
    for p in points {
        let e = peak.entry(column_key(p)).or_insert(0.0f64);
        *e = e.max(p.value.norm());
    }
    peak
}

/// The CSV text.
pub fn csv(points: &[Point]) -> String {
    let peak = column_peaks(points);
    let mut out = String::with_capacity(points.len() * 100);
    out.push_str(CSV_HEADER);
    out.push('\n');
    for p in points {
        let axes = p.kind.axes();
        let col = peak[&column_key(p)];
        let zero = p.value.norm() < STRUCTURAL_ZERO * col;
        let (m, ph, thd) = if zero {
            (0.0, 0.0, 0.0)
        } else {
            (p.value.norm(), p.value.arg().to_degrees(), p.thd)
        };
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{}",
            p.kind.as_str(),
            p.method.as_str(),
            axes[p.input],
            axes[p.output],
            p.frequency_hz,
            p.excitation_amplitude,
            m,
            ph,
            thd,
            p.settled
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
    /// Output axis name.
    pub output: &'static str,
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
    /// `refined` (peak, corner and attenuation found on the exact linear FRF) or `grid`
    /// (read off the sweep's frequencies: only as fine as the grid).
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
    /// What the amplitudes are: `displacement` (N, N·m for force; m, rad for motion) or
    /// `acceleration` (m/s², rad/s², motion only).
    pub excitation: &'static str,
    /// Excitation amplitude (the first of `excitation_amplitudes`).
    pub excitation_amplitude: f64,
    /// Every excitation amplitude, ascending.
    pub excitation_amplitudes: Vec<f64>,
    /// Stepped-sine points that did not settle (marked `settled = false` in the CSV).
    pub unsettled_points: usize,
    /// Largest THD of the stepped sine over the pairs whose fundamental is within
    /// `thd_floor_db` of its column's largest (elsewhere THD divides round-off by round-off).
    pub max_thd: f64,
    /// The floor below the column peak under which THD is left out of `max_thd` \[dB\].
    pub thd_floor_db: f64,
    /// The largest predicted integrator error of a stepped-sine point \[dB\].
    pub max_integrator_error_db: Option<f64>,
    /// The fluid struts' regime per nonlinear method and amplitude.
    pub regime: Vec<RegimeJson>,
    /// Warnings (also printed).
    pub warnings: Vec<String>,
    /// Per pair.
    pub pairs: Vec<PairJson>,
}

/// THD is left out of `max_thd` below this floor of the column peak \[dB\].
pub const THD_FLOOR_DB: f64 = 40.0;

/// Builds the block.
pub fn summary(
    kind: Kind,
    excitation: mvis_model::transmissibility::Excitation,
    points: &[Point],
    metrics: &[PairMetrics],
) -> TransmissibilitySummary {
    let axes = kind.axes();
    let mut methods: Vec<Method> = points.iter().map(|p| p.method).collect();
    methods.sort();
    methods.dedup();
    let mut freqs: Vec<u64> = points.iter().map(|p| p.frequency_hz.to_bits()).collect();
    freqs.sort();
    freqs.dedup();
    let peak = column_peaks(points);
    let floor = 10f64.powf(-THD_FLOOR_DB / 20.0);
    let max_thd = points
        .iter()
        .filter(|p| p.value.norm() >= floor * peak[&column_key(p)])
        .map(|p| p.thd)
        .fold(0.0, f64::max);
    let unsettled = points.iter().filter(|p| !p.settled).count();
    let mut warnings = Vec::new();
    if unsettled > 0 {
        warnings.push(format!(
            "{unsettled} stepped-sine points did not settle within max_windows (raise transmissibility.max_windows); they are marked settled = false in transmissibility.csv"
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
    TransmissibilitySummary {
        kind: kind.as_str(),
        methods: methods.iter().map(|m| m.as_str()).collect(),
        frequencies: freqs.len(),
        excitation: excitation.as_str(),
        excitation_amplitude: points
            .iter()
            .map(|p| p.excitation_amplitude)
            .reduce(f64::min)
            .unwrap_or(0.0),
        excitation_amplitudes: {
            let mut a: Vec<f64> = points.iter().map(|p| p.excitation_amplitude).collect();
            a.sort_by(f64::total_cmp);
            a.dedup();
            a
        },
        unsettled_points: unsettled,
        max_thd,
        thd_floor_db: THD_FLOOR_DB,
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
                output: axes[m.output],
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
                resolution: if m.refined { "refined" } else { "grid" },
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
    let mag_series = |c: &[&Point]| {
        c.iter()
            .map(|p| (p.frequency_hz, 20.0 * p.value.norm().max(1e-300).log10()))
            .collect::<Vec<_>>()
    };
    let phase_series = |c: &[&Point]| {
        c.iter()
            .map(|p| (p.frequency_hz, p.value.arg().to_degrees()))
            .collect::<Vec<_>>()
    };
    let style = |m: Method, label: String, pts: Vec<(f64, f64)>| match m {
        Method::Linear => Series::solid(label, pts),
        Method::EquivalentLinear => Series::dashed(label, pts),
        Method::TimeDomain => Series::markers(label, pts),
    };
    let mut out = Vec::new();
    let unit = match kind {
        Kind::Force => "|T_F|",
        Kind::Motion => "|T_X|",
    };
    for &j in &inputs {
        let mut mag = Chart::new(
            format!("{title}: {} {} → {}", kind.as_str(), axes[j], axes[j]),
            "frequency [Hz]",
            format!("{unit} [dB]"),
            Vec::new(),
        );
        let mut ph = Chart::new("phase", "frequency [Hz]", "phase [deg]", Vec::new());
        mag.log_x = true;
        ph.log_x = true;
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
                mag.series.push(style(m, label.clone(), mag_series(&c)));
                ph.series.push(style(m, label, phase_series(&c)));
            }
        }
        out.push((
            format!("bode_{}_{}.svg", kind.as_str(), axes[j]),
            render_svg(&[mag, ph], 1000, 420)?,
        ));
    }
    // Overview: the diagonal pairs of the first method (linear if present).
    if let Some(&m) = methods.first() {
        let mut mag = Chart::new(
            format!(
                "{title}: {} transmissibility, diagonal ({})",
                kind.as_str(),
                m.as_str()
            ),
            "frequency [Hz]",
            format!("{unit} [dB]"),
            Vec::new(),
        );
        mag.log_x = true;
        for &j in &inputs {
            mag.series.push(Series::solid(
                format!("{} → {}", axes[j], axes[j]),
                mag_series(&curve(points, m, amplitudes(points)[0], j, j)),
            ));
        }
        out.push((
            format!("bode_{}.svg", kind.as_str()),
            render_svg(&[mag], 1000, 520)?,
        ));
    }
    Ok(out)
}

/// Writes `transmissibility.csv`, the Bode SVGs and `bode_<kind>.png` (the diagonal
/// overview, for the Rerun recording and reports) into `dir`; returns the PNG bytes.
pub fn write_transmissibility(
    dir: &Path,
    kind: Kind,
    points: &[Point],
    title: &str,
) -> Result<Vec<u8>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    write_atomic(&dir.join("transmissibility.csv"), csv(points).as_bytes())?;
    for (name, svg) in bode_svgs(kind, points, title)? {
        write_atomic(&dir.join(name), svg.as_bytes())?;
    }
    let axes = kind.axes();
    let mut inputs: Vec<usize> = points.iter().map(|p| p.input).collect();
    inputs.sort();
    inputs.dedup();
    let m = points
        .iter()
        .map(|p| p.method)
        .min()
        .unwrap_or(Method::Linear);
    let mut mag = Chart::new(
        format!(
            "{title}: {} transmissibility ({})",
            kind.as_str(),
            m.as_str()
        ),
        "frequency [Hz]",
        "|T| [dB]",
        Vec::new(),
    );
    let mut ph = Chart::new("phase", "frequency [Hz]", "phase [deg]", Vec::new());
    mag.log_x = true;
    ph.log_x = true;
    let a0 = amplitudes(points).first().copied().unwrap_or(0.0);
    for &j in &inputs {
        let c = curve(points, m, a0, j, j);
        mag.series.push(Series::solid(
            format!("{} → {}", axes[j], axes[j]),
            c.iter()
                .map(|p| (p.frequency_hz, 20.0 * p.value.norm().max(1e-300).log10()))
                .collect(),
        ));
        ph.series.push(Series::solid(
            format!("{} → {}", axes[j], axes[j]),
            c.iter()
                .map(|p| (p.frequency_hz, p.value.arg().to_degrees()))
                .collect(),
        ));
    }
    crate::plot::render_png(
        &[mag, ph],
        1000,
        420,
        &dir.join(format!("bode_{}.png", kind.as_str())),
    )
}
