//! The modal solver never loses modes: a sweep of the rotor's spin inertia on the default
//! design (the cases that made nalgebra's Schur iteration give up and `mvis modes` print an
//! empty table) always lists six rigid-body modes, and each one is an eigenvalue of an
//! independent model written here from first principles: the dynamic stiffness
//!
//! ```text
//! D(λ) = M·λ² − G·λ + Jᵀ·diag(k_a + H_i(λ))·J,   G = [h]× on the rotations,
//! ```
//!
//! with the Jacobian built here from the anchors and H(s) the damper's own closed-form
//! transfer function (no state-space assembly). A reported λ of multiplicity m must make
//! at least m singular values of D(λ) vanish (relative 1e-7).

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_damper::LinearDamper;
use mvis_hexapod::DamperLaw;
use mvis_model::IsolatorScenario;
use nalgebra::{DMatrix, Vector3};
use num_complex::Complex64;

fn repo(rel: &str) -> std::path::PathBuf {
    std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap())
        .join("../..")
        .join(rel)
}

/// The default scenario with the rotor's spin inertia (and optionally the bulk modulus)
/// replaced.
fn scenario(spin_inertia: f64, bulk_modulus: Option<f64>) -> IsolatorScenario {
    let path = repo("scenarios/default.toml");
    let mut text = std::fs::read_to_string(&path).unwrap();
    text = text.replace(
        "[disturbance.rotor]\n",
        &format!("[disturbance.rotor]\nspin_inertia_kg_m2 = {spin_inertia:e}\n"),
    );
    if let Some(b) = bulk_modulus {
        text = text.replace(
            "bulk_modulus_pa = 1.0e8",
            &format!("bulk_modulus_pa = {b:e}"),
        );
    }
    IsolatorScenario::from_toml(&path, &text).unwrap()
}

fn skew(v: &Vector3<f64>) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The independent dynamic stiffness at λ.
fn dynamic_stiffness(sc: &IsolatorScenario, lambda: Complex64) -> DMatrix<Complex64> {
    let iso = &sc.isolator;
    let c = iso.payload.com_m;
    let mut j = DMatrix::<f64>::zeros(6, 6);
    for i in 0..6 {
        let b = iso.hexapod.base_anchors_m[i];
        let p = iso.hexapod.payload_anchors_m[i];
        let s = (p - b).normalize();
        let m = (p - c).cross(&s);
        for k in 0..3 {
            j[(i, k)] = s[k];
            j[(i, 3 + k)] = m[k];
        }
    }
    let k_strut: Vec<Complex64> = iso
        .struts
        .iter()
        .map(|s| {
            let h = match s.law {
                DamperLaw::FluidEntrance(p) | DamperLaw::FluidLinear(p) => {
                    LinearDamper::laminar(&p).transfer(lambda)
                }
                _ => panic!("the default design has fluid struts"),
            };
            Complex64::new(s.parallel_stiffness_n_per_m, 0.0) + h
        })
        .collect();
    let mut d = DMatrix::<Complex64>::zeros(6, 6);
    for r in 0..6 {
        for col in 0..6 {
            let mut k = Complex64::new(0.0, 0.0);
            for i in 0..6 {
                k += k_strut[i] * j[(i, r)] * j[(i, col)];
            }
            d[(r, col)] = k;
        }
    }
    let m = iso.payload.mass_kg;
    let inertia = iso.payload.inertia_kg_m2;
    let g = skew(&iso.internal_momentum_n_m_s);
    for k in 0..3 {
        d[(k, k)] += m * lambda * lambda;
    }
    for r in 0..3 {
        for col in 0..3 {
            d[(3 + r, 3 + col)] += inertia[(r, col)] * lambda * lambda - g[(r, col)] * lambda;
        }
    }
    d
}

/// Singular values of a complex matrix, descending.
fn singular_values(d: &DMatrix<Complex64>) -> Vec<f64> {
    let s = d.clone().svd(false, false).singular_values;
    let mut v: Vec<f64> = s.iter().copied().collect();
    v.sort_by(|a, b| b.total_cmp(a));
    v
}

fn check_modes_against_the_independent_model(sc: &IsolatorScenario, what: &str) {
    let a =
        mvis_analysis::analyse_modes(&sc.isolator, None).unwrap_or_else(|e| panic!("{what}: {e}"));
    let rigid = &a.modes.rigid;
    assert_eq!(rigid.len(), 6, "{what}: {} rigid-body modes", rigid.len());
    for m in rigid {
        assert!(
            m.eigenvalue.im > 0.0 && m.frequency_hz > 0.1,
            "{what}: rigid mode {m:?} should oscillate"
        );
        let multiplicity = rigid
            .iter()
            .filter(|o| (o.eigenvalue - m.eigenvalue).norm() <= 1e-6 * m.eigenvalue.norm())
            .count();
        let sv = singular_values(&dynamic_stiffness(sc, m.eigenvalue));
        let small = sv.iter().filter(|s| **s <= 1e-7 * sv[0]).count();
        assert!(
            small >= multiplicity,
            "{what}: λ = {} ({:.4} Hz) of multiplicity {multiplicity}: singular values of D(λ) relative to the largest {:?}",
            m.eigenvalue,
            m.frequency_hz,
            sv.iter().map(|s| s / sv[0]).collect::<Vec<_>>()
        );
    }
    // The dt check uses the modes: a period, never "0.0 Hz".
    assert!(a.dt.highest_frequency_hz > 1.0, "{what}: {:?}", a.dt);
}

/// Pins the vanishing-modes bug: J_s = 0.035, 0.05 and 0.0318309886 kg·m² at 6000 rpm (and
/// β = 500 Pa) made the Schur iteration fail and `mvis modes` print `modes: []`.
#[test]
fn spin_inertia_sweep_always_lists_six_rigid_modes_of_the_gyroscopic_problem() {
    let mut cases: Vec<f64> = (0..=40).map(|k| 0.005 * k as f64).collect();
    cases.extend([0.035, 0.05, 0.031_830_988_6]);
    let mut methods = std::collections::BTreeMap::new();
    for js in cases {
        let sc = scenario(js, None);
        check_modes_against_the_independent_model(&sc, &format!("J_s = {js}"));
        let m = mvis_analysis::analyse_modes(&sc.isolator, None).unwrap();
        *methods.entry(m.modes.method).or_insert(0) += 1;
    }
    // The sweep reaches the fallback (the reason for this test), and the first method too.
    assert!(methods.len() >= 2, "methods used: {methods:?}");
}

#[test]
fn a_very_soft_oil_keeps_its_modes() {
    let sc = scenario(0.0318, Some(500.0));
    let a = mvis_analysis::analyse_modes(&sc.isolator, None).unwrap();
    assert_eq!(a.modes.rigid.len(), 6, "{:?}", a.modes.rigid);
    assert!(a.modes.max_residual <= mvis_hexapod::eigen::RESIDUAL_TOLERANCE);
}
