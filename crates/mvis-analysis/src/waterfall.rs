//! Waterfalls: short-time amplitude spectra of a vector channel (a force, a torque, an
//! acceleration) along a run whose rotor speed changes, each spectrum tagged with the speed at
//! its centre, as micro-vibration test reports show a wheel's run-up.
//!
//! Method (stated in every summary that carries a waterfall, [`Waterfall::method`]):
//! - segments of `segment_s` with a flat-top window ([`crate::spectrum::flat_top_window`],
//!   the same as the whole-record spectra), overlapping by `overlap` (default 75 %); each
//!   segment's mean removed;
//! - per bin the complex one-sided amplitude of each axis, 2·X_k/Σw (the window's coherent
//!   gain corrected, so a line's amplitude reads within 0.1 % wherever it falls between
//!   bins); the bin's amplitude is the vector amplitude of the three axes, the semi-major axis
//!   of the ellipse they trace ([`crate::lines::vector_amplitude`]): a rotating force of
//!   magnitude A reads A, the convention of the line tables;
//! - the segment length, unless given, keeps the top line from moving more than one bin
//!   within a segment, T = 1/√(h_top·ḟ_s,max) (a bin 1/T), at most an eighth of the record
//!   and at least 1/256 of it (a near-step ramp); a constant speed takes the eighth.
//!
//! Limitations: a line moves by up to one bin within a segment during a ramp, so the peak of
//! a ramping line reads somewhat low (the energy spreads over the bins it crosses); the
//! constant-speed stretches read exactly. Lines closer than the flat-top's main lobe
//! (±2.5 bins) merge.

use num_complex::Complex64;
use rustfft::FftPlanner;

use crate::lines::vector_amplitude;
use crate::spectrum::flat_top_window;

/// Segmenting of a waterfall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaterfallSettings {
    /// Segment length \[s\].
    pub segment_s: f64,
    /// Overlap of successive segments, in [0, 0.95].
    pub overlap: f64,
    /// Highest frequency kept \[Hz\].
    pub max_frequency_hz: f64,
}

/// The default overlap of successive segments.
pub const DEFAULT_OVERLAP: f64 = 0.75;

impl WaterfallSettings {
    /// The default settings for a record of `duration_s` whose top line (harmonic
    /// `top_harmonic`) reaches `top_line_hz`, and whose spin frequency changes at most at
    /// `max_spin_rate_change_hz_per_s`.
    pub fn for_run(
        duration_s: f64,
        top_harmonic: f64,
        top_line_hz: f64,
        max_spin_rate_change_hz_per_s: f64,
    ) -> Self {
        let eighth = duration_s / 8.0;
        let sweep = top_harmonic.abs() * max_spin_rate_change_hz_per_s.abs();
        // A near-step ramp would ask for a vanishing segment: never below 1/256 of the
        // record (the constant stretches around a step still read correctly).
        let segment_s = if sweep > 0.0 {
            (1.0 / sweep.sqrt()).min(eighth).max(duration_s / 256.0)
        } else {
            eighth
        };
        Self {
            segment_s,
            overlap: DEFAULT_OVERLAP,
            max_frequency_hz: 1.3 * top_line_hz.max(10.0),
        }
    }
}

/// One waterfall.
#[derive(Clone, Debug, PartialEq)]
pub struct Waterfall {
    /// Channel name (`force`, `torque`, `base_force`, `payload_acceleration`).
    pub channel: String,
    /// Unit of the amplitudes.
    pub unit: &'static str,
    /// Segment centres \[s\].
    pub times_s: Vec<f64>,
    /// Rotor speed at each segment's centre \[rpm\].
    pub speeds_rpm: Vec<f64>,
    /// Bin frequencies \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// Vector amplitude `amplitude[segment][bin]` \[unit\].
    pub amplitude: Vec<Vec<f64>>,
    /// The settings used.
    pub settings: WaterfallSettings,
    /// Bin width \[Hz\].
    pub bin_hz: f64,
}

impl Waterfall {
    /// How the waterfall was computed, for the summary.
    pub fn method(&self) -> String {
        format!(
            "short-time spectra: {:.4} s segments ({} Hz bins), flat-top window, {:.0} % overlap, mean removed per segment; amplitude 2·|X_k|/Σw per axis (coherent gain corrected: a line reads its amplitude within 0.1 % between bins), combined as the vector amplitude (semi-major axis of the ellipse the three axes trace; a rotating vector of magnitude A reads A); speed at each segment's centre",
            self.settings.segment_s,
            format_bin(self.bin_hz),
            100.0 * self.settings.overlap
        )
    }
}

fn format_bin(b: f64) -> String {
    format!("{:.4}", b)
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string()
}

/// Errors of a waterfall.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WaterfallError {
    /// The record is shorter than one segment, or the segment shorter than 8 samples.
    #[error(
        "a waterfall segment of {segment_s:.3e} s is {} samples at {dt_s} s in a record of {samples} samples: it needs at least 8 samples and must fit in the record (lengthen simulation.duration_s or shorten simulation.dt_s)",
        (segment_s / dt_s).round()
    )]
    TooShort {
        /// Samples in the record.
        samples: usize,
        /// Sample step \[s\].
        dt_s: f64,
        /// Segment \[s\].
        segment_s: f64,
    },
    /// A setting is out of range.
    #[error("waterfall: {0}")]
    Settings(String),
}

/// The waterfall of a 3-axis channel sampled at `dt_s` from `t0_s` (`axes[k]` the value at
/// t0 + k·dt), with the speed at time t from `speed_rpm_at`.
pub fn waterfall(
    channel: &str,
    unit: &'static str,
    axes: &[[f64; 3]],
    dt_s: f64,
    t0_s: f64,
    speed_rpm_at: impl Fn(f64) -> f64,
    settings: WaterfallSettings,
) -> Result<Waterfall, WaterfallError> {
    if !(0.0..=0.95).contains(&settings.overlap) {
        return Err(WaterfallError::Settings(format!(
            "overlap {} must be in [0, 0.95]",
            settings.overlap
        )));
    }
    if !(settings.segment_s.is_finite() && settings.segment_s > 0.0 && dt_s > 0.0) {
        return Err(WaterfallError::Settings(format!(
            "segment {} s and sample step {dt_s} s must be positive",
            settings.segment_s
        )));
    }
    let n = (settings.segment_s / dt_s).round() as usize;
    if n < 8 || n > axes.len() {
        return Err(WaterfallError::TooShort {
            samples: axes.len(),
            dt_s,
            segment_s: settings.segment_s,
        });
    }
    let hop = ((1.0 - settings.overlap) * n as f64).round().max(1.0) as usize;
    let w = flat_top_window(n);
    let sum_w: f64 = w.iter().sum();
    let bin_hz = 1.0 / (n as f64 * dt_s);
    let bins = ((settings.max_frequency_hz / bin_hz).floor() as usize + 1).min(n / 2);
    let fft = FftPlanner::new().plan_fft_forward(n);
    let mut buf = vec![Complex64::new(0.0, 0.0); n];
    let (mut times_s, mut speeds_rpm, mut amplitude) = (Vec::new(), Vec::new(), Vec::new());
    let mut start = 0usize;
    while start + n <= axes.len() {
        let seg = &axes[start..start + n];
        let mut per_axis: [Vec<Complex64>; 3] = Default::default();
        for (a, out) in per_axis.iter_mut().enumerate() {
            let mean = seg.iter().map(|v| v[a]).sum::<f64>() / n as f64;
            for ((b, v), wk) in buf.iter_mut().zip(seg).zip(&w) {
                *b = Complex64::new((v[a] - mean) * wk, 0.0);
            }
            fft.process(&mut buf);
            *out = buf[..bins].iter().map(|c| 2.0 * c / sum_w).collect();
        }
        let row: Vec<f64> = (0..bins)
            .map(|k| {
                if k == 0 {
                    0.0
                } else {
                    vector_amplitude(&[per_axis[0][k], per_axis[1][k], per_axis[2][k]])
                }
            })
            .collect();
        let t_mid = t0_s + (start as f64 + 0.5 * (n - 1) as f64) * dt_s;
        times_s.push(t_mid);
        speeds_rpm.push(speed_rpm_at(t_mid));
        amplitude.push(row);
        start += hop;
    }
    Ok(Waterfall {
        channel: channel.into(),
        unit,
        times_s,
        speeds_rpm,
        frequencies_hz: (0..bins).map(|k| k as f64 * bin_hz).collect(),
        amplitude,
        settings,
        bin_hz,
    })
}

/// The rotor speed against time of a CMG run with a speed ramp, and the default settings of
/// its waterfalls over `duration_s`; `None` for a constant speed (no waterfall) or another
/// disturbance.
pub fn ramp_of(
    d: &mvis_model::Disturbance,
    duration_s: f64,
) -> Option<(mvis_cmg::SpinProfile, WaterfallSettings)> {
    let mvis_model::Disturbance::Cmg(model) = d else {
        return None;
    };
    let spin = model.spec.spin.clone();
    let mvis_cmg::SpinProfile::Ramp {
        from_rpm,
        to_rpm,
        duration_s: ramp_s,
        ..
    } = spin
    else {
        return None;
    };
    let lines = crate::campbell::cmg_lines(&model.spec);
    let top_h = lines.iter().copied().fold(1.0, f64::max);
    let top_rpm = crate::campbell::top_speed_rpm(&model.spec);
    let rate = if ramp_s > 0.0 {
        (to_rpm - from_rpm).abs() / 60.0 / ramp_s
    } else {
        0.0
    };
    Some((
        spin,
        WaterfallSettings::for_run(duration_s, top_h, top_h * top_rpm / 60.0, rate),
    ))
}

/// The speed \[rpm\] of a spin profile at t.
pub fn speed_rpm(spin: &mvis_cmg::SpinProfile, t_s: f64) -> f64 {
    spin.at(t_s).1 * 60.0 / std::f64::consts::TAU
}

/// The waterfalls of a disturbance alone: `force` \[N\] and `torque` \[N·m\] at the rotor
/// centre, payload axes, when its speed ramps.
pub fn disturbance_waterfalls(
    d: &mvis_model::Disturbance,
    samples: &[mvis_cmg::DisturbanceSample],
    dt_s: f64,
) -> Option<Result<Vec<Waterfall>, WaterfallError>> {
    let duration_s = samples.len() as f64 * dt_s;
    let (spin, settings) = ramp_of(d, duration_s)?;
    let force: Vec<[f64; 3]> = samples.iter().map(|s| s.force_n.into()).collect();
    let torque: Vec<[f64; 3]> = samples.iter().map(|s| s.torque_n_m.into()).collect();
    let at = |t: f64| speed_rpm(&spin, t);
    Some(
        [("force", "N", force), ("torque", "N·m", torque)]
            .into_iter()
            .map(|(name, unit, x)| waterfall(name, unit, &x, dt_s, 0.0, at, settings))
            .collect(),
    )
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A rotating vector of magnitude 2 at a fixed 50 Hz reads 2 within 0.1 % at its bin, in
    /// every segment, wherever it falls between bins.
    #[test]
    fn a_steady_rotating_vector_reads_its_magnitude() {
        let dt = 1e-3;
        for f in [50.0, 51.3, 52.5] {
            let x: Vec<[f64; 3]> = (0..4000)
                .map(|k| {
                    let t = k as f64 * dt;
                    let p = std::f64::consts::TAU * f * t;
                    [2.0 * p.cos(), 2.0 * p.sin(), 0.0]
                })
                .collect();
            let s = WaterfallSettings {
                segment_s: 0.4,
                overlap: 0.5,
                max_frequency_hz: 200.0,
            };
            let wf = waterfall("force", "N", &x, dt, 0.0, |_| 3000.0, s).unwrap();
            assert_eq!(wf.bin_hz, 2.5);
            assert_eq!(wf.times_s.len(), 19);
            for row in &wf.amplitude {
                let peak = row.iter().copied().fold(0.0, f64::max);
                assert!((peak - 2.0).abs() < 2e-3, "{f} Hz: {peak}");
            }
        }
    }

    #[test]
    fn a_record_shorter_than_a_segment_is_an_error() {
        let x = vec![[0.0; 3]; 100];
        let s = WaterfallSettings {
            segment_s: 1.0,
            overlap: 0.5,
            max_frequency_hz: 10.0,
        };
        assert!(matches!(
            waterfall("force", "N", &x, 1e-3, 0.0, |_| 0.0, s),
            Err(WaterfallError::TooShort { .. })
        ));
    }
}
