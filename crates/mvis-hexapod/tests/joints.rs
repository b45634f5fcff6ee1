//! Flexure joints (issue 16, DESIGN.md §11): the linear model's modes against an independent
//! stiffness model written here: the joint energy V(q) from its small-motion definition, its
//! Hessian by central finite differences, added to the struts' Jᵀ·k·J, and the generalised
//! eigenproblem K·x = ω²·M·x solved with nalgebra's symmetric eigensolver.
#![allow(clippy::unwrap_used, missing_docs)]

use mvis_hexapod::*;
use nalgebra::{DMatrix, Matrix3, Vector3};

const KB: f64 = 40.0; // N·m/rad, each end
const KT: f64 = 25.0; // N·m/rad, each end

fn with_joints(base: BaseKind) -> Isolator {
    let mut iso = Isolator::cmg_example(DamperLaw::Dashpot {
        damping_n_s_per_m: 0.0,
    });
    // Different joints per strut, so that a mix-up of struts shows.
    for (i, s) in iso.struts.iter_mut().enumerate() {
        s.joint_bending_stiffness_n_m_per_rad = KB * (1.0 + 0.1 * i as f64);
        s.joint_torsion_stiffness_n_m_per_rad = KT * (1.0 + 0.2 * i as f64);
    }
    iso.base = base;
    iso
}

/// The joint energy of DESIGN.md §11 at small motions q = [u, θ (payload about its COM),
/// u_b, θ_b (base about `base_point`)], written out directly.
fn joint_energy(iso: &Isolator, q: &[f64], base_point: &Vector3<f64>) -> f64 {
    let v = |k: usize| Vector3::new(q[k], q[k + 1], q[k + 2]);
    let (u, th) = (v(0), v(3));
    let (ub, thb) = if q.len() >= 12 {
        (v(6), v(9))
    } else {
        (Vector3::zeros(), Vector3::zeros())
    };
    let hex = &iso.hexapod;
    let mut e = 0.0;
    for i in 0..6 {
        let (b, p) = (hex.base_anchors_m[i], hex.payload_anchors_m[i]);
        let l = (p - b).norm();
        let s = (p - b) / l;
        let d = (u + th.cross(&(p - iso.payload.com_m))) - (ub + thb.cross(&(b - base_point)));
        let phi = s.cross(&d) / l;
        let proj = |x: Vector3<f64>| x - s * s.dot(&x);
        let (beta_b, beta_p) = (proj(phi - thb), proj(phi - th));
        let tau = s.dot(&(th - thb));
        let st = &iso.struts[i];
        e += 0.5
            * st.joint_bending_stiffness_n_m_per_rad
            * (beta_b.norm_squared() + beta_p.norm_squared())
            + 0.5 * (0.5 * st.joint_torsion_stiffness_n_m_per_rad) * tau * tau;
    }
    e
}

fn hessian(f: impl Fn(&[f64]) -> f64, n: usize) -> DMatrix<f64> {
    let h = 1e-4;
    let mut k = DMatrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            let at = |di: f64, dj: f64| {
                let mut q = vec![0.0; n];
                q[i] += di;
                q[j] += dj;
                f(&q)
            };
            k[(i, j)] = (at(h, h) - at(h, -h) - at(-h, h) + at(-h, -h)) / (4.0 * h * h);
        }
    }
    k
}

/// Undamped natural frequencies of K·x = ω²·M·x [Hz], ascending (M = L·Lᵀ).
fn frequencies(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Vec<f64> {
    let l = m.clone().cholesky().unwrap();
    let linv = l.l().try_inverse().unwrap();
    let a = &linv * k * linv.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let mut f: Vec<f64> = a
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .filter(|w2| **w2 > 1e-6)
        .map(|w2| w2.sqrt() / std::f64::consts::TAU)
        .collect();
    f.sort_by(|a, b| a.total_cmp(b));
    f
}

fn model_frequencies(iso: &Isolator) -> Vec<f64> {
    let modes = iso.linearise().unwrap().modes().unwrap();
    let mut f: Vec<f64> = modes
        .rigid
        .iter()
        .filter(|m| m.frequency_hz > 0.0)
        .map(|m| m.frequency_hz)
        .collect();
    f.sort_by(|a, b| a.total_cmp(b));
    f.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * *b);
    f
}

fn check(independent: &[f64], model: &[f64], what: &str) {
    assert_eq!(
        independent.len(),
        model.len(),
        "{what}: {independent:?} vs {model:?}"
    );
    for (a, b) in independent.iter().zip(model) {
        assert!(
            (a / b - 1.0).abs() < 1e-6,
            "{what}: {independent:?} vs {model:?}"
        );
    }
}

#[test]
fn modes_with_flexure_joints_equal_the_finite_difference_stiffness_model_on_a_fixed_base() {
    let iso = with_joints(BaseKind::Fixed);
    let k_struts = iso.hexapod.stiffness_matrix(&[2e4; 6], &iso.payload.com_m);
    let h = hessian(|q| joint_energy(&iso, q, &Vector3::zeros()), 6);
    let k = DMatrix::from_fn(6, 6, |r, c| k_struts[(r, c)]) + &h;
    let m = DMatrix::from_fn(6, 6, |r, c| iso.payload.mass_matrix()[(r, c)]);
    let with = frequencies(&k, &m);
    check(&with, &model_frequencies(&iso), "fixed base");
    // The joints stiffen the rocking and torsion modes: the check is not of zero joints.
    let without = frequencies(&DMatrix::from_fn(6, 6, |r, c| k_struts[(r, c)]), &m);
    assert!(
        with.iter().zip(&without).any(|(a, b)| a / b > 1.01),
        "{with:?} vs {without:?}"
    );
    // The static stiffness reports them too.
    let ks = iso.static_stiffness_about_com();
    for r in 0..6 {
        for c in 0..6 {
            assert!((ks[(r, c)] - k[(r, c)]).abs() < 1e-6 * k[(r, r)].abs().max(1.0));
        }
    }
}

#[test]
fn modes_with_flexure_joints_equal_the_finite_difference_stiffness_model_on_a_free_bus() {
    let bus = MassProperties {
        mass_kg: 60.0,
        com_m: Vector3::new(0.01, 0.02, -0.15),
        inertia_kg_m2: Matrix3::new(2.0, 0.1, 0.0, 0.1, 2.5, 0.05, 0.0, 0.05, 3.0),
    };
    let iso = with_joints(BaseKind::Free(bus));
    let h = hessian(|q| joint_energy(&iso, q, &bus.com_m), 12);
    // The struts' part: k_a along the elongation δ = J_p·q_p − J_b·q_b.
    let jp = iso.hexapod.jacobian_at_rest(&iso.payload.com_m);
    let jb = iso.hexapod.base_jacobian_at_rest(&bus.com_m);
    let mut j = DMatrix::zeros(6, 12);
    for r in 0..6 {
        for c in 0..6 {
            j[(r, c)] = jp[(r, c)];
            j[(r, 6 + c)] = -jb[(r, c)];
        }
    }
    let k = j.transpose() * j * 2e4 + &h;
    let mut m = DMatrix::zeros(12, 12);
    for r in 0..6 {
        for c in 0..6 {
            m[(r, c)] = iso.payload.mass_matrix()[(r, c)];
            m[(6 + r, 6 + c)] = bus.mass_matrix()[(r, c)];
        }
    }
    check(&frequencies(&k, &m), &model_frequencies(&iso), "free bus");
}
