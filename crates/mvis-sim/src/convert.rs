//! glam (rapier's API) ↔ nalgebra (the rest of mvis), at the boundary only.

use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::glamx::{DMat3, DPose3, DQuat, DVec3};

/// nalgebra → glam vector.
#[inline]
pub fn to_glam(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

/// glam → nalgebra vector.
#[inline]
pub fn to_na(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// glam quaternion → nalgebra unit quaternion.
#[inline]
pub fn quat_to_na(q: DQuat) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(Quaternion::new(q.w, q.x, q.y, q.z))
}

/// nalgebra unit quaternion → glam.
#[inline]
pub fn quat_to_glam(q: &UnitQuaternion<f64>) -> DQuat {
    DQuat::from_xyzw(q.i, q.j, q.k, q.w)
}

/// glam pose → nalgebra isometry.
#[inline]
pub fn pose_to_na(p: &DPose3) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(to_na(p.translation)),
        quat_to_na(p.rotation),
    )
}

/// nalgebra isometry → glam pose.
#[inline]
pub fn pose_to_glam(p: &Isometry3<f64>) -> DPose3 {
    DPose3::from_parts(to_glam(&p.translation.vector), quat_to_glam(&p.rotation))
}

/// nalgebra → glam 3×3 matrix.
pub fn mat_to_glam(m: &Matrix3<f64>) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(m[(0, 0)], m[(1, 0)], m[(2, 0)]),
        DVec3::new(m[(0, 1)], m[(1, 1)], m[(2, 1)]),
        DVec3::new(m[(0, 2)], m[(1, 2)], m[(2, 2)]),
    )
}
