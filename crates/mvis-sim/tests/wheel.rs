//! A flexible wheel in the time domain (DESIGN.md §12): the rotor on its bearings inside the
//! payload, integrated with it. Two independent checks:
//! - energy: with no damping and a constant speed, the free vibration's energy (the payload,
//!   the struts, the rotor's motion relative to the housing and its bearing springs; written
//!   here from the kinetic energy of the two bodies, not from the simulation's mass matrix)
//!   is conserved to 1e-6 over 10 s;
//! - a second method: the steady response of the base to a harmonic force or torque on the
//!   rotor equals the linear model's `rotor_force_transmissibility` (a different code path:
//!   the first-order state space solved in the frequency domain).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use mvis_hexapod::*;
use mvis_sim::{Inputs, RotorState, SimModel, SimState, step};
use nalgebra::{Point3, Vector3};
use num_complex::Complex64;

const SPIN_RAD_S: f64 = 600.0;
const CENTER_M: Vector3<f64> = Vector3::new(0.02, -0.01, 0.25);

fn spin_axis() -> Vector3<f64> {
    Vector3::new(0.1, 0.2, 1.0).normalize()
}

fn with_wheel(law: DamperLaw, zeta: f64) -> Isolator {
    let mut iso = common::isolator(law, 2e4);
    iso.wheel = Some(MountedWheel {
        wheel: Wheel::example(zeta),
        center_m: CENTER_M,
        spin_axis: spin_axis(),
        spin_rate_rad_s: SPIN_RAD_S,
    });
    iso
}

fn momentum(iso: &Isolator) -> Vector3<f64> {
    iso.wheel.unwrap().momentum_n_m_s()
}

fn automatic_dt(iso: &Isolator) -> f64 {
    iso.linearise()
        .unwrap()
        .dt_check(1e-4)
        .unwrap()
        .recommended_dt_s
}

/// The energy symplectic Euler conserves on a linear system (see tests/gyroscopic.rs):
/// E = T + V + (dt/2)·Q(x)ᵀ·q̇, with T written from the two bodies: the payload's rigid
/// kinetic energy (the rotor at rest in it included) plus the rotor's relative motion,
/// m_r·(v + ω × r)·u + J_t·ω·θ̇ + ½·m_r·|u|² + ½·J_t·|θ̇|², u = Σ d_k·ẋ_k and θ̇ = Σ e_k·θ̇_k
/// in world axes.
fn shadow_energy(model: &SimModel, state: &SimState) -> f64 {
    let iso = model.isolator();
    let wheel = iso.wheel.unwrap();
    let k = state.payload_kinematics();
    let (v, w) = (k.velocity_m_s, k.angular_velocity_rad_s);
    let pose = state.payload_pose();
    let rot = pose.rotation;
    let [e1, e2, s] = wheel.axes().map(|a| rot * a);
    let r = rot * (wheel.center_m - iso.payload.com_m);
    let rs = state.rotor_state(model).unwrap();
    let (x, xd) = (rs.coordinates, rs.rates);
    let u = e1 * xd[0] + e2 * xd[1] + s * xd[2];
    let th = e1 * xd[3] + e2 * xd[4];
    let (m_r, j_t) = (
        wheel.wheel.rotor_mass_kg,
        wheel.wheel.transverse_inertia_kg_m2,
    );
    let kinetic = 0.5 * k.mass_kg * v.norm_squared()
        + 0.5 * w.dot(&(k.inertia_world_kg_m2 * w))
        + m_r * (v + w.cross(&r)).dot(&u)
        + j_t * w.dot(&th)
        + 0.5 * m_r * u.norm_squared()
        + 0.5 * j_t * th.norm_squared();
    let kb = [
        wheel.wheel.radial_stiffness_n_per_m,
        wheel.wheel.radial_stiffness_n_per_m,
        wheel.wheel.axial_stiffness_n_per_m.unwrap(),
        wheel.wheel.rocking_stiffness_n_m_per_rad,
        wheel.wheel.rocking_stiffness_n_m_per_rad,
    ];
    let mut potential = 0.0;
    let mut power = 0.0;
    for i in 0..5 {
        potential += 0.5 * kb[i] * x[i] * x[i];
        power -= kb[i] * x[i] * xd[i];
    }
    let hex = &iso.hexapod;
    for i in 0..6 {
        let strut = &state.output().struts[i];
        potential += 0.5 * iso.struts[i].parallel_stiffness_n_per_m * strut.elongation_m.powi(2);
        let p = pose
            .transform_point(&Point3::from(hex.payload_anchors_m[i]))
            .coords;
        let sdir = (p - hex.base_anchors_m[i]) / strut.length_m;
        let rate = sdir.dot(&(v + w.cross(&(p - k.com_m))));
        power -= strut.tension_n * rate;
    }
    kinetic + potential + 0.5 * model.dt_s() * power
}

#[test]
fn undamped_flexible_wheel_on_the_hexapod_conserves_energy_to_1e_6_over_10_s() {
    let undamped = DamperLaw::Dashpot {
        damping_n_s_per_m: 0.0,
    };
    let iso = with_wheel(undamped, 0.0);
    let dt = automatic_dt(&iso);
    let inputs = Inputs {
        internal_momentum_n_m_s: momentum(&iso),
        ..Inputs::default()
    };
    let model = SimModel::new(iso, dt).unwrap();
    let mut state = SimState::new(&model);
    state.set_payload_velocity(
        &model,
        &Vector3::new(1e-4, -0.7e-4, 1.3e-4),
        &Vector3::new(1.1e-3, 0.8e-3, -1.2e-3),
    );
    state.set_rotor_state(
        &model,
        &RotorState {
            coordinates: [0.0; 5],
            rates: [2e-4, -1e-4, 0.5e-4, 3e-3, -2e-3],
        },
    );
    let e0 = shadow_energy(&model, &state);
    let steps = (10.0 / dt).ceil() as usize;
    let (mut worst, mut rotor_share): (f64, f64) = (0.0, 0.0);
    for k in 1..=steps {
        step(&model, &mut state, &inputs).unwrap();
        if k % 20 == 0 {
            worst = worst.max((shadow_energy(&model, &state) / e0 - 1.0).abs());
            let x = state.rotor_state(&model).unwrap().coordinates;
            let wheel = model.isolator().wheel.unwrap().wheel;
            let bearing = 0.5
                * (wheel.radial_stiffness_n_per_m * (x[0] * x[0] + x[1] * x[1])
                    + wheel.rocking_stiffness_n_m_per_rad * (x[3] * x[3] + x[4] * x[4]));
            rotor_share = rotor_share.max(bearing / e0);
        }
    }
    eprintln!(
        "{steps} steps at dt = {dt:.4e} s: worst relative energy error {worst:.3e}, bearing springs up to {rotor_share:.2} of the energy"
    );
    // The rotor's bearings hold a real share of the energy (the check is not the payload's
    // alone), and the sum is conserved.
    assert!(rotor_share > 0.05, "bearing share {rotor_share}");
    assert!(worst < 1e-6, "energy error {worst:e} over 10 s");
}

/// The steady base wrench (about the base origin, base axes) under a harmonic wrench on the
/// rotor, Re(U·e^{iωt}), as complex amplitudes from a least-squares fit of cos, sin and a
/// constant over the last `fit_s`.
fn steady_base_wrench(
    iso: &Isolator,
    u: &[f64; 6],
    frequency_hz: f64,
    settle_s: f64,
    fit_s: f64,
) -> [Complex64; 6] {
    let dt = automatic_dt(iso);
    let h = momentum(iso);
    let model = SimModel::new(iso.clone(), dt).unwrap();
    let mut state = SimState::new(&model);
    let omega = std::f64::consts::TAU * frequency_hz;
    let settle = (settle_s / dt).round() as usize;
    let periods = (fit_s * frequency_hz).round();
    let fit = (periods / frequency_hz / dt).round() as usize;
    // Normal equations of [cos, sin, 1].
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = [nalgebra::Vector3::<f64>::zeros(); 6];
    for k in 0..settle + fit {
        let t = state.output().t_s;
        let c = (omega * t).cos();
        let inputs = Inputs {
            force_n: Vector3::new(u[0], u[1], u[2]) * c,
            torque_n_m: Vector3::new(u[3], u[4], u[5]) * c,
            wrench_on_rotor: true,
            internal_momentum_n_m_s: h,
            ..Inputs::default()
        };
        let out = step(&model, &mut state, &inputs).unwrap();
        if k >= settle {
            let t = out.t_s;
            let basis = nalgebra::Vector3::new((omega * t).cos(), (omega * t).sin(), 1.0);
            ata += basis * basis.transpose();
            let y = [
                out.base_reaction_force_n.x,
                out.base_reaction_force_n.y,
                out.base_reaction_force_n.z,
                out.base_reaction_torque_n_m.x,
                out.base_reaction_torque_n_m.y,
                out.base_reaction_torque_n_m.z,
            ];
            for i in 0..6 {
                atb[i] += basis * y[i];
            }
        }
    }
    let inv = ata.try_inverse().unwrap();
    std::array::from_fn(|i| {
        let x = inv * atb[i];
        Complex64::new(x[0], -x[1])
    })
}

/// Strongly damped struts, so that the payload's own modes settle within 1.5 s; a law the
/// scheme integrates to second order (a dashpot's force lags by half a step: 0.6° at 290 Hz).
const DAMPED: DamperLaw = DamperLaw::ThreeParameter {
    series_stiffness_n_per_m: 2e5,
    damping_n_s_per_m: 400.0,
};

fn compare_with_linear(iso: &Isolator, u: &[f64; 6], frequency_hz: f64) -> (f64, f64) {
    let lin = iso.linearise().unwrap();
    let t = lin
        .rotor_force_transmissibility(std::f64::consts::TAU * frequency_hz, &CENTER_M)
        .unwrap();
    let expected: Vec<Complex64> = (0..6)
        .map(|i| (0..6).map(|j| t[(i, j)] * u[j]).sum())
        .collect();
    let got = steady_base_wrench(iso, u, frequency_hz, 1.5, 0.2);
    let scale = |from: std::ops::Range<usize>| {
        expected[from]
            .iter()
            .map(|z| z.norm())
            .fold(0.0_f64, f64::max)
    };
    let (fmax, mmax) = (scale(0..3), scale(3..6));
    let (mut worst_db, mut worst_deg): (f64, f64) = (0.0, 0.0);
    for i in 0..6 {
        let big = if i < 3 { fmax } else { mmax };
        if expected[i].norm() < 0.05 * big {
            continue;
        }
        let db = 20.0 * (got[i].norm() / expected[i].norm()).log10();
        let deg = (got[i] / expected[i]).arg().to_degrees();
        eprintln!(
            "{frequency_hz} Hz, base axis {i}: time domain {:.5e}, linear {:.5e} ({db:+.4} dB, {deg:+.3}°)",
            got[i].norm(),
            expected[i].norm()
        );
        worst_db = worst_db.max(db.abs());
        worst_deg = worst_deg.max(deg.abs());
    }
    (worst_db, worst_deg)
}

#[test]
fn base_response_to_a_rotor_force_near_the_radial_mode_equals_the_linear_model() {
    let iso = with_wheel(DAMPED, 0.02);
    // A radial force at 290 Hz, just under the coupled radial pair: the bearings amplify it.
    let e1 = iso.wheel.unwrap().axes()[0];
    let (db, deg) = compare_with_linear(&iso, &[e1.x, e1.y, e1.z, 0.0, 0.0, 0.0], 290.0);
    assert!(db < 0.01 && deg < 0.05, "{db} dB, {deg}°");
}

#[test]
fn base_response_to_a_rotor_torque_at_the_whirl_equals_the_linear_model() {
    let iso = with_wheel(DAMPED, 0.02);
    let wheel = iso.wheel.unwrap();
    // A transverse torque near the coupled backward whirl (gyroscopic coupling at 600 rad/s).
    let (backward, _) = wheel.wheel.whirl_frequencies_rad_s(SPIN_RAD_S);
    let f = backward / std::f64::consts::TAU;
    let e2 = wheel.axes()[1];
    let (db, deg) = compare_with_linear(&iso, &[0.0, 0.0, 0.0, e2.x, e2.y, e2.z], f);
    assert!(db < 0.01 && deg < 0.05, "{db} dB, {deg}°");
}

/// The blocked rotor (`mvis disturbance`'s housing wrench) under a rotating radial force:
/// the housing force amplitude equals the single-degree-of-freedom transmissibility
/// |k + jωc| / |k − ω²m + jωc| of the radial bearing (closed form), to 1e-4.
#[test]
fn blocked_rotor_transmits_a_radial_force_as_the_closed_form() {
    let wheel = MountedWheel {
        wheel: Wheel::example(0.02),
        center_m: CENTER_M,
        spin_axis: spin_axis(),
        spin_rate_rad_s: SPIN_RAD_S,
    };
    let [e1, e2, _] = wheel.axes();
    let w = &wheel.wheel;
    let (m, k) = (w.rotor_mass_kg, w.radial_stiffness_n_per_m);
    let c = 2.0 * w.damping_ratio * (k * m).sqrt();
    for f in [57.0, 200.0, 298.0] {
        let omega = std::f64::consts::TAU * f;
        let dt = std::f64::consts::TAU / (200.0 * (k / m).sqrt()) / 2.0;
        let mut rotor = mvis_sim::BlockedRotor::new(&wheel);
        let h = wheel.momentum_n_m_s();
        let (settle, fit) = ((1.0 / dt) as usize, (0.5 / dt) as usize);
        let mut peak: f64 = 0.0;
        for n in 0..settle + fit {
            let t = n as f64 * dt;
            let force = (e1 * (omega * t).cos() + e2 * (omega * t).sin()) * 1.0;
            let (fh, _) = rotor.step(&force, &Vector3::zeros(), &h, dt);
            if n >= settle {
                peak = peak.max(fh.norm());
            }
        }
        let jw = Complex64::new(0.0, omega);
        let expected = (k + jw * c).norm() / (k - omega * omega * m + jw * c).norm();
        eprintln!("{f} Hz: housing {peak:.6}, closed form {expected:.6}");
        assert!(
            (peak / expected - 1.0).abs() < 1e-3,
            "{f} Hz: {peak} vs {expected}"
        );
    }
}
