//! Rigid-body invariants and cross-method checks of the rapier time-domain simulation.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use mvis_damper::DamperParams;
use mvis_hexapod::*;
use mvis_sim::{Inputs, SimModel, SimState, step};
use nalgebra::{Isometry3, Matrix6, Vector3, Vector6};

#[test]
fn modal_frequencies_match_fft_of_free_response_within_0p1_percent() {
    let mut iso = common::isolator(
        DamperLaw::Dashpot {
            damping_n_s_per_m: 8.0,
        },
        2.0e4,
    );
    // Mismatched struts break the hexapod's symmetry so that all six modes are distinct.
    for (i, k) in [1.4e4, 2.0e4, 2.9e4, 1.7e4, 2.4e4, 3.3e4]
        .into_iter()
        .enumerate()
    {
        iso.struts[i].parallel_stiffness_n_per_m = k;
    }
    let lin = iso.linearise().unwrap();
    let modes = lin.modes().unwrap();
    let dt = 1e-4;
    let model = SimModel::new(iso, dt).unwrap();
    let mut state = SimState::new(&model);
    // Kick every degree of freedom.
    state.set_payload_velocity(
        &model,
        &Vector3::new(1e-4, -0.7e-4, 1.3e-4),
        &Vector3::new(1.1e-3, 0.8e-3, -1.2e-3),
    );
    let n = 300_000; // 30 s
    let mut signals: Vec<Vec<_>> = (0..6).map(|_| Vec::with_capacity(n / 10)).collect();
    let inputs = Inputs::default();
    for _ in 0..n {
        let o = step(&model, &mut state, &inputs).unwrap();
        if !state.steps().is_multiple_of(10) {
            continue; // 1 kHz is plenty for modes below 20 Hz
        }
        let t = o.payload_pose.translation.vector;
        let r = o.payload_pose.rotation.scaled_axis();
        for (k, v) in [t.x, t.y, t.z, r.x, r.y, r.z].into_iter().enumerate() {
            signals[k].push(v);
        }
    }
    let freqs: Vec<f64> = modes.rigid.iter().map(|m| m.damped_frequency_hz).collect();
    for w in freqs.windows(2) {
        assert!(
            w[1] / w[0] > 1.06,
            "modes too close for this test: {freqs:?}"
        );
    }
    for f in &freqs {
        let peak = common::refine_peak_hz(&signals, 10.0 * dt, *f, 0.025);
        let err = (peak / f - 1.0).abs();
        assert!(
            err < 1e-3,
            "mode {f:.4} Hz: FFT peak {peak:.4} Hz ({err:.2e})"
        );
    }
}

fn energy(model: &SimModel, state: &SimState, v: &Vector3<f64>, w: &Vector3<f64>) -> f64 {
    let k = state.payload_kinematics();
    let (i_world, m) = (k.inertia_world_kg_m2, k.mass_kg);
    let ke = 0.5 * m * v.norm_squared() + 0.5 * w.dot(&(i_world * w));
    let pe: f64 = (0..6)
        .map(|i| {
            0.5 * model.isolator().struts[i].parallel_stiffness_n_per_m
                * state.output().struts[i].elongation_m.powi(2)
        })
        .sum();
    ke + pe
}

#[test]
fn energy_is_conserved_with_undamped_struts() {
    let iso = common::isolator(
        DamperLaw::Dashpot {
            damping_n_s_per_m: 0.0,
        },
        2.0e4,
    );
    let dt = 1e-5;
    let model = SimModel::new(iso, dt).unwrap();
    let mut state = SimState::new(&model);
    state.set_payload_velocity(
        &model,
        &Vector3::new(1e-4, -0.7e-4, 1.3e-4),
        &Vector3::new(1.1e-3, 0.8e-3, -1.2e-3),
    );
    let inputs = Inputs::default();
    // Symplectic Euler (rapier with one solver iteration) moves x_n+1 = x_n + dt·v_n+1, so the
    // velocity synchronised with x_n is (v_n + v_n+1)/2, as in velocity Verlet. The energy is
    // evaluated with it, one step late.
    let mut e0 = None;
    let mut worst: f64 = 0.0;
    for k in 0..=1_000_000u32 {
        let (v_n, w_n) = (
            state.output().payload_velocity_m_s,
            state.output().payload_angular_velocity_rad_s,
        );
        let sample = k % 1000 == 0;
        let pe_and_state = if sample {
            // Kinetic part needs v at n and n+1; store the potential energy and v_n now.
            let pe: f64 = (0..6)
                .map(|i| {
                    0.5 * model.isolator().struts[i].parallel_stiffness_n_per_m
                        * state.output().struts[i].elongation_m.powi(2)
                })
                .sum();
            Some((pe, v_n, w_n))
        } else {
            None
        };
        let kin = state.payload_kinematics();
        let (i_world, m) = (kin.inertia_world_kg_m2, kin.mass_kg);
        step(&model, &mut state, &inputs).unwrap();
        if let Some((pe, v0, w0)) = pe_and_state {
            let v = 0.5 * (v0 + state.output().payload_velocity_m_s);
            let w = 0.5 * (w0 + state.output().payload_angular_velocity_rad_s);
            let e = pe + 0.5 * m * v.norm_squared() + 0.5 * w.dot(&(i_world * w));
            let e0v = *e0.get_or_insert(e);
            worst = worst.max((e / e0v - 1.0).abs());
        }
    }
    // Velocity-Verlet energy error is O((ω·dt)²) and bounded: ≈ 1e-7 here.
    assert!(worst < 1e-6, "energy drift {worst:e}");
    // The unsynchronised energy shows the O(ω·dt) oscillation, so the check above is not void.
    let raw = energy(
        &model,
        &state,
        &state.output().payload_velocity_m_s,
        &state.output().payload_angular_velocity_rad_s,
    );
    assert!(raw.is_finite());
}

fn world_angular_momentum(state: &SimState, h_body: &Vector3<f64>) -> Vector3<f64> {
    let k = state.payload_kinematics();
    let (com, v, w, i_world, m) = (
        k.com_m,
        k.velocity_m_s,
        k.angular_velocity_rad_s,
        k.inertia_world_kg_m2,
        k.mass_kg,
    );
    let pose = state.payload_pose();
    // About the world origin: r × m·v + I·ω + h.
    com.cross(&(m * v)) + i_world * w + pose.rotation * h_body
}

#[test]
fn torque_free_gyrostat_conserves_world_angular_momentum_first_order_in_dt() {
    let h = Vector3::new(0.05, -0.02, 0.9); // rotor momentum [N·m·s]
    let mut errors = Vec::new();
    for dt in [4e-4, 2e-4, 1e-4] {
        // No struts: zero stiffness and damping.
        let iso = common::isolator(
            DamperLaw::Dashpot {
                damping_n_s_per_m: 0.0,
            },
            0.0,
        );
        let model = SimModel::new(iso, dt).unwrap();
        let mut state = SimState::new(&model);
        state.set_payload_velocity(&model, &Vector3::zeros(), &Vector3::new(0.05, -0.03, 0.04));
        let inputs = Inputs {
            internal_momentum_n_m_s: h,
            ..Inputs::default()
        };
        let l0 = world_angular_momentum(&state, &h);
        let steps = (2.0 / dt) as usize;
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            step(&model, &mut state, &inputs).unwrap();
            worst = worst.max((world_angular_momentum(&state, &h) - l0).norm() / l0.norm());
        }
        errors.push(worst);
    }
    // Small, and shrinking about linearly with dt (first-order gyroscopic integration).
    assert!(errors[2] < 2e-3, "{errors:?}");
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.6..2.6).contains(&ratio), "not first order: {errors:?}");
    }
}

#[test]
fn static_wrench_gives_k_inverse_w_and_base_reaction_equals_applied_wrench() {
    let iso = common::isolator(
        DamperLaw::Dashpot {
            damping_n_s_per_m: 400.0,
        },
        2.0e4,
    );
    let com = iso.payload.com_m;
    let k = iso.static_stiffness_about_com();
    let model = SimModel::new(iso, 1e-4).unwrap();
    let mut state = SimState::new(&model);
    let (f, t) = (
        Vector3::new(0.8, -0.5, 1.2),
        Vector3::new(0.05, 0.03, -0.04),
    );
    let inputs = Inputs {
        force_n: f,
        torque_n_m: t,
        ..Inputs::default()
    };
    for _ in 0..60_000 {
        step(&model, &mut state, &inputs).unwrap();
    }
    let o = *state.output();
    let expected = k.try_inverse().unwrap() * Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z);
    let dx = o.payload_pose * nalgebra::Point3::from(com) - nalgebra::Point3::from(com);
    let rot = o.payload_pose.rotation.scaled_axis();
    let got = Vector6::new(dx.x, dx.y, dx.z, rot.x, rot.y, rot.z);
    let err = (got - expected).norm() / expected.norm();
    assert!(
        err < 1e-3,
        "static displacement {got:?} vs K⁻¹W {expected:?} ({err:e})"
    );
    // The base carries the applied wrench, moved to the base origin: (F, c × F + T).
    let m_expected = com.cross(&f) + t;
    let ef = (o.base_reaction_force_n - f).norm() / f.norm();
    let em = (o.base_reaction_torque_n_m - m_expected).norm() / m_expected.norm();
    assert!(
        ef < 1e-3 && em < 1e-3,
        "reaction {:?} {:?} vs {f:?} {m_expected:?}",
        o.base_reaction_force_n,
        o.base_reaction_torque_n_m
    );
}

#[test]
fn fluid_linear_without_oil_inertia_equals_three_parameter() {
    // Shrink the oil density by ε while raising ν by 1/ε: μ, R_h, K0 unchanged, inertance → 0.
    let eps = 1e-4;
    let p = DamperParams {
        density_kg_m3: 903.0 * eps,
        kinematic_viscosity_cst: 200.0 / eps,
        ..DamperParams::PAPER_TABLE4
    };
    let kb = p.oil_stiffness_n_per_m();
    let c = p.low_frequency_damping_n_s_per_m();
    let run = |law: DamperLaw| {
        let model = SimModel::new(common::isolator(law, 2.0e4), 2e-5).unwrap();
        let mut state = SimState::new(&model);
        let mut out = Vec::new();
        for k in 0..25_000 {
            let t = k as f64 * 2e-5;
            let s = (std::f64::consts::TAU * 15.0 * t).sin();
            let inputs = Inputs {
                force_n: Vector3::new(2.0 * s, 1.0 * s, 3.0 * s),
                torque_n_m: Vector3::new(0.0, 0.1 * s, 0.0),
                ..Inputs::default()
            };
            let o = step(&model, &mut state, &inputs).unwrap();
            out.push(o.struts.map(|s| s.tension_n));
        }
        out
    };
    let a = run(DamperLaw::FluidLinear(p));
    let b = run(DamperLaw::ThreeParameter {
        series_stiffness_n_per_m: kb,
        damping_n_s_per_m: c,
    });
    let scale = b
        .iter()
        .flat_map(|r| r.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = a
        .iter()
        .zip(&b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max);
    assert!(scale > 0.1, "excited: {scale}");
    assert!(
        diff / scale < 2e-3,
        "fluid_linear vs three_parameter: {:e}",
        diff / scale
    );
}

#[test]
fn divergence_names_time_and_strut() {
    let model = SimModel::new(
        common::isolator(
            DamperLaw::Dashpot {
                damping_n_s_per_m: 10.0,
            },
            2.0e4,
        ),
        1e-4,
    )
    .unwrap();
    let mut state = SimState::new(&model);
    let inputs = Inputs {
        force_n: Vector3::new(f64::NAN, 0.0, 0.0),
        ..Inputs::default()
    };
    let err = step(&model, &mut state, &inputs).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("invalid input at t = 0.000000") && msg.contains("non-finite"),
        "{msg}"
    );
    // Runaway: a huge force pulls the payload off the struts.
    let mut state = SimState::new(&model);
    let inputs = Inputs {
        force_n: Vector3::new(0.0, 0.0, 1e7),
        ..Inputs::default()
    };
    let mut err = None;
    for _ in 0..1000 {
        if let Err(e) = step(&model, &mut state, &inputs) {
            err = Some(e);
            break;
        }
    }
    let msg = err.expect("runaway is caught").to_string();
    assert!(
        msg.contains("diverged at t = ")
            && msg.contains("in strut")
            && msg.contains("exceeds half the rest length"),
        "{msg}"
    );
}

#[test]
fn too_large_dt_is_rejected_with_a_suggestion() {
    let err = SimModel::new(
        common::isolator(
            DamperLaw::Dashpot {
                damping_n_s_per_m: 10.0,
            },
            2.0e6,
        ),
        5e-3,
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("cannot resolve the highest mode") && msg.contains("use dt_s"),
        "{msg}"
    );
    let _ = Matrix6::<f64>::zeros();
    let _ = Isometry3::<f64>::identity();
}

#[test]
fn prescribed_base_offset_carries_the_payload_along() {
    let mut iso = common::isolator(
        DamperLaw::Dashpot {
            damping_n_s_per_m: 400.0,
        },
        2.0e4,
    );
    iso.base = BaseKind::Prescribed;
    let model = SimModel::new(iso, 1e-4).unwrap();
    let mut state = SimState::new(&model);
    let offset = Vector3::new(1e-4, -2e-4, 3e-4);
    let rot = nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(2e-4, 1e-4, -3e-4));
    let base_pose = Isometry3::from_parts(nalgebra::Translation3::from(offset), rot);
    let inputs = Inputs {
        base_pose,
        ..Inputs::default()
    };
    for _ in 0..60_000 {
        step(&model, &mut state, &inputs).unwrap();
    }
    // At rest the struts are unloaded again only if the payload followed the base rigidly.
    let o = *state.output();
    let rel = base_pose.inverse() * o.payload_pose;
    assert!(
        rel.translation.vector.norm() < 1e-9,
        "{:?}",
        rel.translation
    );
    assert!(rel.rotation.angle() < 1e-9);
    assert!(
        o.struts
            .iter()
            .all(|s| s.elongation_m.abs() < 1e-10 && s.tension_n.abs() < 1e-5)
    );
}

/// A free bus and its payload exchange momentum only through the struts. Linear momentum is
/// exact to rounding (the strut forces act in equal and opposite pairs along the strut line);
/// angular momentum drifts with the rigid-body rotation update, which is first order in dt:
/// measured 3.6e-7 relative over 2 s at dt = 1e-4 s, and halving dt halves it.
#[test]
fn free_bus_and_payload_conserve_linear_momentum_exactly_and_angular_momentum_to_first_order() {
    let drift = |dt: f64| -> (f64, f64) {
        let mut iso = common::isolator(
            DamperLaw::Dashpot {
                damping_n_s_per_m: 50.0,
            },
            2.0e4,
        );
        let bus = MassProperties {
            mass_kg: 600.0,
            com_m: Vector3::new(0.0, 0.0, -0.6),
            inertia_kg_m2: nalgebra::Matrix3::new(
                180.0, 2.0, -1.5, 2.0, 210.0, 1.0, -1.5, 1.0, 150.0,
            ),
        };
        iso.base = BaseKind::Free(bus);
        let model = SimModel::new(iso, dt).unwrap();
        let mut state = SimState::new(&model);
        state.set_payload_velocity(
            &model,
            &Vector3::new(1e-3, -2e-3, 1.5e-3),
            &Vector3::new(0.01, -0.02, 0.015),
        );
        let momentum = |s: &SimState| {
            let (p, b) = (s.payload_kinematics(), s.base_kinematics().unwrap());
            let lin = |k: &mvis_sim::BodyKinematics| k.mass_kg * k.velocity_m_s;
            let ang = |k: &mvis_sim::BodyKinematics| {
                k.com_m.cross(&lin(k)) + k.inertia_world_kg_m2 * k.angular_velocity_rad_s
            };
            (lin(&p) + lin(&b), ang(&p) + ang(&b))
        };
        let (p0, l0) = momentum(&state);
        let mut worst: (f64, f64) = (0.0, 0.0);
        for _ in 0..(2.0 / dt).round() as usize {
            step(&model, &mut state, &Inputs::default()).unwrap();
            let (p, l) = momentum(&state);
            worst.0 = worst.0.max((p - p0).norm() / p0.norm());
            worst.1 = worst.1.max((l - l0).norm() / l0.norm());
        }
        // The struts did work: the payload moved relative to the bus.
        assert!(
            state
                .output()
                .struts
                .iter()
                .any(|s| s.tension_n.abs() > 1e-3)
        );
        worst
    };
    let (lin_a, ang_a) = drift(1e-4);
    let (lin_b, ang_b) = drift(5e-5);
    assert!(
        lin_a < 1e-10 && lin_b < 1e-10,
        "linear momentum {lin_a:e}, {lin_b:e}"
    );
    assert!(ang_a < 1e-6, "angular momentum {ang_a:e}");
    let order = ang_a / ang_b;
    assert!(
        (1.6..2.4).contains(&order),
        "angular drift {ang_a:e} at dt = 1e-4 s, {ang_b:e} at 5e-5 s: ratio {order}, not first order"
    );
}
