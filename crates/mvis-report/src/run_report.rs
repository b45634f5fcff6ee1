//! Outputs of the CMG run inside `mvis run`: `cmg_spectra.csv`, the transmitted-spectrum
//! plot, and the `cmg_run` block of `summary.json`.
//!
//! Line amplitudes are vector amplitudes (the semi-major axis of the ellipse the line's
//! vector traces: a rotating force of magnitude A reads A), the same convention as
//! `mvis disturbance`.

use std::fmt::Write as _;
use std::path::Path;

use mvis_analysis::cmg_run::{CmgRunResult, LineMethod};
use mvis_analysis::run_plan::RunPlan;
use serde::Serialize;

use crate::plot::{Chart, Series, render_svg};
use crate::{ReportError, write_atomic};

/// One line of the attenuation table.
#[derive(Clone, Debug, Serialize)]
pub struct LineJson {
    /// \[Hz\].
    pub frequency_hz: f64,
    /// radial_force | axial_force | radial_torque, joined by `+` when lines share the
    /// frequency.
    pub kind: String,
    /// static_imbalance | dynamic_imbalance | harmonic | sine_force | sine_torque (joined
    /// by `+`).
    pub source: String,
    /// Disturbance amplitude (vector amplitude) [N or N·m].
    pub disturbance_amplitude: f64,
    /// Transmitted force at the base, vector amplitude \[N\].
    pub transmitted_force_n: f64,
    /// Rigid-mount force \[N\] (`null` for a torque-only line: the rigid mount carries no
    /// force there).
    pub rigid_force_n: Option<f64>,
    /// \[dB\] (negative: attenuation), for lines that carry a force.
    pub force_attenuation_db: Option<f64>,
    /// Transmitted moment about the base origin, vector amplitude [N·m].
    pub transmitted_moment_n_m: f64,
    /// Rigid-mount moment [N·m] (`null` where the rigid mount carries none).
    pub rigid_moment_n_m: Option<f64>,
    /// \[dB\], for lines that carry a moment about the base origin.
    pub moment_attenuation_db: Option<f64>,
    /// Payload COM acceleration, vector amplitude [m/s²].
    pub acceleration_m_s2: f64,
    /// The integrator's predicted error on this line at the run's dt \[dB\] (the larger of
    /// force and moment).
    pub predicted_integrator_error_db: Option<f64>,
}

/// One band.
#[derive(Clone, Debug, Serialize)]
pub struct BandJson {
    /// [low, high) \[Hz\].
    pub band_hz: [f64; 2],
    /// Transmitted force RMS \[N\].
    pub force_rms_n: f64,
    /// Transmitted moment RMS [N·m].
    pub moment_rms_n_m: f64,
    /// Payload acceleration RMS [m/s²].
    pub acceleration_rms_m_s2: f64,
    /// Rigid-mount force RMS \[N\].
    pub rigid_force_rms_n: f64,
    /// Rigid-mount moment RMS [N·m].
    pub rigid_moment_rms_n_m: f64,
    /// 20·log10(force RMS / rigid force RMS) \[dB\] (`null` where the rigid mount carries
    /// less than 1e-4 of its largest band).
    pub force_attenuation_db: Option<f64>,
    /// 20·log10(moment RMS / rigid moment RMS) \[dB\] (`null` likewise).
    pub moment_attenuation_db: Option<f64>,
    /// Lines counted in the band (each line once, in the band holding its frequency).
    pub lines: usize,
}

/// The mean wrench at the base over the analysed record.
#[derive(Clone, Debug, Serialize)]
pub struct QuasiStaticJson {
    /// Transmitted force \[N\].
    pub force_n: [f64; 3],
    /// Transmitted moment about the base origin [N·m].
    pub moment_n_m: [f64; 3],
    /// Rigid-mount force \[N\].
    pub rigid_force_n: [f64; 3],
    /// Rigid-mount moment [N·m] (the gimbal output torque −ḣ on a fixed base).
    pub rigid_moment_n_m: [f64; 3],
}

/// The `cmg_run` block.
#[derive(Clone, Debug, Serialize)]
pub struct CmgRunJson {
    /// Simulation step \[s\].
    pub dt_s: f64,
    /// Why this step.
    pub dt_rule: String,
    /// Steps.
    pub steps: u64,
    /// Analysed from \[s\].
    pub settle_s: f64,
    /// Sample step of the analysed record \[s\].
    pub sample_dt_s: f64,
    /// The disturbance seed in effect (with a `--seed` override).
    pub seed: Option<u64>,
    /// `least_squares` (every expected line fitted over the whole post-settle record, mean
    /// and trend removed) or `none` (with `line_table_note`).
    pub line_method: &'static str,
    /// Why there is no line table, if there is none.
    pub line_table_note: Option<String>,
    /// Record length of the line fit \[s\].
    pub line_record_s: Option<f64>,
    /// Line resolution 1/record \[Hz\]: lines closer than this are not separable.
    pub line_resolution_hz: Option<f64>,
    /// Spectrum resolution (Welch bin spacing) \[Hz\]; kept under this key for scripts.
    pub frequency_resolution_hz: f64,
    /// `welch` (flat-top window, half-overlapping linearly detrended segments).
    pub spectrum_method: &'static str,
    /// Welch segment length \[samples\].
    pub spectrum_segment_samples: usize,
    /// Welch segments averaged.
    pub spectrum_segments: usize,
    /// The largest predicted integrator error over the lines \[dB\].
    pub predicted_max_line_error_db: Option<f64>,
    /// Lines.
    pub lines: Vec<LineJson>,
    /// Bands.
    pub bands: Vec<BandJson>,
    /// The mean wrench.
    pub quasi_static: QuasiStaticJson,
    /// Peak orifice Reynolds number after settle_s (the steady regime; fluid struts).
    pub peak_orifice_reynolds: f64,
    /// Peak c − 1 after settle_s: how far the entrance effect moved the orifice resistance.
    pub peak_resistance_factor_minus_one: f64,
    /// Peak fluid-strut stroke after settle_s, as a fraction of its chamber length.
    pub peak_stroke_fraction: f64,
    /// Peak Reynolds number of the start-up transient (before settle_s).
    pub transient_peak_orifice_reynolds: f64,
    /// Peak c − 1 of the start-up transient.
    pub transient_peak_resistance_factor_minus_one: f64,
    /// When the transient peak occurred \[s\].
    pub transient_peak_time_s: f64,
    /// `micro-vibration (linear regime)` when the steady c − 1 < 1 %, else
    /// `nonlinear (entrance effect matters)`.
    pub regime: &'static str,
    /// The waterfalls of a speed ramp (`base_force`, `payload_acceleration`): window,
    /// overlap, amplitude correction and files. Absent at constant speed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waterfall: Option<crate::waterfall_report::WaterfallJson>,
    /// Why a speed ramp has no waterfall, if it has none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waterfall_note: Option<String>,
    /// The sensor points (`[[sensor]]`): what reaches each, against the rigid mount.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sensors: Vec<SensorJson>,
}

/// A sensor's levels: vector amplitudes for a line, RMS over the three axes for a band;
/// world axes (the base's at rest). The attenuations are 20·log10(isolated / rigid) \[dB\],
/// null where the rigid mount does not move (a fixed base) or carries less than 1e-4 of its
/// largest band.
#[derive(Clone, Debug, Serialize)]
pub struct SensorLevelsJson {
    /// Linear acceleration at the point [m/s²].
    pub acceleration_m_s2: f64,
    /// On the rigid mount [m/s²].
    pub rigid_acceleration_m_s2: f64,
    /// \[dB\].
    pub acceleration_attenuation_db: Option<f64>,
    /// Angular rate of the body [rad/s].
    pub angular_rate_rad_s: f64,
    /// On the rigid mount [rad/s].
    pub rigid_angular_rate_rad_s: f64,
    /// \[dB\].
    pub angular_rate_attenuation_db: Option<f64>,
    /// Jitter, the body's angular displacement \[µrad\].
    pub jitter_urad: f64,
    /// On the rigid mount \[µrad\].
    pub rigid_jitter_urad: f64,
    /// \[dB\].
    pub jitter_attenuation_db: Option<f64>,
}

/// One line at a sensor.
#[derive(Clone, Debug, Serialize)]
pub struct SensorLineJson {
    /// \[Hz\].
    pub frequency_hz: f64,
    /// Vector amplitudes.
    #[serde(flatten)]
    pub levels: SensorLevelsJson,
}

/// One band at a sensor.
#[derive(Clone, Debug, Serialize)]
pub struct SensorBandJson {
    /// [low, high) \[Hz\].
    pub band_hz: [f64; 2],
    /// RMS levels.
    #[serde(flatten)]
    pub levels: SensorLevelsJson,
}

/// One sensor point in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct SensorJson {
    /// Its name.
    pub name: String,
    /// payload | base.
    pub body: &'static str,
    /// In that body's frame \[m\].
    pub point_m: [f64; 3],
    /// Whether the rigid-mount reference moves (false on a fixed base: there is no
    /// attenuation to give).
    pub rigid_mount_moves: bool,
    /// Per line of the line table.
    pub lines: Vec<SensorLineJson>,
    /// Per RMS band.
    pub bands: Vec<SensorBandJson>,
}

fn sensor_levels(
    l: &mvis_analysis::cmg_run::SensorLevels,
    floor: &mvis_analysis::cmg_run::SensorLevels,
) -> SensorLevelsJson {
    let att = |a: f64, b: f64, floor: f64| (b > floor).then(|| db(a, b)).flatten();
    SensorLevelsJson {
        acceleration_m_s2: l.acceleration_m_s2,
        rigid_acceleration_m_s2: l.rigid_acceleration_m_s2,
        acceleration_attenuation_db: att(
            l.acceleration_m_s2,
            l.rigid_acceleration_m_s2,
            floor.rigid_acceleration_m_s2,
        ),
        angular_rate_rad_s: l.angular_rate_rad_s,
        rigid_angular_rate_rad_s: l.rigid_angular_rate_rad_s,
        angular_rate_attenuation_db: att(
            l.angular_rate_rad_s,
            l.rigid_angular_rate_rad_s,
            floor.rigid_angular_rate_rad_s,
        ),
        jitter_urad: l.jitter_rad * 1e6,
        rigid_jitter_urad: l.rigid_jitter_rad * 1e6,
        jitter_attenuation_db: att(l.jitter_rad, l.rigid_jitter_rad, floor.rigid_jitter_rad),
    }
}

/// The `sensors` block: attenuations against 1e-4 of the rigid mount's largest band (or
/// line) of each quantity, as for the wrench.
pub fn sensors_json(r: &CmgRunResult) -> Vec<SensorJson> {
    use mvis_analysis::cmg_run::SensorLevels;
    r.sensors
        .iter()
        .map(|s| {
            let floor_of = |v: &mut dyn Iterator<Item = &SensorLevels>| {
                v.fold(SensorLevels::default(), |f, l| SensorLevels {
                    rigid_acceleration_m_s2: f
                        .rigid_acceleration_m_s2
                        .max(1e-4 * l.rigid_acceleration_m_s2),
                    rigid_angular_rate_rad_s: f
                        .rigid_angular_rate_rad_s
                        .max(1e-4 * l.rigid_angular_rate_rad_s),
                    rigid_jitter_rad: f.rigid_jitter_rad.max(1e-4 * l.rigid_jitter_rad),
                    ..f
                })
            };
            let line_floor = floor_of(&mut s.lines.iter().map(|(_, l)| l));
            let band_floor = floor_of(&mut s.bands.iter().map(|(_, l)| l));
            SensorJson {
                name: s.sensor.name.clone(),
                body: s.sensor.body.as_str(),
                point_m: s.sensor.point_m.into(),
                rigid_mount_moves: s.rigid_moves,
                lines: s
                    .lines
                    .iter()
                    .map(|(f, l)| SensorLineJson {
                        frequency_hz: *f,
                        levels: sensor_levels(l, &line_floor),
                    })
                    .collect(),
                bands: s
                    .bands
                    .iter()
                    .map(|(b, l)| SensorBandJson {
                        band_hz: *b,
                        levels: sensor_levels(l, &band_floor),
                    })
                    .collect(),
            }
        })
        .collect()
}

/// The `sensors.csv` header for `sensors`: per sensor its Welch amplitude spectra (flat-top
/// window, per axis: a line reads its amplitude on that axis), isolated then on the rigid
/// mount: `<name>_ax_m_s2 … <name>_wz_rad_s … <name>_jitter_z_urad`, then `rigid_<name>_…`.
/// Rows run up to 1.3× the top line or the top RMS band's upper edge, whichever is higher.
pub fn sensors_header(sensors: &[mvis_hexapod::Sensor]) -> String {
    let mut h = String::from("frequency_hz");
    for s in sensors {
        for prefix in ["", "rigid_"] {
            for a in [
                "ax_m_s2",
                "ay_m_s2",
                "az_m_s2",
                "wx_rad_s",
                "wy_rad_s",
                "wz_rad_s",
                "jitter_x_urad",
                "jitter_y_urad",
                "jitter_z_urad",
            ] {
                let _ = write!(h, ",{prefix}{}_{a}", s.name);
            }
        }
    }
    h
}

/// Writes `sensors.csv` and `sensors.svg` (nothing without sensors).
pub fn write_sensors(
    dir: &Path,
    r: &CmgRunResult,
    f_max_hz: f64,
    title: &str,
) -> Result<(), ReportError> {
    if r.sensors.is_empty() {
        return Ok(());
    }
    let sensors: Vec<mvis_hexapod::Sensor> = r.sensors.iter().map(|s| s.sensor.clone()).collect();
    let s = &r.spectrum;
    let first = mvis_analysis::cmg_run::sensor_channel(0);
    let last = mvis_analysis::cmg_run::sensor_channel(sensors.len());
    if s.amplitude.len() < last {
        return Err(ReportError::Csv {
            path: dir.join("sensors.csv"),
            line: 1,
            reason: format!(
                "the run has {} spectra, not the {last} its sensors need: not written",
                s.amplitude.len()
            ),
        });
    }
    let mut csv = sensors_header(&sensors);
    csv.push('\n');
    // Up to the plots' top (1.3× the top line) or the top RMS band's edge, whichever is
    // higher: the whole Welch range is Nyquist of the sample rate, tens of MB per sensor.
    let f_csv_hz = r
        .bands
        .iter()
        .map(|b| b.band_hz[1])
        .fold(f_max_hz, f64::max);
    for (k, f) in s
        .frequencies_hz
        .iter()
        .enumerate()
        .take_while(|(_, f)| **f <= f_csv_hz)
    {
        let _ = write!(csv, "{f}");
        for ch in first..last {
            // Jitter channels (the last three of each nine) in µrad.
            let scale = if (ch - first) % 9 >= 6 { 1e6 } else { 1.0 };
            let _ = write!(
                csv,
                ",{}",
                s.amplitude[ch].get(k).copied().unwrap_or(f64::NAN) * scale
            );
        }
        csv.push('\n');
    }
    write_atomic(&dir.join("sensors.csv"), csv.as_bytes())?;
    let mag = |chans: std::ops::Range<usize>, scale: f64| -> Vec<(f64, f64)> {
        (1..s.frequencies_hz.len())
            .filter(|&k| s.frequencies_hz[k] <= f_max_hz)
            .map(|k| {
                let v: f64 = chans
                    .clone()
                    .map(|c| s.amplitude[c][k].powi(2))
                    .sum::<f64>()
                    .sqrt();
                (s.frequencies_hz[k], v * scale)
            })
            .filter(|p| p.1 > 0.0)
            .collect()
    };
    let mut charts = Vec::new();
    for (k, sr) in r.sensors.iter().enumerate() {
        let c = mvis_analysis::cmg_run::sensor_channel(k);
        for (what, unit, off, scale) in [
            ("acceleration", "|a| [m/s²]", 0, 1.0),
            ("angular rate", "|ω| [rad/s]", 3, 1.0),
            ("jitter", "|θ| [µrad]", 6, 1e6),
        ] {
            let mut series = Vec::new();
            if sr.rigid_moves {
                series.push(Series::solid(
                    "rigid mount",
                    mag(c + 9 + off..c + 12 + off, scale),
                ));
            }
            series.push(Series::solid("isolated", mag(c + off..c + off + 3, scale)));
            let mut chart = Chart::new(
                format!(
                    "{title}: sensor {} ({}) {what}",
                    sr.sensor.name,
                    sr.sensor.body.as_str()
                ),
                "frequency [Hz]",
                unit,
                series,
            );
            chart.log_y = true;
            charts.push(chart);
        }
    }
    write_atomic(
        &dir.join("sensors.svg"),
        render_svg(&charts, 1000, 300)?.as_bytes(),
    )?;
    Ok(())
}

fn finite(v: Option<f64>) -> Option<f64> {
    v.filter(|x| x.is_finite())
}

fn db(a: f64, b: f64) -> Option<f64> {
    (a > 0.0 && b > 0.0).then(|| 20.0 * (a / b).log10())
}

/// Band attenuation is given only where the rigid mount carries something in the band:
/// above 1e-4 of its largest band (force, moment); elsewhere the ratio compares residue
/// with residue.
fn band_floor(r: &CmgRunResult) -> (f64, f64) {
    let f = r.bands.iter().map(|b| b.rigid_force_n).fold(0.0, f64::max);
    let m = r
        .bands
        .iter()
        .map(|b| b.rigid_moment_n_m)
        .fold(0.0, f64::max);
    (1e-4 * f, 1e-4 * m)
}

/// The regime's name for a steady c − 1.
pub fn regime_name(c_minus_one: f64) -> &'static str {
    if c_minus_one < 0.01 {
        "micro-vibration (linear regime)"
    } else {
        "nonlinear (entrance effect matters)"
    }
}

/// Builds the block.
pub fn cmg_json(r: &CmgRunResult, plan: &RunPlan) -> CmgRunJson {
    let (method, note, rec, res) = match &r.line_method {
        LineMethod::LeastSquares {
            record_s,
            resolution_hz,
            ..
        } => ("least_squares", None, Some(*record_s), Some(*resolution_hz)),
        LineMethod::None { reason } => ("none", Some(reason.clone()), None, None),
    };
    let v3 = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
    CmgRunJson {
        dt_s: r.dt_s,
        dt_rule: plan.dt_rule.clone(),
        steps: r.steps,
        settle_s: r.settle_s,
        sample_dt_s: r.sample_dt_s,
        seed: plan.seed,
        line_method: method,
        line_table_note: note,
        line_record_s: rec,
        line_resolution_hz: res,
        frequency_resolution_hz: r.spectrum.resolution_hz,
        spectrum_method: "welch",
        spectrum_segment_samples: r.spectrum.segment_samples,
        spectrum_segments: r.spectrum.segments,
        predicted_max_line_error_db: plan.max_line_error_db(),
        lines: r
            .lines
            .iter()
            .map(|l| {
                let acc = plan
                    .line_accuracy
                    .iter()
                    .find(|a| (a.frequency_hz - l.frequency_hz).abs() <= 1e-9 * l.frequency_hz);
                LineJson {
                    frequency_hz: l.frequency_hz,
                    kind: l.kind(),
                    source: l.source(),
                    disturbance_amplitude: l.disturbance_amplitude(),
                    transmitted_force_n: l.transmitted_force_n,
                    rigid_force_n: l.carries_force.then_some(l.rigid_force_n),
                    force_attenuation_db: finite(l.force_attenuation_db),
                    transmitted_moment_n_m: l.transmitted_moment_n_m,
                    rigid_moment_n_m: l.carries_moment.then_some(l.rigid_moment_n_m),
                    moment_attenuation_db: finite(l.moment_attenuation_db),
                    acceleration_m_s2: l.acceleration_m_s2,
                    predicted_integrator_error_db: acc.map(|a| a.worst_db()),
                }
            })
            .collect(),
        bands: r
            .bands
            .iter()
            .map(|b| (b, band_floor(r)))
            .map(|(b, (ff, mf))| BandJson {
                band_hz: b.band_hz,
                force_rms_n: b.force_n,
                moment_rms_n_m: b.moment_n_m,
                acceleration_rms_m_s2: b.acceleration_m_s2,
                rigid_force_rms_n: b.rigid_force_n,
                rigid_moment_rms_n_m: b.rigid_moment_n_m,
                force_attenuation_db: (b.rigid_force_n > ff)
                    .then(|| db(b.force_n, b.rigid_force_n))
                    .flatten(),
                moment_attenuation_db: (b.rigid_moment_n_m > mf)
                    .then(|| db(b.moment_n_m, b.rigid_moment_n_m))
                    .flatten(),
                lines: b.lines,
            })
            .collect(),
        quasi_static: QuasiStaticJson {
            force_n: v3(&r.quasi_static.force_n),
            moment_n_m: v3(&r.quasi_static.moment_n_m),
            rigid_force_n: v3(&r.quasi_static.rigid_force_n),
            rigid_moment_n_m: v3(&r.quasi_static.rigid_moment_n_m),
        },
        peak_orifice_reynolds: r.regime.steady_peak_reynolds,
        peak_resistance_factor_minus_one: r.regime.steady_peak_resistance_factor_minus_one,
        peak_stroke_fraction: r.regime.steady_peak_stroke_fraction,
        transient_peak_orifice_reynolds: r.regime.transient_peak_reynolds,
        transient_peak_resistance_factor_minus_one: r
            .regime
            .transient_peak_resistance_factor_minus_one,
        transient_peak_time_s: r.regime.transient_peak_time_s,
        regime: regime_name(r.regime.steady_peak_resistance_factor_minus_one),
        waterfall: crate::waterfall_report::summary(&r.waterfalls),
        waterfall_note: r.waterfall_note.clone(),
        sensors: sensors_json(r),
    }
}

/// The `cmg_spectra.csv` header: Welch amplitude spectra (flat-top window; a line's
/// per-axis amplitude) of the transmitted and rigid-mount wrenches and the payload
/// acceleration.
pub const SPECTRA_HEADER: &str = "frequency_hz,fx_n,fy_n,fz_n,mx_n_m,my_n_m,mz_n_m,rigid_fx_n,rigid_fy_n,rigid_fz_n,rigid_mx_n_m,rigid_my_n_m,rigid_mz_n_m,ax_m_s2,ay_m_s2,az_m_s2";

/// Writes `cmg_spectra.csv` and `cmg_spectrum.svg`.
pub fn write_cmg(
    dir: &Path,
    r: &CmgRunResult,
    plan: &RunPlan,
    title: &str,
) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let s = &r.spectrum;
    let mut csv = String::from(SPECTRA_HEADER);
    csv.push('\n');
    if let Some(ch) = s
        .amplitude
        .iter()
        .find(|c| c.len() != s.frequencies_hz.len())
    {
        return Err(ReportError::Csv {
            path: dir.join("cmg_spectra.csv"),
            line: 1,
            reason: format!(
                "a spectrum has {} values for {} frequencies: not written",
                ch.len(),
                s.frequencies_hz.len()
            ),
        });
    }
    for (k, f) in s.frequencies_hz.iter().enumerate() {
        let _ = write!(csv, "{f}");
        // The wrench and payload channels; the sensors' go to sensors.csv.
        for ch in s.amplitude.iter().take(mvis_analysis::cmg_run::CHANNELS) {
            let _ = write!(csv, ",{}", ch[k]);
        }
        csv.push('\n');
    }
    write_atomic(&dir.join("cmg_spectra.csv"), csv.as_bytes())?;
    // The plot covers 1.3× the top line at the run's top speed.
    let f_max = plan
        .lines_at_top_speed
        .iter()
        .map(|l| l.frequency_hz)
        .fold(0.0, f64::max)
        .max(50.0)
        * 1.3;
    let mag = |chans: std::ops::Range<usize>| -> Vec<(f64, f64)> {
        (1..s.frequencies_hz.len())
            .filter(|&k| s.frequencies_hz[k] <= f_max)
            .map(|k| {
                (
                    s.frequencies_hz[k],
                    chans
                        .clone()
                        .map(|c| s.amplitude[c][k].powi(2))
                        .sum::<f64>()
                        .sqrt(),
                )
            })
            .filter(|p| p.1 > 0.0)
            .collect()
    };
    let lines_marked = |rigid: bool, force: bool| -> Vec<(f64, f64)> {
        r.lines
            .iter()
            .filter_map(|l| {
                let v = match (rigid, force) {
                    (true, true) => l.carries_force.then_some(l.rigid_force_n),
                    (true, false) => l.carries_moment.then_some(l.rigid_moment_n_m),
                    (false, true) => Some(l.transmitted_force_n),
                    (false, false) => Some(l.transmitted_moment_n_m),
                };
                v.filter(|x| *x > 0.0).map(|x| (l.frequency_hz, x))
            })
            .collect()
    };
    let mut force = Chart::new(
        format!("{title}: force at the base"),
        "frequency [Hz]",
        // The curves are the root sum of squares of the axes' amplitude spectra, the markers
        // vector amplitudes (the ellipse's semi-major axis): a rotating vector of amplitude A
        // reads √2·A on the curve. Both said, since a marker below its peak read as an error.
        "√(|Fx|²+|Fy|²+|Fz|²) [N]",
        vec![
            Series::solid("rigid mount (RSS of the axes)", mag(6..9)),
            Series::solid("isolated (RSS of the axes)", mag(0..3)),
            Series::markers(
                "lines, rigid (vector amplitude: √2 below the RSS of a rotating one)",
                lines_marked(true, true),
            ),
            Series::markers(
                "lines, isolated (vector amplitude)",
                lines_marked(false, true),
            ),
        ],
    );
    force.log_y = true;
    let mut moment = Chart::new(
        format!("{title}: moment at the base origin"),
        "frequency [Hz]",
        "√(|Mx|²+|My|²+|Mz|²) [N·m]",
        vec![
            Series::solid("rigid mount (RSS of the axes)", mag(9..12)),
            Series::solid("isolated (RSS of the axes)", mag(3..6)),
            Series::markers(
                "lines, rigid (vector amplitude: √2 below the RSS of a rotating one)",
                lines_marked(true, false),
            ),
            Series::markers(
                "lines, isolated (vector amplitude)",
                lines_marked(false, false),
            ),
        ],
    );
    moment.log_y = true;
    let mut acc = Chart::new(
        format!("{title}: payload acceleration"),
        "frequency [Hz]",
        "√(|ax|²+|ay|²+|az|²) [m/s²]",
        vec![Series::solid("payload COM (RSS of the axes)", mag(12..15))],
    );
    acc.log_y = true;
    write_atomic(
        &dir.join("cmg_spectrum.svg"),
        render_svg(&[force, moment, acc], 1000, 380)?.as_bytes(),
    )?;
    write_sensors(dir, r, f_max, title)?;
    Ok(())
}
