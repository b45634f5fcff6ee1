//! The gyroscopic coupling of a spinning rotor (h = 100 N·m·s, an HR16 wheel) must do no work:
//! a stable gyroscopic isolator stays stable at the automatic dt, its energy is conserved, and
//! its free response oscillates at the gyroscopic eigenproblem's frequencies.
//!
//! These pin the bug of issue 21: `scenarios/hexapod/cubic_dashpot.toml` with the `hr16_100`
//! preset "diverged at t = 4.36 s" at its own dt because −ω × h was applied explicitly.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use mvis_hexapod::*;
use mvis_sim::{Inputs, SimModel, SimState, step};
use nalgebra::{Point3, Vector3};

const H_N_M_S: f64 = 100.0;

/// `scenarios/hexapod/cubic_dashpot.toml`, written inline, with strut damping `c`.
fn cubic_dashpot(c_n_s_per_m: f64) -> Isolator {
    Isolator {
        internal_momentum_n_m_s: Vector3::new(0.0, 0.0, H_N_M_S),
        ..Isolator::cmg_example(DamperLaw::Dashpot {
            damping_n_s_per_m: c_n_s_per_m,
        })
    }
}

fn spinning() -> Inputs {
    Inputs {
        internal_momentum_n_m_s: Vector3::new(0.0, 0.0, H_N_M_S),
        ..Inputs::default()
    }
}

fn kick(model: &SimModel, state: &mut SimState) {
    state.set_payload_velocity(
        model,
        &Vector3::new(1e-4, -0.7e-4, 1.3e-4),
        &Vector3::new(1.1e-3, 0.8e-3, -1.2e-3),
    );
}

/// The energy that symplectic Euler conserves exactly on a linear system (x⁺ = x + dt·v⁺,
/// v⁺ = v + dt·M⁻¹·F(x)): E = ½vᵀMv + V(x) + (dt/2)·F(x)ᵀv, with F the strut wrench on the
/// payload at the step's start. (Scalar proof: with Q = v² + ω²x² − dt·ω²xv = v² + ω²x² + dt·F·v, one step gives
/// Q⁺ = v·v⁺ + ω²x² = Q.) The gyroscopic terms, integrated by the implicit midpoint rule, are
/// perpendicular to the mean angular velocity and leave it unchanged. What remains is the
/// geometric nonlinearity of the struts, O(δ/L) smaller.
fn shadow_energy(model: &SimModel, state: &SimState) -> f64 {
    let k = state.payload_kinematics();
    let (v, w) = (k.velocity_m_s, k.angular_velocity_rad_s);
    let kinetic = 0.5 * k.mass_kg * v.norm_squared() + 0.5 * w.dot(&(k.inertia_world_kg_m2 * w));
    let hex = &model.isolator().hexapod;
    let pose = state.payload_pose();
    let mut potential = 0.0;
    let mut power = 0.0;
    for i in 0..6 {
        let strut = &state.output().struts[i];
        potential += 0.5
            * model.isolator().struts[i].parallel_stiffness_n_per_m
            * strut.elongation_m.powi(2);
        let p = pose
            .transform_point(&Point3::from(hex.payload_anchors_m[i]))
            .coords;
        let s = (p - hex.base_anchors_m[i]) / strut.length_m;
        let rate = s.dot(&(v + w.cross(&(p - k.com_m))));
        // The strut's force on the payload is −tension·s, its power −tension·δ̇.
        power -= strut.tension_n * rate;
    }
    kinetic + potential + 0.5 * model.dt_s() * power
}

#[test]
fn undamped_gyroscopic_isolator_conserves_energy_to_1e_6_over_100_s_at_the_automatic_dt() {
    let iso = cubic_dashpot(0.0);
    let dt: f64 = iso
        .linearise()
        .unwrap()
        .dt_check(1e-4)
        .unwrap()
        .recommended_dt_s;
    assert!((1.0e-4..5.0e-4).contains(&dt), "automatic dt {dt:e}");
    let model = SimModel::new(iso, dt).unwrap();
    let mut state = SimState::new(&model);
    kick(&model, &mut state);
    let inputs = spinning();
    let e0 = shadow_energy(&model, &state);
    let steps = (100.0 / dt).ceil() as usize;
    let mut worst: f64 = 0.0;
    for k in 1..=steps {
        step(&model, &mut state, &inputs).unwrap();
        if k % 50 == 0 {
            worst = worst.max((shadow_energy(&model, &state) / e0 - 1.0).abs());
        }
    }
    eprintln!("{steps} steps at dt = {dt:.4e} s: worst relative energy error {worst:.3e}");
    // Measured 4.6e-10 (the strut geometry's nonlinearity); the explicit −ω × h of the first
    // version fed energy in every step and this design diverged within 5 s.
    assert!(worst < 1e-6, "energy error {worst:e} over 100 s");
}

#[test]
fn hr16_on_the_cubic_dashpot_hexapod_runs_60_s_without_divergence_at_every_dt_that_diverged() {
    for dt in [1.25e-4, 1e-4, 5e-5] {
        let model = SimModel::new(cubic_dashpot(10.0), dt).unwrap();
        let mut state = SimState::new(&model);
        kick(&model, &mut state);
        let inputs = spinning();
        let e0 = shadow_energy(&model, &state);
        let steps = (60.0 / dt).ceil() as usize;
        for _ in 0..steps {
            step(&model, &mut state, &inputs).unwrap();
        }
        // Damped: the free response decays (ζ ≥ 0.003 in every mode: after 60 s the least
        // damped, 0.97 Hz, keeps e^(−2·ζ·ω·t) ≈ 0.11 of its energy).
        let e = shadow_energy(&model, &state);
        assert!(
            e < 0.5 * e0,
            "dt {dt:e}: energy {e:e} J after 60 s, {e0:e} J at the start"
        );
    }
}

#[test]
fn free_response_oscillates_at_the_gyroscopic_eigenfrequencies() {
    let iso = cubic_dashpot(0.0);
    let lin = iso.linearise().unwrap();
    let modes = lin.modes().unwrap();
    let dt: f64 = lin.dt_check(1e-4).unwrap().recommended_dt_s;
    let model = SimModel::new(iso, dt).unwrap();
    let mut state = SimState::new(&model);
    kick(&model, &mut state);
    let inputs = spinning();
    let every = 5; // ≈ 1.5 kHz samples for modes up to 38 Hz
    let steps = (60.0 / dt) as usize;
    let mut signals: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(steps / every)).collect();
    for k in 1..=steps {
        let o = step(&model, &mut state, &inputs).unwrap();
        if k % every != 0 {
            continue;
        }
        let t = o.payload_pose.translation.vector;
        let r = o.payload_pose.rotation.scaled_axis();
        for (s, v) in signals.iter_mut().zip([t.x, t.y, t.z, r.x, r.y, r.z]) {
            s.push(v);
        }
    }
    let mut freqs: Vec<f64> = modes.rigid.iter().map(|m| m.damped_frequency_hz).collect();
    freqs.dedup_by(|a, b| (*a / *b - 1.0).abs() < 1e-3);
    // Precession (0.97 Hz) and nutation (37.6 Hz) exist only through h = 100 N·m·s.
    let (slow, fast) = (freqs[0], freqs[freqs.len() - 1]);
    assert!(slow < 1.5 && fast > 30.0, "{freqs:?}");
    for f in freqs {
        let peak = common::refine_peak_hz(&signals, every as f64 * dt, f, 0.02);
        let err = (peak / f - 1.0).abs();
        assert!(
            err < 1e-3,
            "mode {f:.4} Hz: FFT peak {peak:.4} Hz ({err:.2e})"
        );
    }
}
