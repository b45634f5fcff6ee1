//! The linearised isolator about equilibrium: rigid-body states plus strut internal states.
//!
//! Coordinates: q_p = [displacement of the payload COM; small rotation] (base axes), and for
//! a free base q_b likewise about the bus COM. The strut elongations are δ = J_p·q_p − J_b·q_b
//! with the Jacobians of [`crate::geometry`], and the tensions f = C·x_s + D_δ·δ + D_v·δ̇.
//!
//! ```text
//! M·q̈ = −Jᵀ·f + G·q̇ + B_w·w           (G: gyrostat term [h]× on the payload rotation)
//! ẋ_s = A_s·x_s + B_δ·δ + B_v·δ̇
//! ```
//!
//! exact for the linear strut laws; `fluid_entrance` is linearised at u = 0 (R = R_h). The
//! wrench input w is applied at the payload COM; the prescribed base motion input (q_b, q̇_b)
//! drives motion transmissibility.

use nalgebra::{DMatrix, DVector, Matrix6, Vector3};

use crate::HexapodError;
pub use crate::eigen::balance;
use crate::geometry::skew;
use crate::isolator::{BaseKind, Isolator};
pub use crate::modes::{DtCheck, MIN_STEPS_PER_PERIOD, Mode, Modes, RECOMMENDED_STEPS_PER_PERIOD};

/// Which part of the state vector a state belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct StateLayout {
    /// Number of rigid-body coordinates (6 or 12).
    pub n_q: usize,
    /// Offsets of each strut's internal states (and their count).
    pub strut_offsets: [(usize, usize); 6],
    /// Total number of states.
    pub n: usize,
}

/// The linear model ẋ = A·x + B_w·w + B_b·[q_b; q̇_b], tension f = C_f·x + D_b·[q_b; q̇_b].
#[derive(Clone, Debug, PartialEq)]
pub struct LinearModel {
    /// A (n×n).
    pub a: DMatrix<f64>,
    /// Wrench input at the payload COM (n×6).
    pub b_wrench: DMatrix<f64>,
    /// Prescribed-base input [q_b; q̇_b] about the base origin (n×12); zero unless prescribed.
    pub b_base: DMatrix<f64>,
    /// Strut tensions from the state (6×n).
    pub c_tension: DMatrix<f64>,
    /// Strut tensions from the prescribed-base input (6×12).
    pub d_tension_base: DMatrix<f64>,
    /// Layout.
    pub layout: StateLayout,
    /// The mass matrix of the rigid coordinates (n_q×n_q).
    pub mass: DMatrix<f64>,
    /// The parallel-spring stiffness matrix of the rigid coordinates, Jᵀ·diag(k_a)·J.
    pub parallel_stiffness: DMatrix<f64>,
    /// Potential-energy weights of all internal states (n, zero for rigid states).
    pub potential_weights: DVector<f64>,
    /// Kinetic-energy weights of all internal states (n, zero for rigid states).
    pub kinetic_weights: DVector<f64>,
    /// The base-side Jacobian about the base origin, for reaction wrenches: W = J_b0ᵀ·f.
    pub base_jacobian_origin: Matrix6<f64>,
    /// δ = J·q (6×n_q).
    pub elongation_jacobian: DMatrix<f64>,
    /// The payload COM the rigid coordinates refer to \[m\].
    pub payload_com_m: Vector3<f64>,
    /// Each strut's parallel stiffness k_a [N/m].
    pub parallel_stiffness_per_strut: [f64; 6],
    /// Each strut's series stiffness [N/m] (k_b, or the oil column's K0; infinite for a
    /// dashpot): the damper force f_d stores the energy f_d²/(2·K_s).
    pub series_stiffness_n_per_m: [f64; 6],
    /// The gyroscopic matrix G (n_q×n_q): the generalised force G·q̇ is the torque h × ω the
    /// rotor's momentum exerts on the payload housing.
    pub gyroscopic: DMatrix<f64>,
    /// Each strut's linear state-space form (its internal states sit at
    /// `layout.strut_offsets`).
    pub strut_spaces: Vec<crate::StrutStateSpace>,
}

impl Isolator {
    /// Builds the linear model.
    pub fn linearise(&self) -> Result<LinearModel, HexapodError> {
        self.linearise_with_resistance_factors(&[1.0; 6])
    }

    /// Builds the linear model with each fluid strut's orifice resistance scaled by its
    /// factor (the equivalent-linear model of `fluid_entrance` struts).
    pub fn linearise_with_resistance_factors(
        &self,
        factors: &[f64; 6],
    ) -> Result<LinearModel, HexapodError> {
        self.validate()?;
        let free = matches!(self.base, BaseKind::Free(_));
        let n_q = if free { 12 } else { 6 };
        let spaces: Vec<_> = self
            .struts
            .iter()
            .zip(factors)
            .map(|(s, f)| s.state_space_with_resistance_factor(*f))
            .collect();
        let mut strut_offsets = [(0, 0); 6];
        let mut off = 2 * n_q;
        for (i, ss) in spaces.iter().enumerate() {
            strut_offsets[i] = (off, ss.a.nrows());
            off += ss.a.nrows();
        }
        let n = off;
        let jp = self.hexapod.jacobian_at_rest(&self.payload.com_m);
        let base_com = match &self.base {
            BaseKind::Free(b) => b.com_m,
            _ => Vector3::zeros(),
        };
        let jb = self.hexapod.base_jacobian_at_rest(&base_com);
        let jb0 = self.hexapod.base_jacobian_at_rest(&Vector3::zeros());
        // J (6×n_q): δ = J·q.
        let mut j = DMatrix::zeros(6, n_q);
        j.view_mut((0, 0), (6, 6)).copy_from(&jp);
        if free {
            j.view_mut((0, 6), (6, 6)).copy_from(&(-jb));
        }
        let mut mass = DMatrix::zeros(n_q, n_q);
        mass.view_mut((0, 0), (6, 6))
            .copy_from(&self.payload.mass_matrix());
        if let BaseKind::Free(b) = &self.base {
            mass.view_mut((6, 6), (6, 6)).copy_from(&b.mass_matrix());
        }
        let mass_inv = mass
            .clone()
            .try_inverse()
            .ok_or(HexapodError::InvalidMass {
                what: "payload",
                field: "inertia_kg_m2",
                reason: "mass matrix is singular".into(),
            })?;
        // Tension rows: f = C_x·x + D_δ·J·q + D_v·J·q̇ (+ prescribed base terms).
        let mut c_tension = DMatrix::zeros(6, n);
        let mut d_tension_base = DMatrix::zeros(6, 12);
        let mut a = DMatrix::zeros(n, n);
        let mut b_base = DMatrix::zeros(n, 12);
        let mut potential_weights = DVector::zeros(n);
        let mut kinetic_weights = DVector::zeros(n);
        for (i, ss) in spaces.iter().enumerate() {
            let (o, k) = strut_offsets[i];
            let ji = j.row(i).clone_owned();
            let jbi = jb0.row(i).clone_owned();
            for c in 0..n_q {
                c_tension[(i, c)] += ss.d_elongation * ji[c];
                c_tension[(i, n_q + c)] += ss.d_rate * ji[c];
            }
            for c in 0..k {
                c_tension[(i, o + c)] = ss.c[c];
                potential_weights[o + c] = ss.potential_weights[c];
                kinetic_weights[o + c] = ss.kinetic_weights[c];
            }
            // Prescribed base: δ gains −J_b0·q_b.
            if matches!(self.base, BaseKind::Prescribed) {
                for c in 0..6 {
                    d_tension_base[(i, c)] = -ss.d_elongation * jbi[c];
                    d_tension_base[(i, 6 + c)] = -ss.d_rate * jbi[c];
                }
            }
            // Internal states.
            if k > 0 {
                a.view_mut((o, o), (k, k)).copy_from(&ss.a);
                for r in 0..k {
                    for c in 0..n_q {
                        a[(o + r, c)] += ss.b_elongation[r] * ji[c];
                        a[(o + r, n_q + c)] += ss.b_rate[r] * ji[c];
                    }
                    if matches!(self.base, BaseKind::Prescribed) {
                        for c in 0..6 {
                            b_base[(o + r, c)] = -ss.b_elongation[r] * jbi[c];
                            b_base[(o + r, 6 + c)] = -ss.b_rate[r] * jbi[c];
                        }
                    }
                }
            }
        }
        // q̇ rows.
        for c in 0..n_q {
            a[(c, n_q + c)] = 1.0;
        }
        // q̈ rows: M⁻¹(−Jᵀ·f + G·q̇).
        let jt = j.transpose();
        let force_rows = -(&mass_inv * &jt) * &c_tension; // n_q × n
        add_block(&mut a, n_q, 0, &force_rows);
        let mut g = DMatrix::zeros(n_q, n_q);
        g.view_mut((3, 3), (3, 3))
            .copy_from(&skew(&self.internal_momentum_n_m_s));
        let gyro = &mass_inv * &g;
        add_block(&mut a, n_q, n_q, &gyro);
        let mut b_wrench = DMatrix::zeros(n, 6);
        b_wrench
            .view_mut((n_q, 0), (n_q, 6))
            .copy_from(&mass_inv.view((0, 0), (n_q, 6)));
        add_block(&mut b_base, n_q, 0, &(-(&mass_inv * &jt) * &d_tension_base));
        let ka = DMatrix::from_diagonal(&DVector::from_iterator(
            6,
            self.struts.iter().map(|s| s.parallel_stiffness_n_per_m),
        ));
        let parallel_stiffness = &jt * ka * &j;
        Ok(LinearModel {
            a,
            b_wrench,
            b_base,
            c_tension,
            d_tension_base,
            layout: StateLayout {
                n_q,
                strut_offsets,
                n,
            },
            mass,
            parallel_stiffness,
            potential_weights,
            kinetic_weights,
            base_jacobian_origin: jb0,
            elongation_jacobian: j,
            payload_com_m: self.payload.com_m,
            parallel_stiffness_per_strut: std::array::from_fn(|i| {
                self.struts[i].parallel_stiffness_n_per_m
            }),
            series_stiffness_n_per_m: std::array::from_fn(|i| spaces[i].series_stiffness_n_per_m),
            gyroscopic: g,
            strut_spaces: spaces,
        })
    }
}

/// m[r0.., c0..] += block.
fn add_block(m: &mut DMatrix<f64>, r0: usize, c0: usize, block: &DMatrix<f64>) {
    for r in 0..block.nrows() {
        for c in 0..block.ncols() {
            m[(r0 + r, c0 + c)] += block[(r, c)];
        }
    }
}
