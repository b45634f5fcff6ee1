//! Amplitudes of known spectral lines by least squares, streamed.
//!
//! The lines of a CMG run are known in advance (h_i·f_s and the imbalance lines), so each
//! channel x(t) of the analysed record is fitted, over the whole record, by
//!
//! ```text
//! x(t) ≈ a + b·τ + c·τ² (+ d·τ³ + e·τ⁴ + f·τ⁵) + Σ_k Re(c_k·e^{jω_k·(t − t_c)}),
//! τ = (t − t_c)/(T/2) ∈ [−1, 1],
//! ```
//!
//! (t_c the record's centre, T its length): the mean, the trend and the curvature (the
//! quasi-static gimbal torque turning with the gimbal, a slow drift) are removed by the same
//! fit, so they leak into no line. The CMG run fits a quintic ([`LineFit::with_degree`]): the
//! quasi-static moment of a slewing gimbal (2 N·m on the default design) turns with the
//! gimbal, and what a quadratic leaves of it (1e-4 N·m) leaked 2 dB into its 420 and 569 Hz
//! moment lines (3e-7 N·m) through the record's ends. Two
//! lines 1 Hz apart are separated exactly whenever the record is longer than about 1/Δf,
//! where a window's main lobe would merge them. Memory is flat: the normal equations
//! (p×p with p = 3 + 2·lines, shared by every channel) and one right-hand side per channel
//! are accumulated as the samples arrive.
//!
//! A line's amplitude follows one convention everywhere in mvis: the amplitude of the
//! vector it traces ([`vector_amplitude`], the semi-major axis of its ellipse): a rotating
//! force of magnitude A has amplitude A (not A·√2, the root-sum-square of its two axis
//! amplitudes), an axial force of amplitude A has A.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// Polynomial terms of the fit by default (1, τ, τ²).
const POLY: usize = 3;

/// The streaming least-squares fit of known lines on several channels.
#[derive(Clone, Debug)]
pub struct LineFit {
    /// Polynomial terms (1, τ, …, τ^(poly − 1)).
    poly: usize,
    omegas_rad_s: Vec<f64>,
    transients: Vec<(f64, f64)>,
    t_center_s: f64,
    half_span_s: f64,
    channels: usize,
    gram: DMatrix<f64>,
    rhs: DMatrix<f64>,
    reg: DVector<f64>,
    samples: u64,
    first_t_s: f64,
    last_t_s: f64,
    modulated: bool,
}

/// Why a fit has no answer.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LineFitError {
    /// Fewer samples than unknowns.
    #[error("{samples} samples for {unknowns} unknowns")]
    TooShort {
        /// Samples pushed.
        samples: u64,
        /// Unknowns.
        unknowns: usize,
    },
    /// The normal equations are singular (lines closer than the record resolves).
    #[error(
        "the line fit is singular: lines closer than the record's resolution {resolution_hz:.3} Hz"
    )]
    Singular {
        /// 1/T \[Hz\].
        resolution_hz: f64,
    },
}

/// The fitted lines.
#[derive(Clone, Debug, PartialEq)]
pub struct LineFitResult {
    /// `[channel][line]`: the complex amplitude c_k, x ≈ Re(c_k·e^{jω_k(t − t_c)}).
    pub phasors: Vec<Vec<Complex64>>,
    /// Mean of each channel's polynomial part over the record.
    pub mean: Vec<f64>,
    /// Linear trend of each channel at the record's centre [unit/s].
    pub trend_per_s: Vec<f64>,
    /// The record length T \[s\].
    pub record_s: f64,
    /// 1/T \[Hz\]: lines closer than about this are not separable.
    pub resolution_hz: f64,
    /// The normal equations' condition number (≫ 1e8: near-coincident lines).
    pub condition: f64,
    /// The coefficients (p × channels: 1, τ, τ², then cos and sin of each line).
    pub beta: DMatrix<f64>,
}

impl LineFit {
    /// A fit of the lines at `frequencies_hz` (distinct, > 0) on `channels` channels over the
    /// record t_start ≤ t ≤ t_end \[s\].
    pub fn new(frequencies_hz: &[f64], channels: usize, t_start_s: f64, t_end_s: f64) -> Self {
        Self::with_modulation(frequencies_hz, channels, t_start_s, t_end_s, false)
    }

    /// As [`Self::new`]; with `modulated`, each line's amplitude may also vary over the
    /// record as a quadratic (regressors τ·cos, τ·sin, τ²·cos, τ²·sin): a line whose
    /// direction turns slowly (a slewing gimbal carries the rotor plane) is not a fixed
    /// sinusoid per axis, and without these terms its residual leaks into a line 1 Hz away.
    /// The reported phasor is then the line's amplitude at the record's centre.
    pub fn with_modulation(
        frequencies_hz: &[f64],
        channels: usize,
        t_start_s: f64,
        t_end_s: f64,
        modulated: bool,
    ) -> Self {
        Self::with_transients(frequencies_hz, &[], channels, t_start_s, t_end_s, modulated)
    }

    /// As [`Self::with_modulation`], with the decaying modes `transients` (σ [1/s] < 0,
    /// ω_d [rad/s]) fitted too, as nuisance terms e^{σ(t − t_c)}·(cos, sin)(ω_d·(t − t_c)):
    /// a lightly damped start-up transient still ringing in the record is then removed
    /// exactly (its modes are known from the linear model) and leaks into no line. Modes
    /// that change by more than e^±30 over the record are left out (they have died, or
    /// would overflow).
    pub fn with_transients(
        frequencies_hz: &[f64],
        transients: &[(f64, f64)],
        channels: usize,
        t_start_s: f64,
        t_end_s: f64,
        modulated: bool,
    ) -> Self {
        let half = (0.5 * (t_end_s - t_start_s)).max(f64::MIN_POSITIVE);
        // Modes the record cannot tell apart (a cubic hexapod's three translations: within
        // 0.1 rad of phase over the record) are one term.
        let mut kept: Vec<(f64, f64)> = Vec::new();
        for (s, w) in transients.iter().copied() {
            if s.is_finite()
                && w.is_finite()
                && (s * half).abs() <= 30.0
                && !kept
                    .iter()
                    .any(|(s2, w2)| ((s - s2).abs() + (w - w2).abs()) * 2.0 * half < 0.1)
            {
                kept.push((s, w));
            }
        }
        let transients = kept;
        let per_line = if modulated { 6 } else { 2 };
        let p = POLY + per_line * frequencies_hz.len() + 2 * transients.len();
        Self {
            poly: POLY,
            transients,
            omegas_rad_s: frequencies_hz
                .iter()
                .map(|f| std::f64::consts::TAU * f)
                .collect(),
            t_center_s: 0.5 * (t_start_s + t_end_s),
            half_span_s: (0.5 * (t_end_s - t_start_s)).max(f64::MIN_POSITIVE),
            channels,
            gram: DMatrix::zeros(p, p),
            rhs: DMatrix::zeros(p, channels),
            reg: DVector::zeros(p),
            samples: 0,
            first_t_s: f64::NAN,
            last_t_s: f64::NAN,
            modulated,
        }
    }

    /// The same fit with a polynomial of `degree` (1 to 5; the default is 2) for the slow
    /// part of the record. Call it before the first sample.
    pub fn with_degree(mut self, degree: usize) -> Self {
        let poly = degree.clamp(1, 5) + 1;
        let p = self.reg.len() - self.poly + poly;
        self.poly = poly;
        self.gram = DMatrix::zeros(p, p);
        self.rhs = DMatrix::zeros(p, self.channels);
        self.reg = DVector::zeros(p);
        self
    }

    /// The number of regressors p.
    pub fn unknowns(&self) -> usize {
        self.reg.len()
    }

    /// The regressors (1, τ, τ², cos and sin of each line) at time t, into `out` (length
    /// [`Self::unknowns`]).
    pub fn regressors(&self, t_s: f64, out: &mut [f64]) {
        let u = t_s - self.t_center_s;
        let tau = u / self.half_span_s;
        let mut power = 1.0;
        for x in out.iter_mut().take(self.poly) {
            *x = power;
            power *= tau;
        }
        let per_line = if self.modulated { 6 } else { 2 };
        for (k, w) in self.omegas_rad_s.iter().enumerate() {
            let (s, c) = (w * u).sin_cos();
            let o = self.poly + per_line * k;
            out[o] = c;
            out[o + 1] = s;
            if self.modulated {
                out[o + 2] = tau * c;
                out[o + 3] = tau * s;
                out[o + 4] = tau * tau * c;
                out[o + 5] = tau * tau * s;
            }
        }
        let o = self.poly + per_line * self.omegas_rad_s.len();
        for (k, (sigma, w)) in self.transients.iter().enumerate() {
            let e = (sigma * u).exp();
            let (s, c) = (w * u).sin_cos();
            out[o + 2 * k] = e * c;
            out[o + 2 * k + 1] = e * s;
        }
    }

    /// Adds one sample of every channel at time t \[s\].
    pub fn push(&mut self, t_s: f64, values: &[f64]) {
        let p = self.reg.len();
        let mut reg = std::mem::take(&mut self.reg);
        self.regressors(t_s, reg.as_mut_slice());
        self.reg = reg;
        // Upper triangle of the Gram matrix (mirrored in `solve`).
        for r in 0..p {
            let rr = self.reg[r];
            for c in r..p {
                self.gram[(r, c)] += rr * self.reg[c];
            }
        }
        for (ch, v) in values.iter().take(self.channels).enumerate() {
            for r in 0..p {
                self.rhs[(r, ch)] += self.reg[r] * v;
            }
        }
        if self.samples == 0 {
            self.first_t_s = t_s;
        }
        self.last_t_s = t_s;
        self.samples += 1;
    }

    /// Samples pushed so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Solves the normal equations.
    pub fn solve(&self) -> Result<LineFitResult, LineFitError> {
        let p = self.reg.len();
        let record_s = 2.0 * self.half_span_s;
        let resolution_hz = 1.0 / record_s;
        if self.samples < p as u64 {
            return Err(LineFitError::TooShort {
                samples: self.samples,
                unknowns: p,
            });
        }
        let mut g = self.gram.clone();
        for r in 0..p {
            for c in 0..r {
                g[(r, c)] = g[(c, r)];
            }
        }
        // Jacobi scaling, then Cholesky; the condition number from the symmetric eigenvalues.
        let d: Vec<f64> = (0..p)
            .map(|i| g[(i, i)].max(f64::MIN_POSITIVE).sqrt())
            .collect();
        let gs = DMatrix::from_fn(p, p, |r, c| g[(r, c)] / (d[r] * d[c]));
        let eig = gs.clone().symmetric_eigenvalues();
        let (lo, hi) = eig
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &e| (a.min(e), b.max(e)));
        let condition = if lo > 0.0 { hi / lo } else { f64::INFINITY };
        if !(condition < 1e13) {
            return Err(LineFitError::Singular { resolution_hz });
        }
        let chol = gs
            .cholesky()
            .ok_or(LineFitError::Singular { resolution_hz })?;
        let rhs = DMatrix::from_fn(p, self.channels, |r, c| self.rhs[(r, c)] / d[r]);
        let beta = chol.solve(&rhs);
        let beta = DMatrix::from_fn(p, self.channels, |r, c| beta[(r, c)] / d[r]);
        let lines = self.omegas_rad_s.len();
        Ok(LineFitResult {
            phasors: (0..self.channels)
                .map(|ch| {
                    (0..lines)
                        .map(|k| {
                            let per_line = if self.modulated { 6 } else { 2 };
                            let o = self.poly + per_line * k;
                            Complex64::new(beta[(o, ch)], -beta[(o + 1, ch)])
                        })
                        .collect()
                })
                .collect(),
            // The mean of Σ β_k·τ^k over τ ∈ [−1, 1]: Σ over even k of β_k/(k + 1).
            mean: (0..self.channels)
                .map(|ch| {
                    (0..self.poly)
                        .step_by(2)
                        .map(|k| beta[(k, ch)] / (k + 1) as f64)
                        .sum()
                })
                .collect(),
            trend_per_s: (0..self.channels)
                .map(|ch| beta[(1, ch)] / self.half_span_s)
                .collect(),
            beta: beta.clone(),
            record_s,
            resolution_hz,
            condition,
        })
    }
}

impl LineFitResult {
    /// The fitted value of channel `ch` for the regressors of one sample
    /// ([`LineFit::regressors`]).
    pub fn predict(&self, ch: usize, regressors: &[f64]) -> f64 {
        regressors
            .iter()
            .enumerate()
            .map(|(r, x)| self.beta[(r, ch)] * x)
            .sum()
    }
}

/// The amplitude of the vector a line traces: with complex amplitudes c (one per axis,
/// v(t) = Re(c·e^{jωt})), the semi-major axis of its ellipse,
/// max_t |v(t)| = √((‖c‖² + |cᵀc|)/2). A rotating vector of magnitude A gives A, a
/// fixed-direction one of amplitude A gives A.
pub fn vector_amplitude(c: &[Complex64]) -> f64 {
    let n2: f64 = c.iter().map(|z| z.norm_sqr()).sum();
    let cc: Complex64 = c.iter().map(|z| z * z).sum();
    (0.5 * (n2 + cc.norm())).max(0.0).sqrt()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// Pins a review finding: under a slewing gimbal, the default design's 2 N·m
    /// quasi-static moment turns with the gimbal (0.1 rad/s); a quadratic trend left enough
    /// of it to move its 420 Hz moment line (3e-7 N·m) by 3 dB (7 dB with the slew's
    /// modulation terms). The CMG run's fit (modulated, a quintic) recovers it exactly.
    #[test]
    fn a_turning_quasi_static_moment_leaks_into_no_weak_line() {
        let (t0, t1, fs) = (1.0, 4.0, 1600.0);
        let amplitude = |degree: usize| {
            let mut fit =
                LineFit::with_modulation(&[100.0, 420.0], 1, t0, t1, true).with_degree(degree);
            let n = ((t1 - t0) * fs) as usize;
            for k in 1..=n {
                let t = t0 + k as f64 / fs;
                let x = 2.0 * (0.1 * t + 0.3).cos()
                    + 1e-3 * (std::f64::consts::TAU * 100.0 * t).cos()
                    + 3e-7 * (std::f64::consts::TAU * 420.0 * t + 0.4).cos();
                fit.push(t, &[x]);
            }
            fit.solve().unwrap().phasors[0][1].norm()
        };
        let db = |a: f64| 20.0 * (a / 3e-7).log10();
        let cmg = db(amplitude(crate::cmg_run::SLEW_TREND_DEGREE));
        assert!(cmg.abs() < 0.01, "{cmg} dB");
        let quadratic = db(amplitude(2));
        assert!(
            quadratic.abs() > 1.0,
            "the quadratic's leak ({quadratic} dB) is what this pins"
        );
    }

    /// Two lines 1 Hz apart (199 and 200 Hz, the default design's axial and radial lines)
    /// on a trend and a mean: the least-squares amplitudes equal the synthetic ones, where a
    /// flat-top window's main lobe merges them.
    #[test]
    fn lines_one_hertz_apart_are_separated_exactly() {
        let dt = 4e-5;
        let (t0, t1) = (1.0, 4.0);
        let mut fit = LineFit::new(&[199.0, 200.0, 57.0], 2, t0, t1);
        let n = ((t1 - t0) / dt).round() as usize;
        let w = |f: f64| std::f64::consts::TAU * f;
        for k in 0..=n {
            let t = t0 + k as f64 * dt;
            let x = 0.0320 * (w(199.0) * t + 0.3).cos()
                + 0.0396 * (w(200.0) * t - 1.1).sin()
                + 1e-3 * (w(57.0) * t).cos()
                + 1.99
                + 0.01 * (t - 2.5);
            let y = 0.5 * (w(200.0) * t).cos();
            fit.push(t, &[x, y]);
        }
        let r = fit.solve().unwrap();
        let amp: Vec<f64> = r.phasors[0].iter().map(|c| c.norm()).collect();
        assert!((amp[0] - 0.0320).abs() < 1e-9, "{amp:?}");
        assert!((amp[1] - 0.0396).abs() < 1e-9, "{amp:?}");
        assert!((amp[2] - 1e-3).abs() < 1e-9, "{amp:?}");
        assert!((r.mean[0] - 1.99).abs() < 1e-9, "{:?}", r.mean);
        assert!(
            (r.trend_per_s[0] - 0.01).abs() < 1e-9,
            "{:?}",
            r.trend_per_s
        );
        assert!((r.phasors[1][1].norm() - 0.5).abs() < 1e-9);
        assert!(r.phasors[1][0].norm() < 1e-9);
        assert!((r.resolution_hz - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn coincident_lines_are_reported_singular() {
        let mut fit = LineFit::new(&[100.0, 100.0], 1, 0.0, 1.0);
        for k in 0..=1000 {
            let t = k as f64 * 1e-3;
            fit.push(t, &[(t * 628.3).sin()]);
        }
        assert!(matches!(fit.solve(), Err(LineFitError::Singular { .. })));
    }

    #[test]
    fn vector_amplitude_of_rotating_and_axial_lines() {
        let a = 0.505;
        // Rotating in the x-y plane: x = A cos, y = A sin → c = (A, −jA).
        let rot = [
            Complex64::new(a, 0.0),
            Complex64::new(0.0, -a),
            Complex64::new(0.0, 0.0),
        ];
        assert!((vector_amplitude(&rot) - a).abs() < 1e-15);
        let axial = [
            Complex64::new(0.0, 0.0),
            Complex64::new(0.0, 0.0),
            Complex64::new(0.0, a),
        ];
        assert!((vector_amplitude(&axial) - a).abs() < 1e-15);
        // An ellipse with semi-axes 2 and 1.
        let ell = [Complex64::new(2.0, 0.0), Complex64::new(0.0, 1.0)];
        assert!((vector_amplitude(&ell) - 2.0).abs() < 1e-15);
    }
}
