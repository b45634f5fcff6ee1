//! The payload pose the 3D scenes show: its motion *relative to its base*, low-pass filtered
//! and magnified about its COM. One implementation for both sinks, so the two viewers show
//! the same thing.
//!
//! - **Relative to the base**: on a free bus the base is drawn at its true pose and only the
//!   isolator's deflection is magnified (magnifying the bus's own attitude would be wrong).
//! - **About the payload COM**: the COM's displacement d and the rotation θ (a rotation
//!   vector) relative to the base are scaled, x ↦ exp(e·θ)·(x − c) + c + e·d. Magnifying
//!   about the payload frame's origin (the base origin, 0.1 m below the COM) turned a 3 mrad
//!   tilt ×1000 into a payload drawn upside down inside the base plate.
//! - **Low-pass filtered**: the scene is drawn at [`SCENE_RATE_HZ`]; sampled there, the
//!   100–600 Hz lines would strobe (the 100 Hz spin line at 100 Hz stands still) or alias.
//!   The scene therefore shows the motion below [`SCENE_RATE_HZ`]/5 (a fourth-order
//!   Butterworth filter run at the record rate): the quasi-static tilt and the rigid-body
//!   modes. The plots and `/tf` hold the true, full-rate motion.
//! - **Bounded**: the magnification is chosen so that the largest predicted rotation shows as
//!   0.1 rad; should a run exceed its prediction, the shown rotation is capped at
//!   [`MAX_SHOWN_ROTATION_RAD`] (and the capping is counted).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::StepOutput;

/// The 3D scene's rate \[Hz\].
pub const SCENE_RATE_HZ: f64 = 120.0;
/// The largest rotation the scene shows \[rad\].
pub const MAX_SHOWN_ROTATION_RAD: f64 = 0.25;

/// One second-order section (transposed direct form II).
#[derive(Clone, Copy, Debug, Default)]
struct Biquad {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
    z1: f64,
    z2: f64,
}

impl Biquad {
    /// A low-pass section at `fc` for the sample rate `fs`, quality `q` (bilinear transform
    /// with prewarping).
    fn lowpass(fc: f64, fs: f64, q: f64) -> Self {
        let k = (std::f64::consts::PI * (fc / fs).min(0.49)).tan();
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b0 = k * k * norm;
        Self {
            b0,
            b1: 2.0 * b0,
            b2: b0,
            a1: 2.0 * (k * k - 1.0) * norm,
            a2: (1.0 - k / q + k * k) * norm,
            z1: 0.0,
            z2: 0.0,
        }
    }

    fn step(&mut self, x: f64) -> f64 {
        let y = self.b0 * x + self.z1;
        self.z1 = self.b1 * x - self.a1 * y + self.z2;
        self.z2 = self.b2 * x - self.a2 * y;
        y
    }
}

/// A fourth-order Butterworth low-pass filter (two sections).
#[derive(Clone, Copy, Debug, Default)]
struct Butterworth4([Biquad; 2]);

impl Butterworth4 {
    fn new(fc: f64, fs: f64) -> Self {
        Self([
            Biquad::lowpass(fc, fs, 0.541_196_100_146_197),
            Biquad::lowpass(fc, fs, 1.306_562_964_876_376_6),
        ])
    }

    fn step(&mut self, x: f64) -> f64 {
        let y = self.0[0].step(x);
        self.0[1].step(y)
    }
}

/// The shown payload pose of a run (state: the filters).
#[derive(Clone, Debug)]
pub struct ScenePose {
    magnification: f64,
    com_m: Vector3<f64>,
    filters: [Butterworth4; 6],
    /// Frames whose shown rotation was capped.
    pub capped: u64,
    /// The largest shown rotation so far \[rad\].
    pub max_shown_rotation_rad: f64,
    /// The low-pass corner \[Hz\].
    pub cutoff_hz: f64,
}

impl ScenePose {
    /// For frames at `record_rate_hz`, a scene at `scene_rate_hz`.
    pub fn new(
        magnification: f64,
        com_m: Vector3<f64>,
        record_rate_hz: f64,
        scene_rate_hz: f64,
    ) -> Self {
        let cutoff_hz = scene_rate_hz / 5.0;
        Self {
            magnification,
            com_m,
            filters: [Butterworth4::new(cutoff_hz, record_rate_hz); 6],
            capped: 0,
            max_shown_rotation_rad: 0.0,
            cutoff_hz,
        }
    }

    /// The payload's motion relative to its base: (COM displacement \[m\], rotation vector
    /// \[rad\]), base axes.
    pub fn relative_motion(out: &StepOutput, com_m: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let rel = out.base_pose.inverse() * out.payload_pose;
        let c = nalgebra::Point3::from(*com_m);
        let d = (rel * c).coords - com_m;
        (d, rel.rotation.scaled_axis())
    }

    /// Feeds one recorded frame (every frame, at the record rate) and returns the pose to
    /// draw: world frame, the base at its true pose.
    pub fn shown(&mut self, out: &StepOutput) -> Isometry3<f64> {
        let (d, th) = Self::relative_motion(out, &self.com_m);
        let mut f = [0.0; 6];
        for (k, v) in [d.x, d.y, d.z, th.x, th.y, th.z].into_iter().enumerate() {
            f[k] = self.filters[k].step(v);
        }
        let e = self.magnification;
        let d = Vector3::new(f[0], f[1], f[2]) * e;
        let mut th = Vector3::new(f[3], f[4], f[5]) * e;
        let n = th.norm();
        if n > MAX_SHOWN_ROTATION_RAD {
            th *= MAX_SHOWN_ROTATION_RAD / n;
            self.capped += 1;
        }
        self.max_shown_rotation_rad = self.max_shown_rotation_rad.max(th.norm());
        let r = UnitQuaternion::from_scaled_axis(th);
        let c = self.com_m;
        let rel = Isometry3::from_parts(Translation3::from(c + d - r * c), r);
        out.base_pose * rel
    }

    /// The magnification.
    pub fn magnification(&self) -> f64 {
        self.magnification
    }
}

/// The six struts' ends (base anchor, payload anchor) in the world frame, for the base at
/// `base_pose` and the payload drawn at `shown`.
pub fn strut_ends(
    meta: &crate::RunMeta,
    base_pose: &Isometry3<f64>,
    shown: &Isometry3<f64>,
) -> [(Vector3<f64>, Vector3<f64>); 6] {
    std::array::from_fn(|i| {
        (
            base_pose
                .transform_point(&nalgebra::Point3::from(meta.base_anchors_m[i]))
                .coords,
            shown
                .transform_point(&nalgebra::Point3::from(meta.payload_anchors_m[i]))
                .coords,
        )
    })
}

/// Where strut `i`'s label sits: a third of the way up the strut at rest (base frame).
pub fn strut_label_position(meta: &crate::RunMeta, i: usize) -> Vector3<f64> {
    let b = meta.base_anchors_m[i];
    b + (meta.payload_anchors_m[i] - b) / 3.0
}

/// Centre and radius of the isolator at rest (anchors and boxes), base frame \[m\].
pub fn extent(meta: &crate::RunMeta) -> (Vector3<f64>, f64) {
    let mut pts: Vec<Vector3<f64>> = meta
        .base_anchors_m
        .iter()
        .chain(meta.payload_anchors_m.iter())
        .copied()
        .collect();
    for b in meta.base_boxes.iter().chain(&meta.payload_boxes) {
        for k in 0..8 {
            let c = Vector3::new(
                if k & 1 == 0 { -0.5 } else { 0.5 },
                if k & 2 == 0 { -0.5 } else { 0.5 },
                if k & 4 == 0 { -0.5 } else { 0.5 },
            )
            .component_mul(&b.size_m);
            pts.push(b.pose.transform_point(&nalgebra::Point3::from(c)).coords);
        }
    }
    let lo = pts
        .iter()
        .fold(Vector3::repeat(f64::INFINITY), |a, p| a.inf(p));
    let hi = pts
        .iter()
        .fold(Vector3::repeat(f64::NEG_INFINITY), |a, p| a.sup(p));
    if !(lo.iter().all(|x| x.is_finite()) && hi.iter().all(|x| x.is_finite())) {
        return (Vector3::zeros(), 0.1);
    }
    let centre = 0.5 * (lo + hi);
    (centre, (0.5 * (hi - lo).norm()).max(1e-3))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn out(pose: Isometry3<f64>, base: Isometry3<f64>) -> StepOutput {
        StepOutput {
            payload_pose: pose,
            base_pose: base,
            ..Default::default()
        }
    }

    /// Pins the flip: a 3 mrad tilt about the COM, magnified ×20, is a 60 mrad tilt about
    /// the COM (the COM stays put), not a rotation about the base origin.
    #[test]
    fn magnifies_about_the_com_relative_to_the_base() {
        let c = Vector3::new(0.0, 0.0, 0.1);
        let r = UnitQuaternion::from_scaled_axis(Vector3::new(0.003, 0.0, 0.0));
        // A rotation about the COM: p ↦ R(p − c) + c.
        let pose = Isometry3::from_parts(Translation3::from(c - r * c), r);
        // A bus turned by 0.5 rad and moved: only the relative motion is magnified.
        let base = Isometry3::from_parts(
            Translation3::new(1.0, 2.0, 3.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.5, 0.0)),
        );
        let mut s = ScenePose::new(20.0, c, 1000.0, 100.0);
        let o = out(base * pose, base);
        let mut shown = Isometry3::identity();
        for _ in 0..5000 {
            shown = s.shown(&o); // the filter settles on the constant pose
        }
        let rel = base.inverse() * shown;
        assert!((rel.rotation.scaled_axis() - Vector3::new(0.06, 0.0, 0.0)).norm() < 1e-9);
        let com_shown = rel * nalgebra::Point3::from(c);
        assert!(
            (com_shown.coords - c).norm() < 1e-12,
            "the COM does not move"
        );
    }

    #[test]
    fn the_filter_removes_lines_above_the_scene_band_and_caps_rotation() {
        let c = Vector3::zeros();
        let mut s = ScenePose::new(1e4, c, 2500.0, 100.0);
        let mut peak: f64 = 0.0;
        for k in 0..10_000 {
            let t = k as f64 / 2500.0;
            let a = 1e-5 * (std::f64::consts::TAU * 100.0 * t).sin();
            let r = UnitQuaternion::from_scaled_axis(Vector3::new(a, 0.0, 0.0));
            let o = out(
                Isometry3::from_parts(Translation3::identity(), r),
                Isometry3::identity(),
            );
            let shown = s.shown(&o);
            if k > 5000 {
                peak = peak.max(shown.rotation.angle());
            }
        }
        // 0.1 rad magnified, attenuated by (100/20)^4 = 625 at 100 Hz.
        assert!(peak < 0.1 / 300.0, "{peak}");
        // A step far beyond the prediction is capped.
        let r = UnitQuaternion::from_scaled_axis(Vector3::new(0.01, 0.0, 0.0));
        let o = out(
            Isometry3::from_parts(Translation3::identity(), r),
            Isometry3::identity(),
        );
        for _ in 0..2000 {
            s.shown(&o);
        }
        assert!(s.capped > 0);
        assert!(s.max_shown_rotation_rad <= MAX_SHOWN_ROTATION_RAD + 1e-12);
    }
}
