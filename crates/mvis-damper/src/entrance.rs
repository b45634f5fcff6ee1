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
    /// The law in terms of the flow, for the time-domain step: R = R_h + g·|Q|^(3/4) or
    /// R_h + g·|Q| (see [`EntranceLaw::excess_resistance_terms`]).
    flow_form: FlowForm,
}

/// The constants of c(u) rewritten for the flow Q = u·A_g, so that a step reaches R from Q
/// without forming u or c first.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FlowForm {
    /// switch_speed·A_g [m³/s].
    switch_flow_m3_s: f64,
    /// R_h·α1·A_g^(−3/4) [Pa·s/m³ per (m³/s)^(3/4)].
    developing_gain: f64,
    /// R_h·α2/A_g [Pa·s²/m⁶].
    developed_gain: f64,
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
        let rh = params.laminar_resistance_pa_s_m3();
        let ag = params.orifice_area_m2();
        let alpha1 = LANGHAAR_DEVELOPING_COEFFICIENT / LAMINAR_FRICTION_CONSTANT * g.powf(0.75);
        let alpha2 = LANGHAAR_DEVELOPED_COEFFICIENT / LAMINAR_FRICTION_CONSTANT * g;
        let switch_speed_m_s = 1.0 / (LANGHAAR_DEVELOPMENT_LENGTH * g);
        Self {
            laminar_resistance_pa_s_m3: rh,
            inverse_orifice_area_per_m2: 1.0 / ag,
            alpha1,
            alpha2,
            switch_speed_m_s,
            reynolds_per_speed_s_m: rho * d / mu,
            flow_form: FlowForm {
                switch_flow_m3_s: switch_speed_m_s * ag,
                developing_gain: rh * alpha1 / ag.powf(0.75),
                developed_gain: rh * alpha2 / ag,
            },
        }
    }

    /// The resistance factor c(u) for a mean orifice speed u ≥ 0 [m/s] (closed form).
    #[inline]
    pub fn factor(&self, speed_m_s: f64) -> f64 {
        let u = speed_m_s.abs();
        if u >= self.switch_speed_m_s {
            1.0 + self.alpha1 * three_quarter_power(u)
        } else {
            1.0 + self.alpha2 * u
        }
    }

    /// The resistance R = c(u)·R_h for an orifice flow Q [m³/s] of either sign [Pa·s/m³].
    #[inline]
    pub fn resistance_for_flow(&self, flow_m3_s: f64) -> f64 {
        let (gain, w) = self.excess_resistance_terms(flow_m3_s);
        self.laminar_resistance_pa_s_m3 + gain * w
    }

    /// R − R_h = g·w for an orifice flow Q of either sign, continuing w = |Q|^(3/4) from
    /// `anchor` when Q is near it (see [`FlowAnchor`]); otherwise the same as
    /// [`EntranceLaw::excess_resistance_terms`]. The two agree to rounding (a few ulps).
    #[inline]
    pub fn excess_resistance_terms_near(&self, flow_m3_s: f64, anchor: &FlowAnchor) -> (f64, f64) {
        let q = flow_m3_s.abs();
        let f = &self.flow_form;
        // Written out rather than falling back on `excess_resistance_terms`: one test of the
        // branch, which keeps the chain through this function short (measured: ~3 ns a step).
        if q >= f.switch_flow_m3_s {
            let d = q - anchor.flow_m3_s;
            if d.abs() <= anchor.flow_m3_s * FlowAnchor::REACH {
                // w = w_a·(1 + t)^(3/4), t = (|Q| − Q_a)/Q_a; w_a goes into the gain.
                let t = d * anchor.inverse_flow_per_m3_s;
                return (
                    f.developing_gain * anchor.w,
                    three_quarter_power_of_one_plus(t),
                );
            }
            (f.developing_gain, three_quarter_power(q))
        } else {
            (f.developed_gain, q)
        }
    }

    /// The anchor at a flow Q (either sign) for [`EntranceLaw::excess_resistance_terms_near`]:
    /// w = |Q|^(3/4) by two square roots, or no anchor where the flow is fully developed
    /// (or not finite).
    #[inline]
    pub fn anchor_at(&self, flow_m3_s: f64) -> FlowAnchor {
        let q = flow_m3_s.abs();
        if q >= self.flow_form.switch_flow_m3_s && q.is_finite() {
            FlowAnchor {
                flow_m3_s: q,
                inverse_flow_per_m3_s: 1.0 / q,
                w: three_quarter_power(q),
            }
        } else {
            FlowAnchor::default()
        }
    }

    /// R − R_h = g·w for an orifice flow Q of either sign: `(g, w)` with w = |Q|^(3/4)
    /// (developing flow) or w = |Q| (fully developed), so that R = R_h + g·w. This is
    /// [`EntranceLaw::factor`] with u = |Q|/A_g folded into the constants, so that R follows
    /// from Q in one multiply–add after w (the time-domain step, where R is on the serial
    /// chain from one step's flow to the next, uses it through
    /// [`EntranceLaw::excess_resistance_terms_near`]).
    #[inline]
    pub fn excess_resistance_terms(&self, flow_m3_s: f64) -> (f64, f64) {
        let q = flow_m3_s.abs();
        let f = &self.flow_form;
        if q >= f.switch_flow_m3_s {
            (f.developing_gain, three_quarter_power(q))
        } else {
            (f.developed_gain, q)
        }
    }

    /// The entrance effect's excess pressure drop n(Q) = (R(Q) − R_h)·Q \[Pa\] for an orifice
    /// flow Q of either sign, and its slope dn/dQ \[Pa·s/m³\]: the one nonlinear term of a
    /// `fluid_entrance` strut, as harmonic balance needs it (DESIGN.md §10). With
    /// R − R_h = g·w, n = g·w·Q, so dn/dQ = (7/4)·g·w where the flow is developing
    /// (w = |Q|^(3/4)) and 2·g·w where it is fully developed (w = |Q|); both vanish at Q = 0,
    /// where n is continuous with a continuous slope.
    #[inline]
    pub fn excess_pressure_and_slope(&self, flow_m3_s: f64) -> (f64, f64) {
        let q = flow_m3_s.abs();
        let f = &self.flow_form;
        if q >= f.switch_flow_m3_s {
            let gw = f.developing_gain * three_quarter_power(q);
            (gw * flow_m3_s, 1.75 * gw)
        } else {
            let gw = f.developed_gain * q;
            (gw * flow_m3_s, 2.0 * gw)
        }
    }

    /// The orifice Reynolds number Re = ρud/μ at a mean orifice speed u [m/s].
    pub fn reynolds(&self, speed_m_s: f64) -> f64 {
        self.reynolds_per_speed_s_m * speed_m_s.abs()
    }
}

/// A point (Q_a, Q_a^(3/4)) of the developing-flow law, kept by a time-domain damper from one
/// step to the next.
///
/// w = |Q|^(3/4) takes two dependent square roots, and the step is a serial chain through
/// it (each step's flow sets the next step's resistance). From a nearby anchor it is instead
/// the binomial series w = w_a·(1 + t)^(3/4), t = (|Q| − Q_a)/Q_a, summed to below one ulp
/// for |t| ≤ 1/32 ([`FlowAnchor::REACH`]): the same value to rounding, in about half the
/// latency. The anchor of the next step is computed exactly (square roots and a division)
/// off that chain, so the series never compounds. The default anchor is none: every flow is
/// out of its reach.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlowAnchor {
    /// Q_a ≥ 0 [m³/s] (0: no anchor).
    flow_m3_s: f64,
    /// 1/Q_a [s/m³].
    inverse_flow_per_m3_s: f64,
    /// Q_a^(3/4) [(m³/s)^(3/4)].
    w: f64,
}

impl FlowAnchor {
    /// The largest relative distance |t| = ||Q| − Q_a|/Q_a the series is used for.
    pub const REACH: f64 = 1.0 / 32.0;
}

/// v^(3/4) for v ≥ 0 as sqrt(v·sqrt(v)): two square roots instead of a powf.
#[inline]
fn three_quarter_power(v: f64) -> f64 {
    (v * v.sqrt()).sqrt()
}

/// (1 + t)^(3/4) for |t| ≤ 1/32 by the binomial series: ten terms, truncation below 4e-18
/// (the first omitted term is C(3/4, 10)·32⁻¹⁰ ≈ 3.5e-18; for t < 0 the tail has one
/// sign). Estrin's scheme, for a short dependency chain.
#[inline]
fn three_quarter_power_of_one_plus(t: f64) -> f64 {
    const B: [f64; 10] = binomial_coefficients(0.75);
    let t2 = t * t;
    let t4 = t2 * t2;
    let t8 = t4 * t4;
    ((B[0] + B[1] * t) + t2 * (B[2] + B[3] * t))
        + t4 * ((B[4] + B[5] * t) + t2 * (B[6] + B[7] * t))
        + t8 * (B[8] + B[9] * t)
}

/// `[C(a, 0), C(a, 1), …]`, the coefficients of (1 + t)^a, at compile time.
const fn binomial_coefficients<const N: usize>(a: f64) -> [f64; N] {
    let mut out = [0.0; N];
    let mut c = 1.0;
    let mut k = 0;
    while k < N {
        out[k] = c;
        c = c * (a - k as f64) / (k + 1) as f64;
        k += 1;
    }
    out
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::excessive_precision)]
mod tests {
    use super::*;

    /// n(Q) = (c(u) − 1)·R_h·Q against the closed-form factor, and dn/dQ against central
    /// differences of n, on both branches and both signs (relative 1e-12 and 1e-6).
    #[test]
    fn excess_pressure_and_its_slope_match_the_factor_and_finite_differences() {
        let p = DamperParams::PAPER_TABLE4;
        let law = EntranceLaw::new(&p);
        let ag = p.orifice_area_m2();
        let switch = law.flow_form.switch_flow_m3_s;
        for k in -20..20 {
            for sign in [-1.0, 1.0] {
                let q = sign * switch * 1.5f64.powi(k);
                // Stay clear of the branch switch, where the slope steps.
                if ((q.abs() / switch) - 1.0).abs() < 0.05 {
                    continue;
                }
                let (n, slope) = law.excess_pressure_and_slope(q);
                let expect = (law.factor(q.abs() / ag) - 1.0) * law.laminar_resistance_pa_s_m3 * q;
                assert!(
                    ((n - expect) / expect).abs() < 1e-12,
                    "n at {q}: {n} vs {expect}"
                );
                let h = q.abs() * 1e-5;
                let fd = (law.excess_pressure_and_slope(q + h).0
                    - law.excess_pressure_and_slope(q - h).0)
                    / (2.0 * h);
                assert!(
                    ((slope - fd) / fd).abs() < 1e-6,
                    "slope at {q}: {slope} vs {fd}"
                );
            }
        }
        assert_eq!(law.excess_pressure_and_slope(0.0), (0.0, 0.0));
    }

    /// The binomial series against 40-digit references (mpmath) at the ends of its reach and
    /// inside it: within ε relative (the references are at the f64 arguments).
    #[test]
    fn three_quarter_power_series_matches_high_precision_references() {
        #[rustfmt::skip]
        let refs: [(f64, f64); 5] = [
            (-0.03125, 0.9764697337826798923691764),
            (0.03125, 1.023347118820199867188566),
            (0.01, 1.007490663844191619021135),
            (-0.007, 0.9947453927985649143643065),
            (1e-9, 1.00000000074999999990625),
        ];
        for (t, reference) in refs {
            let got = three_quarter_power_of_one_plus(t);
            let err = ((got - reference) / reference).abs();
            assert!(
                err <= f64::EPSILON,
                "t = {t}: {got} vs {reference} ({err:e})"
            );
        }
    }

    /// The continued resistance against the direct one, for anchors across the developing
    /// range and flows across the anchor's reach (either sign): R − R_h within 4 ulps; and
    /// the direct form against 40-digit values of |Q|^(3/4) (at the f64 arguments).
    #[test]
    fn resistance_near_an_anchor_equals_direct_resistance() {
        let p = DamperParams::PAPER_TABLE4;
        let law = EntranceLaw::new(&p);
        let switch = law.flow_form.switch_flow_m3_s;
        let mut worst: f64 = 0.0;
        let (mut continued, mut expected) = (0, 0);
        for k in 0..60 {
            let qa = switch * 1.2f64.powi(k);
            let anchor = law.anchor_at(-qa);
            for j in -40i32..=40 {
                let q = qa * (1.0 + FlowAnchor::REACH * f64::from(j) / 40.0);
                for flow in [q, -q] {
                    let (g_near, w_near) = law.excess_resistance_terms_near(flow, &anchor);
                    let (g, w) = law.excess_resistance_terms(flow);
                    // Strictly inside the reach and developing: must be continued (the gain
                    // then carries w_a).
                    if j.abs() < 40 && q >= switch {
                        expected += 1;
                        continued += usize::from(g_near != g);
                    }
                    worst = worst.max(((g_near * w_near - g * w) / (g * w)).abs());
                }
            }
        }
        assert!(
            worst <= 4.0 * f64::EPSILON,
            "continued and direct differ by {worst:e}"
        );
        assert!(
            expected > 9000 && continued == expected,
            "{continued} of {expected} continued"
        );

        #[rustfmt::skip]
        let refs: [(f64, f64); 3] = [
            (3.3e-5, 0.0004353970226537556005023625),
            (1.234567e-4, 0.001171213306970815704931704),
            (2.5, 1.988176821917626662934669),
        ];
        for (q, reference) in refs {
            assert!(q > switch);
            let (g, w) = law.excess_resistance_terms(q);
            assert_eq!(g, law.flow_form.developing_gain);
            assert!(
                ((w - reference) / reference).abs() <= 2.0 * f64::EPSILON,
                "{q}: {w}"
            );
        }
    }

    /// Outside its reach, in the developed range, with no anchor or with NaN, the direct
    /// form is used.
    #[test]
    fn anchor_out_of_reach_falls_back_to_direct_form() {
        let law = EntranceLaw::new(&DamperParams::PAPER_TABLE4);
        let switch = law.flow_form.switch_flow_m3_s;
        let direct = |q: f64| law.excess_resistance_terms(q);
        let anchor = law.anchor_at(10.0 * switch);
        for q in [
            10.0 * switch * (1.0 + 1.01 * FlowAnchor::REACH),
            0.5 * switch,
            0.0,
        ] {
            assert_eq!(
                law.excess_resistance_terms_near(q, &anchor),
                direct(q),
                "{q}"
            );
        }
        assert_eq!(law.anchor_at(0.5 * switch), FlowAnchor::default());
        let q = 10.0 * switch;
        assert_eq!(
            law.excess_resistance_terms_near(q, &FlowAnchor::default()),
            direct(q)
        );
        for bad in [f64::NAN, f64::INFINITY] {
            let anchor = law.anchor_at(bad);
            assert_eq!(anchor, FlowAnchor::default());
            assert_eq!(law.excess_resistance_terms_near(q, &anchor), direct(q));
        }
    }
}
