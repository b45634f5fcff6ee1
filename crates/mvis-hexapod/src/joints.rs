//! Flexure joints at the struts' ends (DESIGN.md §11): the one description the linear model
//! and the time domain share.
//!
//! A massless strut from base anchor b to payload anchor p, unit vector ŝ, length L. For small
//! motions of the payload (u, θ) about its COM and of the base (u_b, θ_b) about a base point:
//!
//! ```text
//! d   = (u + θ × r_p) − (u_b + θ_b × r_b)      anchor displacement
//! φ   = ŝ × d / L                               the strut's line turns
//! β_b = P·(φ − θ_b),  β_p = P·(φ − θ),  P = 1 − ŝŝᵀ   bending at each joint
//! τ   = ŝ·(θ − θ_b)                             twist (the two torsion springs in series)
//! V   = ½·k_b·(|β_b|² + |β_p|²) + ½·(k_t/2)·τ²
//! ```
//!
//! Its gradient gives the strut's shear f_s = (k_b/L)·(β_b + β_p) × ŝ, carried to the anchors
//! (−f_s on the payload at p, +f_s on the base at b), and the joint moments k_b·β_p − (k_t/2)·τ·ŝ
//! on the payload and k_b·β_b + (k_t/2)·τ·ŝ on the base ([`JointWrench`]). The linear model
//! takes the Hessian, Σ Gᵀ·W·G ([`joint_maps`]); the time domain evaluates the same angles on
//! the exact geometry ([`joint_wrench`]).
//!
//! Assumptions: isotropic bending, the same at both ends; small joint angles; massless struts.

use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};

/// The joint stiffness weights W = diag(k_b·1₃, k_b·1₃, k_t/2) of [β_b, β_p, τ].
pub fn weights(bending_n_m_per_rad: f64, torsion_n_m_per_rad: f64) -> [f64; 7] {
    let b = bending_n_m_per_rad;
    [b, b, b, b, b, b, 0.5 * torsion_n_m_per_rad]
}

/// The maps G_p and G_b (7×6 each) from the payload's (u, θ) about `payload_com_m` and the
/// base's (u_b, θ_b) about `base_point_m` to [β_b; β_p; τ], for a strut from `base_anchor_m`
/// to `payload_anchor_m` (world, at rest).
pub fn joint_maps(
    base_anchor_m: &Vector3<f64>,
    payload_anchor_m: &Vector3<f64>,
    payload_com_m: &Vector3<f64>,
    base_point_m: &Vector3<f64>,
) -> (SMatrix<f64, 7, 6>, SMatrix<f64, 7, 6>) {
    let l = payload_anchor_m - base_anchor_m;
    let len = l.norm();
    let s = l / len;
    let skew_s = s.cross_matrix() / len;
    let p = Matrix3::identity() - s * s.transpose();
    // d = D_p·q_p − D_b·q_b, D = [1, −[r]×].
    let d_of = |r: Vector3<f64>| {
        let mut d = SMatrix::<f64, 3, 6>::zeros();
        d.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
        d.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-r.cross_matrix()));
        d
    };
    let dp = d_of(payload_anchor_m - payload_com_m);
    let db = d_of(base_anchor_m - base_point_m);
    let phi_p = skew_s * dp;
    let phi_b = -(skew_s * db);
    let mut gp = SMatrix::<f64, 7, 6>::zeros();
    let mut gb = SMatrix::<f64, 7, 6>::zeros();
    gp.fixed_view_mut::<3, 6>(0, 0).copy_from(&phi_p);
    gp.fixed_view_mut::<3, 6>(3, 0).copy_from(&phi_p);
    let mut block = gp.fixed_view_mut::<3, 3>(3, 3);
    block -= p;
    gb.fixed_view_mut::<3, 6>(0, 0).copy_from(&phi_b);
    gb.fixed_view_mut::<3, 6>(3, 0).copy_from(&phi_b);
    let mut block = gb.fixed_view_mut::<3, 3>(0, 3);
    block -= p;
    for i in 0..3 {
        gp[(6, 3 + i)] = s[i];
        gb[(6, 3 + i)] = -s[i];
    }
    (gp, gb)
}

/// The joints' wrenches on both bodies (world axes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointWrench {
    /// The strut's shear on the payload, at its anchor \[N\] (the base gets its opposite at
    /// its anchor).
    pub payload_force_n: Vector3<f64>,
    /// The joint moment on the payload [N·m].
    pub payload_moment_n_m: Vector3<f64>,
    /// The joint moment on the base [N·m].
    pub base_moment_n_m: Vector3<f64>,
}

/// The joints' wrench at the current geometry: strut unit vector `s` and length `len_m`, the
/// strut's rest direction `s0` (world at rest), the bodies' rotations from rest.
pub fn joint_wrench(
    s: &Vector3<f64>,
    len_m: f64,
    s0: &Vector3<f64>,
    payload_rotation: &UnitQuaternion<f64>,
    base_rotation: &UnitQuaternion<f64>,
    bending_n_m_per_rad: f64,
    torsion_n_m_per_rad: f64,
) -> JointWrench {
    // β: the rotation taking each joint's rest direction (turned with its body) to the line.
    let beta_p = (payload_rotation * s0).cross(s);
    let beta_b = (base_rotation * s0).cross(s);
    let twist = s.dot(&(payload_rotation * base_rotation.inverse()).scaled_axis());
    let kt = 0.5 * torsion_n_m_per_rad;
    let shear = (beta_b + beta_p).cross(s) * (bending_n_m_per_rad / len_m);
    JointWrench {
        payload_force_n: -shear,
        payload_moment_n_m: beta_p * bending_n_m_per_rad - s * (kt * twist),
        base_moment_n_m: beta_b * bending_n_m_per_rad + s * (kt * twist),
    }
}
