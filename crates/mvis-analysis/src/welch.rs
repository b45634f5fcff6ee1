//! Averaged spectra of long records with flat memory (Welch's method).
//!
//! The record is cut into segments of `n` samples overlapping by half, and the squared
//! magnitudes of their transforms are averaged. Two spectra come out:
//! - the amplitude spectrum 2·√P̄_k / Σw of each segment with its quadratic trend removed
//!   and the flat-top window of [`crate::spectrum`] applied (a sinusoid's amplitude within
//!   0.1 % wherever it falls between bins; for plots, lines included);
//! - the power spectral density 2·P̄_k / (f_s·Σw²) [unit²/Hz] of the *residual*: each
//!   segment with its known lines and quadratic trend fitted by least squares
//!   ([`crate::lines`]) and subtracted, Hann-windowed. It holds the broadband content only,
//!   free of the lines' window leakage (a strong line's side lobes would otherwise fill the
//!   bands around it), for band power.
//!
//! Only one segment per channel is held, so memory does not grow with the run length.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// Bins this close to a line are left out of the residual's band power \[bins\] (the Hann
/// window's main lobe is ±2 bins; a line the fit does not remove exactly, slowly modulated
/// by the gimbal, stays there).
pub const MAIN_LOBE_HALF_WIDTH_BINS: usize = 3;

/// A streaming Welch estimator.
pub struct Welch {
    n: usize,
    hop: usize,
    dt_s: f64,
    window: Vec<f64>,
    hann: Vec<f64>,
    lines_hz: Vec<f64>,
    modulated: bool,
    transients: Vec<(f64, f64)>,
    rings: Vec<Vec<f64>>,
    residual_power: Vec<Vec<f64>>,
    filled: usize,
    since_last: usize,
    power: Vec<Vec<f64>>,
    segments: usize,
    fft: std::sync::Arc<dyn rustfft::Fft<f64>>,
    buf: Vec<Complex<f64>>,
}

/// Averaged spectra.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WelchResult {
    /// Bin frequencies k·f_s/n \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// `[channel][bin]` amplitude spectrum [signal units].
    pub amplitude: Vec<Vec<f64>>,
    /// `[channel][bin]` one-sided power spectral density of the residual (lines and
    /// quadratic trend removed) [unit²/Hz].
    pub psd: Vec<Vec<f64>>,
    /// Segments averaged.
    pub segments: usize,
    /// Segment length \[samples\].
    pub segment_samples: usize,
    /// Bin spacing f_s/n \[Hz\].
    pub resolution_hz: f64,
}

impl Welch {
    /// A Welch estimator of `channels` channels sampled every `dt_s`, for a record of
    /// `record_samples` samples, with segments of at most `max_segment` samples (the largest
    /// power of two that fits the record); `lines_hz` are removed from the residual PSD
    /// (with a quadratic envelope if `modulated`: [`crate::lines::LineFit::with_modulation`]).
    pub fn new(
        channels: usize,
        dt_s: f64,
        record_samples: usize,
        max_segment: usize,
        lines_hz: &[f64],
        modulated: bool,
    ) -> Self {
        let cap = record_samples.min(max_segment).max(8);
        let n = 1usize << (usize::BITS - 1 - cap.leading_zeros());
        let window = crate::spectrum::flat_top_window(n);
        let hann = (0..n)
            .map(|k| 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / n as f64).cos())
            .collect();
        let fft = FftPlanner::new().plan_fft_forward(n);
        Self {
            n,
            hop: n / 2,
            dt_s,
            window,
            hann,
            lines_hz: lines_hz.to_vec(),
            modulated,
            transients: Vec::new(),
            rings: vec![vec![0.0; n]; channels],
            residual_power: vec![vec![0.0; n / 2 + 1]; channels],
            filled: 0,
            since_last: 0,
            power: vec![vec![0.0; n / 2 + 1]; channels],
            segments: 0,
            fft,
            buf: vec![Complex::new(0.0, 0.0); n],
        }
    }

    /// Also fits these decaying modes (σ, ω_d) out of the residual
    /// ([`crate::lines::LineFit::with_transients`]).
    pub fn with_transients(mut self, transients: &[(f64, f64)]) -> Self {
        self.transients = transients.to_vec();
        self
    }

    /// Adds one sample of every channel.
    pub fn push(&mut self, values: &[f64]) {
        let pos = self.filled % self.n;
        for (ring, v) in self.rings.iter_mut().zip(values) {
            ring[pos] = *v;
        }
        self.filled += 1;
        self.since_last += 1;
        if self.filled >= self.n && (self.segments == 0 || self.since_last >= self.hop) {
            self.process();
            self.since_last = 0;
        }
    }

    fn transform_into(&mut self, x: &[f64], hann: bool, into_residual: bool, ch: usize) {
        let w = if hann { &self.hann } else { &self.window };
        for (b, (v, wk)) in self.buf.iter_mut().zip(x.iter().zip(w)) {
            *b = Complex::new(v * wk, 0.0);
        }
        self.fft.process(&mut self.buf);
        let acc = if into_residual {
            &mut self.residual_power[ch]
        } else {
            &mut self.power[ch]
        };
        for (p, c) in acc.iter_mut().zip(&self.buf) {
            *p += c.norm_sqr();
        }
    }

    fn process(&mut self) {
        let n = self.n;
        let start = self.filled % n; // oldest sample
        let channels = self.rings.len();
        let t_end = (n - 1) as f64 * self.dt_s;
        // One fit of the polynomial alone (for the plotted spectrum) and one of the
        // polynomial and the lines (for the residual), shared by every channel.
        let mut poly = crate::lines::LineFit::new(&[], channels, 0.0, t_end);
        let mut full = crate::lines::LineFit::with_transients(
            &self.lines_hz,
            &self.transients,
            channels,
            0.0,
            t_end,
            self.modulated,
        );
        let mut values = vec![0.0; channels];
        for k in 0..n {
            for (v, ring) in values.iter_mut().zip(&self.rings) {
                *v = ring[(start + k) % n];
            }
            let t = k as f64 * self.dt_s;
            poly.push(t, &values);
            full.push(t, &values);
        }
        let (Ok(pf), ff) = (poly.solve(), full.solve()) else {
            return;
        };
        let mut reg_p = vec![0.0; poly.unknowns()];
        let mut reg_f = vec![0.0; full.unknowns()];
        let mut detrended = vec![vec![0.0; n]; channels];
        let mut residual = vec![vec![0.0; n]; channels];
        for k in 0..n {
            let t = k as f64 * self.dt_s;
            poly.regressors(t, &mut reg_p);
            full.regressors(t, &mut reg_f);
            for ch in 0..channels {
                let x = self.rings[ch][(start + k) % n];
                detrended[ch][k] = x - pf.predict(ch, &reg_p);
                residual[ch][k] = match &ff {
                    Ok(f) => x - f.predict(ch, &reg_f),
                    Err(_) => detrended[ch][k],
                };
            }
        }
        for ch in 0..channels {
            self.transform_into(&detrended[ch], false, false, ch);
            self.transform_into(&residual[ch], true, true, ch);
        }
        self.segments += 1;
    }

    /// The averaged spectra (empty if no segment was complete). A record that the hop does
    /// not end on gets one last segment, ending at its last sample, so that the spectra cover
    /// the whole record (a run-up's last 2.5 s were left out: 65536 of 90000 samples).
    pub fn finish(&mut self) -> WelchResult {
        if self.segments > 0 && self.since_last > 0 {
            self.process();
            self.since_last = 0;
        }
        let n = self.n;
        let fs = 1.0 / self.dt_s;
        let df = fs / n as f64;
        if self.segments == 0 {
            return WelchResult {
                segment_samples: n,
                resolution_hz: df,
                ..Default::default()
            };
        }
        let sum_w: f64 = self.window.iter().sum();
        let sum_w2: f64 = self.hann.iter().map(|w| w * w).sum();
        let m = self.segments as f64;
        let half = n / 2 + 1;
        WelchResult {
            frequencies_hz: (0..half).map(|k| k as f64 * df).collect(),
            amplitude: self
                .power
                .iter()
                .map(|p| {
                    p.iter()
                        .enumerate()
                        .map(|(k, v)| {
                            let a = (v / m).sqrt() / sum_w;
                            if k == 0 { a } else { 2.0 * a }
                        })
                        .collect()
                })
                .collect(),
            psd: self
                .residual_power
                .iter()
                .map(|p| {
                    p.iter()
                        .enumerate()
                        .map(|(k, v)| {
                            let d = v / m / (fs * sum_w2);
                            if k == 0 || k == n / 2 { d } else { 2.0 * d }
                        })
                        .collect()
                })
                .collect(),
            segments: self.segments,
            segment_samples: n,
            resolution_hz: df,
        }
    }
}

/// Broadband power of a PSD in the band lo ≤ f < hi \[unit²\], leaving out the bins within the
/// main lobe of any of `lines_hz` (their power is counted once, from the line fit).
pub fn band_power_excluding_lines(
    freqs: &[f64],
    psd: &[f64],
    lo_hz: f64,
    hi_hz: f64,
    lines_hz: &[f64],
) -> f64 {
    if freqs.len() < 2 {
        return 0.0;
    }
    let df = freqs[1] - freqs[0];
    let guard = (MAIN_LOBE_HALF_WIDTH_BINS as f64 + 0.5) * df;
    freqs
        .iter()
        .zip(psd)
        .filter(|(f, _)| **f >= lo_hz && **f < hi_hz)
        .filter(|(f, _)| lines_hz.iter().all(|l| (*f - l).abs() > guard))
        .map(|(_, p)| p * df)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record the hop does not end on: its tail gets a segment of its own (a line that
    /// appears only in the last 30 % of the record is in the spectrum).
    #[test]
    fn the_tail_of_the_record_is_in_the_spectrum() {
        let dt = 1e-3;
        let n = 3000;
        let mut w = Welch::new(1, dt, n, 4096, &[], false);
        for k in 0..n {
            let t = k as f64 * dt;
            let tail = if k >= 2100 { 1.0 } else { 0.0 };
            w.push(&[tail * (std::f64::consts::TAU * 100.0 * t).sin()]);
        }
        let r = w.finish();
        assert_eq!((r.segment_samples, r.segments), (2048, 2));
        let k = (100.0 / r.resolution_hz).round() as usize;
        let peak = (k - 2..=k + 2)
            .map(|i| r.amplitude[0][i])
            .fold(0.0, f64::max);
        assert!(peak > 0.1, "{peak}");
    }

    /// Sinusoid amplitude and white-noise PSD through many overlapping segments.
    #[test]
    fn welch_reads_line_amplitudes_and_noise_density() {
        let dt = 1e-3;
        let n = 200_000;
        let mut w = Welch::new(2, dt, n, 4096, &[123.4], false);
        let mut rng = crate::welch::tests::Lcg(7);
        let sigma = 0.01;
        for k in 0..n {
            let t = k as f64 * dt;
            let line = 0.7 * (std::f64::consts::TAU * 123.4 * t).sin() + 0.2 * t;
            w.push(&[line, sigma * rng.gauss()]);
        }
        let r = w.finish();
        assert!(r.segments > 90, "{}", r.segments);
        let k = (123.4 / r.resolution_hz).round() as usize;
        let peak = (k - 2..=k + 2)
            .map(|i| r.amplitude[0][i])
            .fold(0.0, f64::max);
        assert!((peak / 0.7 - 1.0).abs() < 2e-3, "{peak}");
        // White noise of variance σ² has one-sided PSD 2σ²·dt.
        let mid: Vec<f64> = r.psd[1][100..1900].to_vec();
        let mean = mid.iter().sum::<f64>() / mid.len() as f64;
        assert!(
            (mean / (2.0 * sigma * sigma * dt) - 1.0).abs() < 0.03,
            "{mean}"
        );
        // The residual of the line channel holds no line and no leakage: its band power
        // around the line is at round-off level.
        let near = band_power_excluding_lines(&r.frequencies_hz, &r.psd[0], 100.0, 150.0, &[]);
        assert!(near < 1e-20, "residual power near the line: {near}");
    }

    pub(crate) struct Lcg(pub u64);
    impl Lcg {
        fn uniform(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn gauss(&mut self) -> f64 {
            let (u, v) = (self.uniform(), self.uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }
}
