//! The entrance effect of the orifice (paper §3, after Langhaar) and the equivalent-linear
//! model built on it.
//!
//! Near the orifice entrance the velocity profile is still developing, so the pressure drop
//! exceeds Hagen–Poiseuille. The paper writes the resistance as R = c·R_h with
//!
//! ```text
//! c  = 1 + ξ'·(Re/64)·(d/L_g),        Re = ρ·u·d/μ,  u = |Q|/A_g
//! ξ' = 2.62·(L_g/(Re·d))^(1/4)         if L_g/(Re·d) ≤ 0.058   (developing flow)
//! ξ' = 1.28                            otherwise              (fully developed)
//! ```
//!
//! which is, in closed form, `c = 1 + α1·u^(3/4)` or `c = 1 + α2·u` with
//! `α1 = (2.62/64)(ρd²/(μL_g))^(3/4)` and `α2 = (1.28/64)(ρd²/(μL_g))`.
//!
//! **Correction to the paper.** Eq. 25 prints the exponent 5/4. Substituting eq. 24 into
//! eq. 22 gives 3/4, the only exponent dimensionally consistent with α1 as printed, and 3/4
//! reproduces Table 4 (42 N at 5 Hz, 751 N at 50 Hz; see `tests/paper_tables.rs`).
//!
//! The two branches of ξ' almost meet at the switch: 2.62·0.058^(1/4) = 1.2857 against
//! 1.28, a 0.45 % step in ξ' (and a smaller one in c) that this module keeps, as the paper
//! does.

use std::f64::consts::PI;

use crate::{DamperError, DamperParams, LinearDamper, RootCase, SteadyHarmonic};

/// Langhaar's coefficient of the developing-flow branch, ξ' = 2.62·(L_g/(Re·d))^(1/4).
pub const LANGHAAR_DEVELOPING_COEFFICIENT: f64 = 2.62;
/// Langhaar's ξ' for fully developed flow, L_g/(Re·d) > 0.058.
pub const LANGHAAR_DEVELOPED_COEFFICIENT: f64 = 1.28;
/// The value of L_g/(Re·d) at which the flow is taken as fully developed.
pub const LANGHAAR_DEVELOPMENT_LENGTH: f64 = 0.058;
/// The laminar friction constant of Hagen–Poiseuille flow, f·Re = 64.
pub const LAMINAR_FRICTION_CONSTANT: f64 = 64.0;
/// Upper end of the laminar range of pipe flow. Above it the Langhaar law (and R_h) no
/// longer hold; reports flag such cases.
pub const LAMINAR_REYNOLDS_LIMIT: f64 = 2300.0;

/// The entrance-effect resistance law of one damper, with its constants precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EntranceLaw {
    /// R_h [Pa·s/m³].
    pub laminar_resistance_pa_s_m3: f64,
    /// 1/A_g [1/m²].
    pub inverse_orifice_area_per_m2: f64,
    /// α1 [(s/m)^(3/4)].
    pub alpha1: f64,
    /// α2 [s/m].
    pub alpha2: f64,
    /// The orifice speed at which L_g/(Re·d) = 0.058 [m/s]: faster flow is developing.
    pub switch_speed_m_s: f64,
    /// ρ·d/μ [s/m], so that Re = u·(ρd/μ).
    pub reynolds_per_speed_s_m: f64,
}

impl EntranceLaw {
    /// The law for one damper.
    pub fn new(params: &DamperParams) -> Self {
        let mu = params.dynamic_viscosity_pa_s();
        let d = params.orifice_diameter_m;
        let lg = params.orifice_length_m;
        let rho = params.density_kg_m3;
        // ρd²/(μL_g) [s/m]: Re·d/L_g per unit orifice speed.
        let g = rho * d * d / (mu * lg);
        Self {
            laminar_resistance_pa_s_m3: params.laminar_resistance_pa_s_m3(),
            inverse_orifice_area_per_m2: 1.0 / params.orifice_area_m2(),
            alpha1: LANGHAAR_DEVELOPING_COEFFICIENT / LAMINAR_FRICTION_CONSTANT * g.powf(0.75),
            alpha2: LANGHAAR_DEVELOPED_COEFFICIENT / LAMINAR_FRICTION_CONSTANT * g,
            switch_speed_m_s: 1.0 / (LANGHAAR_DEVELOPMENT_LENGTH * g),
            reynolds_per_speed_s_m: rho * d / mu,
        }
    }

    /// The resistance factor c(u) for a mean orifice speed u ≥ 0 [m/s] (closed form).
    #[inline]
    pub fn factor(&self, speed_m_s: f64) -> f64 {
        let u = speed_m_s.abs();
        if u >= self.switch_speed_m_s {
            // u^(3/4) = sqrt(u·sqrt(u)): two square roots instead of a powf.
            1.0 + self.alpha1 * (u * u.sqrt()).sqrt()
        } else {
            1.0 + self.alpha2 * u
        }
    }

    /// The resistance R = c(u)·R_h for an orifice flow Q [m³/s] of either sign [Pa·s/m³].
    #[inline]
    pub fn resistance_for_flow(&self, flow_m3_s: f64) -> f64 {
        self.laminar_resistance_pa_s_m3
            * self.factor(flow_m3_s.abs() * self.inverse_orifice_area_per_m2)
    }

    /// The orifice Reynolds number Re = ρud/μ at a mean orifice speed u [m/s].
    pub fn reynolds(&self, speed_m_s: f64) -> f64 {
        self.reynolds_per_speed_s_m * speed_m_s.abs()
    }
}

/// The resistance factor c evaluated literally from the paper's eqs. 22–23 (Re, ξ' and the
/// branch test), for checking the closed form [`EntranceLaw::factor`].
pub fn resistance_factor_from_reynolds(params: &DamperParams, speed_m_s: f64) -> f64 {
    let d = params.orifice_diameter_m;
    let lg = params.orifice_length_m;
    let re = params.density_kg_m3 * speed_m_s.abs() * d / params.dynamic_viscosity_pa_s();
    if re == 0.0 {
        return 1.0;
    }
    let development = lg / (re * d);
    let xi = if development <= LANGHAAR_DEVELOPMENT_LENGTH {
        LANGHAAR_DEVELOPING_COEFFICIENT * development.powf(0.25)
    } else {
        LANGHAAR_DEVELOPED_COEFFICIENT
    };
    1.0 + xi * re / LAMINAR_FRICTION_CONSTANT * d / lg
}

/// The equivalent-linear damper at one amplitude and frequency: the linear model with the
/// resistance evaluated at the amplitude of the steady orifice speed, iterated to a fixed
/// point (the paper's "nonlinear analytical" results).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquivalentLinear {
    /// The linear damper with R = c·R_h.
    pub damper: LinearDamper,
    /// The steady response of that damper.
    pub steady: SteadyHarmonic,
    /// Amplitude of the steady mean orifice speed U [m/s].
    pub orifice_speed_amplitude_m_s: f64,
    /// Orifice Reynolds number at U.
    pub reynolds: f64,
    /// c(U).
    pub resistance_factor: f64,
    /// Fixed-point iterations used.
    pub iterations: u32,
}

impl EquivalentLinear {
    /// The nature of the poles of the equivalent-linear damper.
    pub fn root_case(&self) -> RootCase {
        self.damper.root_case()
    }
}

/// Steady mean orifice speed amplitude [m/s] of a linear damper driven at x0, ω:
/// |Q(jω)|/A_g with Q/X = A_P·A3·s/(s² + A1·s + A3).
fn orifice_speed_amplitude(params: &DamperParams, damper: &LinearDamper, x0: f64, w: f64) -> f64 {
    let den = num_complex::Complex64::new(damper.a3_per_s2 - w * w, damper.a1_per_s * w);
    params.piston_area_m2() * damper.a3_per_s2 * w * x0 / den.norm() / params.orifice_area_m2()
}

/// Solves the equivalent-linear fixed point U = |Q(jω; c(U)·R_h)|/A_g.
///
/// The orifice speed falls monotonically as R rises, so g(U) = U − Φ(U) increases from
/// −Φ(0) < 0 to g(U_laminar) ≥ 0 and has exactly one root, which a safeguarded secant
/// (Illinois) iteration on that bracket finds to 1e-14 relative.
pub fn equivalent_linear(
    params: &DamperParams,
    amplitude_m: f64,
    omega_rad_s: f64,
) -> Result<EquivalentLinear, DamperError> {
    params.validate()?;
    if !(amplitude_m.is_finite() && amplitude_m > 0.0) {
        return Err(DamperError::InvalidParameter {
            field: "amplitude_m",
            value: amplitude_m,
            reason: "must be finite and strictly positive".into(),
        });
    }
    if !(omega_rad_s.is_finite() && omega_rad_s > 0.0) {
        return Err(DamperError::InvalidParameter {
            field: "frequency_hz",
            value: omega_rad_s / (2.0 * PI),
            reason: "must be finite and strictly positive".into(),
        });
    }
    let law = EntranceLaw::new(params);
    let rh = law.laminar_resistance_pa_s_m3;
    let speed_for = |u: f64| {
        let damper = LinearDamper::with_resistance(params, rh * law.factor(u));
        orifice_speed_amplitude(params, &damper, amplitude_m, omega_rad_s)
    };
    let residual = |u: f64| u - speed_for(u);

    let (mut lo, mut hi) = (0.0, speed_for(0.0));
    let (mut f_lo, mut f_hi) = (residual(lo), residual(hi));
    let mut iterations = 0;
    let mut side = 0i8;
    let mut u = hi;
    if f_hi != 0.0 {
        while iterations < 200 {
            iterations += 1;
            u = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
            if !(u > lo && u < hi) {
                u = 0.5 * (lo + hi);
            }
            let f = residual(u);
            if f == 0.0 || (hi - lo) <= 1e-14 * hi {
                break;
            }
            if f.signum() == f_hi.signum() {
                hi = u;
                f_hi = f;
                if side == 1 {
                    f_lo *= 0.5;
                }
                side = 1;
            } else {
                lo = u;
                f_lo = f;
                if side == -1 {
                    f_hi *= 0.5;
                }
                side = -1;
            }
        }
    }
    let factor = law.factor(u);
    let damper = LinearDamper::with_resistance(params, rh * factor);
    Ok(EquivalentLinear {
        damper,
        steady: damper.steady(amplitude_m, omega_rad_s),
        orifice_speed_amplitude_m_s: u,
        reynolds: law.reynolds(u),
        resistance_factor: factor,
        iterations,
    })
}
