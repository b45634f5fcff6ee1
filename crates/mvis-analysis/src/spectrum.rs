//! Amplitude spectra of sampled signals.
//!
//! One-sided amplitude spectrum with a flat-top window (HFT-style 5-term coefficients), so that
//! a sinusoid's amplitude reads correctly within 0.1 % wherever it falls between bins (at the
//! cost of a wider peak, ±2 bins). Frequencies k/(n·dt).

use std::f64::consts::TAU;

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// The flat-top window's coefficients (Heinzel et al., SFT5F-like "flattop" of MATLAB).
const FLAT_TOP: [f64; 5] = [
    0.215_578_95,
    0.416_631_58,
    0.277_263_158,
    0.083_578_947,
    0.006_947_368,
];

/// The flat-top window of `n` samples (periodic form).
pub fn flat_top_window(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let t = TAU * k as f64 / n as f64;
            FLAT_TOP[0] - FLAT_TOP[1] * t.cos() + FLAT_TOP[2] * (2.0 * t).cos()
                - FLAT_TOP[3] * (3.0 * t).cos()
                + FLAT_TOP[4] * (4.0 * t).cos()
        })
        .collect()
}

/// One-sided amplitude spectrum: (frequencies \[Hz\], amplitudes [signal units]).
pub fn amplitude_spectrum(x: &[f64], dt_s: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    if n < 8 {
        return (Vec::new(), Vec::new());
    }
    let w = flat_top_window(n);
    let gain: f64 = w.iter().sum::<f64>() / n as f64;
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .zip(&w)
        .map(|(v, w)| Complex::new((v - mean) * w, 0.0))
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let df = 1.0 / (n as f64 * dt_s);
    let half = n / 2;
    let f = (0..half).map(|k| k as f64 * df).collect();
    let a = buf[..half]
        .iter()
        .enumerate()
        .map(|(k, c)| {
            if k == 0 {
                mean.abs()
            } else {
                2.0 * c.norm() / (n as f64 * gain)
            }
        })
        .collect();
    (f, a)
}

/// The largest amplitude within ±`bins` bins of `frequency_hz`, with its frequency.
pub fn peak_near(
    freqs: &[f64],
    amps: &[f64],
    frequency_hz: f64,
    bins: usize,
) -> Option<(f64, f64)> {
    if freqs.len() < 2 {
        return None;
    }
    let df = freqs[1] - freqs[0];
    let k0 = (frequency_hz / df).round() as isize;
    let lo = (k0 - bins as isize).max(0) as usize;
    let hi = ((k0 + bins as isize) as usize).min(freqs.len() - 1);
    if lo > hi {
        return None;
    }
    (lo..=hi)
        .map(|k| (freqs[k], amps[k]))
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// RMS of the amplitude spectrum in the band `lo ≤ f < hi` Hz (sum of line powers a²/2; the
/// flat-top window's noise bandwidth of 3.77 bins is divided out for broadband content).
///
/// The band is half-open so that adjacent bands (10–100 and 100–1000 Hz) never count a bin
/// twice: their powers add up to the power of the joined band. A line on a shared edge has
/// its window leakage split between the two.
pub fn band_rms(freqs: &[f64], amps: &[f64], lo_hz: f64, hi_hz: f64) -> f64 {
    const FLAT_TOP_ENBW_BINS: f64 = 3.7702;
    let p: f64 = freqs
        .iter()
        .zip(amps)
        .filter(|(f, _)| **f >= lo_hz && **f < hi_hz)
        .map(|(_, a)| 0.5 * a * a)
        .sum();
    (p / FLAT_TOP_ENBW_BINS).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pins a bug: a line on the edge shared by two bands (100 Hz in 10–100 and 100–1000 Hz)
    /// was counted in both, so the two bands reported the same RMS. Adjacent bands must add up
    /// (in power) to the joined band.
    #[test]
    fn adjacent_bands_add_up_to_the_joined_band() {
        let freqs: Vec<f64> = (0..4000).map(|k| 0.25 * k as f64).collect();
        // A flat-top-windowed line at exactly 100 Hz: the peak bin and its leakage.
        let amps: Vec<f64> = freqs
            .iter()
            .map(|&f| match ((f - 100.0) / 0.25).round() as i64 {
                0 => 1.0,
                -1 | 1 => 0.6,
                -2 | 2 => 0.1,
                _ => 1e-6,
            })
            .collect();
        let low = band_rms(&freqs, &amps, 10.0, 100.0);
        let high = band_rms(&freqs, &amps, 100.0, 1000.0);
        let joined = band_rms(&freqs, &amps, 10.0, 1000.0);
        assert!(
            (low.powi(2) + high.powi(2) - joined.powi(2)).abs() <= 1e-12 * joined.powi(2),
            "{low} + {high} vs {joined}"
        );
        assert!(high > low, "the 100 Hz bin belongs to the upper band");
    }
}
