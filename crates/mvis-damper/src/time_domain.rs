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
    /// A_P \[m²\].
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
    /// ΔP = P1 − P2 \[Pa\].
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
    inv_dt_per_s: f64,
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

    /// The resisting force F = A_P·ΔP \[N\] of a state.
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
        state.flow_rate_m3_s2 = (q1 - q0) * disc.inv_dt_per_s;
    }

    /// The exact transition of the frozen-R linear system over h.
    ///
    /// Every entry of Φ, Γ0·b and J·b is linear in (E − 1, O, h) with coefficients that
    /// depend on R only. With s = A1/A3 = R/k1 and t = 1 − s·A1/2 (first columns, the only
    /// ones b = [k1·A_P, 0] needs):
    ///
    /// ```text
    /// Γ0·e1 = [ t·O − s·(E−1),                       −(E−1 + O·A1/2)/k1 ]
    /// J·e1  = [ (s² − 1/A3)(E−1) − (A1/(2A3) + s·t)·O + s·h,   (s·(E−1) − t·O + h)/k1 ]
    /// ```
    ///
    /// so the coefficients are formed while the series run, and each entry then costs one
    /// multiply–add level (the step is a serial chain through R: its latency is its cost).
    #[inline(always)]
    fn discretise(&self, resistance: f64, h: f64) -> Discretisation {
        let k1 = self.compliance_gain_pa_per_m3;
        let k2 = self.inertance_gain_m4_per_kg;
        let a3 = k1 * k2;
        let half_a1 = 0.5 * k2 * resistance;
        let q2 = half_a1 * half_a1 - a3;
        let (em1, o) = exponential_parts(-half_a1 * h, q2 * h * h, h);

        // Coefficients (off the critical path).
        let inv_k1 = 1.0 / k1;
        let inv_a3 = 1.0 / a3;
        let s = resistance * inv_k1;
        let t = 1.0 - s * half_a1;
        let b = k1 * self.piston_area_m2;
        let b_over_h = b / h;
        // [coefficient of E − 1, coefficient of O, constant].
        let gamma0 = [-s, t, 0.0];
        let gamma1 = [-inv_k1, -inv_k1 * half_a1, 0.0];
        let j0 = [s * s - inv_a3, -(inv_a3 * half_a1 + s * t), s * h];
        let j1 = [inv_k1 * s, -inv_k1 * t, inv_k1 * h];
        let g1c = |j: [f64; 3]| j.map(|c| b_over_h * c);
        let g0c = |g: [f64; 3], j: [f64; 3]| [0, 1, 2].map(|i| b * g[i] - b_over_h * j[i]);
        let (g0_0, g0_1, g1_0, g1_1) = (g0c(gamma0, j0), g0c(gamma1, j1), g1c(j0), g1c(j1));
        let at = |c: [f64; 3]| c[0] * em1 + c[1] * o + c[2];

        let e = 1.0 + em1;
        // A − μI = [[A1/2, −k1], [k2, −A1/2]].
        let phi = [[e + o * half_a1, -o * k1], [o * k2, e - o * half_a1]];
        Discretisation {
            resistance_pa_s_m3: resistance,
            dt_s: h,
            phi,
            g0: [at(g0_0), at(g0_1)],
            g1: [at(g1_0), at(g1_1)],
            inv_dt_per_s: 1.0 / h,
        }
    }
}

/// The scalar parts of Φ = e^{Ah} for y = μh and x = q²h² (either sign): `em1 = E − 1` and
/// `O`, where `E = e^{y}·C(x)`, `O = h·e^{y}·S(x)` with
///
/// ```text
/// C(x) = Σ xⁿ/(2n)!   = cosh √x  (cos √−x for x < 0)
/// S(x) = Σ xⁿ/(2n+1)! = sinh √x / √x  (sin √−x / √−x)
/// ```
///
/// Both are entire in x, so one series serves all three root cases with no square root, no
/// trigonometric call and no division. For |x| ≤ 1 the series are summed to below one ulp
/// (Estrin's scheme, for a short dependency chain: this is the hot path of every strut
/// step); e^y − 1 likewise for |y| ≤ ½. Larger arguments (stiff dampers at long steps) take
/// the transcendental forms, written so that nothing overflows or cancels.
#[inline(always)]
fn exponential_parts(y: f64, x: f64, h: f64) -> (f64, f64) {
    if x.abs() <= 1.0 {
        let (cm1, s) = cosh_sinhc_series(x);
        let em = if y.abs() <= 0.5 {
            expm1_series(y)
        } else {
            y.exp_m1()
        };
        (em * (1.0 + cm1) + cm1, (1.0 + em) * h * s)
    } else {
        exponential_parts_transcendental(y, x, h)
    }
}

/// `[1/first!, 1/(first + step)!, 1/(first + 2·step)!, …]`, evaluated at compile time. Every
/// factorial up to 22! is exact in f64, so each entry is the correctly rounded reciprocal.
const fn reciprocal_factorials<const N: usize>(first: usize, step: usize) -> [f64; N] {
    let mut out = [0.0; N];
    let mut factorial = 1.0;
    let mut m = 1;
    let mut k = 0;
    while k < N {
        let target = first + k * step;
        while m <= target {
            factorial *= m as f64;
            m += 1;
        }
        out[k] = 1.0 / factorial;
        k += 1;
    }
    out
}

/// `(C(x) − 1, S(x))` by their Taylor series, for |x| ≤ 1: truncation below 1/20! ≈ 4e-19.
#[inline]
fn cosh_sinhc_series(x: f64) -> (f64, f64) {
    const C: [f64; 9] = reciprocal_factorials(2, 2); // 1/(2n + 2)!
    const S: [f64; 10] = reciprocal_factorials(1, 2); // 1/(2n + 1)!
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let c = (C[0] + C[1] * x)
        + x2 * (C[2] + C[3] * x)
        + x4 * ((C[4] + C[5] * x) + x2 * (C[6] + C[7] * x))
        + x8 * C[8];
    let s = (S[0] + S[1] * x)
        + x2 * (S[2] + S[3] * x)
        + x4 * ((S[4] + S[5] * x) + x2 * (S[6] + S[7] * x))
        + x8 * (S[8] + S[9] * x);
    (x * c, s)
}

/// e^y − 1 by its Taylor series, for |y| ≤ ½: truncation below 0.5¹⁴/15! ≈ 5e-17 relative.
#[inline]
fn expm1_series(y: f64) -> f64 {
    const E: [f64; 14] = reciprocal_factorials(1, 1); // 1/(n + 1)!
    let y2 = y * y;
    let y4 = y2 * y2;
    let y8 = y4 * y4;
    let lo = ((E[0] + E[1] * y) + y2 * (E[2] + E[3] * y))
        + y4 * ((E[4] + E[5] * y) + y2 * (E[6] + E[7] * y));
    let hi = ((E[8] + E[9] * y) + y2 * (E[10] + E[11] * y)) + y4 * (E[12] + E[13] * y);
    y * (lo + y8 * hi)
}

/// [`exponential_parts`] through exp, sin and cos, for any arguments.
fn exponential_parts_transcendental(y: f64, x: f64, h: f64) -> (f64, f64) {
    // e = e^y·cosh(qh), em1 = e − 1, o = e^y·sinh(qh)/q, all without cancellation.
    if x < 0.0 {
        let wh = (-x).sqrt();
        let (s_half, c_half) = (0.5 * wh).sin_cos();
        let sin_wh = 2.0 * s_half * c_half;
        let cos_wh_m1 = -2.0 * s_half * s_half;
        let em = y.exp_m1();
        (
            em * (1.0 + cos_wh_m1) + cos_wh_m1,
            (1.0 + em) * h * sin_wh / wh,
        )
    } else if x > 0.0 {
        let qh = x.sqrt();
        let m1 = (qh + y).exp_m1();
        let m2 = (y - qh).exp_m1();
        let o = if 2.0 * qh > 0.5 {
            (m1 - m2) * (0.5 * h / qh)
        } else {
            (1.0 + m2) * (2.0 * qh).exp_m1() * (0.5 * h / qh)
        };
        (0.5 * (m1 + m2), o)
    } else {
        let em = y.exp_m1();
        (em, h * (1.0 + em))
    }
}

/// An axial force element driven by an elongation history: the interface a strut uses.
///
/// Sign convention: elongation δ and its rate are positive when the element extends; the
/// returned tension is positive when the element pulls its two ends together.
pub trait AxialForceElement {
    /// The current tension \[N\].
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

    /// ΔP \[Pa\].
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::excessive_precision)]
mod tests {
    use super::*;

    /// Against 40-digit references (mpmath: e^y·cos √−x − 1 and e^y·sin √−x / √−x, or the
    /// cosh/sinh forms for x > 0) across the series range, including its corners: O within
    /// 2 ulps, and E − 1 within 2 ulps of the scale of the terms it sums,
    /// max(|E − 1|, min(1, |y| + |x|)) (E − 1 cancels when e^y − 1 and C − 1 have opposite
    /// signs; its error on the scale of E is what Φ inherits).
    #[test]
    fn series_parts_match_high_precision_references() {
        #[rustfmt::skip]
        let refs: [(f64, f64, f64, f64); 12] = [
            (-8e-3, -2.195e-4, -0.0080769586740929057161, 0.99199562340114363998),
            (-0.5, -1.0, -0.67229008597754016809, 0.51037795154457280535),
            (-0.5, 1.0, -0.064074284575721012109, 0.71279555527584915896),
            (0.5, -1.0, -0.10919209570687138044, 1.3873511113297633557),
            (0.5, 1.0, 1.5441098650253491231, 1.9375792053127156995),
            (-0.3, 0.7, 0.015587000125289546238, 0.8303229309211639965),
            (-1e-9, -2e-12, -1.0009999994989998958e-9, 0.99999999899966666717),
            (-0.25, -0.999, -0.57888444264385003771, 0.65545554314101797994),
            (-0.1, 0.0, -0.095162581964040431859, 0.90483741803595956814),
            (0.0, -0.3, -0.14628729977526629894, 0.95074466511781171036),
            (-0.45, 0.01, -0.35918104995039994221, 0.63869139669113368811),
            (-0.02, 0.9, 0.45537834337748131221, 1.1339883809025845498),
        ];
        for (y, x, em1_ref, o_ref) in refs {
            let (em1, o) = exponential_parts(y, x, 1.0);
            let scale = em1_ref.abs().max((y.abs() + x.abs()).min(1.0));
            let (de, d_o) = ((em1 - em1_ref) / scale, (o - o_ref) / o_ref);
            assert!(
                de.abs() <= 2.0 * f64::EPSILON && d_o.abs() <= 2.0 * f64::EPSILON,
                "y = {y}, x = {x}: E − 1 off by {de:e} (of its scale), O by {d_o:e}"
            );
        }
    }

    /// The series path against the transcendental one over a grid of the series range,
    /// where both are valid: they agree to the few ulps the transcendental forms lose
    /// (relative 2e-15 of E and of O).
    #[test]
    fn series_parts_match_transcendental_parts() {
        let h = 1e-5;
        let mut worst: f64 = 0.0;
        for i in 0..=400 {
            let x = -1.0 + 2.0 * i as f64 / 400.0;
            for j in 0..=100 {
                let y = -0.5 + j as f64 / 100.0;
                let (em1_s, o_s) = exponential_parts(y, x, h);
                let (em1_t, o_t) = exponential_parts_transcendental(y, x, h);
                // em1 is compared on the scale of E (it is E − 1), o on its own scale.
                let e = 1.0 + em1_t.abs();
                worst = worst.max((em1_s - em1_t).abs() / e);
                worst = worst.max((o_s - o_t).abs() / o_t.abs());
            }
        }
        assert!(
            worst < 2e-15,
            "series and transcendental parts differ by {worst:e}"
        );
    }

    /// Tiny arguments, where the transcendental forms cancel and the series must not: E − 1
    /// and O against their leading Taylor terms.
    #[test]
    fn series_parts_keep_full_precision_for_tiny_arguments() {
        let (y, x, h) = (-1e-9, -2e-12, 1e-6);
        let (em1, o) = exponential_parts(y, x, h);
        let em1_ref = y + 0.5 * y * y + 0.5 * x + 0.5 * x * y;
        let o_ref = h * (1.0 + y + x / 6.0);
        assert!(
            ((em1 - em1_ref) / em1_ref).abs() < 1e-14,
            "{em1:e} vs {em1_ref:e}"
        );
        assert!(((o - o_ref) / o_ref).abs() < 1e-15, "{o:e} vs {o_ref:e}");
    }
}
