//! The linear damper: transfer function H(s) = F/X and the closed-form response to a sine.
//!
//! With a constant orifice resistance R the state equations (paper eqs. 2–6, small stroke)
//!
//! ```text
//! d(ΔP)/dt = (2β/V0)(A_P·ẋ − Q)
//! dQ/dt    = (A_g/(ρ L_g))(ΔP − R·Q)
//! F        = A_P·ΔP
//! ```
//!
//! give `H(s) = K0·s(s + A1)/(s² + A1·s + A3)`. The response to `x = x0·sin ωt` from rest is
//! the inverse Laplace transform of `H(s)·x0ω/(s² + ω²)`: a steady part from the poles ±jω,
//! which splits into the elastic force `k_eq·x` and the damping force `c_eq·ẋ`, and a
//! transient part from the residues at the two poles of H. The residues are derived here
//! directly (the paper's printed coefficients contain typos, e.g. eq. 16's c4 denominator
//! should be (s2² + ω²)(s2 − s1)); `tests/closed_form.rs` checks them against an independent
//! numerical integration in all three root cases.

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::{DamperParams, RootCase};

/// A damper with a constant orifice resistance: the paper's linear model when R = R_h, and
/// the equivalent-linear model when R = c·R_h.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearDamper {
    /// K0 = 2βA_P²/V0 [N/m].
    pub oil_stiffness_n_per_m: f64,
    /// A1 = R·A_g/(ρ L_g) [1/s].
    pub a1_per_s: f64,
    /// A3 = 2βA_g/(ρ L_g V0) [1/s²].
    pub a3_per_s2: f64,
}

/// The steady harmonic response to `x = x0·sin ωt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyHarmonic {
    /// Excitation amplitude x0 \[m\].
    pub amplitude_m: f64,
    /// Excitation frequency ω [rad/s].
    pub omega_rad_s: f64,
    /// k_eq = Re H(jω) [N/m]: the elastic force is k_eq·x.
    pub stiffness_n_per_m: f64,
    /// c_eq = Im H(jω)/ω [N·s/m]: the damping force is c_eq·ẋ.
    pub damping_n_s_per_m: f64,
    /// x0·|H(jω)| \[N\].
    pub force_amplitude_n: f64,
    /// Phase of the force ahead of the displacement, arg H(jω) \[rad\].
    pub phase_rad: f64,
    /// Energy dissipated per cycle, π·c_eq·ω·x0² \[J\] (the area of the hysteresis loop).
    pub energy_per_cycle_j: f64,
}

/// The resisting force split as in the paper §4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceDecomposition {
    /// Elastic force k_eq·x \[N\].
    pub elastic_n: f64,
    /// Damping force c_eq·ẋ \[N\].
    pub damping_n: f64,
    /// Transient force from the poles of H(s) \[N\]; decays to zero.
    pub transient_n: f64,
}

impl ForceDecomposition {
    /// The total pressure-gradient force F = elastic + damping + transient \[N\].
    pub fn total_n(&self) -> f64 {
        self.elastic_n + self.damping_n + self.transient_n
    }
}

impl LinearDamper {
    /// The linear model of `params` with orifice resistance `resistance_pa_s_m3` [Pa·s/m³].
    pub fn with_resistance(params: &DamperParams, resistance_pa_s_m3: f64) -> Self {
        Self {
            oil_stiffness_n_per_m: params.oil_stiffness_n_per_m(),
            a1_per_s: params.a1_per_s(resistance_pa_s_m3),
            a3_per_s2: params.a3_per_s2(),
        }
    }

    /// The paper's linear model, R = R_h (no entrance effect).
    pub fn laminar(params: &DamperParams) -> Self {
        Self::with_resistance(params, params.laminar_resistance_pa_s_m3())
    }

    /// H(s) = F(s)/X(s) [N/m] at a complex frequency s [rad/s].
    pub fn transfer(&self, s: Complex64) -> Complex64 {
        let num = s * (s + self.a1_per_s);
        let den = s * s + self.a1_per_s * s + self.a3_per_s2;
        self.oil_stiffness_n_per_m * num / den
    }

    /// H(jω) [N/m].
    pub fn frequency_response(&self, omega_rad_s: f64) -> Complex64 {
        self.transfer(Complex64::new(0.0, omega_rad_s))
    }

    /// Discriminant Δ = A1² − 4A3 [1/s²].
    pub fn discriminant_per_s2(&self) -> f64 {
        self.a1_per_s * self.a1_per_s - 4.0 * self.a3_per_s2
    }

    /// The nature of the poles.
    pub fn root_case(&self) -> RootCase {
        RootCase::classify(self.a1_per_s, self.a3_per_s2)
    }

    /// The two poles s1, s2 of H(s) [rad/s]; for complex roots s1 has the positive imaginary
    /// part, for real roots s1 is the slower (less negative) one.
    pub fn poles(&self) -> (Complex64, Complex64) {
        let mean = -0.5 * self.a1_per_s;
        let half_disc = 0.25 * self.discriminant_per_s2();
        let spread = Complex64::new(half_disc, 0.0).sqrt();
        (mean + spread, mean - spread)
    }

    /// k_eq(ω) = Re H(jω) [N/m].
    pub fn stiffness_n_per_m(&self, omega_rad_s: f64) -> f64 {
        self.frequency_response(omega_rad_s).re
    }

    /// c_eq(ω) = Im H(jω)/ω [N·s/m].
    pub fn damping_n_s_per_m(&self, omega_rad_s: f64) -> f64 {
        self.frequency_response(omega_rad_s).im / omega_rad_s
    }

    /// The steady harmonic response to `x = amplitude_m·sin(omega_rad_s·t)`.
    pub fn steady(&self, amplitude_m: f64, omega_rad_s: f64) -> SteadyHarmonic {
        let h = self.frequency_response(omega_rad_s);
        let damping = h.im / omega_rad_s;
        SteadyHarmonic {
            amplitude_m,
            omega_rad_s,
            stiffness_n_per_m: h.re,
            damping_n_s_per_m: damping,
            force_amplitude_n: amplitude_m * h.norm(),
            phase_rad: h.arg(),
            energy_per_cycle_j: PI * damping * omega_rad_s * amplitude_m * amplitude_m,
        }
    }

    /// The complete response to `x = amplitude_m·sin(omega_rad_s·t)` starting from rest
    /// (ΔP = Q = 0 at t = 0), ready to evaluate at any time.
    pub fn sine_response(&self, amplitude_m: f64, omega_rad_s: f64) -> SineResponse {
        let steady = self.steady(amplitude_m, omega_rad_s);
        let k0 = self.oil_stiffness_n_per_m;
        let a1 = self.a1_per_s;
        let w2 = omega_rad_s * omega_rad_s;
        let gain = k0 * amplitude_m * omega_rad_s;
        // g(s) = K0·x0·ω·s(s + A1)/(s² + ω²); F(s) = g(s)/((s − s1)(s − s2)).
        let g = |s: Complex64| gain * s * (s + a1) / (s * s + w2);
        let (s1, s2) = self.poles();
        let transient = match self.root_case() {
            RootCase::Complex => {
                // Residue at s1 is g(s1)/(s1 − s2); the one at s2 is its conjugate.
                TransientTerms::Complex {
                    pole: s1,
                    residue: g(s1) / (s1 - s2),
                }
            }
            RootCase::DistinctReal => TransientTerms::DistinctReal {
                pole1: s1.re,
                residue1: (g(s1) / (s1 - s2)).re,
                pole2: s2.re,
                residue2: (g(s2) / (s2 - s1)).re,
            },
            RootCase::Repeated => {
                // Double pole n: residue of g(s)e^{st}/(s − n)² is (g'(n) + g(n)·t)e^{nt}.
                let n = -0.5 * a1;
                let den = n * n + w2;
                let g_n = gain * n * (n + a1) / den;
                let dg_n = gain * ((2.0 * n + a1) * den - n * (n + a1) * 2.0 * n) / (den * den);
                TransientTerms::Repeated {
                    pole: n,
                    constant: dg_n,
                    slope: g_n,
                }
            }
        };
        SineResponse { steady, transient }
    }
}

/// Transient part of a sine response: the residues at the poles of H(s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TransientTerms {
    /// `2·Re(residue·e^{pole·t})`.
    Complex {
        /// s1 [rad/s].
        pole: Complex64,
        /// Residue at s1 \[N\].
        residue: Complex64,
    },
    /// `residue1·e^{pole1·t} + residue2·e^{pole2·t}`.
    DistinctReal {
        /// s1 [1/s].
        pole1: f64,
        /// Residue at s1 \[N\].
        residue1: f64,
        /// s2 [1/s].
        pole2: f64,
        /// Residue at s2 \[N\].
        residue2: f64,
    },
    /// `(constant + slope·t)·e^{pole·t}`.
    Repeated {
        /// n = −A1/2 [1/s].
        pole: f64,
        /// \[N\].
        constant: f64,
        /// [N/s].
        slope: f64,
    },
}

impl TransientTerms {
    /// The transient force at time t \[s\] after the start \[N\].
    pub fn at(&self, t_s: f64) -> f64 {
        match *self {
            Self::Complex { pole, residue } => 2.0 * (residue * (pole * t_s).exp()).re,
            Self::DistinctReal {
                pole1,
                residue1,
                pole2,
                residue2,
            } => residue1 * (pole1 * t_s).exp() + residue2 * (pole2 * t_s).exp(),
            Self::Repeated {
                pole,
                constant,
                slope,
            } => (constant + slope * t_s) * (pole * t_s).exp(),
        }
    }

    /// The slowest decay rate of the transient, −max Re(pole) [1/s].
    pub fn slowest_decay_rate_per_s(&self) -> f64 {
        match *self {
            Self::Complex { pole, .. } => -pole.re,
            Self::DistinctReal { pole1, pole2, .. } => -pole1.max(pole2),
            Self::Repeated { pole, .. } => -pole,
        }
    }
}

/// Closed-form response to `x = x0·sin ωt` from rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineResponse {
    /// The steady part.
    pub steady: SteadyHarmonic,
    /// The transient part.
    pub transient: TransientTerms,
}

impl SineResponse {
    /// Displacement x(t) \[m\].
    pub fn displacement_m(&self, t_s: f64) -> f64 {
        self.steady.amplitude_m * (self.steady.omega_rad_s * t_s).sin()
    }

    /// Velocity ẋ(t) [m/s].
    pub fn velocity_m_s(&self, t_s: f64) -> f64 {
        self.steady.amplitude_m * self.steady.omega_rad_s * (self.steady.omega_rad_s * t_s).cos()
    }

    /// The force and its decomposition at time t \[s\].
    pub fn at(&self, t_s: f64) -> ForceDecomposition {
        ForceDecomposition {
            elastic_n: self.steady.stiffness_n_per_m * self.displacement_m(t_s),
            damping_n: self.steady.damping_n_s_per_m * self.velocity_m_s(t_s),
            transient_n: self.transient.at(t_s),
        }
    }
}
