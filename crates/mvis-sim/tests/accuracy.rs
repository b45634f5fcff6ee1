//! The integrator's error predicted by [`mvis_sim::accuracy`] against the error measured in
//! the time domain, and the scheme's order: a sine force at the payload drives a fluid-strut
//! hexapod; the steady base force, extracted by single-bin DFTs over whole cycles, is
//! compared with the exact (continuous) frequency response.

#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use mvis_damper::DamperParams;
use mvis_hexapod::DamperLaw;
use mvis_sim::accuracy::{DiscreteScheme, line_error_db};
use mvis_sim::{Inputs, SimModel, SimState, step};
use nalgebra::Vector3;
use num_complex::Complex64;

fn fluid() -> DamperLaw {
    DamperLaw::FluidLinear(DamperParams {
        piston_diameter_m: 0.008,
        chamber_length_m: 0.05,
        orifice_diameter_m: 0.0012,
        orifice_length_m: 0.01,
        density_kg_m3: 960.0,
        kinematic_viscosity_cst: 100.0,
        bulk_modulus_pa: 1.0e9,
    })
}

/// (measured, predicted) base-force error [dB] of a 100 Hz sine force along `dir` at `point`,
/// with `steps` steps per period. The error compares the amplitude of the base force vector
/// (RSS of its three phasors) with the exact frequency response's.
fn measured_error_db(steps: usize, dir: Vector3<f64>, point: Vector3<f64>) -> (f64, f64) {
    let iso = common::isolator(fluid(), 2.0e4);
    let f_hz = 100.0;
    let dt = 1.0 / (f_hz * steps as f64);
    let model = SimModel::new(iso.clone(), dt).unwrap();
    let mut state = SimState::new(&model);
    let w = std::f64::consts::TAU * f_hz;
    let settle = (1.5 * f_hz) as usize * steps; // 1.5 s: the slowest mode decays by e^-20
    let measure = 20 * steps;
    let mut acc = [Complex64::new(0.0, 0.0); 3];
    for k in 0..settle + measure {
        let t = k as f64 * dt;
        let inputs = Inputs {
            force_n: dir * (w * t).sin(),
            application_point_m: Some(point),
            ..Inputs::default()
        };
        let out = step(&model, &mut state, &inputs).unwrap();
        if k >= settle {
            let e = Complex64::from_polar(1.0, -w * (k + 1) as f64 * dt);
            for (a, f) in acc.iter_mut().zip(out.base_reaction_force_n.iter()) {
                *a += *f * e;
            }
        }
    }
    let measured = acc
        .iter()
        .map(|a| (a * 2.0 / measure as f64).norm_sqr())
        .sum::<f64>()
        .sqrt();
    let lin = iso.linearise().unwrap();
    let t = lin.force_transmissibility(w, &point).unwrap();
    // sin ωt = Re(−j·e^{jωt}).
    let u: [Complex64; 6] =
        std::array::from_fn(|i| Complex64::new(0.0, if i < 3 { -dir[i] } else { 0.0 }));
    let exact = (0..3)
        .map(|r| {
            (0..6)
                .map(|c| t[(r, c)] * u[c])
                .sum::<Complex64>()
                .norm_sqr()
        })
        .sum::<f64>()
        .sqrt();
    let scheme = DiscreteScheme::for_wrench(&lin, dt, &point).unwrap();
    let (predicted, _) = line_error_db(&lin, &scheme, w, &u);
    (20.0 * (measured / exact).log10(), predicted.unwrap())
}

/// The prediction matches the measured error to 0.01 dB at a coarse step (40 steps per
/// period, where the error is large) and at a fine one.
#[test]
fn predicted_integrator_error_matches_the_time_domain() {
    let dir = Vector3::new(0.6, -0.3, 0.74).normalize();
    let point = Vector3::new(0.02, 0.01, 0.25);
    let (coarse_meas, coarse_pred) = measured_error_db(40, dir, point);
    assert!(
        coarse_meas.abs() > 0.1,
        "the coarse step must show an error ({coarse_meas} dB)"
    );
    assert!(
        (coarse_meas - coarse_pred).abs() < 0.01,
        "measured {coarse_meas} dB, predicted {coarse_pred} dB"
    );
    let (fine_meas, fine_pred) = measured_error_db(160, dir, point);
    eprintln!(
        "40 steps: measured {coarse_meas:.5} dB, predicted {coarse_pred:.5} dB; 160 steps: measured {fine_meas:.6} dB, predicted {fine_pred:.6} dB"
    );
    assert!(
        (fine_meas - fine_pred).abs() < 0.005,
        "measured {fine_meas} dB, predicted {fine_pred} dB"
    );
    // Second order: four times the steps, about 1/16 of the error.
    let ratio = coarse_meas / fine_meas;
    assert!(
        (10.0..25.0).contains(&ratio),
        "{coarse_meas} / {fine_meas} = {ratio}"
    );
}
