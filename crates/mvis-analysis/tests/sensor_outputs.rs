//! Sensor outputs of the transmissibility (`sensor:<name>:<quantity>`, DESIGN.md §11): the
//! linear FRF against a second method (the direct solve of the state response, mapped to the
//! sensor's point here), and the nonlinear stepped sine (which reads the sensor as the time
//! domain does: a = a_O + α × r + ω × (ω × r), ω, the rotation vector) against the linear
//! FRF within 0.1 dB and 0.2°.
#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::TAU;

use mvis_analysis::transmissibility::*;
use mvis_hexapod::*;
use nalgebra::{Matrix3, Vector3};
use num_complex::Complex64;

const POINT_M: [f64; 3] = [0.18, -0.07, 0.26];

fn isolator() -> Isolator {
    let mut iso = Isolator::cmg_example(DamperLaw::ThreeParameter {
        series_stiffness_n_per_m: 1.2e5,
        damping_n_s_per_m: 150.0,
    });
    iso.payload.com_m = Vector3::new(0.002, -0.001, 0.10);
    iso.payload.inertia_kg_m2 =
        Matrix3::new(0.42, 0.008, -0.004, 0.008, 0.45, 0.006, -0.004, 0.006, 0.36);
    iso
}

fn every_sensor_output() -> Vec<SensorOutput> {
    SensorQuantity::ALL
        .iter()
        .flat_map(|&quantity| {
            (0..3).map(move |axis| SensorOutput {
                sensor: "imu".into(),
                point_m: POINT_M,
                quantity,
                axis,
            })
        })
        .collect()
}

fn spec(kind: Kind, inputs: Vec<usize>, amplitude: f64) -> Spec {
    Spec {
        kind,
        frequencies_hz: frequency_grid(1.0, 1000.0, 8, true),
        inputs,
        outputs: vec![0],
        sensor_outputs: every_sensor_output(),
        excitation_amplitude: amplitude,
        excitation: Default::default(),
        reference_point_m: Vector3::new(0.01, 0.02, 0.12),
        settle_tolerance: 1e-5,
        min_steps_per_cycle: 400,
        window_cycles: 2,
        max_windows: 400,
        harmonics: 5,
    }
}

/// The second method: the payload's full state response by a dense LU solve
/// ([`LinearModel::wrench_state_response`], [`LinearModel::base_state_response`]), its rigid
/// coordinates moved to the sensor's point, then ×(jω)² (acceleration), ×jω (rate), ×1.
#[test]
fn the_linear_sensor_frf_is_the_motion_at_its_point() {
    let iso = isolator();
    for (kind, inputs) in [(Kind::Force, vec![0, 4]), (Kind::Motion, vec![1, 5])] {
        let s = spec(kind, inputs, 1.0);
        let mut iso_k = iso.clone();
        iso_k.base = base_for(kind);
        let lin = iso_k.linearise().unwrap();
        let points = linear(&iso, &s).unwrap();
        let at = lin.motion_at_point(&Vector3::from(POINT_M));
        let mut worst = 0.0f64;
        for p in points.iter().filter(|p| p.output >= 6) {
            let w = TAU * p.frequency_hz;
            let x = match kind {
                Kind::Force => lin.wrench_state_response(w, &s.reference_point_m).unwrap(),
                Kind::Motion => lin.base_state_response(w).unwrap(),
            };
            let q: Vec<Complex64> = (0..6).map(|r| x[(r, p.input)]).collect();
            let motion: Vec<Complex64> = (0..6)
                .map(|r| (0..6).map(|c| q[c] * at[(r, c)]).sum())
                .collect();
            let so = &s.sensor_outputs[p.output - 6];
            let jw = Complex64::new(0.0, w);
            let want = match so.quantity {
                SensorQuantity::Acceleration => jw * jw * motion[so.axis],
                SensorQuantity::AngularRate => jw * motion[3 + so.axis],
                SensorQuantity::Jitter => motion[3 + so.axis],
            };
            // Relative to the quantity's largest axis here (the modal form is exact to
            // 1e-8 of a column, not of each small cross term).
            let scale = points
                .iter()
                .filter(|o| {
                    o.output >= 6
                        && o.input == p.input
                        && o.frequency_hz == p.frequency_hz
                        && s.sensor_outputs[o.output - 6].quantity == so.quantity
                })
                .map(|o| o.value.norm())
                .fold(0.0, f64::max);
            let e = (p.value - want).norm() / scale.max(1e-300);
            worst = worst.max(e);
            assert!(
                e < 1e-8,
                "{kind:?} {} at {} Hz: {} vs {want} ({e:e})",
                so.label(),
                p.frequency_hz,
                p.value
            );
        }
        eprintln!("{kind:?}: linear sensor FRF vs the direct solve: {worst:e}");
        // Only the requested axis output is kept.
        assert!(
            points
                .iter()
                .filter(|p| p.output < 6)
                .all(|p| p.output == 0)
        );
    }
}

/// On the outputs within 60 dB of their quantity's largest axis (at that input and
/// frequency). Measured: force (1 Hz–1 kHz) 0.0021 dB / 0.002°, motion (1–300 Hz) 0.022 dB /
/// 0.053°.
/// Above 300 Hz the motion stepped sine's own step (not refined for accuracy, as the force
/// sweep's is) leaves a weak cross term 0.13 dB off at 1 kHz, in its `rx` axis output and in
/// the sensor's `jitter_x` alike (they are the same number: checked below). Tolerances
/// 0.1 dB and 0.2° (tighter in phase than the wrench comparisons' 1°, so that it sees the
/// sample lag: reading the acceleration without its one-step lag fails it by 0.90°, at 400
/// steps per cycle). A sign slip in the acceleration (+ω²) fails the phase by 180°.
#[test]
fn sensor_outputs_of_the_stepped_sine_equal_the_linear_frf() {
    let iso = isolator();
    for (kind, inputs, amplitude) in [
        (Kind::Force, vec![0, 4], 1.0),
        (Kind::Motion, vec![1, 5], 1e-6),
    ] {
        let mut s = spec(kind, inputs, amplitude);
        if kind == Kind::Motion {
            s.frequencies_hz = frequency_grid(1.0, 300.0, 8, true);
            s.outputs = (0..6).collect();
        }
        let lin = linear(&iso, &s).unwrap();
        let td = stepped_sine(&iso, &s, || true).unwrap();
        let td: Vec<&Point> = td
            .iter()
            .filter(|p| s.outputs.contains(&p.output) || p.output >= 6)
            .collect();
        assert_eq!(lin.len(), td.len());
        let mut worst = (0.0f64, 0.0f64);
        for (l, t) in lin.iter().zip(&td) {
            assert_eq!(
                (l.input, l.output, l.frequency_hz),
                (t.input, t.output, t.frequency_hz)
            );
            assert!(t.settled);
            if l.output < 6 {
                continue;
            }
            // The outputs that carry signal: within 60 dB of the quantity's largest axis at
            // this input and frequency (as the wrench comparisons take a column).
            let q = s.sensor_outputs[l.output - 6].quantity;
            let quantity_max = lin
                .iter()
                .filter(|p| {
                    p.output >= 6
                        && p.input == l.input
                        && p.frequency_hz == l.frequency_hz
                        && s.sensor_outputs[p.output - 6].quantity == q
                })
                .map(|p| p.value.norm())
                .fold(0.0, f64::max);
            if l.value.norm() < 1e-3 * quantity_max {
                continue;
            }
            let e_db = (20.0 * (t.value.norm() / l.value.norm()).log10()).abs();
            let e_deg = (t.value / l.value).arg().to_degrees().abs();
            worst = (worst.0.max(e_db), worst.1.max(e_deg));
            assert!(
                e_db < 0.1 && e_deg < 0.2,
                "{kind:?} input {} output {} at {} Hz: {e_db:.4} dB, {e_deg:.3}°",
                l.input,
                output_label(&s, l.output),
                l.frequency_hz
            );
        }
        eprintln!(
            "{kind:?}: stepped sine vs linear on the sensor outputs: {:.4} dB, {:.3}°",
            worst.0, worst.1
        );
        if kind == Kind::Motion {
            // The sensor's jitter is the payload's rotation, the motion axes rx ry rz.
            for t in td.iter().filter(|p| p.output >= 6) {
                let so = &s.sensor_outputs[t.output - 6];
                if so.quantity != SensorQuantity::Jitter {
                    continue;
                }
                let axis = td
                    .iter()
                    .find(|p| {
                        p.input == t.input
                            && p.frequency_hz == t.frequency_hz
                            && p.output == 3 + so.axis
                    })
                    .unwrap();
                assert!(
                    (t.value - axis.value).norm() <= 1e-12 * axis.value.norm(),
                    "{t:?} vs {axis:?}"
                );
            }
        }
    }
}

fn output_label(s: &Spec, o: usize) -> String {
    mvis_model::transmissibility::output_name(s.kind, &s.sensor_outputs, o)
}
