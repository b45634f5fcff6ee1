//! Time-domain model of the damper: the states (ΔP, Q) advanced by an exact discretisation.
//!
//! Over one step of length h the orifice resistance R is frozen, which makes the state
//! equations linear with constant coefficients,
//!
//! ```text
//! ż = A·z + b·ẋ(t),   z = [ΔP, Q],   A = [[0, −k1], [k2, −k2·R]],   b = [k1·A_P, 0]
//! k1 = 2β/V0,  k2 = A_g/(ρ L_g),  A1 = k2·R,  A3 = k1·k2
//! ```
//!
//! and the piston rate ẋ is taken as linear over the step (first-order hold between the rates
//! at its two ends). The step is then the exact solution of that linear problem:
//!
//! ```text
//! z(h) = Φ·z0 + Γ0·b·ẋ0 + J·b·(ẋ1 − ẋ0)/h,
//! Φ = e^{Ah},  Γ0 = ∫₀ʰ e^{Aσ}dσ = A⁻¹(Φ − I),  J = ∫₀ʰ (h − σ)e^{Aσ}dσ = A⁻¹(Γ0 − h·I).
//! ```
//!
//! Φ comes from Cayley–Hamilton, `Φ = E·I + O·(A − μI)` with μ = −A1/2 and q² = A1²/4 − A3,
//! `E = e^{μh}cosh(qh)`, `O = e^{μh}sinh(qh)/q` (cos and sin for q² < 0), written with
//! `expm1` so that nothing overflows or cancels at any stiffness: the step is stable and
//! exact for the linear law at every h, including A1·h ≫ 1 (A1 up to 1e5 1/s at h = 1e-2 s
//! is tested). For the entrance law, R is evaluated at the flow extrapolated to mid-step,
//! which makes the scheme second order in h; since each step is the exact flow of a passive
//! linear system, no choice of R can make it unstable.
//!
//! The discretisation is cached on (R, h): for the linear law it is computed once.

use crate::{DamperParams, EntranceLaw};

/// Which orifice resistance law the time-domain model uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResistanceLaw {
    /// R = R_h (the paper's linear model).
    Laminar,
    /// R = c(|Q|/A_g)·R_h (the entrance effect).
    Entrance(EntranceLaw),
}

/// The immutable part of a time-domain damper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidDamperModel {
    /// A_P [m²].
    pub piston_area_m2: f64,
    /// k1 = 2β/V0 [Pa/m³].
    pub compliance_gain_pa_per_m3: f64,
    /// k2 = A_g/(ρ L_g) [m⁴/kg].
    pub inertance_gain_m4_per_kg: f64,
    /// R_h [Pa·s/m³].
    pub laminar_resistance_pa_s_m3: f64,
    /// The resistance law.
    pub law: ResistanceLaw,
}

/// The mutable state of a time-domain damper.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluidDamperState {
    /// ΔP = P1 − P2 [Pa].
    pub pressure_difference_pa: f64,
    /// Orifice volume flow Q from chamber 1 to chamber 2 [m³/s].
    pub flow_m3_s: f64,
    /// dQ/dt over the last step [m³/s²], used to extrapolate Q to mid-step.
    pub flow_rate_m3_s2: f64,
    cache: Option<Discretisation>,
}

/// One step's exact transition: z1 = Φ·z0 + g0·ẋ0 + g1·ẋ1.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Discretisation {
    resistance_pa_s_m3: f64,
    dt_s: f64,
    phi: [[f64; 2]; 2],
    g0: [f64; 2],
    g1: [f64; 2],
}

impl FluidDamperModel {
    /// A damper with the paper's linear law (R = R_h).
    pub fn laminar(params: &DamperParams) -> Self {
        Self::with_law(params, ResistanceLaw::Laminar)
    }

    /// A damper with the entrance-effect law.
    pub fn entrance(params: &DamperParams) -> Self {
        Self::with_law(params, ResistanceLaw::Entrance(EntranceLaw::new(params)))
    }

    fn with_law(params: &DamperParams, law: ResistanceLaw) -> Self {
        Self {
            piston_area_m2: params.piston_area_m2(),
            compliance_gain_pa_per_m3: params.compliance_gain_pa_per_m3(),
            inertance_gain_m4_per_kg: params.inertance_gain_m4_per_kg(),
            laminar_resistance_pa_s_m3: params.laminar_resistance_pa_s_m3(),
            law,
        }
    }

    /// The resisting force F = A_P·ΔP [N] of a state.
    #[inline]
    pub fn force_n(&self, state: &FluidDamperState) -> f64 {
        self.piston_area_m2 * state.pressure_difference_pa
    }

    /// The resistance used for a step of `dt_s` from `state` [Pa·s/m³].
    #[inline]
    pub fn step_resistance_pa_s_m3(&self, state: &FluidDamperState, dt_s: f64) -> f64 {
        match &self.law {
            ResistanceLaw::Laminar => self.laminar_resistance_pa_s_m3,
            ResistanceLaw::Entrance(law) => {
                let mid_flow = state.flow_m3_s + 0.5 * dt_s * state.flow_rate_m3_s2;
                law.resistance_for_flow(mid_flow)
            }
        }
    }

    /// Advances `state` by `dt_s` with the piston rate going linearly from `rate_start_m_s`
    /// to `rate_end_m_s` (positive rate compresses chamber 1).
    #[inline]
    pub fn step(
        &self,
        state: &mut FluidDamperState,
        dt_s: f64,
        rate_start_m_s: f64,
        rate_end_m_s: f64,
    ) {
        let resistance = self.step_resistance_pa_s_m3(state, dt_s);
        let disc = match state.cache {
            Some(d) if d.resistance_pa_s_m3 == resistance && d.dt_s == dt_s => d,
            _ => {
                let d = self.discretise(resistance, dt_s);
                state.cache = Some(d);
                d
            }
        };
        let p0 = state.pressure_difference_pa;
        let q0 = state.flow_m3_s;
        let p1 = disc.phi[0][0] * p0
            + disc.phi[0][1] * q0
            + disc.g0[0] * rate_start_m_s
            + disc.g1[0] * rate_end_m_s;
        let q1 = disc.phi[1][0] * p0
            + disc.phi[1][1] * q0
            + disc.g0[1] * rate_start_m_s
            + disc.g1[1] * rate_end_m_s;
        state.pressure_difference_pa = p1;
        state.flow_m3_s = q1;
        state.flow_rate_m3_s2 = (q1 - q0) / dt_s;
    }

    /// The exact transition of the frozen-R linear system over h.
    fn discretise(&self, resistance: f64, h: f64) -> Discretisation {
        let k1 = self.compliance_gain_pa_per_m3;
        let k2 = self.inertance_gain_m4_per_kg;
        let a1 = k2 * resistance;
        let a3 = k1 * k2;
        let half_a1 = 0.5 * a1;
        let q2 = half_a1 * half_a1 - a3;
        // e = e^{μh}cosh(qh), em1 = e − 1, o = e^{μh}sinh(qh)/q, all without cancellation.
        let (em1, o) = if q2 < 0.0 {
            let w = (-q2).sqrt();
            let (s_half, c_half) = (0.5 * w * h).sin_cos();
            let sin_wh = 2.0 * s_half * c_half;
            let cos_wh_m1 = -2.0 * s_half * s_half;
            let em = (-half_a1 * h).exp_m1();
            (em * (1.0 + cos_wh_m1) + cos_wh_m1, (1.0 + em) * sin_wh / w)
        } else if q2 > 0.0 {
            let q = q2.sqrt();
            let inv_2q = 0.5 / q;
            let m1 = ((q - half_a1) * h).exp_m1();
            let m2 = ((-half_a1 - q) * h).exp_m1();
            let o = if 2.0 * q * h > 0.5 {
                (m1 - m2) * inv_2q
            } else {
                (1.0 + m2) * (2.0 * q * h).exp_m1() * inv_2q
            };
            (0.5 * (m1 + m2), o)
        } else {
            let em = (-half_a1 * h).exp_m1();
            (em, h * (1.0 + em))
        };
        let e = 1.0 + em1;
        // A − μI = [[A1/2, −k1], [k2, −A1/2]].
        let phi = [[e + o * half_a1, -o * k1], [o * k2, e - o * half_a1]];
        // First column of N = Φ − I.
        let n00 = em1 + o * half_a1;
        let n10 = o * k2;
        // A⁻¹ = (1/A3)·[[−A1, k1], [−k2, 0]]; Γ0 = A⁻¹N, J = A⁻¹(Γ0 − h·I).
        let inv_a3 = 1.0 / a3;
        let gamma00 = (k1 * n10 - a1 * n00) * inv_a3;
        let gamma10 = -k2 * n00 * inv_a3;
        let r0 = gamma00 - h;
        let j00 = (k1 * gamma10 - a1 * r0) * inv_a3;
        let j10 = -k2 * r0 * inv_a3;
        let b = k1 * self.piston_area_m2;
        let b_over_h = b / h;
        Discretisation {
            resistance_pa_s_m3: resistance,
            dt_s: h,
            phi,
            g0: [b * gamma00 - b_over_h * j00, b * gamma10 - b_over_h * j10],
            g1: [b_over_h * j00, b_over_h * j10],
        }
    }
}

/// An axial force element driven by an elongation history: the interface a strut uses.
///
/// Sign convention: elongation δ and its rate are positive when the element extends; the
/// returned tension is positive when the element pulls its two ends together.
pub trait AxialForceElement {
    /// The current tension [N].
    fn tension_n(&self) -> f64;
    /// Advances the internal state by `dt_s`, the elongation rate going linearly from
    /// `rate_start_m_s` to `rate_end_m_s`, the elongation ending at `elongation_end_m`.
    fn advance(&mut self, dt_s: f64, elongation_end_m: f64, rate_start_m_s: f64, rate_end_m_s: f64);
    /// Returns to rest (all internal states zero).
    fn reset(&mut self);
}

/// The fluid damper as a reusable strut force element: model plus state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidDamperElement {
    /// The immutable model.
    pub model: FluidDamperModel,
    /// The state.
    pub state: FluidDamperState,
}

impl FluidDamperElement {
    /// An element at rest.
    pub fn new(model: FluidDamperModel) -> Self {
        Self {
            model,
            state: FluidDamperState::default(),
        }
    }

    /// ΔP [Pa].
    pub fn pressure_difference_pa(&self) -> f64 {
        self.state.pressure_difference_pa
    }

    /// Q [m³/s].
    pub fn flow_m3_s(&self) -> f64 {
        self.state.flow_m3_s
    }
}

impl AxialForceElement for FluidDamperElement {
    #[inline]
    fn tension_n(&self) -> f64 {
        self.model.force_n(&self.state)
    }

    #[inline]
    fn advance(
        &mut self,
        dt_s: f64,
        _elongation_end_m: f64,
        rate_start_m_s: f64,
        rate_end_m_s: f64,
    ) {
        self.model
            .step(&mut self.state, dt_s, rate_start_m_s, rate_end_m_s);
    }

    fn reset(&mut self) {
        self.state = FluidDamperState::default();
    }
}
