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
//! For the linear law the transition is computed once per step size and cached; for the
//! entrance law it is evaluated directly on every step, with R continued from the previous
//! step's mid-step flow ([`FlowAnchor`]: the same value to rounding, with a shorter
//! dependency chain than two square roots).
//!
//! Precision: the transition is exact to rounding, with a conditioning that grows for
//! strongly overdamped dampers at short steps, ~max(1, A1/ω)³/min(1, ωh) ulps with
//! ω = √A3 (tested against Van Loan's augmented exponential).

use crate::{DamperParams, EntranceLaw, FlowAnchor};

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
    piston_area_m2: f64,
    /// k1 = 2β/V0 [Pa/m³].
    compliance_gain_pa_per_m3: f64,
    /// k2 = A_g/(ρ L_g) [m⁴/kg].
    inertance_gain_m4_per_kg: f64,
    /// R_h [Pa·s/m³].
    laminar_resistance_pa_s_m3: f64,
    /// The resistance law.
    law: ResistanceLaw,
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
    /// The last step's mid-step flow on the entrance law, from which the next step's
    /// resistance is continued (see [`FlowAnchor`]).
    anchor: FlowAnchor,
}

/// One step's exact transition for the laminar law (R = R_h): z1 = Φ·z0 + g0·ẋ0 + g1·ẋ1.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Discretisation {
    /// What it was computed for: the model's [k1, k2, R_h, A_P] and the step.
    model_key: [f64; 4],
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

    /// The resisting force F = A_P·ΔP \[N\] of a state.
    #[inline]
    pub fn force_n(&self, state: &FluidDamperState) -> f64 {
        self.piston_area_m2 * state.pressure_difference_pa
    }

    /// The resistance used for a step of `dt_s` from `state` [Pa·s/m³].
    #[inline]
    pub fn step_resistance_pa_s_m3(&self, state: &FluidDamperState, dt_s: f64) -> f64 {
        self.step_resistance(state, dt_s).value()
    }

    /// The step's resistance as R = R_h + g·w: the entrance law at the flow extrapolated to
    /// mid-step.
    #[inline(always)]
    fn step_resistance(&self, state: &FluidDamperState, dt_s: f64) -> StepResistance {
        let base = self.laminar_resistance_pa_s_m3;
        match &self.law {
            ResistanceLaw::Laminar => StepResistance {
                base,
                gain: 0.0,
                w: 0.0,
            },
            ResistanceLaw::Entrance(law) => {
                let (gain, w) =
                    law.excess_resistance_terms_near(mid_flow(state, dt_s), &state.anchor);
                StepResistance { base, gain, w }
            }
        }
    }

    /// Advances `state` by `dt_s` with the piston rate going linearly from `rate_start_m_s`
    /// to `rate_end_m_s` (positive rate compresses chamber 1).
    #[inline(always)]
    pub fn step(
        &self,
        state: &mut FluidDamperState,
        dt_s: f64,
        rate_start_m_s: f64,
        rate_end_m_s: f64,
    ) {
        let z0 = [state.pressure_difference_pa, state.flow_m3_s];
        let (z1, flow_change) = match &self.law {
            // R is constant: the transition is computed once and cached (recomputed if the
            // step or the model's public fields change).
            ResistanceLaw::Laminar => {
                let disc = match state.cache {
                    Some(d) if d.dt_s == dt_s && d.model_key == self.key() => d,
                    _ => {
                        let d = self.discretise(self.step_resistance(state, dt_s), dt_s);
                        state.cache = Some(d);
                        d
                    }
                };
                let z1 = disc.apply(z0, rate_start_m_s, rate_end_m_s);
                (z1, z1[1] - z0[1])
            }
            // R changes on every step: the step is evaluated directly, never tabulated.
            ResistanceLaw::Entrance(law) => {
                let resistance = self.step_resistance(state, dt_s);
                // The exact anchor for the next step, computed off the serial chain.
                state.anchor = law.anchor_at(mid_flow(state, dt_s));
                let dz = self.frozen_step(resistance, dt_s, z0, rate_start_m_s, rate_end_m_s);
                ([z0[0] + dz[0], z0[1] + dz[1]], dz[1])
            }
        };
        [state.pressure_difference_pa, state.flow_m3_s] = z1;
        // A multiply, not a divide: this is on the chain into the next step's R.
        state.flow_rate_m3_s2 = flow_change * (1.0 / dt_s);
    }

    /// The change z1 − z0 over the exact step of the frozen-R linear system over h from z0,
    /// with the piston rate going linearly from `rate_start` to `rate_end`.
    ///
    /// Every entry of Φ, Γ0·b and J·b is linear in (E − 1, O, h) with coefficients that
    /// depend on R only. With s = A1/A3 = R/k1 and t = 1 − s·A1/2 (first columns, the only
    /// ones b = [k1·A_P, 0] needs):
    ///
    /// ```text
    /// Φ     = I + (E−1)·I + O·[[A1/2, −k1], [k2, −A1/2]]
    /// Γ0·e1 = [ t·O − s·(E−1),                       −(E−1 + O·A1/2)/k1 ]
    /// J·e1  = [ (s² − 1/A3)(E−1) − (A1/(2A3) + s·t)·O + s·h,   (s·(E−1) − t·O + h)/k1 ]
    /// ```
    ///
    /// so z1 − z0 = α·(E − 1) + β·O + γ, where α, β, γ (one pair each) combine those
    /// coefficients with z0 and the rates.
    ///
    /// The step is a serial chain (the flow of one step sets the resistance of the next),
    /// so its latency is its cost, and the arithmetic is arranged for a short chain from
    /// the law's w to the change: x and y are formed from w directly, α and β are
    /// polynomials in R whose coefficients are ready before R is, and the change costs two
    /// multiply–add levels after the series. It is returned as a change so that the flow
    /// rate the next step extrapolates with needs no subtraction.
    #[inline(always)]
    fn frozen_step(
        &self,
        resistance: StepResistance,
        h: f64,
        z0: [f64; 2],
        rate_start: f64,
        rate_end: f64,
    ) -> [f64; 2] {
        let k1 = self.compliance_gain_pa_per_m3;
        let k2 = self.inertance_gain_m4_per_kg;
        let a3 = k1 * k2;
        // The series take y = −m and x = q²h² = m² − A3·h², where m = A1·h/2 = m0 + m1·w
        // with w from the resistance law; both are formed from w directly (x as a quadratic
        // in w), not through R and m, to keep the chain from w short.
        let half_k2_h = 0.5 * k2 * h;
        let (m0, m1, w) = (
            resistance.base * half_k2_h,
            resistance.gain * half_k2_h,
            resistance.w,
        );
        let y = -(m0 + m1 * w);
        let x = (m0 * m0 - a3 * (h * h) + (2.0 * m0 * m1) * w) + (m1 * m1) * (w * w);

        // α, β·h and γ as polynomials in R, their coefficients combining z0 and the rates
        // (these are ready long before R, which waits on the law's w; R then reaches α and β
        // in a few multiply–adds). With b0 = b·ẋ0, b1 = b·(ẋ1 − ẋ0)/h:
        //   α_p = (p0 − b1/A3) − (b0/k1)·R + (b1/k1²)·R²
        //   β_p = (b0 − k1·q0) + (k2·p0/2 − 3·b1/(2k1))·R − (b0·k2/(2k1))·R² + (b1·k2/(2k1²))·R³
        //   γ_p = (b1·h/k1)·R
        //   α_q = (q0 − b0/k1) + (b1/k1²)·R
        //   β_q = (k2·p0 − b1/k1) − (k2/2)·(q0 + b0/k1)·R + (b1·k2/(2k1²))·R²
        //   γ_q = b1·h/k1
        let [p0, q0] = z0;
        let inv_k1 = 1.0 / k1;
        let half_k2 = 0.5 * k2;
        let b = k1 * self.piston_area_m2;
        let b0_k1 = b * rate_start * inv_k1;
        // 1/h as in `step`'s flow rate, so that one division serves both.
        let b1_k1 = b * (rate_end - rate_start) * (1.0 / h) * inv_k1;
        let b1_k1k1 = b1_k1 * inv_k1;
        let r = resistance.value();
        let r2 = r * r;
        let alpha_p = (p0 - b1_k1 / k2 - b0_k1 * r) + b1_k1k1 * r2;
        let betah_p = (h * (k1 * (b0_k1 - q0)) + h * (half_k2 * p0 - 1.5 * b1_k1) * r)
            + r2 * (h * half_k2 * (b1_k1k1 * r - b0_k1));
        let gamma_p = (b1_k1 * h) * r;
        let alpha_q = (q0 - b0_k1) + b1_k1k1 * r;
        let betah_q = (h * (k2 * p0 - b1_k1) - (h * half_k2 * (q0 + b0_k1)) * r)
            + (h * half_k2 * b1_k1k1) * r2;
        let gamma_q = b1_k1 * h;
        if x.abs() <= 1.0 {
            // E − 1 = em + e·x·c and O = e·h·S with e = e^y and C − 1 = x·c: grouped so
            // that only the last multiply waits for e.
            let (em, c, s) = series_parts(y, x);
            let e = 1.0 + em;
            let z = |alpha: f64, betah: f64, gamma: f64| {
                (alpha * em + gamma) + e * ((alpha * x) * c + betah * s)
            };
            [z(alpha_p, betah_p, gamma_p), z(alpha_q, betah_q, gamma_q)]
        } else {
            // O/h from the transcendental forms (h enters them as a factor only).
            let (em1, o_per_h) = exponential_parts_transcendental(y, x, 1.0);
            [
                alpha_p * em1 + (betah_p * o_per_h + gamma_p),
                alpha_q * em1 + (betah_q * o_per_h + gamma_q),
            ]
        }
    }

    /// The fields a cached transition depends on.
    #[inline]
    fn key(&self) -> [f64; 4] {
        [
            self.compliance_gain_pa_per_m3,
            self.inertance_gain_m4_per_kg,
            self.laminar_resistance_pa_s_m3,
            self.piston_area_m2,
        ]
    }

    /// The transition over h as a matrix, z1 = Φ·z0 + g0·ẋ0 + g1·ẋ1: from
    /// [`Self::frozen_step`] for unit inputs.
    fn discretise(&self, resistance: StepResistance, h: f64) -> Discretisation {
        let step = |z0: [f64; 2], r0: f64, r1: f64| self.frozen_step(resistance, h, z0, r0, r1);
        let (c0, c1) = (step([1.0, 0.0], 0.0, 0.0), step([0.0, 1.0], 0.0, 0.0));
        Discretisation {
            model_key: self.key(),
            dt_s: h,
            phi: [[1.0 + c0[0], c1[0]], [c0[1], 1.0 + c1[1]]],
            g0: step([0.0, 0.0], 1.0, 0.0),
            g1: step([0.0, 0.0], 0.0, 1.0),
        }
    }
}

/// The flow extrapolated to mid-step, at which a step evaluates the entrance law [m³/s].
#[inline(always)]
fn mid_flow(state: &FluidDamperState, dt_s: f64) -> f64 {
    state.flow_m3_s + 0.5 * dt_s * state.flow_rate_m3_s2
}

/// A step's resistance R = base + gain·w \[Pa·s/m³\], kept in parts so that the step can
/// scale them before the sum.
#[derive(Clone, Copy, Debug)]
struct StepResistance {
    base: f64,
    gain: f64,
    w: f64,
}

impl StepResistance {
    #[inline(always)]
    fn value(self) -> f64 {
        self.base + self.gain * self.w
    }
}

impl Discretisation {
    #[inline]
    fn apply(&self, z0: [f64; 2], rate_start: f64, rate_end: f64) -> [f64; 2] {
        [0, 1].map(|i| {
            self.phi[i][0] * z0[0]
                + self.phi[i][1] * z0[1]
                + self.g0[i] * rate_start
                + self.g1[i] * rate_end
        })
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
/// trigonometric call and no division: see [`series_parts`], for |x| ≤ 1 (the whole range a
/// rigid-body step uses). Larger arguments (stiff dampers at long steps) take the
/// transcendental forms, written so that nothing overflows or cancels.
///
/// The step itself combines the parts of [`series_parts`] directly (see
/// [`FluidDamperModel::frozen_step`]); this composition is what the tests hold against
/// high-precision references.
#[cfg(test)]
fn exponential_parts(y: f64, x: f64, h: f64) -> (f64, f64) {
    if x.abs() <= 1.0 {
        let (em, c, s) = series_parts(y, x);
        let e = 1.0 + em;
        // E − 1 = e^y·C − 1 = (e^y − 1) + e^y·(C − 1), with C − 1 = x·c.
        (em + e * (x * c), e * h * s)
    } else {
        exponential_parts_transcendental(y, x, h)
    }
}

/// `(e^y − 1, (C(x) − 1)/x, S(x))` for |x| ≤ 1, by series summed to below one ulp of their
/// scale (Estrin's scheme, for a short dependency chain: this is the hot path of every strut
/// step). The terms needed depend on the size of the arguments, so each series has a short
/// form for the small arguments of typical steps (|x| ≤ 1/16, |y| ≤ 1/32; 6 and 8 terms)
/// and a long one up to |x| ≤ 1 and |y| ≤ ½; e^y − 1 beyond ½ comes from `exp_m1`.
#[inline(always)]
fn series_parts(y: f64, x: f64) -> (f64, f64, f64) {
    let (c, s) = if x.abs() <= 1.0 / 16.0 {
        cosh_sinhc_series_short(x)
    } else {
        cosh_sinhc_series(x)
    };
    let ya = y.abs();
    let em = if ya <= 1.0 / 32.0 {
        expm1_series_short(y)
    } else if ya <= 0.5 {
        expm1_series(y)
    } else {
        y.exp_m1()
    };
    (em, c, s)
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

/// `((C(x) − 1)/x, S(x))` by their Taylor series, for |x| ≤ 1: truncation below
/// 1/20! ≈ 4e-19.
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
    (c, s)
}

/// `((C(x) − 1)/x, S(x))` for |x| ≤ 1/16: six terms each, truncation below
/// 16⁻⁶/14! ≈ 7e-19 in the first and 16⁻⁶/13! ≈ 1e-17 in S.
#[inline]
fn cosh_sinhc_series_short(x: f64) -> (f64, f64) {
    const C: [f64; 6] = reciprocal_factorials(2, 2); // 1/(2n + 2)!
    const S: [f64; 6] = reciprocal_factorials(1, 2); // 1/(2n + 1)!
    let x2 = x * x;
    let x4 = x2 * x2;
    let c = ((C[0] + C[1] * x) + x2 * (C[2] + C[3] * x)) + x4 * (C[4] + C[5] * x);
    let s = ((S[0] + S[1] * x) + x2 * (S[2] + S[3] * x)) + x4 * (S[4] + S[5] * x);
    (c, s)
}

/// e^y − 1 for |y| ≤ 1/32: eight terms, truncation below 32⁻⁸/9! ≈ 2.5e-18 relative.
#[inline]
fn expm1_series_short(y: f64) -> f64 {
    const E: [f64; 8] = reciprocal_factorials(1, 1); // 1/(n + 1)!
    let y2 = y * y;
    let y4 = y2 * y2;
    let lo = (E[0] + E[1] * y) + y2 * (E[2] + E[3] * y);
    let hi = (E[4] + E[5] * y) + y2 * (E[6] + E[7] * y);
    y * (lo + y4 * hi)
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

    /// e^{M} of a 4×4 matrix by scaling and squaring of the Taylor series (independent of
    /// the closed forms above).
    fn expm4(m: [[f64; 4]; 4]) -> [[f64; 4]; 4] {
        let mul = |a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]| {
            let mut c = [[0.0; 4]; 4];
            for i in 0..4 {
                for j in 0..4 {
                    c[i][j] = (0..4).map(|k| a[i][k] * b[k][j]).sum();
                }
            }
            c
        };
        let norm = (0..4)
            .map(|j| (0..4).map(|i| m[i][j].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let squarings = (norm / 0.125).log2().ceil().max(0.0) as i32;
        let scale = 0.5f64.powi(squarings);
        let a = m.map(|row| row.map(|v| v * scale));
        let mut sum = [[0.0; 4]; 4];
        let mut term = [[0.0; 4]; 4];
        for i in 0..4 {
            sum[i][i] = 1.0;
            term[i][i] = 1.0;
        }
        for k in 1..=20 {
            term = mul(&term, &a).map(|row| row.map(|v| v / f64::from(k)));
            for i in 0..4 {
                for j in 0..4 {
                    sum[i][j] += term[i][j];
                }
            }
        }
        for _ in 0..squarings {
            sum = mul(&sum, &sum);
        }
        sum
    }

    /// The step's transition against Van Loan's augmented exponential: with
    /// M = [[A, b, 0], [0, 0, 1], [0, 0, 0]], e^{Mh} holds Φ, Γ0·b and J·b. Checked in
    /// balanced units (ΔP/√k1, Q/√k2), block by block, over step sizes and resistances that
    /// reach every evaluation tier of the series (both lengths of each, and exp_m1) and the
    /// transcendental forms, in all three root cases; with R given whole and split as
    /// R_h + g·w, as the entrance law gives it.
    ///
    /// Tolerance: 16 ε·κ relative to each block, κ = max(1, A1/ω)³ / min(1, ωh), ω = √A3.
    /// κ is the measured conditioning of writing Γ0·b and J·b through E − 1 and O: for a
    /// strongly overdamped damper (A1 ≫ ω) at a short step the slow pole A3/A1 is a small
    /// difference of large terms. At A1 ≤ ω the blocks agree to a few 1e-15 at steps from
    /// 1e-4 s up, and to ~1e-13 at 1e-6 s; at A1 = 95ω, h = 1e-6 s, J·b keeps 7 digits.
    #[test]
    fn step_transition_matches_augmented_matrix_exponential_in_every_tier() {
        let p = DamperParams::PAPER_TABLE4;
        let model = FluidDamperModel::laminar(&p);
        let (k1, k2) = (
            model.compliance_gain_pa_per_m3,
            model.inertance_gain_m4_per_kg,
        );
        let b = k1 * model.piston_area_m2;
        let omega = (k1 * k2).sqrt();
        let rh = model.laminar_resistance_pa_s_m3;
        let (mut x_tiers, mut y_tiers) = ([0; 3], [0; 3]);
        let mut worst: f64 = 0.0;
        for h in [1e-6, 1e-5, 4e-5, 1e-4, 3e-4, 1e-3] {
            // Around the repeated root too: R = 2ω/k2.
            for c in [1.0, 2.0, 5.0, 2.0 * omega / (k2 * rh), 20.0, 100.0] {
                let r = c * rh;
                let y = -0.5 * k2 * r * h;
                let x = y * y - k1 * k2 * h * h;
                x_tiers[if x.abs() <= 1.0 / 16.0 {
                    0
                } else if x.abs() <= 1.0 {
                    1
                } else {
                    2
                }] += 1;
                if x.abs() <= 1.0 {
                    let ya = y.abs();
                    y_tiers[if ya <= 1.0 / 32.0 {
                        0
                    } else if ya <= 0.5 {
                        1
                    } else {
                        2
                    }] += 1;
                }
                // Balanced: ζ̃ = [ΔP/√k1, Q/√k2, u/σu, u̇/σv].
                let su = omega * k1.sqrt() / b;
                let sv = omega * su;
                let a1 = k2 * r;
                #[rustfmt::skip]
                let m = [
                    [0.0, -omega * h, b / k1.sqrt() * su * h, 0.0],
                    [omega * h, -a1 * h, 0.0, 0.0],
                    [0.0, 0.0, 0.0, sv / su * h],
                    [0.0, 0.0, 0.0, 0.0],
                ];
                let e = expm4(m);
                let d = [k1.sqrt(), k2.sqrt()];
                let split = StepResistance {
                    base: rh,
                    gain: (r - rh) / 0.37,
                    w: 0.37,
                };
                let whole = StepResistance {
                    base: r,
                    gain: 0.0,
                    w: 0.0,
                };
                for resistance in [whole, split] {
                    let disc = model.discretise(resistance, h);
                    let mut err: f64 = 0.0;
                    let mut scale = [0.0f64; 3];
                    let mut diff = [0.0f64; 3];
                    for i in 0..2 {
                        // Φ, Γ0·b = g0 + g1 and J·b = g1·h, in balanced units.
                        let ours = [
                            [disc.phi[i][0] * d[0] / d[i], disc.phi[i][1] * d[1] / d[i]],
                            [(disc.g0[i] + disc.g1[i]) * su / d[i], 0.0],
                            [disc.g1[i] * h * sv / d[i], 0.0],
                        ];
                        let theirs = [[e[i][0], e[i][1]], [e[i][2], 0.0], [e[i][3], 0.0]];
                        for k in 0..3 {
                            for j in 0..2 {
                                scale[k] = scale[k].max(theirs[k][j].abs());
                                diff[k] = diff[k].max((ours[k][j] - theirs[k][j]).abs());
                            }
                        }
                    }
                    for k in 0..3 {
                        err = err.max(diff[k] / scale[k]);
                    }
                    let conditioning = (a1 / omega).max(1.0).powi(3) / (omega * h).min(1.0);
                    let tolerance = 16.0 * f64::EPSILON * conditioning;
                    assert!(
                        err <= tolerance,
                        "h = {h}, R = {c}·R_h (x = {x}, y = {y}): {err:e} > {tolerance:e}"
                    );
                    worst = worst.max(err);
                }
            }
        }
        assert!(x_tiers.iter().all(|&n| n > 0), "x tiers {x_tiers:?}");
        assert!(y_tiers.iter().all(|&n| n > 0), "y tiers {y_tiers:?}");
        assert!(worst > 0.0);
    }

    /// Stepping with the flow anchor (the resistance continued from the last step's flow)
    /// against stepping with the anchor cleared before every step (the direct square roots):
    /// over ten 50 Hz cycles at 1 mm the forces agree to 1e-12 of their peak, and the
    /// anchored path was taken on most steps.
    #[test]
    fn anchored_steps_equal_direct_steps() {
        let p = DamperParams::PAPER_TABLE4;
        let model = FluidDamperModel::entrance(&p);
        let ResistanceLaw::Entrance(law) = model.law else {
            unreachable!()
        };
        let (dt, w) = (1e-5, 2.0 * std::f64::consts::PI * 50.0);
        let rate = |k: usize| 1e-3 * w * (w * k as f64 * dt).cos();
        let (mut anchored, mut direct) = (FluidDamperState::default(), FluidDamperState::default());
        let (mut peak, mut worst, mut used) = (0.0f64, 0.0f64, 0);
        let steps = 20_000;
        for k in 0..steps {
            let (gain, _) =
                law.excess_resistance_terms_near(mid_flow(&anchored, dt), &anchored.anchor);
            let (direct_gain, _) = law.excess_resistance_terms(mid_flow(&anchored, dt));
            used += usize::from(gain != direct_gain);
            model.step(&mut anchored, dt, rate(k), rate(k + 1));
            direct.anchor = FlowAnchor::default();
            model.step(&mut direct, dt, rate(k), rate(k + 1));
            let (fa, fd) = (model.force_n(&anchored), model.force_n(&direct));
            peak = peak.max(fd.abs());
            worst = worst.max((fa - fd).abs());
        }
        assert!(
            worst <= 1e-12 * peak,
            "forces differ by {worst:e} N of {peak} N"
        );
        assert!(
            used > steps * 8 / 10,
            "anchor used on {used} of {steps} steps"
        );
    }

    /// A state stepped by one laminar model and then by another (the model is immutable,
    /// but a state is plain data that can move between models) must not keep the first
    /// model's cached transition: the bug the cache key pins.
    #[test]
    fn laminar_cache_follows_a_changed_model() {
        let p = DamperParams::PAPER_TABLE4;
        let first = FluidDamperModel::laminar(&p);
        let mut state = FluidDamperState::default();
        first.step(&mut state, 1e-5, 0.0, 1e-2);
        let mut model = first;
        model.laminar_resistance_pa_s_m3 *= 3.0;
        let mut fresh = state;
        fresh.cache = None;
        model.step(&mut state, 1e-5, 1e-2, 2e-2);
        model.step(&mut fresh, 1e-5, 1e-2, 2e-2);
        assert_eq!(state.flow_m3_s, fresh.flow_m3_s);
        assert_eq!(state.pressure_difference_pa, fresh.pressure_difference_pa);
    }
}
