//! Outputs of the CMG run inside `mvis run`: `cmg_spectra.csv`, the transmitted-spectrum
//! plot, and the `cmg_run` block of `summary.json`.

use std::fmt::Write as _;
use std::path::Path;

use mvis_analysis::cmg_run::CmgRunResult;
use serde::Serialize;

use crate::plot::{Chart, Series, render_svg};
use crate::{ReportError, write_atomic};

/// One line of the attenuation table.
#[derive(Clone, Debug, Serialize)]
pub struct LineJson {
    /// \[Hz\].
    pub frequency_hz: f64,
    /// radial_force | axial_force | radial_torque.
    pub kind: &'static str,
    /// static_imbalance | dynamic_imbalance | harmonic | sine_*.
    pub source: &'static str,
    /// Disturbance amplitude [N or N·m].
    pub disturbance_amplitude: f64,
    /// Transmitted force at the base \[N\].
    pub transmitted_force_n: f64,
    /// Rigid-mount force \[N\].
    pub rigid_force_n: f64,
    /// \[dB\] (negative: attenuation).
    pub force_attenuation_db: Option<f64>,
    /// Transmitted moment about the base origin [N·m].
    pub transmitted_moment_n_m: f64,
    /// Rigid-mount moment [N·m].
    pub rigid_moment_n_m: f64,
    /// \[dB\].
    pub moment_attenuation_db: Option<f64>,
}

/// One band.
#[derive(Clone, Debug, Serialize)]
pub struct BandJson {
    /// [low, high] \[Hz\].
    pub band_hz: [f64; 2],
    /// Transmitted force RMS \[N\].
    pub force_rms_n: f64,
    /// Transmitted moment RMS [N·m].
    pub moment_rms_n_m: f64,
    /// Payload acceleration RMS [m/s²].
    pub acceleration_rms_m_s2: f64,
}

/// The `cmg_run` block.
#[derive(Clone, Debug, Serialize)]
pub struct CmgRunJson {
    /// Simulation step \[s\].
    pub dt_s: f64,
    /// Steps.
    pub steps: u64,
    /// Analysed from \[s\].
    pub settle_s: f64,
    /// Spectrum resolution \[Hz\].
    pub frequency_resolution_hz: f64,
    /// Lines.
    pub lines: Vec<LineJson>,
    /// Bands.
    pub bands: Vec<BandJson>,
    /// Peak orifice Reynolds number (fluid struts).
    pub peak_orifice_reynolds: f64,
    /// Peak c − 1: how far the entrance effect moved the orifice resistance.
    pub peak_resistance_factor_minus_one: f64,
    /// Peak fluid-strut stroke as a fraction of its chamber length.
    pub peak_stroke_fraction: f64,
    /// `micro-vibration (linear regime)` when c − 1 < 1 %, else `nonlinear (entrance effect matters)`.
    pub regime: &'static str,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Builds the block.
pub fn cmg_json(r: &CmgRunResult) -> CmgRunJson {
    CmgRunJson {
        dt_s: r.dt_s,
        steps: r.steps,
        settle_s: r.settle_s,
        frequency_resolution_hz: r.frequencies_hz.get(1).copied().unwrap_or(0.0),
        lines: r
            .lines
            .iter()
            .map(|l| LineJson {
                frequency_hz: l.line.frequency_hz,
                kind: l.line.kind.as_str(),
                source: l.line.source,
                disturbance_amplitude: l.line.amplitude,
                transmitted_force_n: l.transmitted_force_n,
                rigid_force_n: l.rigid_force_n,
                force_attenuation_db: finite(l.force_attenuation_db),
                transmitted_moment_n_m: l.transmitted_moment_n_m,
                rigid_moment_n_m: l.rigid_moment_n_m,
                moment_attenuation_db: finite(l.moment_attenuation_db),
            })
            .collect(),
        bands: r
            .bands
            .iter()
            .map(|b| BandJson {
                band_hz: b.band_hz,
                force_rms_n: b.force_n,
                moment_rms_n_m: b.moment_n_m,
                acceleration_rms_m_s2: b.acceleration_m_s2,
            })
            .collect(),
        peak_orifice_reynolds: r.peak_reynolds,
        peak_resistance_factor_minus_one: r.peak_resistance_factor_minus_one,
        peak_stroke_fraction: r.peak_stroke_fraction,
        regime: if r.peak_resistance_factor_minus_one < 0.01 {
            "micro-vibration (linear regime)"
        } else {
            "nonlinear (entrance effect matters)"
        },
    }
}

/// Writes `cmg_spectra.csv` and `cmg_spectrum.svg`.
pub fn write_cmg(dir: &Path, r: &CmgRunResult, title: &str) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut csv = String::from(
        "frequency_hz,fx_n,fy_n,fz_n,mx_n_m,my_n_m,mz_n_m,rigid_fx_n,rigid_fy_n,rigid_fz_n,rigid_mx_n_m,rigid_my_n_m,rigid_mz_n_m,ax_m_s2,ay_m_s2,az_m_s2\n",
    );
    for (k, f) in r.frequencies_hz.iter().enumerate() {
        let _ = write!(csv, "{f}");
        for s in r.transmitted.iter().chain(&r.rigid).chain(&r.acceleration) {
            let _ = write!(csv, ",{}", s.get(k).copied().unwrap_or(0.0));
        }
        csv.push('\n');
    }
    write_atomic(&dir.join("cmg_spectra.csv"), csv.as_bytes())?;
    let f_max = r
        .lines
        .iter()
        .map(|l| l.line.frequency_hz)
        .fold(0.0, f64::max)
        .max(50.0)
        * 1.3;
    let mag = |chans: &[Vec<f64>]| -> Vec<(f64, f64)> {
        (1..r.frequencies_hz.len())
            .filter(|&k| r.frequencies_hz[k] <= f_max)
            .map(|k| {
                (
                    r.frequencies_hz[k],
                    chans.iter().map(|c| c[k].powi(2)).sum::<f64>().sqrt(),
                )
            })
            .collect()
    };
    let mut force = Chart::new(
        format!("{title}: force at the base"),
        "frequency [Hz]",
        "|F| [N]",
        vec![
            Series::solid("rigid mount", mag(&r.rigid[0..3])),
            Series::solid("isolated", mag(&r.transmitted[0..3])),
        ],
    );
    force.log_y = true;
    let mut moment = Chart::new(
        format!("{title}: moment at the base origin"),
        "frequency [Hz]",
        "|M| [N·m]",
        vec![
            Series::solid("rigid mount", mag(&r.rigid[3..6])),
            Series::solid("isolated", mag(&r.transmitted[3..6])),
        ],
    );
    moment.log_y = true;
    let mut acc = Chart::new(
        format!("{title}: payload acceleration"),
        "frequency [Hz]",
        "|a| [m/s²]",
        vec![Series::solid("payload COM", mag(&r.acceleration))],
    );
    acc.log_y = true;
    write_atomic(
        &dir.join("cmg_spectrum.svg"),
        render_svg(&[force, moment, acc], 1000, 380)?.as_bytes(),
    )?;
    Ok(())
}
