//! Sensor points against an independent computation (DESIGN.md §11): a body moves along an
//! analytic trajectory (its COM on a curve, its attitude Rz(φ1(t))·Rx(φ2(t)), so that ω and
//! α are not parallel); the sensor point's world position p(t) = c(t) + R(t)·(point − com)
//! is differentiated twice by central differences, from positions alone, and must equal the
//! reading a = a_O + α × r + ω × (ω × r) built from the analytic a_O, ω and α.
#![allow(clippy::unwrap_used, missing_docs)]

use mvis_hexapod::output::StepOutput;
use mvis_hexapod::{Sensor, SensorBody};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// (COM position, its acceleration, attitude, ω, α).
type Motion = (
    Vector3<f64>,
    Vector3<f64>,
    UnitQuaternion<f64>,
    Vector3<f64>,
    Vector3<f64>,
);

/// The trajectory at t.
fn motion(t: f64) -> Motion {
    let (w1, w2) = (3.0, 5.0);
    let (a1, a2) = (0.7, 0.4);
    let (p1, p1d, p1dd) = (
        a1 * (w1 * t).sin(),
        a1 * w1 * (w1 * t).cos(),
        -a1 * w1 * w1 * (w1 * t).sin(),
    );
    let (p2, p2d, p2dd) = (
        a2 * (w2 * t).cos(),
        -a2 * w2 * (w2 * t).sin(),
        -a2 * w2 * w2 * (w2 * t).cos(),
    );
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), p1);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), p2);
    let rot = UnitQuaternion::from_rotation_matrix(&(rz * rx));
    // ω = φ1'·ez + φ2'·Rz·ex; α its derivative.
    let ez = Vector3::z();
    let ex_w = rz * Vector3::x();
    let omega = ez * p1d + ex_w * p2d;
    let alpha = ez * p1dd + ex_w * p2dd + (ez * p1d).cross(&ex_w) * p2d;
    let c = Vector3::new(0.3 * (2.0 * t).sin(), -0.1 * t * t, 0.05 * (7.0 * t).cos());
    let a = Vector3::new(-1.2 * (2.0 * t).sin(), -0.2, -2.45 * (7.0 * t).cos());
    (c, a, rot, omega, alpha)
}

fn output_at(t: f64, com: &Vector3<f64>, body: SensorBody) -> StepOutput {
    let (c, a, rot, w, al) = motion(t);
    let mut out = StepOutput {
        t_s: t,
        ..Default::default()
    };
    match body {
        SensorBody::Payload => {
            // The pose maps payload-frame points; its COM is at `com` in that frame.
            out.payload_pose = Isometry3::from_parts(Translation3::from(c - rot * com), rot);
            out.payload_acceleration_m_s2 = a;
            out.payload_angular_velocity_rad_s = w;
            out.payload_angular_acceleration_rad_s2 = al;
        }
        SensorBody::Base => {
            // The base's reference point is its origin: c is the origin here.
            out.base_pose = Isometry3::from_parts(Translation3::from(c), rot);
            out.base_acceleration_m_s2 = a;
            out.base_angular_velocity_rad_s = w;
            out.base_angular_acceleration_rad_s2 = al;
        }
    }
    out
}

fn world_point(t: f64, com: &Vector3<f64>, body: SensorBody, point: &Vector3<f64>) -> Vector3<f64> {
    let (c, _, rot, _, _) = motion(t);
    match body {
        SensorBody::Payload => c + rot * (point - com),
        SensorBody::Base => c + rot * point,
    }
}

/// Tolerance: 1e-7 of the acceleration's size (central differences with h = 1e-4 s are
/// accurate to h²·|p⁗|/12 ≈ 1e-8 here); dropping either rotational term fails it by far.
#[test]
fn a_sensor_reads_the_second_derivative_of_its_point() {
    let com = Vector3::new(0.01, -0.02, 0.1);
    let point = Vector3::new(0.25, 0.1, -0.3);
    let h = 1e-4;
    for body in [SensorBody::Payload, SensorBody::Base] {
        let s = Sensor {
            name: "s".into(),
            body,
            point_m: point,
        };
        for t in [0.0, 0.37, 1.1, 2.9] {
            let p = |t: f64| world_point(t, &com, body, &point);
            let a_fd = (p(t + h) - 2.0 * p(t) + p(t - h)) / (h * h);
            let out = output_at(t, &com, body);
            let r = s.read(&out, &com);
            let err = (r.acceleration_m_s2 - a_fd).norm() / a_fd.norm();
            assert!(
                err < 1e-7,
                "{body:?} t = {t}: {:?} vs {a_fd:?} ({err:e})",
                r.acceleration_m_s2
            );
            // The angular rate is the body's: ω from the attitude's central difference,
            // [ω]× = Ṙ·Rᵀ.
            let (_, _, r_m, _, _) = motion(t - h);
            let (_, _, r_p, _, _) = motion(t + h);
            let rdot = (r_p.to_rotation_matrix().into_inner()
                - r_m.to_rotation_matrix().into_inner())
                / (2.0 * h);
            let (_, _, r0, _, _) = motion(t);
            let wx = rdot * r0.to_rotation_matrix().into_inner().transpose();
            let w_fd = Vector3::new(wx[(2, 1)], wx[(0, 2)], wx[(1, 0)]);
            assert!(
                (r.angular_rate_rad_s - w_fd).norm() < 1e-6 * w_fd.norm().max(1.0),
                "{body:?} t = {t}"
            );
            // Jitter is the attitude's rotation vector.
            assert!((r.jitter_rad - r0.scaled_axis()).norm() < 1e-15);
        }
    }
}
