//! A flexible wheel in the time domain (DESIGN.md §12): the rotor's small motion on its
//! bearings relative to the housing, integrated together with the payload.
//!
//! The payload's rapier body keeps the payload's mass properties, rotor included (the rotor at
//! rest in the housing), exactly as the linear model does; the rotor's bearing coordinates
//! η = [x, y, z, θx, θy] (the translations along the rotor axes e1, e2, ŝ, then the tilts
//! about e1 and e2; payload frame, \[m\] and \[rad\]) add the kinetic energy of its motion
//! relative to the housing. With the rotor centre's velocity v_c = v + ω × r + Σ d_k·η̇_k and
//! the rotor's angular velocity ω_r = ω + Σ e_k·η̇_θk, the mass matrix of the generalised
//! velocities [v, ω, η̇] (world axes at the step's start) is that of
//! [`mvis_hexapod::Isolator::linearise`]'s wheel blocks:
//!
//! ```text
//!      ⎡ m·1        0           m_r·D            ⎤
//! M =  ⎢ 0          I           m_r·[r]×·D + J_t·E ⎥,   D, E the world directions of η's
//!      ⎣ sym        sym         diag(m_r, J_t)   ⎦    translations and tilts.
//! ```
//!
//! One step solves the implicit midpoint rule for the gyroscopic terms and the bearing
//! damping, and symplectic Euler for everything else,
//!
//! ```text
//! (M − dt/2·(G − C))·q̇⁺ = (M + dt/2·(G − C))·q̇⁻ + dt·Q(x_n),
//! G = L_pᵀ[I·ω̄]×L_p + L_rᵀ[h]×L_r,
//! ```
//!
//! with Q the generalised forces at the step's start (struts, disturbance, bearing springs,
//! a wrench on the rotor mapped through v_c and ω_r), C the bearing damping, L_p and L_r the
//! maps from q̇ to the payload's and the rotor's angular velocities and h the rotor's momentum
//! in world axes. The damping at the step's mean rate keeps the scheme second order (a rate
//! lagging by half a step put a 0.6° phase error on the response at the radial mode). G is
//! skew, so the gyroscopic terms do no work over a step; the undamped system keeps
//! the energy that symplectic Euler conserves on a linear system (tests/wheel.rs). The payload
//! is then handed the wrench that makes rapier's explicit update land on v⁺ and ω⁺, and
//! η ← η + dt·η̇⁺.
//!
//! Assumptions and limitations: small relative motion (the coupling is linear in η, as in the
//! linear model; the Coriolis and centrifugal terms of η in the rotating housing, of order
//! |ω|·|η̇|, are left out); the spin axis is fixed in the housing (no moving gimbal); the spin
//! about ŝ is held by the motor (no torsion coordinate); without an axial spring the rotor
//! is rigid axially (the z coordinate stays zero).

use mvis_hexapod::MountedWheel;
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// The number of bearing slots: x, y, z, θx, θy (z unused without an axial spring).
pub const SLOTS: usize = 5;
const N: usize = 6 + SLOTS;

/// The rotor's bearing coordinates and their rates (slots [x, y, z, θx, θy], \[m\] and \[rad\],
/// rates [m/s] and [rad/s]; z stays zero without an axial spring).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RotorState {
    /// η.
    pub coordinates: [f64; SLOTS],
    /// η̇.
    pub rates: [f64; SLOTS],
}

impl RotorState {
    /// The bearings' force on the housing, world axes \[N\], and their moment about the rotor
    /// centre [N·m]: the springs and dampers pull the housing towards the rotor.
    pub fn bearing_wrench(
        &self,
        rotor: &RotorModel,
        rotation: &UnitQuaternion<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        for k in 0..SLOTS {
            if !rotor.active[k] {
                continue;
            }
            let f = rotor.stiffness[k] * self.coordinates[k] + rotor.damping[k] * self.rates[k];
            let dir = rotation * rotor.directions[k];
            if k < 3 {
                force += dir * f;
            } else {
                moment += dir * f;
            }
        }
        (force, moment)
    }
}

/// The wheel's constants, in the payload frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorModel {
    /// Directions of the slots: e1, e2, ŝ (translations), e1, e2 (tilt axes).
    pub directions: [Vector3<f64>; SLOTS],
    /// Whether a slot is a coordinate (z only with an axial spring).
    pub active: [bool; SLOTS],
    /// The rotor centre, payload frame \[m\].
    pub center_m: Vector3<f64>,
    /// From the payload COM to the rotor centre, payload frame \[m\].
    pub arm_m: Vector3<f64>,
    /// m_r on the translations, J_t on the tilts \[kg, kg·m²\].
    pub mass: [f64; SLOTS],
    /// Bearing stiffness per slot [N/m, N·m/rad].
    pub stiffness: [f64; SLOTS],
    /// Bearing damping per slot [N·s/m, N·m·s/rad] (2ζ·√(k·m), as in the linear model).
    pub damping: [f64; SLOTS],
}

impl RotorModel {
    /// The constants of `wheel` in a payload whose COM is `payload_com_m`.
    pub fn new(wheel: &MountedWheel, payload_com_m: &Vector3<f64>) -> Self {
        let [e1, e2, s] = wheel.axes();
        let w = &wheel.wheel;
        let (m, jt) = (w.rotor_mass_kg, w.transverse_inertia_kg_m2);
        let kz = w.axial_stiffness_n_per_m.unwrap_or(0.0);
        let k = [
            w.radial_stiffness_n_per_m,
            w.radial_stiffness_n_per_m,
            kz,
            w.rocking_stiffness_n_m_per_rad,
            w.rocking_stiffness_n_m_per_rad,
        ];
        let mass = [m, m, m, jt, jt];
        Self {
            directions: [e1, e2, s, e1, e2],
            active: [true, true, w.axial_stiffness_n_per_m.is_some(), true, true],
            center_m: wheel.center_m,
            arm_m: wheel.center_m - payload_com_m,
            mass,
            stiffness: k,
            damping: std::array::from_fn(|i| 2.0 * w.damping_ratio * (k[i] * mass[i]).sqrt()),
        }
    }
}

/// The payload's part of one step, everything in world axes at the step's start.
pub(crate) struct PayloadStep<'a> {
    pub rotation: &'a UnitQuaternion<f64>,
    pub mass_kg: f64,
    pub inertia_world_kg_m2: &'a Matrix3<f64>,
    pub velocity_m_s: &'a Vector3<f64>,
    pub angular_velocity_rad_s: &'a Vector3<f64>,
    /// Every force on the payload but the rotor's \[N\].
    pub force_n: Vector3<f64>,
    /// Every torque about the COM but the rotor's and the gyroscopic terms [N·m].
    pub torque_n_m: Vector3<f64>,
    /// The wrench on the rotor (force at its centre, torque) [N, N·m].
    pub rotor_force_n: Vector3<f64>,
    pub rotor_torque_n_m: Vector3<f64>,
    /// The rotor's momentum [N·m·s].
    pub rotor_momentum_n_m_s: Vector3<f64>,
}

/// One coupled velocity update: returns the payload force and torque (about its COM) that
/// make rapier's explicit update reach v⁺ and ω⁺, and advances `state` (η̇ ← η̇⁺,
/// η ← η + dt·η̇⁺).
pub(crate) fn coupled_update(
    rotor: &RotorModel,
    p: &PayloadStep<'_>,
    state: &mut RotorState,
    dt_s: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let r = p.rotation * rotor.arm_m;
    let dirs: [Vector3<f64>; SLOTS] = std::array::from_fn(|k| p.rotation * rotor.directions[k]);
    let mut m = SMatrix::<f64, N, N>::zeros();
    for i in 0..3 {
        m[(i, i)] = p.mass_kg;
    }
    m.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(p.inertia_world_kg_m2);
    let mut q = SVector::<f64, N>::zeros();
    q.fixed_rows_mut::<3>(0)
        .copy_from(&(p.force_n + p.rotor_force_n));
    q.fixed_rows_mut::<3>(3)
        .copy_from(&(p.torque_n_m + r.cross(&p.rotor_force_n) + p.rotor_torque_n_m));
    let mut qd = SVector::<f64, N>::zeros();
    qd.fixed_rows_mut::<3>(0).copy_from(p.velocity_m_s);
    qd.fixed_rows_mut::<3>(3)
        .copy_from(p.angular_velocity_rad_s);
    for k in 0..SLOTS {
        let c = 6 + k;
        if !rotor.active[k] {
            // An unused slot: decoupled, at rest.
            m[(c, c)] = 1.0;
            continue;
        }
        let d = dirs[k];
        let (ct, cr) = if k < 3 {
            (d * rotor.mass[k], r.cross(&d) * rotor.mass[k])
        } else {
            (Vector3::zeros(), d * rotor.mass[k])
        };
        for i in 0..3 {
            m[(i, c)] = ct[i];
            m[(c, i)] = ct[i];
            m[(3 + i, c)] = cr[i];
            m[(c, 3 + i)] = cr[i];
        }
        m[(c, c)] = rotor.mass[k];
        let external = if k < 3 {
            d.dot(&p.rotor_force_n)
        } else {
            d.dot(&p.rotor_torque_n_m)
        };
        // The bearing damping enters the implicit part (below), at the step's mean rate.
        q[c] = external - rotor.stiffness[k] * state.coordinates[k];
        qd[c] = state.rates[k];
    }
    // G = L_pᵀ[I·ω̄]×L_p + L_rᵀ[h]×L_r, L_r = [0, 1, E] (E: the tilt slots' axes).
    let h = p.rotor_momentum_n_m_s.cross_matrix();
    let mut l_r = SMatrix::<f64, 3, N>::zeros();
    l_r.fixed_view_mut::<3, 3>(0, 3).fill_with_identity();
    for k in 3..SLOTS {
        l_r.fixed_view_mut::<3, 1>(0, 6 + k).copy_from(&dirs[k]);
    }
    let mut g_rotor = l_r.transpose() * h * l_r;
    let i_w = p.inertia_world_kg_m2;
    let mut w_mean = *p.angular_velocity_rad_s;
    let mut next = qd;
    for k in 0..SLOTS {
        if rotor.active[k] {
            g_rotor[(6 + k, 6 + k)] -= rotor.damping[k];
        }
    }
    for _ in 0..2 {
        let mut g = g_rotor;
        let own = (i_w * w_mean).cross_matrix();
        let mut block = g.fixed_view_mut::<3, 3>(3, 3);
        block += own;
        let s = g * (0.5 * dt_s);
        let b = (m + s) * qd + q * dt_s;
        next = match (m - s).lu().solve(&b) {
            Some(x) => x,
            // Singular only for a non-physical model: fall back to the explicit update.
            None => qd + m.lu().solve(&(q * dt_s)).unwrap_or_default(),
        };
        w_mean = 0.5 * (p.angular_velocity_rad_s + next.fixed_rows::<3>(3));
    }
    for k in 0..SLOTS {
        if rotor.active[k] {
            state.rates[k] = next[6 + k];
            state.coordinates[k] += dt_s * state.rates[k];
        }
    }
    let dv = next.fixed_rows::<3>(0) - p.velocity_m_s;
    let dw = next.fixed_rows::<3>(3) - p.angular_velocity_rad_s;
    (dv * (p.mass_kg / dt_s), i_w * dw / dt_s)
}

/// A flexible wheel's rotor on a rigid (blocked) housing: what `mvis disturbance` reports as
/// the disturbance at the housing. The wrench on the rotor reaches the housing through the
/// bearings, amplified near the bearing modes. The same scheme as the coupled update, with
/// the housing held: symplectic Euler for the springs, the implicit midpoint rule for the
/// gyroscopic coupling of the tilts and the bearing damping. Payload axes throughout.
#[derive(Clone, Debug)]
pub struct BlockedRotor {
    rotor: RotorModel,
    state: RotorState,
}

impl BlockedRotor {
    /// The rotor of `wheel` at rest on its bearings.
    pub fn new(wheel: &MountedWheel) -> Self {
        Self {
            rotor: RotorModel::new(wheel, &wheel.center_m),
            state: RotorState::default(),
        }
    }

    /// The bearing coordinates and rates.
    pub fn state(&self) -> &RotorState {
        &self.state
    }

    /// Advances by `dt_s` under the wrench on the rotor at the step's start (force at its
    /// centre \[N\], torque [N·m]) with the rotor's momentum [N·m·s] (all payload axes) and
    /// returns the bearings' wrench on the housing at the step's end (force \[N\], moment
    /// about the rotor centre [N·m]).
    pub fn step(
        &mut self,
        force_n: &Vector3<f64>,
        torque_n_m: &Vector3<f64>,
        momentum_n_m_s: &Vector3<f64>,
        dt_s: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let r = &self.rotor;
        let s = &mut self.state;
        let before = s.rates;
        for k in 0..3 {
            if !r.active[k] {
                continue;
            }
            let f = r.directions[k].dot(force_n) - r.stiffness[k] * s.coordinates[k];
            let (m, c) = (r.mass[k], 0.5 * dt_s * r.damping[k]);
            s.rates[k] = ((m - c) * s.rates[k] + dt_s * f) / (m + c);
            s.coordinates[k] += dt_s * s.rates[k];
        }
        // Tilts: J_t·θ̈ = T·e − k·θ − c·θ̇ + G·θ̇, G_jk = e_j · (h × e_k).
        let (e1, e2) = (r.directions[3], r.directions[4]);
        let g12 = e1.dot(&momentum_n_m_s.cross(&e2));
        let g21 = e2.dot(&momentum_n_m_s.cross(&e1));
        let (jt, c) = (r.mass[3], r.damping[3]);
        let h2 = 0.5 * dt_s;
        // (J_t − h2·(G − c))·θ̇⁺ = (J_t + h2·(G − c))·θ̇ + dt·(T·e − k·θ)
        let a = nalgebra::Matrix2::new(jt + h2 * c, -h2 * g12, -h2 * g21, jt + h2 * c);
        let b_mat = nalgebra::Matrix2::new(jt - h2 * c, h2 * g12, h2 * g21, jt - h2 * c);
        let rhs = b_mat * nalgebra::Vector2::new(s.rates[3], s.rates[4])
            + nalgebra::Vector2::new(
                e1.dot(torque_n_m) - r.stiffness[3] * s.coordinates[3],
                e2.dot(torque_n_m) - r.stiffness[4] * s.coordinates[4],
            ) * dt_s;
        // The matrix has a positive diagonal and a skew part: never singular.
        let next = a.lu().solve(&rhs).unwrap_or_default();
        for (k, v) in [(3, next.x), (4, next.y)] {
            s.rates[k] = v;
            s.coordinates[k] += dt_s * v;
        }
        // The rates are those of the step (centred half a step back): the damping force at
        // the step's end takes them extrapolated by half a step (a lagging rate put +0.5 % on
        // a 610 Hz line above the rocking mode, where c·ω is a quarter of k).
        let at_end = RotorState {
            coordinates: s.coordinates,
            rates: std::array::from_fn(|k| 1.5 * s.rates[k] - 0.5 * before[k]),
        };
        at_end.bearing_wrench(r, &UnitQuaternion::identity())
    }
}
