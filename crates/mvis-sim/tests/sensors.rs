//! Sensor points in the time domain (DESIGN.md §11), on a payload and on a free bus driven by
//! a two-tone wrench, against two independent computations from the recorded poses alone:
//! - the acceleration a sensor reads (a_O + α × r + ω × (ω × r) from the step's outputs)
//!   equals the second difference of its point's world positions;
//! - its jitter (the body's rotation vector) equals the time integral of the angular rate
//!   it reads.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use mvis_hexapod::*;
use mvis_sim::{Inputs, SimModel, SimState, step};
use nalgebra::{Matrix3, Point3, Vector3};

fn free_bus_model() -> SimModel {
    let mut iso = common::isolator(
        DamperLaw::Dashpot {
            damping_n_s_per_m: 150.0,
        },
        2e4,
    );
    iso.base = BaseKind::Free(MassProperties {
        mass_kg: 80.0,
        com_m: Vector3::new(0.05, 0.02, -0.3),
        inertia_kg_m2: Matrix3::new(6.0, 0.2, -0.1, 0.2, 5.0, 0.3, -0.1, 0.3, 4.0),
    });
    let dt = iso
        .linearise()
        .unwrap()
        .dt_check(1e-4)
        .unwrap()
        .recommended_dt_s;
    SimModel::new(iso, dt).unwrap()
}

/// Measured: acceleration within 1.0e-5 of its largest value (the floor of a second
/// difference of stored positions: ε·|p|/dt² ≈ 1e-16 · 0.7 m / 3e-8 s² ≈ 2.5e-9 m/s²; at a
/// 1000× drive it is 5.7e-6), jitter within 2.1e-7 (θ = ∫ω holds to first order in θ);
/// tolerances 1e-4 and 1e-5. Dropping α × r from the reading fails the first (0.88 of the
/// largest); ω × (ω × r) is far below the floor at micro-vibration rates (it is checked on
/// an analytic motion in mvis-hexapod's tests/sensor.rs).
#[test]
fn sensor_readings_match_the_recorded_motion() {
    let model = free_bus_model();
    let dt = model.dt_s();
    let com = model.isolator().payload.com_m;
    let sensors = [
        Sensor {
            name: "on_payload".into(),
            body: SensorBody::Payload,
            point_m: Vector3::new(0.2, -0.1, 0.35),
        },
        Sensor {
            name: "on_bus".into(),
            body: SensorBody::Base,
            point_m: Vector3::new(0.6, 0.1, -0.4),
        },
    ];
    let mut state = SimState::new(&model);
    let steps = (0.4 / dt) as usize;
    // (world positions, readings) per step, per sensor.
    let mut positions: Vec<[Vector3<f64>; 2]> = Vec::with_capacity(steps);
    let mut readings: Vec<[SensorReading; 2]> = Vec::with_capacity(steps);
    let mut integral = [Vector3::zeros(); 2];
    let (mut jitter_err, mut jitter_max) = (0.0f64, 0.0f64);
    for k in 0..steps {
        let t = k as f64 * dt;
        let (s1, s2) = (
            (std::f64::consts::TAU * 7.0 * t).sin(),
            (std::f64::consts::TAU * 45.0 * t).sin(),
        );
        let inputs = Inputs {
            // Micro-vibration: mN and mN·m (µrad rotations, where θ = ∫ω holds: the
            // two differ at second order in θ, 1e-4 relative at the mrad of a 1000× drive).
            force_n: Vector3::new(1.0 * s1, -0.5 * s2, 0.3 * s1) * 1e-3,
            torque_n_m: Vector3::new(0.1 * s2, 0.2 * s1, -0.15 * s2) * 1e-3,
            application_point_m: Some(Vector3::new(0.03, 0.02, 0.25)),
            ..Inputs::default()
        };
        let out = step(&model, &mut state, &inputs).unwrap();
        let r: [SensorReading; 2] = std::array::from_fn(|i| sensors[i].read(&out, &com));
        let p: [Vector3<f64>; 2] = std::array::from_fn(|i| {
            let pose = match sensors[i].body {
                SensorBody::Payload => out.payload_pose,
                SensorBody::Base => out.base_pose,
            };
            pose.transform_point(&Point3::from(sensors[i].point_m))
                .coords
        });
        for i in 0..2 {
            integral[i] += r[i].angular_rate_rad_s * dt;
            jitter_err = jitter_err.max((r[i].jitter_rad - integral[i]).norm());
            jitter_max = jitter_max.max(r[i].jitter_rad.norm());
        }
        positions.push(p);
        readings.push(r);
    }
    // The reading after step k is the kick of the force at the step's start: the second
    // difference centred on the sample before.
    let (mut err, mut big) = (0.0f64, 0.0f64);
    for k in 2..steps {
        for i in 0..2 {
            let a_fd =
                (positions[k][i] - 2.0 * positions[k - 1][i] + positions[k - 2][i]) / (dt * dt);
            err = err.max((readings[k][i].acceleration_m_s2 - a_fd).norm());
            big = big.max(a_fd.norm());
        }
    }
    println!(
        "acceleration: max error {err:e} of {big:e} m/s²; jitter: {jitter_err:e} of {jitter_max:e} rad"
    );
    assert!(
        big > 1e-5 && jitter_max > 1e-8,
        "the drive must move both bodies"
    );
    assert!(err < 1e-4 * big, "acceleration {err:e} of {big:e}");
    assert!(
        jitter_err < 1e-5 * jitter_max,
        "jitter {jitter_err:e} of {jitter_max:e}"
    );
}
