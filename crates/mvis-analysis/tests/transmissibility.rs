//! Transmissibility: time-domain stepped sine against the linear FRF for every linear law,
//! the single-strut closed form, the static limit, and the entrance-effect regimes.
#![allow(clippy::unwrap_used, missing_docs)]

use mvis_analysis::transmissibility::*;
use mvis_damper::{DamperParams, LinearDamper};
use mvis_hexapod::*;
use nalgebra::{Matrix3, Vector3};
use num_complex::Complex64;

fn damper() -> DamperParams {
    DamperParams {
        piston_diameter_m: 0.008,
        chamber_length_m: 0.05,
        orifice_diameter_m: 0.0012,
        orifice_length_m: 0.01,
        density_kg_m3: 960.0,
        kinematic_viscosity_cst: 100.0,
        bulk_modulus_pa: 1e9,
    }
}

/// The example design's hexapod and struts under a payload with its own COM and inertia.
fn isolator(law: DamperLaw, com: Vector3<f64>, inertia: Matrix3<f64>) -> Isolator {
    let mut iso = Isolator::cmg_example(law);
    iso.payload.com_m = com;
    iso.payload.inertia_kg_m2 = inertia;
    iso
}

fn generic(law: DamperLaw) -> Isolator {
    isolator(
        law,
        Vector3::new(0.002, -0.001, 0.10),
        Matrix3::new(0.42, 0.008, -0.004, 0.008, 0.45, 0.006, -0.004, 0.006, 0.36),
    )
}

fn spec(kind: Kind, freqs: Vec<f64>, inputs: Vec<usize>, amp: f64, point: Vector3<f64>) -> Spec {
    Spec {
        kind,
        frequencies_hz: freqs,
        inputs,
        outputs: (0..6).collect(),
        sensor_outputs: Vec::new(),
        excitation_amplitude: amp,
        excitation: Default::default(),
        reference_point_m: point,
        settle_tolerance: 1e-5,
        min_steps_per_cycle: 400,
        window_cycles: 2,
        max_windows: 400,
        harmonics: 5,
    }
}

fn db(z: Complex64) -> f64 {
    20.0 * z.norm().log10()
}

/// Compares time domain with linear on the pairs that carry signal (|T| above −60 dB of the
/// column's largest entry), returning the worst (dB, deg) errors.
fn compare(iso: &Isolator, s: &Spec) -> (f64, f64) {
    let lin = linear(iso, s).unwrap();
    let td = stepped_sine(iso, s, || true).unwrap();
    assert_eq!(lin.len(), td.len());
    let mut worst = (0.0f64, 0.0f64);
    for (l, t) in lin.iter().zip(&td) {
        assert_eq!(
            (l.input, l.output, l.frequency_hz),
            (t.input, t.output, t.frequency_hz)
        );
        assert!(t.settled, "{t:?}");
        let col_max = lin
            .iter()
            .filter(|p| p.input == l.input && p.frequency_hz == l.frequency_hz)
            .map(|p| p.value.norm())
            .fold(0.0, f64::max);
        if l.value.norm() < 1e-3 * col_max {
            continue;
        }
        let e_db = (db(t.value) - db(l.value)).abs();
        let e_deg = (t.value / l.value).arg().to_degrees().abs();
        worst = (worst.0.max(e_db), worst.1.max(e_deg));
        assert!(
            e_db < 0.1 && e_deg < 1.0,
            "{:?} {} → {} at {} Hz: {:.4} dB, {:.3}°",
            l.method,
            l.input,
            l.output,
            l.frequency_hz,
            e_db,
            e_deg
        );
    }
    worst
}

fn grid() -> Vec<f64> {
    frequency_grid(1.0, 1000.0, 10, true)
}

#[test]
fn stepped_sine_matches_linear_frf_dashpot() {
    let iso = generic(DamperLaw::Dashpot {
        damping_n_s_per_m: 60.0,
    });
    let w = compare(
        &iso,
        &spec(Kind::Force, grid(), vec![0, 2, 4], 1.0, iso.payload.com_m),
    );
    eprintln!("dashpot force: {w:?}");
}

#[test]
fn stepped_sine_matches_linear_frf_three_parameter() {
    let iso = generic(DamperLaw::ThreeParameter {
        series_stiffness_n_per_m: 1.2e5,
        damping_n_s_per_m: 150.0,
    });
    let w = compare(
        &iso,
        &spec(
            Kind::Force,
            grid(),
            vec![1, 3, 5],
            1.0,
            Vector3::new(0.0, 0.0, 0.15),
        ),
    );
    eprintln!("three_parameter force: {w:?}");
}

#[test]
fn stepped_sine_matches_linear_frf_fluid_linear() {
    let iso = generic(DamperLaw::FluidLinear(damper()));
    let w = compare(
        &iso,
        &spec(Kind::Force, grid(), vec![0, 2, 3], 1.0, iso.payload.com_m),
    );
    eprintln!("fluid_linear force: {w:?}");
}

#[test]
fn stepped_sine_matches_linear_frf_motion() {
    let iso = generic(DamperLaw::ThreeParameter {
        series_stiffness_n_per_m: 1.2e5,
        damping_n_s_per_m: 150.0,
    });
    let w = compare(
        &iso,
        &spec(Kind::Motion, grid(), vec![0, 2, 4], 1e-6, iso.payload.com_m),
    );
    eprintln!("three_parameter motion: {w:?}");
}

#[test]
fn stepped_sine_matches_linear_frf_with_a_spinning_rotor() {
    // Bug pinned: the stepped sine once ignored the rotor momentum that the linear model
    // includes, so the gyroscopically split rocking modes disagreed by a factor of two.
    let mut iso = generic(DamperLaw::ThreeParameter {
        series_stiffness_n_per_m: 1.2e5,
        damping_n_s_per_m: 150.0,
    });
    iso.internal_momentum_n_m_s = Vector3::new(0.0, 0.0, 20.0);
    let w = compare(
        &iso,
        &spec(
            Kind::Force,
            frequency_grid(1.0, 100.0, 8, true),
            vec![3, 4],
            1.0,
            iso.payload.com_m,
        ),
    );
    eprintln!("three_parameter with rotor: {w:?}");
}

/// Flexure joints (issue 16): the time domain takes the joints' shear and moments from the
/// exact geometry, the linear model their energy's Hessian; the stepped sine equals the FRF
/// within 0.1 dB and 1°, for force transmissibility (the joints' reaction on the base) and
/// motion transmissibility (the base's own joint rotation driving the payload).
#[test]
fn stepped_sine_matches_linear_frf_with_flexure_joints() {
    let joints = |mut iso: Isolator| {
        for (i, s) in iso.struts.iter_mut().enumerate() {
            s.joint_bending_stiffness_n_m_per_rad = 60.0 * (1.0 + 0.1 * i as f64);
            s.joint_torsion_stiffness_n_m_per_rad = 40.0;
        }
        iso
    };
    let law = DamperLaw::ThreeParameter {
        series_stiffness_n_per_m: 1.2e5,
        damping_n_s_per_m: 150.0,
    };
    let iso = joints(generic(law));
    // The joints matter here: the rocking modes move.
    let bare = generic(law).linearise().unwrap().modes().unwrap();
    let stiff = iso.linearise().unwrap().modes().unwrap();
    assert!(
        stiff.rigid[0].frequency_hz > 1.02 * bare.rigid[0].frequency_hz,
        "{} vs {}",
        stiff.rigid[0].frequency_hz,
        bare.rigid[0].frequency_hz
    );
    let w = compare(
        &iso,
        &spec(
            Kind::Force,
            vec![3.0, 8.0, 20.0, 60.0],
            vec![0, 3, 5],
            1.0,
            iso.payload.com_m,
        ),
    );
    eprintln!("force with joints: {w:?}");
    let mut moving = iso.clone();
    moving.base = BaseKind::Prescribed;
    let w = compare(
        &moving,
        &spec(
            Kind::Motion,
            vec![3.0, 8.0, 20.0],
            vec![2, 3],
            1e-6,
            Vector3::new(0.05, 0.0, 0.15),
        ),
    );
    eprintln!("motion with joints: {w:?}");
}

/// A flexible wheel inside the payload (`Wheel::example`, spinning at 600 rad/s): the time
/// domain integrates the rotor on its bearings with the payload, so the stepped sine through
/// the whirl and radial modes equals the linear model's FRF within 0.1 dB and 1°.
#[test]
fn stepped_sine_matches_linear_frf_with_a_flexible_wheel() {
    let mut iso = generic(DamperLaw::ThreeParameter {
        series_stiffness_n_per_m: 1.2e5,
        damping_n_s_per_m: 150.0,
    });
    iso.wheel = Some(mvis_hexapod::MountedWheel {
        wheel: mvis_hexapod::Wheel::example(0.03),
        center_m: Vector3::new(0.0, 0.0, 0.12),
        spin_axis: Vector3::z(),
        spin_rate_rad_s: 600.0,
    });
    let w = compare(
        &iso,
        &spec(
            Kind::Force,
            vec![20.0, 48.0, 150.0, 280.0],
            vec![0, 3],
            1.0,
            iso.payload.com_m,
        ),
    );
    eprintln!("three_parameter with a flexible wheel: {w:?}");
}

#[test]
fn single_strut_axis_equals_the_damper_closed_form() {
    // Cubic hexapod, COM at the cube centre, diagonal inertia: z translation is decoupled and
    // sees two struts' worth of dynamic stiffness (Σ s_z² = 2): T_zz = 2H/(m·s² + 2H), with
    // H(s) = k_a + H_damper(s) from the damper crate's closed form.
    let iso = isolator(
        DamperLaw::FluidLinear(damper()),
        Vector3::new(0.0, 0.0, 0.10),
        Matrix3::from_diagonal(&Vector3::new(0.42, 0.45, 0.36)),
    );
    let s = spec(
        Kind::Force,
        frequency_grid(0.5, 2000.0, 40, true),
        vec![2],
        1.0,
        iso.payload.com_m,
    );
    let pts = linear(&iso, &s).unwrap();
    let d = LinearDamper::laminar(&damper());
    for p in pts.iter().filter(|p| p.output == 2) {
        let sj = Complex64::new(0.0, std::f64::consts::TAU * p.frequency_hz);
        let h = 2.0 * (d.transfer(sj) + 2e4);
        let expected = h / (sj * sj * 24.0 + h);
        assert!(
            (p.value / expected - 1.0).norm() < 1e-9,
            "{} Hz: {} vs {}",
            p.frequency_hz,
            p.value,
            expected
        );
    }
}

#[test]
fn force_transmissibility_tends_to_the_rigid_wrench_transfer_at_low_frequency() {
    // T_F(0) = [[I, 0], [P×, I]]: the base carries the wrench, moved to its origin.
    let iso = generic(DamperLaw::FluidLinear(damper()));
    let p = Vector3::new(0.03, -0.02, 0.16);
    let pts = linear(
        &iso,
        &spec(Kind::Force, vec![1e-3], (0..6).collect(), 1.0, p),
    )
    .unwrap();
    let px = mvis_hexapod::geometry::skew(&p);
    for pt in &pts {
        let (o, j) = (pt.output, pt.input);
        let expected = if o == j {
            1.0
        } else if o >= 3 && j < 3 {
            px[(o - 3, j)]
        } else {
            0.0
        };
        assert!(
            (pt.value - expected).norm() < 1e-5,
            "T[{o},{j}] = {} vs {expected}",
            pt.value
        );
    }
    // And the motion transmissibility tends to identity (the payload follows the base).
    let pts = linear(
        &iso,
        &spec(
            Kind::Motion,
            vec![1e-3],
            (0..6).collect(),
            1e-6,
            iso.payload.com_m,
        ),
    )
    .unwrap();
    for pt in &pts {
        let expected = if pt.output == pt.input { 1.0 } else { 0.0 };
        // Off-diagonal: a base rotation moves the COM by θ × c.
        if pt.input >= 3 && pt.output < 3 {
            continue;
        }
        assert!(
            (pt.value - expected).norm() < 1e-5,
            "T_X[{},{}] = {}",
            pt.output,
            pt.input,
            pt.value
        );
    }
}

#[test]
fn entrance_effect_converges_at_small_amplitude_and_departs_at_large() {
    let iso = generic(DamperLaw::FluidEntrance(damper()));
    let f = frequency_grid(2.0, 80.0, 12, true);
    let small = spec(Kind::Force, f.clone(), vec![2], 1e-3, iso.payload.com_m);
    let lin = linear(&iso, &small).unwrap();
    let eq = equivalent_linear(&iso, &small).unwrap();
    let td = stepped_sine(&iso, &small, || true).unwrap();
    for ((l, e), t) in lin
        .iter()
        .zip(&eq)
        .zip(&td)
        .filter(|((l, _), _)| l.output == 2)
    {
        assert!(
            (db(e.value) - db(l.value)).abs() < 1e-3,
            "small amplitude: eq-lin ≈ linear at {} Hz",
            l.frequency_hz
        );
        assert!(
            (db(t.value) - db(e.value)).abs() < 0.05,
            "small amplitude: time domain ≈ eq-lin at {} Hz",
            l.frequency_hz
        );
    }
    // Large amplitude (400 N, centimetre strokes): the entrance effect raises the orifice
    // resistance. Documented direction (DESIGN.md §6): the extra damping cuts the resonance
    // peak and lifts the roll-off. Above 1.5× the resonance both nonlinear methods sit above
    // linear and agree with each other; at the resonance the equivalent-linear peak is lower
    // (the time domain there is strongly non-sinusoidal, THD ≈ 20 %, and not compared).
    let large = spec(Kind::Force, f, vec![2], 400.0, iso.payload.com_m);
    let eq = equivalent_linear(&iso, &large).unwrap();
    let td = stepped_sine(&iso, &large, || true).unwrap();
    let lin = linear(&iso, &large).unwrap();
    let zz = |v: &[Point]| {
        v.iter()
            .filter(|p| p.output == 2)
            .copied()
            .collect::<Vec<_>>()
    };
    let (lin, eq, td) = (zz(&lin), zz(&eq), zz(&td));
    let peak = lin
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.value.norm().total_cmp(&b.1.value.norm()))
        .unwrap()
        .0;
    let f_res = lin[peak].frequency_hz;
    assert!(
        db(eq[peak].value) < db(lin[peak].value) - 0.2,
        "peak cut: eq {} vs lin {}",
        db(eq[peak].value),
        db(lin[peak].value)
    );
    let mut checked = 0;
    for ((l, e), t) in lin.iter().zip(&eq).zip(&td) {
        eprintln!(
            "{:8.3} Hz  lin {:7.3} dB  eq {:7.3} dB  td {:7.3} dB thd {:.4}",
            l.frequency_hz,
            db(l.value),
            db(e.value),
            db(t.value),
            t.thd
        );
        if l.frequency_hz > 1.5 * f_res {
            checked += 1;
            // Lifted by more than the stepped sine's integrator error target (0.02 dB).
            assert!(
                db(e.value) > db(l.value) + 0.02 && db(t.value) > db(l.value) + 0.02,
                "{} Hz: roll-off lifted",
                l.frequency_hz
            );
            assert!(
                (db(t.value) - db(e.value)).abs() < 0.05,
                "{} Hz: td {} vs eq {}",
                l.frequency_hz,
                db(t.value),
                db(e.value)
            );
        }
    }
    assert!(checked >= 5);
}

/// `excitation = "acceleration"`: an amplitude a [m/s²] drives the base with a/ω² at every
/// frequency, so each point equals a displacement-specified point of amplitude a/ω² there
/// (the same arithmetic, bit for bit), while the rows keep the specified a.
#[test]
fn an_acceleration_level_drives_the_base_with_a_over_omega_squared() {
    use mvis_model::transmissibility::Excitation;
    let mut iso = Isolator::cmg_example(DamperLaw::FluidEntrance(DamperParams::DEFAULT_DESIGN));
    iso.base = BaseKind::Prescribed;
    let a = 2.0; // m/s²
    let p = iso.payload.com_m;
    let mut acc = spec(Kind::Motion, vec![3.0, 8.0, 40.0], vec![2], a, p);
    acc.excitation = Excitation::Acceleration;
    let eq = equivalent_linear(&iso, &acc).unwrap();
    for f in [3.0, 8.0, 40.0] {
        let x = a / (std::f64::consts::TAU * f).powi(2);
        let disp = spec(Kind::Motion, vec![f], vec![2], x, p);
        let want = equivalent_linear(&iso, &disp).unwrap();
        for w in &want {
            let got = eq
                .iter()
                .find(|q| q.frequency_hz == f && q.output == w.output)
                .unwrap();
            assert_eq!(got.value, w.value, "{f} Hz, output {}", w.output);
            assert_eq!(got.regime, w.regime);
            assert_eq!(got.excitation_amplitude, a);
        }
    }
    // The nonlinearity sees the level: a 2 m/s² level is 5.6 mm of base motion at 3 Hz and
    // 32 µm at 40 Hz, so the entrance effect is stronger at the low end (measured 4.2×).
    let c_minus_1 = |f: f64| {
        eq.iter()
            .find(|q| q.frequency_hz == f)
            .unwrap()
            .regime
            .unwrap()
            .1
    };
    assert!(
        c_minus_1(3.0) > 2.0 * c_minus_1(40.0),
        "{} vs {}",
        c_minus_1(3.0),
        c_minus_1(40.0)
    );
    // The stepped sine drives the same displacement.
    let mut one = spec(Kind::Motion, vec![8.0], vec![2], a, p);
    one.excitation = Excitation::Acceleration;
    let ss = stepped_sine(&iso, &one, || true).unwrap();
    let x = a / (std::f64::consts::TAU * 8.0).powi(2);
    let ref_ss =
        stepped_sine(&iso, &spec(Kind::Motion, vec![8.0], vec![2], x, p), || true).unwrap();
    for (g, w) in ss.iter().zip(&ref_ss) {
        assert_eq!(g.value, w.value);
        assert_eq!(g.excitation_amplitude, a);
    }
}
