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
use crate::isolator::{BaseKind, Isolator, MountedWheel};
pub use crate::modes::{DtCheck, MIN_STEPS_PER_PERIOD, Mode, Modes, RECOMMENDED_STEPS_PER_PERIOD};

/// Which part of the state vector a state belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct StateLayout {
    /// Number of rigid-body coordinates: 6 (payload) or 12 (and a free bus), plus a flexible
    /// wheel's 4 or 5 bearing coordinates (rotor axes e1, e2, (ŝ) translations, then the
    /// tilts about e1, e2; see [`MountedWheel::axes`]).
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
    /// The stiffness matrix of the rigid coordinates: the parallel springs Jᵀ·diag(k_a)·J
    /// and a flexible wheel's bearings.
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
    /// Where a flexible wheel's bearing coordinates sit (`None` without one).
    pub wheel: Option<WheelLayout>,
    /// A flexible wheel's bearing stiffness K_b (n_q×n_q, zero without one).
    pub bearing_stiffness: DMatrix<f64>,
    /// Its bearing damping C_b (n_q×n_q, zero without one).
    pub bearing_damping: DMatrix<f64>,
    /// The struts' flexure joints' stiffness K_j (n_q×n_q, on the bodies' coordinates; zero
    /// without joints): the Hessian of their energy ([`crate::joints`]).
    pub joint_stiffness: DMatrix<f64>,
    /// The joints' wrench on a fixed or prescribed base about its origin, from the state
    /// (6×n; zero without joints), added to the struts' reaction J_b0ᵀ·f.
    pub joint_base_reaction: DMatrix<f64>,
}

/// A flexible wheel's place in the linear model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelLayout {
    /// Index of its first bearing coordinate in q.
    pub offset: usize,
    /// Its translation coordinates (2, or 3 with an axial spring); the two tilts follow.
    pub translations: usize,
    /// Rotor axes (e1, e2, ŝ) in the payload frame.
    pub axes: [Vector3<f64>; 3],
    /// Ω about ŝ \[rad/s\].
    pub spin_rate_rad_s: f64,
    /// From the payload COM to the rotor centre, payload frame \[m\].
    pub arm_m: Vector3<f64>,
    /// m_r \[kg\].
    pub rotor_mass_kg: f64,
    /// J_t [kg·m²].
    pub transverse_inertia_kg_m2: f64,
}

impl LinearModel {
    /// The whirl of a mode (eigenvalue with Im λ > 0, eigenvector `v` over the states): the
    /// sense in which the rotor's absolute tilt (the payload's rotation plus the bearing tilt,
    /// on e1 and e2) turns about ŝ, relative to the spin; `None` at rest, in a mode where the
    /// rotor translates more than it tilts or the payload twists about ŝ more than the rotor
    /// tilts, or when the tilt is not circular enough ([`crate::wheel::WHIRL_CIRCULARITY`]).
    /// Without a wheel, a rigid rotor's: the payload's tilt about the axes ⊥ its momentum.
    pub fn whirl(&self, v: &nalgebra::DVector<num_complex::Complex64>) -> crate::Whirl {
        use num_complex::Complex64;
        let Some(w) = &self.wheel else {
            return self.rigid_rotor_whirl(v);
        };
        if w.spin_rate_rad_s == 0.0 {
            return crate::Whirl::None;
        }
        let t = w.offset + w.translations;
        let tilt = |e: &Vector3<f64>, k: usize| -> Complex64 {
            (0..3).map(|i| v[3 + i] * e[i]).sum::<Complex64>() + v[t + k]
        };
        let (a1, a2) = (tilt(&w.axes[0], 0), tilt(&w.axes[1], 1));
        // Only a mode in which the rotor mostly tilts whirls: its tilt's share of the rotor's
        // motion, J_t·|a|² against m_r·|u_c|² (u_c: the rotor centre's displacement, the
        // payload's plus θ × r plus the bearing translations).
        let theta = [v[3], v[4], v[5]];
        let arm = &w.arm_m;
        let cross = [
            theta[1] * arm.z - theta[2] * arm.y,
            theta[2] * arm.x - theta[0] * arm.z,
            theta[0] * arm.y - theta[1] * arm.x,
        ];
        let centre: f64 = (0..3)
            .map(|i| {
                let bearing: Complex64 = (0..w.translations)
                    .map(|k| v[w.offset + k] * w.axes[k][i])
                    .sum();
                (v[i] + cross[i] + bearing).norm_sqr()
            })
            .sum();
        let tilt_energy = w.transverse_inertia_kg_m2 * (a1.norm_sqr() + a2.norm_sqr());
        if !(tilt_energy > w.rotor_mass_kg * centre) {
            return crate::Whirl::None;
        }
        // A twist of the payload about ŝ (its torsion mode) is no whirl, however circular the
        // little tilt it carries.
        let twist = (0..3).map(|i| v[3 + i] * w.axes[2][i]).sum::<Complex64>();
        if !(a1.norm_sqr() + a2.norm_sqr() > twist.norm_sqr()) {
            return crate::Whirl::None;
        }
        // Of Re(a·e^{jωt}): a1·ȧ2 − a2·ȧ1 averaged is ω·(−Im(conj(a1)·a2)), positive when the
        // tilt turns positively about ŝ (e1 → e2).
        let sense = -(a1.conj() * a2).im;
        let size = a1.norm_sqr() + a2.norm_sqr();
        if !(size > 0.0 && 2.0 * sense.abs() / size > crate::wheel::WHIRL_CIRCULARITY) {
            crate::Whirl::None
        } else if sense * w.spin_rate_rad_s > 0.0 {
            crate::Whirl::Forward
        } else {
            crate::Whirl::Backward
        }
    }
}

impl LinearModel {
    /// The whirl of a mode of a payload with a rigid rotor (internal momentum h, from the
    /// gyroscopic matrix): the sense in which the payload's tilt about the two axes ⊥ h turns
    /// about h (forward: with the spin, the nutation; backward: the precession). `None`
    /// without a momentum, in a mode that translates more than it rotates (m·|x|² against
    /// θᴴ·I·θ) or twists about h more than it tilts, or whose tilt is not circular enough.
    fn rigid_rotor_whirl(&self, v: &nalgebra::DVector<num_complex::Complex64>) -> crate::Whirl {
        use num_complex::Complex64;
        let g = &self.gyroscopic;
        let h = Vector3::new(g[(5, 4)], g[(3, 5)], g[(4, 3)]);
        if !(h.norm() > 0.0) {
            return crate::Whirl::None;
        }
        let [e1, e2, _] = crate::isolator::axes_about(&h);
        let translation: f64 = (0..3).map(|i| self.mass[(i, i)] * v[i].norm_sqr()).sum();
        let mut rotation = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                rotation += (v[3 + i].conj() * v[3 + j]).re * self.mass[(3 + i, 3 + j)];
            }
        }
        if !(rotation > translation) {
            return crate::Whirl::None;
        }
        let tilt = |e: &Vector3<f64>| -> Complex64 { (0..3).map(|i| v[3 + i] * e[i]).sum() };
        let (a1, a2) = (tilt(&e1), tilt(&e2));
        let sense = -(a1.conj() * a2).im;
        let size = a1.norm_sqr() + a2.norm_sqr();
        // A twist about h (the torsion mode) is no whirl, however circular its small tilt.
        let twist = tilt(&h.normalize()).norm_sqr();
        if !(size > twist && 2.0 * sense.abs() / size > crate::wheel::WHIRL_CIRCULARITY) {
            crate::Whirl::None
        } else if sense > 0.0 {
            crate::Whirl::Forward
        } else {
            crate::Whirl::Backward
        }
    }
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
        let n_body = self.body_coordinates();
        // A flexible wheel adds its bearing coordinates after the bodies'.
        let n_q = n_body + self.wheel.map_or(0, |w| w.wheel.coordinates());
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
        let RigidMatrices {
            mass,
            bearing_stiffness,
            bearing_damping,
            rotor_rotation,
        } = self.rigid_matrices()?;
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
        if let Some(w) = &self.wheel {
            // The rotor's momentum tilts with the rotor: h × ω_rotor, mapped back.
            g += rotor_rotation.transpose() * skew(&w.momentum_n_m_s()) * &rotor_rotation;
        }
        let gyro = &mass_inv * (&g - &bearing_damping);
        add_block(&mut a, n_q, n_q, &gyro);
        add_block(&mut a, n_q, 0, &(-(&mass_inv * &bearing_stiffness)));
        // The flexure joints: stiffness on the bodies, a prescribed base's input, the
        // reaction on a held base.
        let joints = self.joint_matrices(n_q, n, &base_com);
        add_block(&mut a, n_q, 0, &(-(&mass_inv * &joints.stiffness)));
        if matches!(self.base, BaseKind::Prescribed) {
            add_block(&mut b_base, n_q, 0, &(-(&mass_inv * &joints.base_input)));
        }
        let mut b_wrench = DMatrix::zeros(n, 6);
        b_wrench
            .view_mut((n_q, 0), (n_q, 6))
            .copy_from(&mass_inv.view((0, 0), (n_q, 6)));
        add_block(&mut b_base, n_q, 0, &(-(&mass_inv * &jt) * &d_tension_base));
        let ka = DMatrix::from_diagonal(&DVector::from_iterator(
            6,
            self.struts.iter().map(|s| s.parallel_stiffness_n_per_m),
        ));
        let parallel_stiffness = &jt * ka * &j + &bearing_stiffness + &joints.stiffness;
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
            bearing_stiffness,
            bearing_damping,
            joint_stiffness: joints.stiffness,
            joint_base_reaction: joints.base_reaction,
            strut_spaces: spaces,
            wheel: self.wheel.map(|w| WheelLayout {
                offset: n_body,
                translations: w.wheel.coordinates() - 2,
                axes: w.axes(),
                spin_rate_rad_s: w.spin_rate_rad_s,
                arm_m: w.center_m - self.payload.com_m,
                rotor_mass_kg: w.wheel.rotor_mass_kg,
                transverse_inertia_kg_m2: w.wheel.transverse_inertia_kg_m2,
            }),
        })
    }
}

/// The flexure joints' matrices in the linear model's coordinates.
pub(crate) struct JointMatrices {
    /// n_q×n_q, on the bodies' coordinates.
    pub(crate) stiffness: DMatrix<f64>,
    /// n_q×6: the generalised force per unit prescribed base displacement (about the base
    /// origin) is −base_input·q_b.
    base_input: DMatrix<f64>,
    /// 6×n: the joints' wrench on a held base about its origin.
    base_reaction: DMatrix<f64>,
}

impl Isolator {
    /// Σ Gᵀ·W·G over the struts with joints (all zero without): payload coordinates about
    /// its COM, a free bus's about `base_com_m`, a held base's about its origin.
    pub(crate) fn joint_matrices(
        &self,
        n_q: usize,
        n: usize,
        base_com_m: &Vector3<f64>,
    ) -> JointMatrices {
        let mut out = JointMatrices {
            stiffness: DMatrix::zeros(n_q, n_q),
            base_input: DMatrix::zeros(n_q, 6),
            base_reaction: DMatrix::zeros(6, n),
        };
        let free = matches!(self.base, BaseKind::Free(_));
        let origin = Vector3::zeros();
        for (i, s) in self.struts.iter().enumerate() {
            let w = crate::joints::weights(
                s.joint_bending_stiffness_n_m_per_rad,
                s.joint_torsion_stiffness_n_m_per_rad,
            );
            if w.iter().all(|k| *k == 0.0) {
                continue;
            }
            let w = nalgebra::SMatrix::<f64, 7, 7>::from_diagonal(&nalgebra::SVector::from(w));
            let (b, p) = (
                self.hexapod.base_anchors_m[i],
                self.hexapod.payload_anchors_m[i],
            );
            let (gp, gb_origin) = crate::joints::joint_maps(&b, &p, &self.payload.com_m, &origin);
            let kpp = gp.transpose() * w * gp;
            let kbp_origin = gb_origin.transpose() * w * gp;
            for r in 0..6 {
                for c in 0..6 {
                    out.stiffness[(r, c)] += kpp[(r, c)];
                    out.base_input[(r, c)] += kbp_origin[(c, r)];
                    out.base_reaction[(r, c)] -= kbp_origin[(r, c)];
                }
            }
            if free && n_q >= 12 {
                let (_, gb) = crate::joints::joint_maps(&b, &p, &self.payload.com_m, base_com_m);
                let kbp = gb.transpose() * w * gp;
                let kbb = gb.transpose() * w * gb;
                for r in 0..6 {
                    for c in 0..6 {
                        out.stiffness[(6 + r, c)] += kbp[(r, c)];
                        out.stiffness[(c, 6 + r)] += kbp[(r, c)];
                        out.stiffness[(6 + r, 6 + c)] += kbb[(r, c)];
                    }
                }
            }
        }
        out
    }
}

/// The rigid coordinates' mass matrix, a flexible wheel's bearing stiffness and damping
/// (zero elsewhere), and the map from q̇ to the rotor's angular velocity.
struct RigidMatrices {
    mass: DMatrix<f64>,
    bearing_stiffness: DMatrix<f64>,
    bearing_damping: DMatrix<f64>,
    rotor_rotation: DMatrix<f64>,
}

impl Isolator {
    /// The number of bodies' coordinates (6, or 12 with a free bus).
    fn body_coordinates(&self) -> usize {
        if matches!(self.base, BaseKind::Free(_)) {
            12
        } else {
            6
        }
    }

    /// The rigid coordinates' matrices; with a flexible wheel, the check that the payload's
    /// mass properties hold the rotor (the mass matrix positive definite).
    fn rigid_matrices(&self) -> Result<RigidMatrices, HexapodError> {
        let n_body = self.body_coordinates();
        let n_q = n_body + self.wheel.map_or(0, |w| w.wheel.coordinates());
        let mut mass = DMatrix::zeros(n_q, n_q);
        mass.view_mut((0, 0), (6, 6))
            .copy_from(&self.payload.mass_matrix());
        if let BaseKind::Free(b) = &self.base {
            mass.view_mut((6, 6), (6, 6)).copy_from(&b.mass_matrix());
        }
        let mut bearing_stiffness = DMatrix::zeros(n_q, n_q);
        let mut bearing_damping = DMatrix::zeros(n_q, n_q);
        let mut rotor_rotation = DMatrix::zeros(3, n_q);
        rotor_rotation.view_mut((0, 3), (3, 3)).fill_with_identity();
        if let Some(w) = &self.wheel {
            wheel_blocks(
                w,
                &self.payload.com_m,
                n_body,
                &mut mass,
                &mut bearing_stiffness,
                &mut bearing_damping,
                &mut rotor_rotation,
            );
            if mass.clone().cholesky().is_none() {
                return Err(HexapodError::InvalidWheel {
                    field: "rotor_mass_kg",
                    reason: "the payload's mass properties must include the rotor: with the rotor (its mass at rotor.center_m, J_t and J_s) taken out, the housing left has no positive mass and inertia about its own COM; lower rotor_mass_kg or transverse_inertia_kg_m2, or check the payload's mass, inertia_kg_m2 and rotor.center_m".into(),
                });
            }
        }
        Ok(RigidMatrices {
            mass,
            bearing_stiffness,
            bearing_damping,
            rotor_rotation,
        })
    }

    /// Checks that a flexible wheel fits its payload (see [`Isolator::validate`]).
    pub(crate) fn validate_wheel_mass(&self) -> Result<(), HexapodError> {
        self.rigid_matrices().map(|_| ())
    }
}

/// A flexible wheel's blocks, its bearing coordinates starting at `offset` (DESIGN.md §12).
/// The payload's mass properties hold the rotor at rest, so only the rotor's motion relative
/// to the housing adds kinetic energy: with the rotor centre's velocity
/// v_c = v_p + ω_p × r + Σ d_k·η̇_k (r from the payload COM to the rotor centre, d_k the
/// translation directions) and the rotor's angular velocity ω_r = ω_p + Σ e_k·η̇_θk, the mass
/// matrix gains m_r·d_k and m_r·(r × d_k) against the payload's translation and rotation,
/// J_t·e_k against its rotation, and m_r or J_t on the diagonal.
fn wheel_blocks(
    w: &MountedWheel,
    payload_com_m: &Vector3<f64>,
    offset: usize,
    mass: &mut DMatrix<f64>,
    stiffness: &mut DMatrix<f64>,
    damping: &mut DMatrix<f64>,
    rotor_rotation: &mut DMatrix<f64>,
) {
    let [e1, e2, s_hat] = w.axes();
    let r = w.center_m - payload_com_m;
    let (m_r, j_t) = (w.wheel.rotor_mass_kg, w.wheel.transverse_inertia_kg_m2);
    let mut translations = vec![e1, e2];
    if w.wheel.axial_stiffness_n_per_m.is_some() {
        translations.push(s_hat);
    }
    let n_t = translations.len();
    let couple = |mass: &mut DMatrix<f64>, row: usize, col: usize, v: Vector3<f64>| {
        for i in 0..3 {
            mass[(row + i, col)] = v[i];
            mass[(col, row + i)] = v[i];
        }
    };
    for (k, d) in translations.iter().enumerate() {
        let col = offset + k;
        couple(mass, 0, col, *d * m_r);
        couple(mass, 3, col, r.cross(d) * m_r);
        mass[(col, col)] = m_r;
    }
    for (k, e) in [e1, e2].iter().enumerate() {
        let col = offset + n_t + k;
        couple(mass, 3, col, *e * j_t);
        mass[(col, col)] = j_t;
        for i in 0..3 {
            rotor_rotation[(i, col)] = e[i];
        }
    }
    // The bearings' K and C: diagonal in the bearing coordinates, as on a rigid housing.
    let mats = w.wheel.matrices(0.0);
    let n = mats.stiffness.nrows();
    stiffness
        .view_mut((offset, offset), (n, n))
        .copy_from(&mats.stiffness);
    damping
        .view_mut((offset, offset), (n, n))
        .copy_from(&mats.damping);
}

/// m[r0.., c0..] += block.
fn add_block(m: &mut DMatrix<f64>, r0: usize, c0: usize, block: &DMatrix<f64>) {
    for r in 0..block.nrows() {
        for c in 0..block.ncols() {
            m[(r0 + r, c0 + c)] += block[(r, c)];
        }
    }
}
