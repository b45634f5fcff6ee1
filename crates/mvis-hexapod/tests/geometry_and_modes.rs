//! Geometry against finite differences, the cubic decoupling property, and the linear model's
//! modes against an independent generalised eigenproblem.
#![allow(clippy::unwrap_used, missing_docs)]

use mvis_hexapod::*;
use nalgebra::{Isometry3, Matrix3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};

fn cubic() -> CubicGeometry {
    CubicGeometry {
        cube_edge_m: 0.25,
        cube_center_height_m: 0.10,
        base_plane_z_m: 0.02,
        top_plane_z_m: 0.17,
    }
}

fn general() -> Hexapod {
    GeneralGeometry {
        base_radius_m: 0.2,
        top_radius_m: 0.15,
        base_half_spacing_deg: 12.0,
        top_half_spacing_deg: 22.0,
        base_z_m: 0.0,
        height_m: 0.15,
    }
    .build()
    .unwrap()
}

fn off_diagonal_ratio(k: &Matrix6<f64>) -> f64 {
    let mut off: f64 = 0.0;
    for r in 0..6 {
        for c in 0..6 {
            if r != c {
                off = off.max(k[(r, c)].abs() / (k[(r, r)] * k[(c, c)]).sqrt());
            }
        }
    }
    off
}

#[test]
fn cubic_stiffness_is_diagonal_about_the_cube_centre() {
    let h = cubic().build().unwrap();
    let centre = Vector3::new(0.0, 0.0, 0.10);
    let k = h.stiffness_matrix(&[1e4; 6], &centre);
    assert!(off_diagonal_ratio(&k) < 1e-12, "{k}");
    // Struts are mutually orthogonal in pairs, so translation stiffness is 2k on every axis.
    for i in 0..3 {
        assert!((k[(i, i)] / 2e4 - 1.0).abs() < 1e-12);
    }
    // Not diagonal about another point, nor for the general geometry: the test can fail.
    assert!(
        off_diagonal_ratio(&h.stiffness_matrix(&[1e4; 6], &Vector3::new(0.0, 0.0, 0.15))) > 1e-2
    );
    assert!(
        off_diagonal_ratio(&general().stiffness_matrix(&[1e4; 6], &Vector3::new(0.0, 0.0, 0.2)))
            > 1e-2
    );
    // Unit struts along cube edges: s_i·s_j ∈ {0, ±1}.
    let s: Vec<Vector3<f64>> = (0..6)
        .map(|i| (h.payload_anchors_m[i] - h.base_anchors_m[i]).normalize())
        .collect();
    for i in 0..6 {
        for j in 0..6 {
            let d = s[i].dot(&s[j]).abs();
            assert!(d < 1e-12 || (d - 1.0).abs() < 1e-12, "s{i}·s{j} = {d}");
        }
    }
}

#[test]
fn jacobian_matches_finite_differences_of_exact_strut_lengths() {
    for h in [cubic().build().unwrap(), general()] {
        let about = Vector3::new(0.01, -0.02, 0.12);
        let j = h.jacobian_at_rest(&about);
        let l0 = h.rest_lengths_m();
        let eps = 1e-7;
        for dof in 0..6 {
            let mut q = Vector6::zeros();
            q[dof] = eps;
            // Small motion about O: rotate about O, then translate O.
            let rot = UnitQuaternion::from_scaled_axis(Vector3::new(q[3], q[4], q[5]));
            let t = Vector3::new(q[0], q[1], q[2]) + about - rot * about;
            let pose = Isometry3::from_parts(Translation3::from(t), rot);
            let struts = h.struts(&pose);
            for i in 0..6 {
                let fd = (struts[i].length_m - l0[i]) / eps;
                assert!(
                    (fd - j[(i, dof)]).abs() < 1e-6,
                    "strut {i} dof {dof}: {fd} vs {}",
                    j[(i, dof)]
                );
            }
        }
    }
}

#[test]
fn undamped_modes_equal_generalised_eigenvalues_of_k_and_m() {
    // Dashpot law with c = 0: the linear model's eigenvalues are ±jω with K·φ = ω²·M·φ.
    let inertia = Matrix3::new(0.40, 0.02, -0.01, 0.02, 0.55, 0.015, -0.01, 0.015, 0.30);
    let payload = MassProperties {
        mass_kg: 20.0,
        com_m: Vector3::new(0.01, -0.005, 0.22),
        inertia_kg_m2: inertia,
    };
    let ks = [1.4e4, 2.0e4, 2.9e4, 1.7e4, 2.4e4, 3.3e4];
    let struts = std::array::from_fn(|i| StrutSpec {
        joint_bending_stiffness_n_m_per_rad: 0.0,
        joint_torsion_stiffness_n_m_per_rad: 0.0,
        parallel_stiffness_n_per_m: ks[i],
        law: DamperLaw::Dashpot {
            damping_n_s_per_m: 0.0,
        },
    });
    let iso = Isolator {
        payload,
        hexapod: general(),
        struts,
        base: BaseKind::Fixed,
        internal_momentum_n_m_s: Vector3::zeros(),
        wheel: None,
    };
    let modes = iso.linearise().unwrap().modes().unwrap();
    // Independent: symmetric eigenproblem L⁻¹·K·L⁻ᵀ with M = L·Lᵀ (Cholesky).
    let k = iso.hexapod.stiffness_matrix(&ks, &payload.com_m);
    let l = payload.mass_matrix().cholesky().unwrap().l();
    let li = l.try_inverse().unwrap();
    let mut w2: Vec<f64> = (li * k * li.transpose())
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .collect();
    w2.sort_by(f64::total_cmp);
    assert_eq!(modes.rigid.len(), 6);
    for (m, w2) in modes.rigid.iter().zip(w2) {
        let f = w2.sqrt() / std::f64::consts::TAU;
        assert!(
            (m.frequency_hz / f - 1.0).abs() < 1e-9,
            "{} vs {f}",
            m.frequency_hz
        );
        assert!(m.damping_ratio.abs() < 1e-9);
    }
}

#[test]
fn free_base_adds_six_rigid_modes_and_conserves_momentum_structure() {
    let payload = MassProperties {
        mass_kg: 20.0,
        com_m: Vector3::new(0.0, 0.0, 0.2),
        inertia_kg_m2: Matrix3::from_diagonal(&Vector3::new(0.4, 0.5, 0.3)),
    };
    let bus = MassProperties {
        mass_kg: 600.0,
        com_m: Vector3::new(0.0, 0.0, -0.6),
        inertia_kg_m2: Matrix3::from_diagonal(&Vector3::new(180.0, 210.0, 150.0)),
    };
    let strut = StrutSpec {
        joint_bending_stiffness_n_m_per_rad: 0.0,
        joint_torsion_stiffness_n_m_per_rad: 0.0,
        parallel_stiffness_n_per_m: 2e4,
        law: DamperLaw::Dashpot {
            damping_n_s_per_m: 0.0,
        },
    };
    let fixed = Isolator {
        payload,
        hexapod: general(),
        struts: [strut; 6],
        base: BaseKind::Fixed,
        internal_momentum_n_m_s: Vector3::zeros(),
        wheel: None,
    };
    let free = Isolator {
        base: BaseKind::Free(bus),
        ..fixed.clone()
    };
    let mf = fixed.linearise().unwrap().modes().unwrap();
    let mb = free.linearise().unwrap().modes().unwrap();
    assert_eq!(mb.rigid.len(), 12);
    // Six zero-frequency (free-floating) modes; the elastic ones rise slightly (reduced mass).
    let zero = mb.rigid.iter().filter(|m| m.frequency_hz < 1e-3).count();
    assert_eq!(
        zero,
        6,
        "{:?}",
        mb.rigid.iter().map(|m| m.frequency_hz).collect::<Vec<_>>()
    );
    let elastic: Vec<f64> = mb
        .rigid
        .iter()
        .map(|m| m.frequency_hz)
        .filter(|f| *f > 1e-3)
        .collect();
    for (a, b) in elastic.iter().zip(mf.rigid.iter().map(|m| m.frequency_hz)) {
        assert!(*a >= b * (1.0 - 1e-9) && *a < b * 1.05, "{a} vs {b}");
    }
}

#[test]
fn singular_and_degenerate_geometries_are_rejected() {
    let b = [Vector3::new(0.1, 0.0, 0.0); 6];
    let p = [Vector3::new(0.1, 0.0, 0.1); 6];
    let e = Hexapod::new(b, p).unwrap_err().to_string();
    assert!(e.contains("singular"), "{e}");
    let e = Hexapod::new(b, b).unwrap_err().to_string();
    assert!(e.contains("strut 0 has length 0"), "{e}");
    let e = CubicGeometry {
        top_plane_z_m: 0.0,
        ..cubic()
    }
    .build()
    .unwrap_err()
    .to_string();
    assert!(e.contains("top_plane_z_m"), "{e}");
}

/// Pins a bug: the three equal translation modes of a cubic hexapod (COM at the cube centre)
/// were printed with one and the same shape, because inverse iteration from one start vector
/// returns the same vector for every copy of a repeated eigenvalue. The shapes of a repeated
/// mode must span its eigenspace, and each must still satisfy K·φ = ω²·M·φ.
#[test]
fn repeated_modes_of_a_cubic_hexapod_get_independent_shapes() {
    let hexapod = cubic().build().unwrap();
    let payload = MassProperties {
        mass_kg: 24.0,
        com_m: Vector3::new(0.0, 0.0, 0.10), // the cube centre
        inertia_kg_m2: Matrix3::from_diagonal(&Vector3::new(0.5, 0.5, 0.3)),
    };
    let k_a = 2.0e4;
    let iso = Isolator {
        payload,
        hexapod,
        struts: std::array::from_fn(|_| StrutSpec {
            joint_bending_stiffness_n_m_per_rad: 0.0,
            joint_torsion_stiffness_n_m_per_rad: 0.0,
            parallel_stiffness_n_per_m: k_a,
            law: DamperLaw::Dashpot {
                damping_n_s_per_m: 0.0,
            },
        }),
        base: BaseKind::Fixed,
        internal_momentum_n_m_s: Vector3::zeros(),
        wheel: None,
    };
    let modes = iso.linearise().unwrap().modes().unwrap();
    // Cubic, COM at the centre, equal struts: translation stiffness 2·k_a on every axis.
    let f_t = (2.0 * k_a / 24.0).sqrt() / std::f64::consts::TAU;
    let repeated: Vec<&Mode> = modes
        .rigid
        .iter()
        .filter(|m| (m.frequency_hz / f_t - 1.0).abs() < 1e-9)
        .collect();
    assert_eq!(repeated.len(), 3, "{:?}", modes.rigid);
    let shapes = nalgebra::DMatrix::from_fn(6, 3, |r, c| repeated[c].shape[r]);
    let sv = shapes.clone().svd(false, false).singular_values;
    assert!(
        sv.min() > 1e-3 * sv.max(),
        "shapes not independent: singular values {sv}"
    );
    let k = iso.hexapod.stiffness_matrix(&[k_a; 6], &payload.com_m);
    let m = payload.mass_matrix();
    let w2 = (std::f64::consts::TAU * f_t).powi(2);
    for c in 0..3 {
        let phi = Vector6::from_iterator(shapes.column(c).iter().copied());
        let r = (k * phi - m * phi * w2).norm() / (k * phi).norm();
        assert!(r < 1e-6, "shape {c} residual {r:e}");
    }
}
