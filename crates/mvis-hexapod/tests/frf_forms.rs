//! The many-frequency FRF (`Frf`): its modal form against the Hessenberg solve and against a
//! dense LU of (jωI − A) (`LinearModel::force_transmissibility`), for every strut law, both
//! kinds, a spinning rotor and a symmetric payload with repeated modes; and the fallback to
//! the Hessenberg solve where the eigenvector basis does not exist (a defective matrix).
#![allow(missing_docs, clippy::unwrap_used)]

use mvis_damper::DamperParams;
use mvis_hexapod::*;
use nalgebra::{DMatrix, Matrix3, Vector3};
use num_complex::Complex64;

fn laws() -> Vec<DamperLaw> {
    vec![
        DamperLaw::Dashpot {
            damping_n_s_per_m: 120.0,
        },
        DamperLaw::ThreeParameter {
            series_stiffness_n_per_m: 6e4,
            damping_n_s_per_m: 300.0,
        },
        DamperLaw::FluidLinear(DamperParams::DEFAULT_DESIGN),
        DamperLaw::FluidEntrance(DamperParams::DEFAULT_DESIGN),
    ]
}

fn max_rel_diff(a: &DMatrix<Complex64>, b: &DMatrix<Complex64>) -> f64 {
    let scale = b.iter().map(|v| v.norm()).fold(0.0, f64::max);
    (a - b).iter().map(|v| v.norm()).fold(0.0, f64::max) / scale
}

fn frequencies_rad_s() -> Vec<f64> {
    (0..400)
        .map(|k| std::f64::consts::TAU * 0.1 * 10f64.powf(k as f64 / 80.0))
        .collect()
}

/// Tolerance of the comparisons: the three forms are exact algebra on the same A, so they
/// agree to round-off amplified by the eigenvector basis's condition number (≲ 1e3 here).
const TOL: f64 = 1e-9;

fn check_force(iso: &Isolator, what: &str) {
    let lin = iso.linearise().unwrap();
    let p = Vector3::new(0.01, -0.02, 0.12);
    let frf = lin.force_frf(&p, None);
    assert_eq!(
        frf.method(),
        FrfMethod::Modal,
        "{what}: the modal form was refused (condition {:.3e})",
        frf.condition()
    );
    for w in frequencies_rad_s() {
        let direct = lin.force_transmissibility(w, &p).unwrap();
        let modal = frf.modal_at(w).unwrap();
        let hess = frf.hessenberg_at(w).unwrap();
        let (dm, dh) = (max_rel_diff(&modal, &direct), max_rel_diff(&hess, &direct));
        assert!(
            dm < TOL && dh < TOL,
            "{what} at {w} rad/s: modal {dm:.2e}, hessenberg {dh:.2e}"
        );
        for (o, j) in [(2, 2), (0, 4), (5, 5)] {
            let e = frf.entry(w, o, j).unwrap();
            assert!(
                (e - direct[(o, j)]).norm()
                    <= TOL * direct.iter().map(|v| v.norm()).fold(0.0, f64::max)
            );
        }
    }
}

#[test]
fn modal_frf_equals_the_hessenberg_and_the_dense_solve_for_every_law() {
    for law in laws() {
        let iso = Isolator::cmg_example(law);
        check_force(&iso, law.name());
    }
}

#[test]
fn modal_frf_with_a_spinning_rotor_equals_the_dense_solve() {
    let mut iso = Isolator::cmg_example(DamperLaw::FluidLinear(DamperParams::DEFAULT_DESIGN));
    iso.internal_momentum_n_m_s = Vector3::new(0.0, 0.0, 50.0);
    check_force(&iso, "rotor");
}

#[test]
fn modal_frf_of_a_symmetric_payload_with_repeated_modes_equals_the_dense_solve() {
    // COM at the cube centre, isotropic inertia: the cubic hexapod's three translation and
    // three rotation modes coincide (repeated eigenvalues, each needing independent vectors).
    let mut iso = Isolator::cmg_example(DamperLaw::Dashpot {
        damping_n_s_per_m: 80.0,
    });
    iso.payload.com_m = Vector3::new(0.0, 0.0, 0.10);
    iso.payload.inertia_kg_m2 = Matrix3::identity() * 0.4;
    let modes = iso.linearise().unwrap().modes().unwrap();
    let f: Vec<f64> = modes.rigid.iter().map(|m| m.frequency_hz).collect();
    let repeated = |a: f64, b: f64| (a - b).abs() < 1e-6 * a;
    assert!(
        repeated(f[0], f[1]) && repeated(f[2], f[3]) && repeated(f[3], f[4]),
        "{f:?}"
    );
    check_force(&iso, "symmetric");
}

#[test]
fn modal_motion_frf_equals_the_dense_solve() {
    for law in laws() {
        let mut iso = Isolator::cmg_example(law);
        iso.base = BaseKind::Prescribed;
        let lin = iso.linearise().unwrap();
        let p = iso.payload.com_m;
        let frf = lin.motion_frf(&p, None);
        assert_eq!(frf.method(), FrfMethod::Modal, "{}", law.name());
        for w in frequencies_rad_s() {
            let direct = lin.motion_transmissibility(w, &p).unwrap();
            let (modal, hess) = (frf.modal_at(w).unwrap(), frf.hessenberg_at(w).unwrap());
            let (dmh, dm) = (max_rel_diff(&modal, &hess), max_rel_diff(&modal, &direct));
            // Above the corner T_X falls as ω⁻³ and more, so relative to its largest entry
            // the unbalanced dense LU's round-off grows (1.5e-9 at 5 kHz); the two
            // balanced forms still agree to TOL.
            assert!(
                dmh < TOL && dm < 1e-8,
                "{} at {w}: modal vs hessenberg {dmh:.2e}, vs dense {dm:.2e}",
                law.name()
            );
        }
    }
}

#[test]
fn a_defective_state_matrix_falls_back_to_the_hessenberg_solve() {
    // A Jordan block: λ = −2 twice with one eigenvector. No modal form exists.
    let a = DMatrix::from_row_slice(3, 3, &[-2.0, 1.0, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0, -5.0]);
    let b = DMatrix::from_fn(3, 6, |r, c| (1 + r + 2 * c) as f64 * 0.1);
    let c = DMatrix::from_fn(6, 3, |r, k| ((r * 3 + k) % 5) as f64 - 1.5);
    let frf = Frf::new(&a, &b, None, &c);
    assert_eq!(
        frf.method(),
        FrfMethod::Hessenberg,
        "condition {:.3e}",
        frf.condition()
    );
    for w in [0.1, 1.0, 2.0, 7.0, 100.0] {
        let m = DMatrix::from_fn(3, 3, |r, k| {
            Complex64::new(0.0, if r == k { w } else { 0.0 }) - Complex64::new(a[(r, k)], 0.0)
        });
        let x = m.lu().solve(&b.map(|v| Complex64::new(v, 0.0))).unwrap();
        let direct = c.map(|v| Complex64::new(v, 0.0)) * x;
        assert!(max_rel_diff(&frf.at(w).unwrap(), &direct) < 1e-12);
    }
}
