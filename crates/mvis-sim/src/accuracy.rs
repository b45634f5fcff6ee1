//! The time integrator of [`crate::step`] written as a linear discrete-time system, so that
//! its error at a given step and frequency can be predicted before a run.
//!
//! For small motion the scheme of [`crate::step`] is linear. With z_n = (q_n, v_n, x_n) (the
//! rigid coordinates at t_n, the rigid velocities over the step that ends at t_n, the strut
//! internal states at t_n) one step is
//!
//! ```text
//! f_n   = C·z_n                                   tensions at t_n (C_f of the linear model)
//! (M − dt/2·(G − C_b))·v_n+1 = (M + dt/2·(G − C_b))·v_n + dt·(−Jᵀ·f_n − K_b·q_n + B·u_n)
//!                                                 kick (gyroscopic, bearing damping: midpoint)
//! q_n+1 = q_n + dt·v_n+1                          drift
//! x_n+1 = e^{A_s·dt}·x_n + Γ0·(b_δ·δ_n + b_v·s) + Γ1·b_δ·s,   s = (δ_n+1 − δ_n)/dt
//! ```
//!
//! (the struts see their elongation linear over the step, which their exact steps integrate
//! exactly; Γ0 = ∫₀^dt e^{A_s·τ}dτ, Γ1 = ∫₀^dt e^{A_s·τ}·(dt − τ)dτ from one augmented matrix
//! exponential). So z_n+1 = Φ·z_n + Γ·u_n, and a sinusoidal input u_n = U·e^{jωn·dt} gives
//! the discrete frequency response C_y·(e^{jω·dt}·I − Φ)⁻¹·Γ. Its ratio to the exact
//! (continuous) response is the integrator's error at ω: mvis uses it to choose the run's dt
//! and to state the accuracy of every reported line ([`line_error_db`]).
//!
//! K_b and C_b are a flexible wheel's bearings (zero without one: [`crate::rotor`]); the
//! struts' flexure joints add their stiffness K_j to K_b and their reaction to the output. The
//! input is a wrench at a point of the payload ([`DiscreteScheme::for_wrench`]) or on the
//! rotor ([`DiscreteScheme::for_rotor_wrench`]).
//!
//! Limitations: small motion (the exact geometry of the time domain is linearised, as in the
//! linear model); `fluid_entrance` struts at R = R_h; a dashpot's rate is the velocity of the
//! step that ends at t_n, as in the simulation.

use nalgebra::{DMatrix, Vector3};
use num_complex::Complex64;

use mvis_hexapod::LinearModel;

/// Where the scheme's wrench input acts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SchemeInput {
    /// On the payload at this point, payload axes at rest \[m\].
    Point(Vector3<f64>),
    /// On the rotor at this centre (a flexible wheel's rotor; without one, the payload at
    /// the centre) \[m\].
    Rotor(Vector3<f64>),
}

/// The linear map of one step: z_n+1 = Φ·z_n + Γ·u_n, for a wrench input at a point.
#[derive(Clone, Debug)]
pub struct DiscreteScheme {
    /// Φ.
    pub phi: DMatrix<f64>,
    /// Γ for a wrench [F; M] at the point (payload axes at rest).
    pub gamma: DMatrix<f64>,
    /// The tensions f_n = C·z_n (6 × n).
    pub tension: DMatrix<f64>,
    /// The step \[s\].
    pub dt_s: f64,
    /// Where the wrench acts.
    pub input: SchemeInput,
}

/// Van Loan: the blocks (e^{A·h}, ∫₀^h e^{A·τ}dτ, ∫₀^h e^{A·τ}·(h − τ)dτ) of a small square A.
fn exponential_blocks(a: &DMatrix<f64>, h: f64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let k = a.nrows();
    let mut m = DMatrix::zeros(3 * k, 3 * k);
    m.view_mut((0, 0), (k, k)).copy_from(&(a * h));
    for i in 0..k {
        m[(i, k + i)] = h;
        m[(k + i, 2 * k + i)] = h;
    }
    let e = m.exp();
    (
        e.view((0, 0), (k, k)).clone_owned(),
        e.view((0, k), (k, k)).clone_owned(),
        e.view((0, 2 * k), (k, k)).clone_owned(),
    )
}

impl DiscreteScheme {
    /// The scheme of a fixed- or free-base linear model for a wrench applied at `point_m`.
    /// Returns `None` for a prescribed base (its motion input is not modelled here) or a
    /// singular kick matrix.
    pub fn for_wrench(lin: &LinearModel, dt_s: f64, point_m: &Vector3<f64>) -> Option<Self> {
        let s = lin.wrench_at_point_to_com(point_m);
        Self::build(lin, dt_s, &lin.b_wrench * s, SchemeInput::Point(*point_m))
    }

    /// The scheme for a wrench on the rotor at `center_m` ([`LinearModel::rotor_wrench_map`]):
    /// a CMG's imbalances and harmonics.
    pub fn for_rotor_wrench(lin: &LinearModel, dt_s: f64, center_m: &Vector3<f64>) -> Option<Self> {
        let b = lin.rotor_wrench_map(center_m)?;
        Self::build(lin, dt_s, b, SchemeInput::Rotor(*center_m))
    }

    /// The continuous force transmissibility of the same input (the reference of
    /// [`line_error_db`]).
    pub fn continuous_force_transmissibility(
        &self,
        lin: &LinearModel,
        omega_rad_s: f64,
    ) -> Option<DMatrix<Complex64>> {
        match &self.input {
            SchemeInput::Point(p) => lin.force_transmissibility(omega_rad_s, p),
            SchemeInput::Rotor(c) => lin.rotor_force_transmissibility(omega_rad_s, c),
        }
    }

    /// `b_input` (n×6): the input rows of the state equation, whose q̈ rows times M are the
    /// generalised force per unit wrench.
    fn build(
        lin: &LinearModel,
        dt_s: f64,
        b_input: DMatrix<f64>,
        input: SchemeInput,
    ) -> Option<Self> {
        let n_q = lin.layout.n_q;
        let n = lin.layout.n;
        let h = dt_s;
        let m = &lin.mass;
        // The gyroscopic terms and a wheel's bearing damping at the step's mean velocity.
        let g = &lin.gyroscopic - &lin.bearing_damping;
        let p = m - &g * (0.5 * h);
        let p_inv = p.try_inverse()?;
        let c = &lin.c_tension; // 6 × n
        let jt = lin.elongation_jacobian.transpose(); // n_q × 6
        // Generalised force of the wrench: M·(rows n_q..2n_q of the input map).
        let b_gen = m * b_input.view((n_q, 0), (n_q, 6));
        // v⁺ = V·z + W·u.
        let mut v_rows = DMatrix::zeros(n_q, n);
        let kick = -(&p_inv * &jt) * c * h; // n_q × n
        v_rows += &kick;
        // A wheel's bearing springs and the struts' flexure joints at q_n.
        let springs = -(&p_inv * (&lin.bearing_stiffness + &lin.joint_stiffness)) * h;
        let mut block = v_rows.view_mut((0, 0), (n_q, n_q));
        block += &springs;
        let carry = &p_inv * (m + &g * (0.5 * h));
        let mut block = v_rows.view_mut((0, n_q), (n_q, n_q));
        block += &carry;
        let v_in = &p_inv * &b_gen * h; // n_q × 6
        // q⁺ = q + h·v⁺.
        let mut q_rows = &v_rows * h;
        for i in 0..n_q {
            q_rows[(i, i)] += 1.0;
        }
        let q_in = &v_in * h;
        let mut phi = DMatrix::zeros(n, n);
        let mut gamma = DMatrix::zeros(n, 6);
        phi.view_mut((0, 0), (n_q, n)).copy_from(&q_rows);
        phi.view_mut((n_q, 0), (n_q, n)).copy_from(&v_rows);
        gamma.view_mut((0, 0), (n_q, 6)).copy_from(&q_in);
        gamma.view_mut((n_q, 0), (n_q, 6)).copy_from(&v_in);
        // Struts: x⁺ = E·x + Γ0·b_δ·δ + (Γ0·b_v + Γ1·b_δ)·(δ⁺ − δ)/h, δ = J_i·q.
        let j = &lin.elongation_jacobian;
        for (i, ss) in lin.strut_spaces.iter().enumerate() {
            let (o, k) = lin.layout.strut_offsets[i];
            if k == 0 {
                continue;
            }
            let (e, g0, g1) = exponential_blocks(&ss.a, h);
            let ji = j.row(i).clone_owned(); // 1 × n_q
            let d_now = &ji; // δ_n = J_i·q_n
            // δ⁺ = J_i·q⁺ = J_i·(q_rows·z + q_in·u)
            let d_next_z = &ji * &q_rows; // 1 × n
            let d_next_u = &ji * &q_in; // 1 × 6
            let gd = &g0 * &ss.b_elongation; // k
            let gs = &g0 * &ss.b_rate + &g1 * &ss.b_elongation; // k
            for r in 0..k {
                for cc in 0..k {
                    phi[(o + r, o + cc)] += e[(r, cc)];
                }
                for cc in 0..n_q {
                    phi[(o + r, cc)] += gd[r] * d_now[cc] - gs[r] * d_now[cc] / h;
                }
                for cc in 0..n {
                    phi[(o + r, cc)] += gs[r] * d_next_z[cc] / h;
                }
                for cc in 0..6 {
                    gamma[(o + r, cc)] += gs[r] * d_next_u[cc] / h;
                }
            }
        }
        Some(Self {
            phi,
            gamma,
            tension: c.clone(),
            dt_s,
            input,
        })
    }

    /// The discrete response of the state to the wrench at ω [rad/s] (n × 6), or `None` if
    /// e^{jω·dt}·I − Φ is singular.
    pub fn state_response(&self, omega_rad_s: f64) -> Option<DMatrix<Complex64>> {
        let n = self.phi.nrows();
        let z = Complex64::from_polar(1.0, omega_rad_s * self.dt_s);
        let m = DMatrix::from_fn(n, n, |r, c| {
            let d = if r == c { z } else { Complex64::new(0.0, 0.0) };
            d - Complex64::new(self.phi[(r, c)], 0.0)
        });
        m.lu().solve(&self.gamma.map(|v| Complex64::new(v, 0.0)))
    }

    /// The discrete force transmissibility (base reaction wrench about the base origin per
    /// unit wrench at the point, 6 × 6), sampled at the step ends as the simulation reports it.
    pub fn force_transmissibility(
        &self,
        lin: &LinearModel,
        omega_rad_s: f64,
    ) -> Option<DMatrix<Complex64>> {
        let x = self.state_response(omega_rad_s)?;
        let jt = lin.base_jacobian_origin.transpose();
        let out: DMatrix<f64> =
            DMatrix::from_fn(6, 6, |r, c| jt[(r, c)]) * &self.tension + &lin.joint_base_reaction;
        Some(out.map(|v| Complex64::new(v, 0.0)) * x)
    }
}

/// The integrator's magnitude error \[dB\] for a wrench phasor `u` (6 complex amplitudes, at
/// the scheme's input) at ω: 20·log10(|T_d·u| / |T·u|) for the force part (rows 0–2) and the
/// moment part (rows 3–5) of the base reaction. `None` where either response vanishes.
pub fn line_error_db(
    lin: &LinearModel,
    scheme: &DiscreteScheme,
    omega_rad_s: f64,
    u: &[Complex64; 6],
) -> (Option<f64>, Option<f64>) {
    let (Some(td), Some(tc)) = (
        scheme.force_transmissibility(lin, omega_rad_s),
        scheme.continuous_force_transmissibility(lin, omega_rad_s),
    ) else {
        return (None, None);
    };
    let apply = |t: &DMatrix<Complex64>, rows: std::ops::Range<usize>| -> f64 {
        rows.map(|r| {
            (0..6)
                .map(|c| t[(r, c)] * u[c])
                .sum::<Complex64>()
                .norm_sqr()
        })
        .sum::<f64>()
        .sqrt()
    };
    let err = |rows: std::ops::Range<usize>| {
        let (d, c) = (apply(&td, rows.clone()), apply(&tc, rows));
        (d > 0.0 && c > 0.0 && d.is_finite() && c.is_finite()).then(|| 20.0 * (d / c).log10())
    };
    (err(0..3), err(3..6))
}
