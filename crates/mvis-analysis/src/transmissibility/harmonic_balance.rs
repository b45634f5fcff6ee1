//! Harmonic balance for the fluid struts (DESIGN.md §10): the exact periodic response of the
//! small-motion isolator with its nonlinear orifice law, per (input, frequency).
//!
//! **The model.** The linear state space of [`LinearModel`] (R = R_h in every fluid strut)
//! plus, in each `fluid_entrance` strut's flow equation, the one nonlinear term
//!
//! ```text
//! Q̇_i = k2_i·(ΔP_i − R_h·Q_i) − k2_i·n_i(Q_i),   n_i = (R(Q_i) − R_h)·Q_i,  k2 = A_g/(ρ·L_g)
//! ```
//!
//! ([`EntranceLaw::excess_pressure_and_slope`]). Every state is a Fourier series in the
//! excitation frequency ω; the linear part is solved exactly per harmonic, so the unknowns
//! are only the flows' harmonics (condensation onto the nonlinear coordinates):
//!
//! ```text
//! Q̂_k = Q̂_lin·[k = 1] + P(kω)·N̂_k(Q̂),   P(s) = S·(sI − A)⁻¹·G  (m×m, m nonlinear struts)
//! ```
//!
//! solved by Newton with the analytic Jacobian. N̂ comes from alternating frequency–time:
//! Q_i(t) on [`samples`] points of one period, n_i and dn/dQ there, back onto the retained
//! harmonics by a DFT (the FFT's bins 1…H: a direct sum is cheaper than a full FFT for
//! H ≪ N).
//!
//! **Retained harmonics.** `harmonics = H` keeps the harmonics 1…H of every state. n is odd
//! in Q, so under a sine input the periodic response has half-wave symmetry
//! x(t + T/2) = −x(t): the mean and the even harmonics are identically zero and are not
//! solved for (they would only add zero blocks to Newton). H = 5 solves for 1, 3, 5.
//!
//! **Continuation.** Along the sweep (ascending frequency, per input) from a secant predictor
//! of the last two solutions' deviation from linear; a point where Newton fails is retried
//! with the frequency step halved (up to [`MAX_STEP_HALVINGS`] times) and then reported as a
//! failed point (`settled = false`, no value: never a silent gap).
//!
//! **Stability** from the Floquet multipliers of the variational equation
//! δẋ = (A + G·diag(dn/dQ(t))·S)·δx over one period: the monodromy matrix as a product of
//! exact exponentials of the matrix frozen at each step's midpoint
//! ([`FLOQUET_STEPS_PER_HALF_PERIOD`] steps per half period; the matrix has period T/2).
//! Stable when every multiplier has |μ| ≤ 1 + [`FLOQUET_STABILITY_MARGIN`].
//!
//! **Assumptions.** Small-motion kinematics (the linearised geometry of §6); the time-domain
//! stepped sine uses the exact geometry, so their agreement at launch amplitudes is the check
//! that small motion holds. All matrices are balanced first (the fluid struts' Pa and m³/s
//! entries otherwise swamp the rigid bodies').

use std::f64::consts::PI;

use nalgebra::DVector;

use super::*;

/// The default number of harmonics (`[transmissibility] harmonics`).
pub const DEFAULT_HARMONICS: usize = mvis_model::transmissibility::HARMONICS_DEFAULT;
/// The largest accepted `harmonics`.
pub const MAX_HARMONICS: usize = mvis_model::transmissibility::HARMONICS_LIMIT;
/// Newton has converged when the step and the residual are below this, relative to the
/// largest linear flow harmonic.
pub const NEWTON_TOLERANCE: f64 = 1e-11;
/// Newton iterations per attempt.
pub const MAX_NEWTON_ITERATIONS: usize = 50;
/// How often a failed frequency step is halved before the point is reported as failed.
pub const MAX_STEP_HALVINGS: usize = 8;
/// Frozen-coefficient exponentials per half period in the monodromy (16 per period: the
/// launch hexapod's spectral radius within 3e-4 of 1024 steps at its resonance, 1e-8 above
/// 200 Hz).
pub const FLOQUET_STEPS_PER_HALF_PERIOD: usize = 8;
/// A periodic solution is stable when every Floquet multiplier has |μ| ≤ 1 + this (a fluid
/// hexapod without parallel springs has neutral multipliers of exactly 1: its static drift).
pub const FLOQUET_STABILITY_MARGIN: f64 = 1e-6;

/// Time samples per period of the AFT and of the monodromy: a power of two, at least 64 and
/// at least 8·(H + 1) (4H + 1 is the least that resolves the products without aliasing; more
/// keep the |Q|^(3/4) law's own aliasing small).
pub fn samples(harmonics: usize) -> usize {
    (8 * (harmonics + 1)).max(64).next_power_of_two()
}

/// One `fluid_entrance` strut's nonlinear term.
#[derive(Clone, Copy, Debug)]
pub(super) struct Nonlinear {
    pub(super) law: EntranceLaw,
    /// The index of its flow state Q.
    row: usize,
    /// k2 = A_g/(ρ·L_g) [m⁴/kg].
    gain: f64,
}

/// The model, balanced, with its input and output maps (shared with the equivalent-linear
/// fixed point, which is the same condensation with one harmonic).
pub(super) struct Context {
    /// D⁻¹·A·D.
    a: DMatrix<f64>,
    /// D.
    scale: Vec<f64>,
    pub(super) nonlinear: Vec<Nonlinear>,
    /// Input maps (n×6): B_p and B_v (motion) in balanced coordinates.
    b_p: DMatrix<f64>,
    b_v: Option<DMatrix<f64>>,
    /// Output map C·D (6×n).
    c: DMatrix<f64>,
    /// Retained harmonic numbers (odd, ≤ H).
    orders: Vec<usize>,
    /// Samples per period.
    samples: usize,
    /// sin(h·θ_s), cos(h·θ_s) per sample and retained harmonic (the AFT's basis, N×2K).
    basis: DMatrix<f64>,
}

/// The linear parts at one frequency.
pub(super) struct FrequencyData {
    frequency_hz: f64,
    /// P(kω) (m×m) per retained harmonic.
    pub(super) p: Vec<DMatrix<Complex64>>,
    /// Outputs per unit N̂ (6×m) per retained harmonic.
    pub(super) y: Vec<DMatrix<Complex64>>,
    /// The flows per unit input at ω (m×6).
    pub(super) q_lin: DMatrix<Complex64>,
    /// The linear transmissibility at ω (6×6).
    pub(super) t_lin: DMatrix<Complex64>,
}

/// A converged periodic solution at one frequency.
#[derive(Clone)]
struct Solution {
    frequency_hz: f64,
    /// Flow harmonics, Im convention (Q(t) = Σ Im(Q̂_k·e^{jkωt})), [strut][harmonic].
    q: Vec<Complex64>,
    /// The linear flows at this frequency and drive (for the predictor).
    q_lin: Vec<Complex64>,
    drive: f64,
}

impl Context {
    /// The context for `spec.harmonics` harmonics (`harmonics = 1`: the fundamental only).
    pub(super) fn new(
        iso: &Isolator,
        spec: &Spec,
        harmonics: usize,
    ) -> Result<(Self, LinearModel), TransmissibilityError> {
        let lin = iso.linearise()?;
        let (a, scale) = mvis_hexapod::eigen::balance(&lin.a);
        let n = lin.layout.n;
        let nonlinear: Vec<Nonlinear> = (0..6)
            .filter_map(|i| match iso.struts[i].law {
                DamperLaw::FluidEntrance(p) => Some(Nonlinear {
                    law: EntranceLaw::new(&p),
                    row: lin.layout.strut_offsets[i].0 + 1,
                    gain: p.inertance_gain_m4_per_kg(),
                }),
                _ => None,
            })
            .collect();
        let d_inv = |b: &DMatrix<f64>| DMatrix::from_fn(n, b.ncols(), |r, c| b[(r, c)] / scale[r]);
        let (b_p, b_v, c) = match spec.kind {
            Kind::Force => {
                let (b, c) = lin.force_maps(&spec.reference_point_m);
                (d_inv(&b), None, c)
            }
            Kind::Motion => {
                let (bp, bv) = lin.base_input_maps();
                (
                    d_inv(&bp),
                    Some(d_inv(&bv)),
                    lin.motion_output_map(&spec.reference_point_m),
                )
            }
        };
        let c = DMatrix::from_fn(6, n, |r, k| c[(r, k)] * scale[k]);
        let orders: Vec<usize> = (1..=harmonics.max(1)).step_by(2).collect();
        let samples = samples(harmonics);
        let basis = DMatrix::from_fn(samples, 2 * orders.len(), |s, col| {
            let theta = 2.0 * PI * s as f64 / samples as f64;
            let h = orders[col / 2] as f64;
            if col % 2 == 0 {
                (h * theta).sin()
            } else {
                (h * theta).cos()
            }
        });
        let ctx = Self {
            a,
            scale,
            nonlinear,
            b_p,
            b_v,
            c,
            basis,
            orders,
            samples,
        };
        Ok((ctx, lin))
    }

    /// The linear parts at `frequency_hz`.
    pub(super) fn frequency_data(
        &self,
        frequency_hz: f64,
    ) -> Result<FrequencyData, TransmissibilityError> {
        let n = self.a.nrows();
        let m = self.nonlinear.len();
        let w = TAU * frequency_hz;
        let singular = || TransmissibilityError::Singular(frequency_hz);
        let mut g = DMatrix::<Complex64>::zeros(n, m);
        for (i, nl) in self.nonlinear.iter().enumerate() {
            g[(nl.row, i)] = Complex64::new(-nl.gain / self.scale[nl.row], 0.0);
        }
        let flows = |x: &DMatrix<Complex64>| {
            DMatrix::from_fn(m, x.ncols(), |i, c| {
                let r = self.nonlinear[i].row;
                x[(r, c)] * self.scale[r]
            })
        };
        let cc = self.c.map(|v| Complex64::new(v, 0.0));
        let mut p = Vec::with_capacity(self.orders.len());
        let mut y = Vec::with_capacity(self.orders.len());
        let mut q_lin = DMatrix::zeros(m, 6);
        let mut t_lin = DMatrix::zeros(6, 6);
        for &h in &self.orders {
            let s = Complex64::new(0.0, h as f64 * w);
            let lu = DMatrix::from_fn(n, n, |r, c| {
                let d = if r == c { s } else { Complex64::new(0.0, 0.0) };
                d - Complex64::new(self.a[(r, c)], 0.0)
            })
            .lu();
            let xg = lu.solve(&g).ok_or_else(singular)?;
            p.push(flows(&xg));
            y.push(&cc * &xg);
            if h == 1 {
                let mut u = self.b_p.map(|v| Complex64::new(v, 0.0));
                if let Some(bv) = &self.b_v {
                    u += bv.map(|v| Complex64::new(0.0, w * v));
                }
                let xu = lu.solve(&u).ok_or_else(singular)?;
                q_lin = flows(&xu);
                t_lin = &cc * &xu;
            }
        }
        if !t_lin.iter().all(|v| v.is_finite()) {
            return Err(singular());
        }
        Ok(FrequencyData {
            frequency_hz,
            p,
            y,
            q_lin,
            t_lin,
        })
    }

    /// Q_i(θ) on `basis`'s samples from the harmonics of strut i.
    fn synthesise(&self, basis: &DMatrix<f64>, q: &[Complex64], i: usize, out: &mut [f64]) {
        let k = self.orders.len();
        for (s, o) in out.iter_mut().enumerate() {
            let mut v = 0.0;
            for kk in 0..k {
                let z = q[i * k + kk];
                v += z.re * basis[(s, 2 * kk)] + z.im * basis[(s, 2 * kk + 1)];
            }
            *o = v;
        }
    }

    /// AFT: N̂ (m·K) and, with `jacobian`, dN̂_i/dz_i (2K×2K per strut) at the flows `q`.
    fn nonlinear_harmonics(
        &self,
        q: &[Complex64],
        jacobian: Option<&mut Vec<DMatrix<f64>>>,
    ) -> Vec<Complex64> {
        let k = self.orders.len();
        let ns = self.samples;
        let norm = 2.0 / ns as f64;
        let mut out = vec![Complex64::new(0.0, 0.0); self.nonlinear.len() * k];
        let mut flow = vec![0.0; ns];
        let mut slope = vec![0.0; ns];
        let mut jac = jacobian;
        for (i, nl) in self.nonlinear.iter().enumerate() {
            self.synthesise(&self.basis, q, i, &mut flow);
            let mut n_t = vec![0.0; ns];
            for s in 0..ns {
                let (n, d) = nl.law.excess_pressure_and_slope(flow[s]);
                n_t[s] = n;
                slope[s] = d;
            }
            for kk in 0..k {
                let (mut re, mut im) = (0.0, 0.0);
                for s in 0..ns {
                    re += n_t[s] * self.basis[(s, 2 * kk)];
                    im += n_t[s] * self.basis[(s, 2 * kk + 1)];
                }
                out[i * k + kk] = Complex64::new(norm * re, norm * im);
            }
            if let Some(j) = jac.as_deref_mut() {
                let b = &self.basis;
                let weighted = DMatrix::from_fn(ns, 2 * k, |s, c| b[(s, c)] * slope[s] * norm);
                j[i] = b.transpose() * weighted;
            }
        }
        out
    }

    /// Newton from `guess` for the flows at one frequency and drive amplitude. `None` if it
    /// does not converge.
    fn newton(
        &self,
        fd: &FrequencyData,
        q_lin: &[Complex64],
        guess: Vec<Complex64>,
    ) -> Option<Vec<Complex64>> {
        let k = self.orders.len();
        let m = self.nonlinear.len();
        let dim = 2 * m * k;
        let reference = q_lin.iter().map(|z| z.norm()).fold(0.0, f64::max);
        if !reference.is_finite() {
            return None;
        }
        if m == 0 || reference == 0.0 {
            return Some(guess);
        }
        let tol = NEWTON_TOLERANCE * reference;
        let residual = |q: &[Complex64], jac: Option<&mut Vec<DMatrix<f64>>>| {
            let nh = self.nonlinear_harmonics(q, jac);
            let mut r = vec![Complex64::new(0.0, 0.0); m * k];
            for i in 0..m {
                for kk in 0..k {
                    let mut v = q[i * k + kk] - q_lin[i * k + kk];
                    for l in 0..m {
                        v -= fd.p[kk][(i, l)] * nh[l * k + kk];
                    }
                    r[i * k + kk] = v;
                }
            }
            r
        };
        // NaN-propagating (f64::max would drop a NaN and call the residual zero).
        let size = |r: &[Complex64]| {
            r.iter().fold(0.0f64, |a, z| {
                if a.is_nan() || z.re.is_nan() || z.im.is_nan() {
                    f64::NAN
                } else {
                    a.max(z.re.abs()).max(z.im.abs())
                }
            })
        };
        let mut q = guess;
        let mut jn = vec![DMatrix::zeros(2 * k, 2 * k); m];
        let mut r = residual(&q, Some(&mut jn));
        for _ in 0..MAX_NEWTON_ITERATIONS {
            if !size(&r).is_finite() {
                return None;
            }
            // J = I − P·dN̂/dz, by blocks (complex p as a 2×2 real rotation–scaling).
            let mut jac = DMatrix::<f64>::identity(dim, dim);
            for i in 0..m {
                for kk in 0..k {
                    let row = 2 * (i * k + kk);
                    for l in 0..m {
                        let p = fd.p[kk][(i, l)];
                        let d = &jn[l];
                        for c in 0..2 * k {
                            let col = 2 * l * k + c;
                            let (dr, di) = (d[(2 * kk, c)], d[(2 * kk + 1, c)]);
                            jac[(row, col)] -= p.re * dr - p.im * di;
                            jac[(row + 1, col)] -= p.re * di + p.im * dr;
                        }
                    }
                }
            }
            let rhs = DVector::from_iterator(dim, r.iter().flat_map(|z| [-z.re, -z.im]));
            let delta = jac.lu().solve(&rhs)?;
            let step_size = delta.amax();
            // Backtracking: halve the step while the residual grows.
            let r0 = size(&r);
            let mut t = 1.0;
            let mut accepted = None;
            for _ in 0..12 {
                let trial: Vec<Complex64> = q
                    .iter()
                    .enumerate()
                    .map(|(u, z)| z + Complex64::new(delta[2 * u], delta[2 * u + 1]) * t)
                    .collect();
                let rt = residual(&trial, None);
                if size(&rt) <= r0 || size(&rt) <= tol {
                    accepted = Some(trial);
                    break;
                }
                t *= 0.5;
            }
            q = accepted?;
            r = residual(&q, Some(&mut jn));
            if step_size * t <= tol && size(&r) <= tol {
                return Some(q);
            }
            if size(&r) <= 1e-3 * tol {
                return Some(q);
            }
        }
        None
    }

    /// The point's transmissibility column, THD per output and regime from converged flows.
    fn outputs(
        &self,
        fd: &FrequencyData,
        j: usize,
        drive: f64,
        q: &[Complex64],
    ) -> ([Complex64; 6], [f64; 6], Option<(f64, f64)>) {
        let k = self.orders.len();
        let m = self.nonlinear.len();
        let nh = self.nonlinear_harmonics(q, None);
        let mut t = [Complex64::new(0.0, 0.0); 6];
        let mut thd = [0.0; 6];
        for o in 0..6 {
            let mut distortion = 0.0;
            for kk in 0..k {
                let mut y = if kk == 0 {
                    fd.t_lin[(o, j)] * drive
                } else {
                    Complex64::new(0.0, 0.0)
                };
                for l in 0..m {
                    y += fd.y[kk][(o, l)] * nh[l * k + kk];
                }
                if kk == 0 {
                    t[o] = y / drive;
                } else {
                    distortion += y.norm_sqr();
                }
            }
            thd[o] = distortion.sqrt() / (t[o].norm() * drive);
            if !thd[o].is_finite() {
                thd[o] = 0.0;
            }
        }
        let regime = (m > 0).then(|| {
            let mut flow = vec![0.0; self.samples];
            let mut worst = (0.0f64, 0.0f64);
            for (i, nl) in self.nonlinear.iter().enumerate() {
                self.synthesise(&self.basis, q, i, &mut flow);
                let peak = flow.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let u = peak * nl.law.inverse_orifice_area_per_m2;
                worst = (
                    worst.0.max(nl.law.reynolds(u)),
                    worst.1.max(nl.law.factor(u) - 1.0),
                );
            }
            worst
        });
        (t, thd, regime)
    }

    /// The Floquet multipliers' largest modulus for the periodic solution `q` at
    /// `frequency_hz`: the monodromy of δẋ = (A + G·diag(dn/dQ(t))·S)·δx as a product of
    /// exact exponentials of the matrix frozen at each step's midpoint (second order in the
    /// step, and exact for the stiff oil-column rates, which a splitting is not: it was 10 %
    /// off at the launch hexapod's resonance). dn/dQ depends on |Q|, so the variational
    /// matrix has period T/2 and M = Φ(T/2)²: [`FLOQUET_STEPS_PER_HALF_PERIOD`] steps.
    fn floquet_radius(&self, frequency_hz: f64, q: &[Complex64]) -> Option<f64> {
        let n = self.a.nrows();
        let steps = FLOQUET_STEPS_PER_HALF_PERIOD;
        let h = 0.5 / (frequency_hz * steps as f64);
        let k = self.orders.len();
        let mut half = DMatrix::<f64>::identity(n, n);
        for s in 0..steps {
            let theta = PI * (s as f64 + 0.5) / steps as f64;
            let mut a = self.a.clone();
            for (i, nl) in self.nonlinear.iter().enumerate() {
                let flow: f64 = (0..k)
                    .map(|kk| {
                        let order = self.orders[kk] as f64;
                        let z = q[i * k + kk];
                        z.re * (order * theta).sin() + z.im * (order * theta).cos()
                    })
                    .sum();
                let (_, slope) = nl.law.excess_pressure_and_slope(flow);
                // Balanced coordinates keep the diagonal.
                a[(nl.row, nl.row)] -= nl.gain * slope;
            }
            half = (a * h).exp() * half;
        }
        let m = &half * &half;
        if !m.iter().all(|v| v.is_finite()) {
            return None;
        }
        let (mb, _) = mvis_hexapod::eigen::balance(&m);
        let mu = mvis_hexapod::eigen::hqr(&mb)?;
        Some(mu.iter().map(|z| z.norm()).fold(0.0, f64::max))
    }
}

/// The peak of |T[input, input]| by harmonic balance between `lower_hz` and `upper_hz` (the
/// grid neighbours of the grid's maximum), by golden-section search on ln f with the
/// solution at every trial frequency (from the linear start): (frequency \[Hz\], |T|).
/// `None` when Newton fails at a trial frequency.
pub fn refine_peak(
    isolator: &Isolator,
    spec: &Spec,
    input: usize,
    lower_hz: f64,
    upper_hz: f64,
) -> Result<Option<(f64, f64)>, TransmissibilityError> {
    check(isolator, spec)?;
    let iso = model_for(isolator, spec.kind);
    let (ctx, _) = Context::new(&iso, spec, spec.harmonics)?;
    let failed = std::cell::Cell::new(false);
    let magnitude = |ln_f: f64| -> f64 {
        let f = ln_f.exp();
        let Ok(fd) = ctx.frequency_data(f) else {
            failed.set(true);
            return f64::NEG_INFINITY;
        };
        let drive = spec.drive_amplitude(f);
        let q_lin = linear_flows(&ctx, &fd, input, drive);
        match ctx.newton(&fd, &q_lin, q_lin.clone()) {
            Some(q) => {
                let (t, _, _) = ctx.outputs(&fd, input, drive, &q);
                t[input].norm()
            }
            None => {
                failed.set(true);
                f64::NEG_INFINITY
            }
        }
    };
    // 40 iterations shrink the bracket by 0.618⁴⁰ ≈ 4e-9.
    let (ln_f, peak) = super::metrics::golden_max(&magnitude, lower_hz.ln(), upper_hz.ln(), 40);
    Ok((!failed.get() && peak.is_finite()).then(|| (ln_f.exp(), peak)))
}

/// One strut's describing function at a periodic solution: its tension's fundamental over
/// its elongation's, f̂/δ̂ = k_eq + j·ω·c_eq (DESIGN.md §2: k_eq is the elastic force per unit
/// stroke, c_eq the damping), the parallel spring included.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrutEquivalent {
    /// Strut index (0–5).
    pub strut: usize,
    /// Amplitude of the elongation's fundamental \[m\].
    pub elongation_amplitude_m: f64,
    /// k_eq = Re(f̂/δ̂) \[N/m\].
    pub equivalent_stiffness_n_per_m: f64,
    /// c_eq = Im(f̂/δ̂)/ω \[N·s/m\].
    pub equivalent_damping_n_s_per_m: f64,
    /// Peak |δ(t)| over the period as a fraction of the chamber length (fluid struts).
    pub peak_stroke_fraction: Option<f64>,
    /// Peak orifice Reynolds number over the period (`fluid_entrance`).
    pub peak_orifice_reynolds: Option<f64>,
    /// Peak c − 1 over the period (`fluid_entrance`).
    pub peak_resistance_factor_minus_one: Option<f64>,
}

/// Every strut's [`StrutEquivalent`] at the harmonic-balance solution for input `input` at
/// `frequency_hz` and the spec's amplitude (solved from the linear start, no continuation).
/// `None` when Newton does not converge there.
pub fn strut_equivalents(
    isolator: &Isolator,
    spec: &Spec,
    input: usize,
    frequency_hz: f64,
) -> Result<Option<Vec<StrutEquivalent>>, TransmissibilityError> {
    check(isolator, spec)?;
    let iso = model_for(isolator, spec.kind);
    let (ctx, lin) = Context::new(&iso, spec, spec.harmonics)?;
    let fd = ctx.frequency_data(frequency_hz)?;
    let drive = spec.drive_amplitude(frequency_hz);
    let q_lin = linear_flows(&ctx, &fd, input, drive);
    let Some(q) = ctx.newton(&fd, &q_lin, q_lin.clone()) else {
        return Ok(None);
    };
    let nh = ctx.nonlinear_harmonics(&q, None);
    let n = lin.layout.n;
    let n_q = lin.layout.n_q;
    let k = ctx.orders.len();
    let w = TAU * frequency_hz;
    let prescribed = spec.kind == Kind::Motion;
    // Elongation and tension harmonics of every strut, [harmonic][strut].
    let mut elongation = vec![[Complex64::new(0.0, 0.0); 6]; k];
    let mut tension = vec![[Complex64::new(0.0, 0.0); 6]; k];
    for (kk, &order) in ctx.orders.iter().enumerate() {
        let s = Complex64::new(0.0, order as f64 * w);
        let mut rhs = DVector::<Complex64>::zeros(n);
        if kk == 0 {
            for r in 0..n {
                let mut u = Complex64::new(ctx.b_p[(r, input)], 0.0);
                if let Some(bv) = &ctx.b_v {
                    u += Complex64::new(0.0, w * bv[(r, input)]);
                }
                rhs[r] = u * drive;
            }
        }
        for (l, nl) in ctx.nonlinear.iter().enumerate() {
            rhs[nl.row] += Complex64::new(-nl.gain / ctx.scale[nl.row], 0.0) * nh[l * k + kk];
        }
        let x_balanced = DMatrix::from_fn(n, n, |r, c| {
            let d = if r == c { s } else { Complex64::new(0.0, 0.0) };
            d - Complex64::new(ctx.a[(r, c)], 0.0)
        })
        .lu()
        .solve(&rhs)
        .ok_or(TransmissibilityError::Singular(frequency_hz))?;
        let x = DVector::from_fn(n, |r, _| x_balanced[r] * ctx.scale[r]);
        for i in 0..6 {
            let mut d = Complex64::new(0.0, 0.0);
            for c in 0..n_q {
                d += x[c] * lin.elongation_jacobian[(i, c)];
            }
            let mut f = Complex64::new(0.0, 0.0);
            for c in 0..n {
                f += x[c] * lin.c_tension[(i, c)];
            }
            // The base's own motion (motion kind, fundamental only): q_b = e_input·drive,
            // q̇_b = jω·q_b.
            if prescribed && kk == 0 {
                d -= Complex64::new(lin.base_jacobian_origin[(i, input)] * drive, 0.0);
                f += Complex64::new(drive, 0.0)
                    * Complex64::new(
                        lin.d_tension_base[(i, input)],
                        w * lin.d_tension_base[(i, 6 + input)],
                    );
            }
            elongation[kk][i] = d;
            tension[kk][i] = f;
        }
    }
    let nonlinear_index = |strut: usize| {
        ctx.nonlinear
            .iter()
            .position(|nl| nl.row == lin.layout.strut_offsets[strut].0 + 1)
    };
    let mut flow = vec![0.0; ctx.samples];
    let mut out = Vec::with_capacity(6);
    for i in 0..6 {
        let ratio = tension[0][i] / elongation[0][i];
        let chamber = match iso.struts[i].law {
            DamperLaw::FluidLinear(p) | DamperLaw::FluidEntrance(p) => Some(p.chamber_length_m),
            _ => None,
        };
        let peak_stroke = chamber.map(|l| {
            let peak = (0..ctx.samples)
                .map(|s| {
                    (0..k)
                        .map(|kk| {
                            let z = elongation[kk][i];
                            z.re * ctx.basis[(s, 2 * kk)] + z.im * ctx.basis[(s, 2 * kk + 1)]
                        })
                        .sum::<f64>()
                        .abs()
                })
                .fold(0.0, f64::max);
            peak / l
        });
        let (re, c) = match nonlinear_index(i) {
            Some(l) => {
                ctx.synthesise(&ctx.basis, &q, l, &mut flow);
                let law = &ctx.nonlinear[l].law;
                let u = flow.iter().fold(0.0f64, |a, v| a.max(v.abs()))
                    * law.inverse_orifice_area_per_m2;
                (Some(law.reynolds(u)), Some(law.factor(u) - 1.0))
            }
            None => (None, None),
        };
        out.push(StrutEquivalent {
            strut: i,
            elongation_amplitude_m: elongation[0][i].norm(),
            equivalent_stiffness_n_per_m: ratio.re,
            equivalent_damping_n_s_per_m: ratio.im / w,
            peak_stroke_fraction: peak_stroke,
            peak_orifice_reynolds: re,
            peak_resistance_factor_minus_one: c,
        });
    }
    Ok(Some(out))
}

/// Harmonic balance at every (input, frequency) of the spec, with `spec.harmonics`
/// harmonics: rows with `method = harmonic_balance`, the fundamental's transmissibility,
/// THD from the retained harmonics, the stability verdict in `stable`, and `settled =
/// false` (value NaN) where Newton did not converge even with the frequency step halved.
pub fn harmonic_balance(
    isolator: &Isolator,
    spec: &Spec,
) -> Result<Vec<Point>, TransmissibilityError> {
    harmonic_balance_with(isolator, spec, || true)
}

/// [`harmonic_balance`] with a callback after each (input, frequency) point: returning
/// `false` stops the sweep with [`TransmissibilityError::Interrupted`] (Ctrl-C, a
/// scheduler's SIGTERM), as the stepped sine does.
pub fn harmonic_balance_with(
    isolator: &Isolator,
    spec: &Spec,
    on_point: impl Fn() -> bool + Sync,
) -> Result<Vec<Point>, TransmissibilityError> {
    check(isolator, spec)?;
    no_sensor_outputs(spec, Method::HarmonicBalance)?;
    if !(1..=MAX_HARMONICS).contains(&spec.harmonics) {
        return Err(TransmissibilityError::Invalid(format!(
            "harmonics = {} must be in 1..={MAX_HARMONICS}",
            spec.harmonics
        )));
    }
    let iso = model_for(isolator, spec.kind);
    let (ctx, _) = Context::new(&iso, spec, spec.harmonics)?;
    let mut order: Vec<usize> = (0..spec.frequencies_hz.len()).collect();
    order.sort_by(|&a, &b| spec.frequencies_hz[a].total_cmp(&spec.frequencies_hz[b]));
    let data: Vec<FrequencyData> = order
        .par_iter()
        .map(|&i| ctx.frequency_data(spec.frequencies_hz[i]))
        .collect::<Result<_, _>>()?;
    let columns: Vec<Vec<Point>> = spec
        .inputs
        .par_iter()
        .map(|&j| sweep_input(&ctx, spec, &data, j, &on_point))
        .collect::<Result<_, _>>()?;
    let mut points: Vec<Point> = columns.into_iter().flatten().collect();
    sort_points(&mut points);
    Ok(points)
}

/// The flows of the linear solution at `fd` for input j at drive amplitude `drive`.
fn linear_flows(ctx: &Context, fd: &FrequencyData, j: usize, drive: f64) -> Vec<Complex64> {
    let k = ctx.orders.len();
    let mut q = vec![Complex64::new(0.0, 0.0); ctx.nonlinear.len() * k];
    for i in 0..ctx.nonlinear.len() {
        q[i * k] = fd.q_lin[(i, j)] * drive;
    }
    q
}

/// The secant predictor at frequency f from the last two solutions: their deviation from
/// linear, per unit drive, extrapolated in log frequency.
fn predict(history: &[Solution], f: f64, q_lin: &[Complex64], drive: f64) -> Vec<Complex64> {
    let dev = |s: &Solution| -> Vec<Complex64> {
        s.q.iter()
            .zip(&s.q_lin)
            .map(|(a, b)| (a - b) / s.drive)
            .collect()
    };
    let d = match history {
        [.., a, b] => {
            let (da, db) = (dev(a), dev(b));
            let u = (f / b.frequency_hz).ln() / (b.frequency_hz / a.frequency_hz).ln();
            da.iter().zip(&db).map(|(x, y)| y + (y - x) * u).collect()
        }
        [b] => dev(b),
        [] => return q_lin.to_vec(),
    };
    q_lin.iter().zip(d).map(|(l, d)| l + d * drive).collect()
}

fn sweep_input(
    ctx: &Context,
    spec: &Spec,
    data: &[FrequencyData],
    j: usize,
    on_point: &(impl Fn() -> bool + Sync),
) -> Result<Vec<Point>, TransmissibilityError> {
    let mut out = Vec::with_capacity(data.len() * 6);
    let mut history: Vec<Solution> = Vec::new();
    for fd in data {
        if !on_point() {
            return Err(TransmissibilityError::Interrupted);
        }
        let f = fd.frequency_hz;
        let drive = spec.drive_amplitude(f);
        let solved = solve_with_halving(ctx, spec, &mut history, fd, j)?
            .map(|q| (ctx.outputs(fd, j, drive, &q), q))
            // A solution whose numbers overflowed is no solution.
            .filter(|((t, thd, _), q)| {
                t.iter().all(|v| v.is_finite())
                    && thd.iter().all(|v| v.is_finite())
                    && q.iter().all(|v| v.is_finite())
            });
        let (value, thd, regime, stable, settled) = match solved {
            Some(((t, thd, regime), q)) => {
                let stable = ctx
                    .floquet_radius(f, &q)
                    .map(|r| r <= 1.0 + FLOQUET_STABILITY_MARGIN);
                (t, thd, regime, stable, true)
            }
            None => {
                history.clear();
                (
                    [Complex64::new(f64::NAN, f64::NAN); 6],
                    [f64::NAN; 6],
                    None,
                    None,
                    false,
                )
            }
        };
        for o in 0..6 {
            out.push(Point {
                kind: spec.kind,
                method: Method::HarmonicBalance,
                input: j,
                output: o,
                frequency_hz: f,
                excitation_amplitude: spec.excitation_amplitude,
                value: value[o],
                thd: thd[o],
                settled,
                integrator_error_db: None,
                regime,
                stable,
            });
        }
    }
    Ok(out)
}

/// Solves at `fd` from the history's predictor; on failure, walks towards f from the last
/// solution in halved log-frequency steps (up to [`MAX_STEP_HALVINGS`]). Appends every
/// solution found to the history (the last two are kept). `None`: the point failed.
fn solve_with_halving(
    ctx: &Context,
    spec: &Spec,
    history: &mut Vec<Solution>,
    target: &FrequencyData,
    j: usize,
) -> Result<Option<Vec<Complex64>>, TransmissibilityError> {
    let f_goal = target.frequency_hz;
    let record = |history: &mut Vec<Solution>, fd: &FrequencyData, q: &[Complex64]| {
        let drive = spec.drive_amplitude(fd.frequency_hz);
        history.push(Solution {
            frequency_hz: fd.frequency_hz,
            q: q.to_vec(),
            q_lin: linear_flows(ctx, fd, j, drive),
            drive,
        });
        if history.len() > 2 {
            history.remove(0);
        }
    };
    let attempt = |history: &[Solution], fd: &FrequencyData| {
        let drive = spec.drive_amplitude(fd.frequency_hz);
        let q_lin = linear_flows(ctx, fd, j, drive);
        let guess = predict(history, fd.frequency_hz, &q_lin, drive);
        ctx.newton(fd, &q_lin, guess).or_else(|| {
            // The predictor can overshoot; the linear solution is the other start.
            ctx.newton(fd, &q_lin, q_lin.clone())
        })
    };
    if let Some(q) = attempt(history, target) {
        record(history, target, &q);
        return Ok(Some(q));
    }
    let Some(last) = history.last().map(|s| s.frequency_hz) else {
        return Ok(None);
    };
    let mut f_from = last;
    let mut step = (f_goal / f_from).ln() / 2.0;
    let mut halvings = 1;
    // Each pass either halves the step or moves half-way to the goal: bounded either way.
    for _ in 0..4 * MAX_STEP_HALVINGS {
        if halvings > MAX_STEP_HALVINGS {
            break;
        }
        let f_try = f_from * step.exp();
        let fd = ctx.frequency_data(f_try)?;
        match attempt(history, &fd) {
            Some(q) => {
                record(history, &fd, &q);
                f_from = f_try;
                if let Some(q) = attempt(history, target) {
                    record(history, target, &q);
                    return Ok(Some(q));
                }
                step = (f_goal / f_from).ln() / 2.0;
            }
            None => {
                step /= 2.0;
                halvings += 1;
            }
        }
    }
    Ok(None)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// The launch scenario's isolator (fixed base, force kind) and a spec for it.
    fn launch(f: f64) -> (Isolator, Spec) {
        let path = std::env::var_os("CARGO_MANIFEST_DIR")
            .map_or_else(
                || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
                std::path::PathBuf::from,
            )
            .join("../../scenarios/launch/force_sine.toml");
        let sc = mvis_model::IsolatorScenario::load(&path).unwrap();
        let req = sc.transmissibility.as_ref().unwrap();
        let spec = Spec {
            frequencies_hz: vec![f],
            excitation_amplitude: 40.0,
            ..spec_from_request(&sc.isolator, req)
        };
        (model_for(&sc.isolator, Kind::Force), spec)
    }

    /// Newton's periodic solution for input fz at the spec's one frequency.
    fn solve(ctx: &Context, spec: &Spec, fd: &FrequencyData) -> Vec<Complex64> {
        let drive = spec.drive_amplitude(fd.frequency_hz);
        let q_lin = linear_flows(ctx, fd, 2, drive);
        ctx.newton(fd, &q_lin, q_lin.clone()).unwrap()
    }

    /// An independent monodromy: a product of exact exponentials of the frozen variational
    /// matrix A + ΔA(t_mid) over `steps` steps (no splitting).
    fn frozen_monodromy(ctx: &Context, f: f64, q: &[Complex64], steps: usize) -> f64 {
        let n = ctx.a.nrows();
        let h = 1.0 / (f * steps as f64);
        let mut m = DMatrix::<f64>::identity(n, n);
        let k = ctx.orders.len();
        for s in 0..steps {
            let theta = 2.0 * PI * (s as f64 + 0.5) / steps as f64;
            let mut a = ctx.a.clone();
            for (i, nl) in ctx.nonlinear.iter().enumerate() {
                let flow: f64 = (0..k)
                    .map(|kk| {
                        let hh = ctx.orders[kk] as f64;
                        let z = q[i * k + kk];
                        z.re * (hh * theta).sin() + z.im * (hh * theta).cos()
                    })
                    .sum();
                let (_, slope) = nl.law.excess_pressure_and_slope(flow);
                a[(nl.row, nl.row)] -= nl.gain * slope;
            }
            m = (a * h).exp() * m;
        }
        let (mb, _) = mvis_hexapod::eigen::balance(&m);
        mvis_hexapod::eigen::hqr(&mb)
            .unwrap()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max)
    }

    /// The monodromy's spectral radius (16 frozen exponentials per period) against 1024
    /// per period, at the launch hexapod's top level (c − 1 ≈ 0.25), at and above the
    /// resonance: within 5e-4 relative at the resonance, where the nonlinearity varies most
    /// over a step, and 1e-6 at 200 Hz.
    #[test]
    fn the_monodromy_matches_frozen_exponentials_on_finer_steps() {
        for (f, tol) in [(7.17, 5e-4), (30.0, 1e-4), (200.0, 1e-6)] {
            let (iso, spec) = launch(f);
            let (ctx, _) = Context::new(&iso, &spec, 5).unwrap();
            let fd = ctx.frequency_data(f).unwrap();
            let q = solve(&ctx, &spec, &fd);
            let radius = ctx.floquet_radius(f, &q).unwrap();
            let reference = frozen_monodromy(&ctx, f, &q, 1024);
            assert!(
                (radius / reference - 1.0).abs() < tol,
                "{f} Hz: {radius} vs {reference} on 1024 steps"
            );
            assert!(
                radius < 1.0,
                "{f} Hz: a passive isolator is stable ({radius})"
            );
        }
    }

    /// Shifting A by σ·I multiplies every Floquet multiplier by e^{σT} exactly (the shift
    /// commutes with everything): the radius scales so, and a shift that pushes it past one
    /// turns the verdict to unstable.
    #[test]
    fn a_shifted_state_matrix_scales_the_multipliers_by_exp_sigma_t() {
        let f = 7.17;
        let (iso, spec) = launch(f);
        let (mut ctx, _) = Context::new(&iso, &spec, 5).unwrap();
        let fd = ctx.frequency_data(f).unwrap();
        let q = solve(&ctx, &spec, &fd);
        let r0 = ctx.floquet_radius(f, &q).unwrap();
        // Enough growth per period to lift the radius to 1.5.
        let sigma = (1.5 / r0).ln() * f;
        let n = ctx.a.nrows();
        ctx.a += DMatrix::<f64>::identity(n, n) * sigma;
        let r1 = ctx.floquet_radius(f, &q).unwrap();
        assert!((r1 / 1.5 - 1.0).abs() < 1e-9, "{r0} → {r1}, expected 1.5");
        assert!(r1 > 1.0 + FLOQUET_STABILITY_MARGIN);
    }

    /// Newton's residual at its solution: the AFT's N̂ put back through P reproduces Q̂ to
    /// the tolerance, and the solution differs from linear (the entrance effect is on).
    #[test]
    fn newton_solves_the_condensed_balance_to_its_tolerance() {
        let f = 7.17;
        let (iso, spec) = launch(f);
        let (ctx, _) = Context::new(&iso, &spec, 7).unwrap();
        let fd = ctx.frequency_data(f).unwrap();
        let q = solve(&ctx, &spec, &fd);
        let q_lin = linear_flows(&ctx, &fd, 2, 40.0);
        let nh = ctx.nonlinear_harmonics(&q, None);
        let k = ctx.orders.len();
        let reference = q_lin.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let mut moved: f64 = 0.0;
        for i in 0..ctx.nonlinear.len() {
            for kk in 0..k {
                let mut r = q[i * k + kk] - q_lin[i * k + kk];
                for l in 0..ctx.nonlinear.len() {
                    r -= fd.p[kk][(i, l)] * nh[l * k + kk];
                }
                assert!(r.norm() < 10.0 * NEWTON_TOLERANCE * reference, "{r}");
                moved = moved.max((q[i * k + kk] - q_lin[i * k + kk]).norm() / reference);
            }
        }
        assert!(
            moved > 0.05,
            "the entrance effect should move the flows ({moved})"
        );
    }
}
