//! The CMG on the isolator: the gyrostat split of the rocking modes (closed form, eigenvalues
//! and time response), and the gimbal output torque carried through the struts.
#![allow(clippy::unwrap_used, missing_docs)]

use std::ops::ControlFlow;

use mvis_analysis::cmg_run::run_coupled;
use mvis_cmg::{CmgSpec, GimbalRate};
use mvis_hexapod::*;
use mvis_model::Disturbance;
use mvis_sim::{Inputs, SimModel, SimState, step};
use nalgebra::{Matrix3, Vector3};

const I_ROCK: f64 = 0.45;

fn symmetric_isolator(c: f64, h_z: f64) -> Isolator {
    // Cubic hexapod with the COM at the cube centre and I_xx = I_yy: the two rocking modes
    // (about x and y) are decoupled from everything else and have one frequency ω0.
    let hexapod = CubicGeometry {
        cube_edge_m: 0.25,
        cube_center_height_m: 0.10,
        base_plane_z_m: 0.02,
        top_plane_z_m: 0.17,
    }
    .build()
    .unwrap();
    Isolator {
        payload: MassProperties {
            mass_kg: 24.0,
            com_m: Vector3::new(0.0, 0.0, 0.10),
            inertia_kg_m2: Matrix3::from_diagonal(&Vector3::new(I_ROCK, I_ROCK, 0.36)),
        },
        hexapod,
        struts: [StrutSpec {
            joint_bending_stiffness_n_m_per_rad: 0.0,
            joint_torsion_stiffness_n_m_per_rad: 0.0,
            parallel_stiffness_n_per_m: 2e4,
            law: DamperLaw::Dashpot {
                damping_n_s_per_m: c,
            },
        }; 6],
        base: BaseKind::Fixed,
        internal_momentum_n_m_s: Vector3::new(0.0, 0.0, h_z),
        wheel: None,
    }
}

/// Gyrostat closed form for a symmetric rotor-carrying body on rocking stiffness k_r with
/// inertia I and momentum h: I·ω² ∓ h·ω − k_r = 0, ω± = √(ω0² + (h/2I)²) ± h/(2I).
fn split(k_r: f64, h: f64) -> (f64, f64) {
    let w0 = (k_r / I_ROCK).sqrt();
    let a = h / (2.0 * I_ROCK);
    ((w0 * w0 + a * a).sqrt() - a, (w0 * w0 + a * a).sqrt() + a)
}

#[test]
fn rocking_modes_split_as_the_gyrostat_closed_form_predicts() {
    let h = 5.0;
    let iso = symmetric_isolator(0.0, h);
    let k = iso
        .hexapod
        .stiffness_matrix(&[2e4; 6], &Vector3::new(0.0, 0.0, 0.10));
    let (lo, hi) = split(k[(3, 3)], h);
    let modes = iso.linearise().unwrap().modes().unwrap();
    let f: Vec<f64> = modes
        .rigid
        .iter()
        .map(|m| m.frequency_hz * std::f64::consts::TAU)
        .collect();
    let near = |w: f64| {
        f.iter()
            .map(|x| (x / w - 1.0).abs())
            .fold(f64::INFINITY, f64::min)
    };
    assert!(
        near(lo) < 1e-9 && near(hi) < 1e-9,
        "eigen {f:?} vs closed form {lo} / {hi}"
    );
    // Without spin the two collapse to ω0.
    let w0 = (k[(3, 3)] / I_ROCK).sqrt();
    let f0: Vec<f64> = symmetric_isolator(0.0, 0.0)
        .linearise()
        .unwrap()
        .modes()
        .unwrap()
        .rigid
        .iter()
        .map(|m| m.frequency_hz * std::f64::consts::TAU)
        .collect();
    assert_eq!(
        f0.iter().filter(|x| (*x / w0 - 1.0).abs() < 1e-9).count(),
        2
    );
}

#[test]
fn time_response_shows_the_split_rocking_frequencies() {
    let h = 5.0;
    let dt = 1e-4;
    let iso = symmetric_isolator(2.0, h);
    let modes = iso.linearise().unwrap().modes().unwrap();
    let model = SimModel::new(iso, dt).unwrap();
    let mut state = SimState::new(&model);
    state.set_payload_velocity(&model, &Vector3::zeros(), &Vector3::new(2e-3, 0.0, 0.0));
    let inputs = Inputs {
        internal_momentum_n_m_s: Vector3::new(0.0, 0.0, h),
        ..Inputs::default()
    };
    let (n, stride) = (400_000, 10); // 40 s, sampled at 1 kHz
    let mut rx = Vec::with_capacity(n / stride);
    for k in 0..n {
        let o = step(&model, &mut state, &inputs).unwrap();
        if k % stride == 0 {
            rx.push(o.payload_pose.rotation.scaled_axis().x);
        }
    }
    // The two rocking modes are the ones with rotation shapes; compare their damped
    // frequencies with the spectrum's peaks.
    let rocking: Vec<f64> = modes
        .rigid
        .iter()
        .filter(|m| m.shape[3].abs() > 0.5 || m.shape[4].abs() > 0.5)
        .map(|m| m.damped_frequency_hz)
        .collect();
    assert_eq!(rocking.len(), 2, "{rocking:?}");
    let (f_lo, f_hi) = (rocking[0], rocking[1]);
    assert!(f_hi / f_lo > 1.3, "visibly split: {f_lo} / {f_hi}");
    let peak = |f0: f64| -> f64 {
        // Golden-section maximisation of the DTFT magnitude near f0 (Hann window).
        let m = rx.len();
        let w: Vec<f64> = (0..m)
            .map(|k| 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / (m - 1) as f64).cos())
            .collect();
        let p = |f: f64| {
            let (mut re, mut im) = (0.0, 0.0);
            for k in 0..m {
                let (s, c) = (std::f64::consts::TAU * f * k as f64 * dt * stride as f64).sin_cos();
                re += w[k] * rx[k] * c;
                im -= w[k] * rx[k] * s;
            }
            re * re + im * im
        };
        let (mut a, mut b) = (f0 * 0.97, f0 * 1.03);
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..50 {
            let (c, d) = (b - g * (b - a), a + g * (b - a));
            if p(c) > p(d) { b = d } else { a = c }
        }
        0.5 * (a + b)
    };
    for f in [f_lo, f_hi] {
        let measured = peak(f);
        // First-order gyroscopic integration: the frequency error is O(ω·dt) ≈ 5e-3 here.
        assert!(
            (measured / f - 1.0).abs() < 2e-3,
            "{f} Hz: time response peak {measured} Hz"
        );
    }
}

#[test]
fn gimbal_output_torque_reaches_the_base_through_the_struts() {
    let iso = symmetric_isolator(200.0, 0.0);
    let model = SimModel::new(iso, 1e-4).unwrap();
    let mut state = SimState::new(&model);
    let mut spec = CmgSpec::cmg_example(Vector3::new(0.0, 0.0, 0.10));
    spec.static_imbalance_kg_m = 0.0;
    spec.dynamic_imbalance_kg_m2 = 0.0;
    spec.gimbal_rate = GimbalRate::Constant(0.1);
    let h = spec.spin_inertia_kg_m2 * 6000.0 * std::f64::consts::TAU / 60.0;
    let d = Disturbance::Cmg(Box::new(spec.build().unwrap()));
    let mut worst: f64 = 0.0;
    let mut k = 0u64;
    run_coupled(&model, &mut state, &d, 50_000, |out, dist| {
        k += 1;
        if k > 30_000 {
            // Quasi-static: the base carries −ḣ_rel = −ω_g·g × h (|·| = 0.1 rad/s × 20 N·m·s).
            let expected = -dist.momentum_rate_n_m;
            worst = worst.max((out.base_reaction_torque_n_m - expected).norm() / expected.norm());
            assert!((expected.norm() - 0.1 * h).abs() < 1e-9);
        }
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(worst < 1e-2, "base torque vs −ω_g × h: {worst:e}");
}
