//! The flexible wheel in the linear model (DESIGN.md §12): on a very massive payload its
//! modes are the closed-form whirl and radial frequencies; a stiff wheel is the rigid rotor;
//! and the coupled rotor–payload–hexapod eigenvalues equal an independent two-body
//! eigenproblem written here (housing and rotor as separate bodies joined by bearing springs,
//! the motor's hold on the spin as a stiff torsion spring).

#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::TAU;

use mvis_hexapod::*;
use nalgebra::{DMatrix, Matrix3, Vector3};
use num_complex::Complex64;

fn wheel(damping_ratio: f64) -> Wheel {
    Wheel::example(damping_ratio)
}

fn mounted(w: Wheel, spin_rate_rad_s: f64) -> MountedWheel {
    MountedWheel {
        wheel: w,
        center_m: Vector3::new(0.004, -0.002, 0.12),
        spin_axis: Vector3::new(0.1, 0.2, 1.0),
        spin_rate_rad_s,
    }
}

fn rpm(r: f64) -> f64 {
    r * TAU / 60.0
}

/// Eigenvalues with Im > 0, sorted by |λ|.
fn oscillatory(values: &[Complex64]) -> Vec<Complex64> {
    let mut v: Vec<Complex64> = values.iter().copied().filter(|l| l.im > 0.0).collect();
    v.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    v
}

/// The wheel in a payload 1e7 times the example's (an effectively rigid housing), linearised.
fn on_a_massive_payload(w: Wheel, omega: f64) -> LinearModel {
    let mut iso = Isolator::cmg_example(DamperLaw::Dashpot {
        damping_n_s_per_m: 1e-3,
    });
    iso.payload.mass_kg *= 1e7;
    iso.payload.inertia_kg_m2 *= 1e7;
    iso.wheel = Some(mounted(w, omega));
    iso.linearise().unwrap()
}

#[test]
fn on_a_massive_payload_the_wheel_modes_are_the_closed_form_at_every_speed() {
    let w = wheel(0.0);
    for i in 0..10 {
        let omega = rpm(f64::from(i) * 1200.0);
        let lin = on_a_massive_payload(w, omega);
        let wheel_modes: Vec<f64> = oscillatory(&lin.eigenvalues().unwrap())
            .iter()
            .map(|l| l.norm())
            .filter(|w| *w > TAU * 1.0)
            .collect();
        let (back, fwd) = w.whirl_frequencies_rad_s(omega);
        let lateral = (w.radial_stiffness_n_per_m / w.rotor_mass_kg).sqrt();
        let axial = (w.axial_stiffness_n_per_m.unwrap() / w.rotor_mass_kg).sqrt();
        let mut expected = vec![back, fwd, lateral, lateral, axial];
        expected.sort_by(f64::total_cmp);
        assert_eq!(wheel_modes.len(), 5, "{omega}: {wheel_modes:?}");
        for (got, want) in wheel_modes.iter().zip(&expected) {
            assert!(
                (got - want).abs() / want < 1e-4,
                "{} rpm: {got} vs {want} rad/s",
                f64::from(i) * 1200.0
            );
        }
    }
}

#[test]
fn a_stiff_wheel_is_the_rigid_rotor() {
    let omega = rpm(6000.0);
    let stiff = Wheel {
        radial_stiffness_n_per_m: 3.0 * (TAU * 5e4f64).powi(2),
        rocking_stiffness_n_m_per_rad: 0.012 * (TAU * 5e4f64).powi(2),
        axial_stiffness_n_per_m: Some(3.0 * (TAU * 5e4f64).powi(2)),
        ..wheel(0.02)
    };
    let base = Isolator::cmg_example(DamperLaw::Dashpot {
        damping_n_s_per_m: 50.0,
    });
    let flexible = Isolator {
        wheel: Some(mounted(stiff, omega)),
        ..base.clone()
    };
    let rigid = Isolator {
        internal_momentum_n_m_s: mounted(stiff, omega).momentum_n_m_s(),
        ..base
    };
    let a = oscillatory(&flexible.linearise().unwrap().eigenvalues().unwrap());
    let b = oscillatory(&rigid.linearise().unwrap().eigenvalues().unwrap());
    assert_eq!(b.len(), 6);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).norm() / y.norm() < 1e-6, "{x} vs {y}");
    }
    // The rest are the bearing modes, far above.
    assert!(a[6..].iter().all(|l| l.norm() > TAU * 1e4), "{:?}", &a[6..]);
    // The eigenvalues cannot tell the gyroscopic term's sign (G and −G give the same
    // spectrum): the forced response does. The force transmissibility at the rotor centre
    // equals the rigid rotor's (h = 12.6 N·m·s moves it by tens of percent near the modes).
    let (lf, lr) = (flexible.linearise().unwrap(), rigid.linearise().unwrap());
    let point = mounted(stiff, omega).center_m;
    for f_hz in [3.0, 7.0, 20.0, 100.0] {
        let y = lr.force_transmissibility(TAU * f_hz, &point).unwrap();
        let scale = y.iter().map(|v| v.norm()).fold(0.0, f64::max);
        // Both a wrench on the housing and one on the rotor (the imbalances': through the
        // stiff bearings) reach the base as on the rigid rotor.
        for x in [
            lf.force_transmissibility(TAU * f_hz, &point).unwrap(),
            lf.rotor_force_transmissibility(TAU * f_hz, &point).unwrap(),
        ] {
            let diff = (&x - &y).iter().map(|v| v.norm()).fold(0.0, f64::max);
            assert!(diff / scale < 1e-5, "{f_hz} Hz: {diff:e} of {scale:e}");
        }
    }
}

/// S(d) = |d|²·I − d·dᵀ (the parallel-axis term).
fn shift(d: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * d.norm_squared() - d * d.transpose()
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Housing and rotor as two free bodies in absolute coordinates (each: its centre's
/// displacement, its small rotation), struts on the housing, the bearings as springs on the
/// relative motion at the rotor centre, the motor's hold on the spin as a torsion spring of
/// 1e12 N·m/rad, the rotor's momentum on its own rotation: M·q̈ + (C − G)·q̇ + K·q = Q.
struct TwoBody {
    m: DMatrix<f64>,
    c: DMatrix<f64>,
    g: DMatrix<f64>,
    k: DMatrix<f64>,
    /// The strut Jacobian at the housing COM (6×6, on q[0..6]).
    j: nalgebra::Matrix6<f64>,
}

fn two_body(iso: &Isolator, strut_c: f64) -> TwoBody {
    let w = iso.wheel.unwrap();
    let r = &w.wheel;
    let s = w.spin_axis.normalize();
    let ss = s * s.transpose();
    let perp = Matrix3::identity() - ss;
    let (m_p, c_p, i_p) = (
        iso.payload.mass_kg,
        iso.payload.com_m,
        iso.payload.inertia_kg_m2,
    );
    let c_r = w.center_m;
    let m_h = m_p - r.rotor_mass_kg;
    let c_h = (c_p * m_p - c_r * r.rotor_mass_kg) / m_h;
    let i_r = perp * r.transverse_inertia_kg_m2 + ss * r.spin_inertia_kg_m2;
    let i_h = i_p - shift(&(c_h - c_p)) * m_h - i_r - shift(&(c_r - c_p)) * r.rotor_mass_kg;
    let n = 12;
    let mut m = DMatrix::zeros(n, n);
    m.view_mut((0, 0), (3, 3))
        .copy_from(&(Matrix3::identity() * m_h));
    m.view_mut((3, 3), (3, 3)).copy_from(&i_h);
    m.view_mut((6, 6), (3, 3))
        .copy_from(&(Matrix3::identity() * r.rotor_mass_kg));
    m.view_mut((9, 9), (3, 3)).copy_from(&i_r);
    // Struts on the housing about its COM.
    let j = iso.hexapod.jacobian_at_rest(&c_h);
    let ka: f64 = iso.struts[0].parallel_stiffness_n_per_m;
    let mut k = DMatrix::zeros(n, n);
    let mut c = DMatrix::zeros(n, n);
    let jtj = j.transpose() * j;
    k.view_mut((0, 0), (6, 6)).copy_from(&(jtj * ka));
    c.view_mut((0, 0), (6, 6)).copy_from(&(jtj * strut_c));
    // Relative motion at the rotor centre: Δ = B·q, B = [−I, [c_r − c_h]×, I, 0; 0, −I, 0, I].
    let mut b = DMatrix::zeros(6, n);
    b.view_mut((0, 0), (3, 3))
        .copy_from(&(-Matrix3::identity()));
    b.view_mut((0, 3), (3, 3)).copy_from(&skew(&(c_r - c_h)));
    b.view_mut((0, 6), (3, 3)).copy_from(&Matrix3::identity());
    b.view_mut((3, 3), (3, 3))
        .copy_from(&(-Matrix3::identity()));
    b.view_mut((3, 9), (3, 3)).copy_from(&Matrix3::identity());
    let kz = r.axial_stiffness_n_per_m.unwrap();
    let damp = |k: f64, m: f64| 2.0 * r.damping_ratio * (k * m).sqrt();
    let mut kb = DMatrix::zeros(6, 6);
    kb.view_mut((0, 0), (3, 3))
        .copy_from(&(perp * r.radial_stiffness_n_per_m + ss * kz));
    kb.view_mut((3, 3), (3, 3))
        .copy_from(&(perp * r.rocking_stiffness_n_m_per_rad + ss * 1e12));
    let mut cb = DMatrix::zeros(6, 6);
    cb.view_mut((0, 0), (3, 3)).copy_from(
        &(perp * damp(r.radial_stiffness_n_per_m, r.rotor_mass_kg)
            + ss * damp(kz, r.rotor_mass_kg)),
    );
    cb.view_mut((3, 3), (3, 3))
        .copy_from(&(perp * damp(r.rocking_stiffness_n_m_per_rad, r.transverse_inertia_kg_m2)));
    k += b.transpose() * kb * &b;
    c += b.transpose() * cb * &b;
    // The rotor's momentum: torque h × ω_r on its rotation.
    let mut g = DMatrix::zeros(n, n);
    g.view_mut((9, 9), (3, 3))
        .copy_from(&skew(&(s * r.spin_inertia_kg_m2 * w.spin_rate_rad_s)));
    TwoBody { m, c, g, k, j }
}

fn two_body_eigenvalues(iso: &Isolator, strut_c: f64) -> Vec<Complex64> {
    let TwoBody { m, c, g, k, .. } = two_body(iso, strut_c);
    let n = m.nrows();
    let m_inv = m.try_inverse().unwrap();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    a.view_mut((0, n), (n, n)).fill_with_identity();
    a.view_mut((n, 0), (n, n)).copy_from(&(-(&m_inv * k)));
    a.view_mut((n, n), (n, n)).copy_from(&(-(&m_inv * (c - g))));
    mvis_hexapod::eigen::eigenvalues(&a).unwrap().values
}

#[test]
fn coupled_modes_equal_an_independent_two_body_eigenproblem() {
    for speed_rpm in [0.0, 3000.0, -6000.0, 12000.0] {
        let strut_c = 40.0;
        let mut iso = Isolator::cmg_example(DamperLaw::Dashpot {
            damping_n_s_per_m: strut_c,
        });
        // The rotor centre well off the payload COM, so that every coupling term counts.
        iso.wheel = Some(MountedWheel {
            center_m: Vector3::new(0.05, -0.03, 0.16),
            ..mounted(wheel(0.02), rpm(speed_rpm))
        });
        let ours = oscillatory(&iso.linearise().unwrap().eigenvalues().unwrap());
        // The independent model's torsion-penalty mode is far above everything else.
        let theirs: Vec<Complex64> = oscillatory(&two_body_eigenvalues(&iso, strut_c))
            .into_iter()
            .filter(|l| l.norm() < 1e5)
            .collect();
        assert_eq!(ours.len(), 11, "{speed_rpm}: {ours:?}");
        assert_eq!(theirs.len(), 11, "{speed_rpm}: {theirs:?}");
        for x in &ours {
            let nearest = theirs
                .iter()
                .map(|y| (x - y).norm() / x.norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 1e-7,
                "{speed_rpm} rpm: {x} has no match ({nearest:e})"
            );
        }
    }
}

/// The imbalances act on the rotor (issue 15): the base reaction to a wrench on the rotor of
/// a flexible wheel, through the bearings, equals the independent two-body model's forced
/// response, D(ω)·q = Q with D = −ω²M + jω(C − G) + K and the base wrench J_b0ᵀ·(k_a + jωc)·J·q,
/// to 1e-7 (rotor centre 6 cm off the COM, near and between the rotor's modes).
#[test]
fn a_wrench_on_the_rotor_reaches_the_base_as_the_two_body_model_says() {
    let strut_c = 40.0;
    let mut iso = Isolator::cmg_example(DamperLaw::Dashpot {
        damping_n_s_per_m: strut_c,
    });
    let centre = Vector3::new(0.05, -0.03, 0.16);
    iso.wheel = Some(MountedWheel {
        center_m: centre,
        ..mounted(wheel(0.02), rpm(4000.0))
    });
    let lin = iso.linearise().unwrap();
    let tb = two_body(&iso, strut_c);
    let ka = iso.struts[0].parallel_stiffness_n_per_m;
    let jb0 = iso.hexapod.base_jacobian_at_rest(&Vector3::zeros());
    for f_hz in [4.0, 60.0, 100.0, 180.0, 300.0, 410.0] {
        let w = TAU * f_hz;
        let ours = lin.rotor_force_transmissibility(w, &centre).unwrap();
        let cz = |v: f64| Complex64::new(v, 0.0);
        let d = tb.m.map(|v| cz(-w * w * v))
            + (&tb.c - &tb.g).map(|v| Complex64::new(0.0, w * v))
            + tb.k.map(cz);
        let mut q = DMatrix::zeros(12, 6);
        for i in 0..6 {
            q[(6 + i, i)] = cz(1.0); // F on the rotor centre, T on the rotor
        }
        let x = d.lu().solve(&q).unwrap();
        let strut = Complex64::new(ka, w * strut_c);
        let theirs = jb0.transpose().map(cz) * (tb.j.map(cz) * x.view((0, 0), (6, 6)) * strut);
        let scale = theirs.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let diff = (&ours - &theirs)
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        assert!(diff / scale < 1e-7, "{f_hz} Hz: {diff:e} of {scale:e}");
    }
}

#[test]
fn a_rotor_heavier_than_its_payload_is_refused() {
    let mut iso = Isolator::cmg_example(DamperLaw::Dashpot {
        damping_n_s_per_m: 50.0,
    });
    iso.wheel = Some(mounted(
        Wheel {
            rotor_mass_kg: 30.0,
            ..wheel(0.02)
        },
        0.0,
    ));
    match iso.linearise() {
        Err(HexapodError::InvalidWheel { field, .. }) => assert_eq!(field, "rotor_mass_kg"),
        other => panic!("{other:?}"),
    }
}

/// The whirl of the coupled modes: on a massive payload the rocking pair splits into a
/// backward (lower) and a forward (higher) whirl in either spin sense, the radial and axial
/// modes have none, and nothing whirls at rest.
#[test]
fn coupled_wheel_modes_are_tagged_with_their_whirl() {
    for speed_rpm in [0.0, 6000.0, -6000.0] {
        let omega = rpm(speed_rpm);
        let w = wheel(0.01);
        let lin = on_a_massive_payload(w, omega);
        let modes: Vec<(f64, Whirl)> = oscillatory(&lin.eigenvalues().unwrap())
            .into_iter()
            .filter(|l| l.norm() > TAU)
            .map(|l| (l.norm(), lin.whirl(&lin.eigenvector(l))))
            .collect();
        let (back, fwd) = w.whirl_frequencies_rad_s(omega);
        let near = |target: f64| {
            modes
                .iter()
                .find(|(f, _)| (f - target).abs() / target < 1e-3)
                .unwrap()
                .1
        };
        if speed_rpm == 0.0 {
            assert!(modes.iter().all(|(_, w)| *w == Whirl::None), "{modes:?}");
        } else {
            assert_eq!(near(back), Whirl::Backward, "{speed_rpm}: {modes:?}");
            assert_eq!(near(fwd), Whirl::Forward, "{speed_rpm}: {modes:?}");
            let lateral = (w.radial_stiffness_n_per_m / w.rotor_mass_kg).sqrt();
            assert_eq!(near(lateral), Whirl::None, "{speed_rpm}: {modes:?}");
        }
    }
}
