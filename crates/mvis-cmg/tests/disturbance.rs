//! The disturbance model against its definitions: amplitudes and rotation of the imbalance
//! terms, the spectrum (an independent FFT) against the expected lines, gimbal kinematics,
//! run-up, broadband power, and seeded determinism.
#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::TAU;

use mvis_cmg::*;
use nalgebra::Vector3;
use rustfft::{FftPlanner, num_complex::Complex};

fn wheel() -> CmgSpec {
    CmgSpec::hr16_100(Vector3::new(0.0, 0.0, 0.1))
}

fn example_harmonics() -> Vec<Harmonic> {
    // The crate folder at run time, not compile time: the build cache is shared between
    // clones, and a test binary built in another (since deleted) clone may be reused.
    let crate_dir = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
        || env!("CARGO_MANIFEST_DIR").into(),
        std::path::PathBuf::from,
    );
    let text = std::fs::read_to_string(crate_dir.join("../../models/wheel_harmonics_example.csv"))
        .unwrap();
    parse_harmonics_csv(&text).unwrap()
}

#[test]
fn hr16_preset_gives_1p90_n_and_0p61_n_m_at_6000_rpm() {
    let m = wheel().build().unwrap();
    let w = 6000.0 * TAU / 60.0;
    for k in 0..50 {
        let s = m.evaluate(k as f64 * 1.3e-4);
        assert!((s.force_n.norm() / (4.8e-6 * w * w) - 1.0).abs() < 1e-12);
        assert!((s.torque_n_m.norm() / (1.54e-6 * w * w) - 1.0).abs() < 1e-12);
        // DESIGN.md quotes 1.90 N and 0.61 N·m: 1.895 N and 0.608 N·m rounded, within 0.5 %.
        assert!(
            (s.force_n.norm() / 1.90 - 1.0).abs() < 5e-3,
            "{}",
            s.force_n.norm()
        );
        assert!(
            (s.torque_n_m.norm() / 0.61 - 1.0).abs() < 5e-3,
            "{}",
            s.torque_n_m.norm()
        );
        // Radial: perpendicular to the spin axis.
        assert!(s.force_n.dot(&s.spin_axis).abs() < 1e-12);
    }
    assert!(
        (m.spec.spin_inertia_kg_m2 * w - 100.0).abs() < 1e-9,
        "100 N·m·s"
    );
}

#[test]
fn static_imbalance_rotates_with_the_rotor() {
    let m = wheel().build().unwrap();
    let (a, b) = (m.evaluate(1e-3), m.evaluate(1e-3 + 1e-5));
    // Positive rotation about the spin axis, by Ω·dt.
    let turn =
        a.force_n.cross(&b.force_n).dot(&a.spin_axis) / (a.force_n.norm() * b.force_n.norm());
    let expected = (6000.0 * TAU / 60.0 * 1e-5_f64).sin();
    assert!((turn / expected - 1.0).abs() < 1e-9, "{turn} vs {expected}");
}

/// One-sided amplitude spectrum of `x` (flat-top window, amplitude-corrected), bin width
/// 1/(n·dt).
fn amplitude_spectrum(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let (a0, a1, a2, a3, a4) = (
        0.21557895,
        0.41663158,
        0.277263158,
        0.083578947,
        0.006947368,
    );
    let w: Vec<f64> = (0..n)
        .map(|k| {
            let t = TAU * k as f64 / n as f64;
            a0 - a1 * t.cos() + a2 * (2.0 * t).cos() - a3 * (3.0 * t).cos() + a4 * (4.0 * t).cos()
        })
        .collect();
    let gain: f64 = w.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .zip(&w)
        .map(|(v, w)| Complex::new(v * w, 0.0))
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    buf[..n / 2]
        .iter()
        .map(|c| 2.0 * c.norm() / (n as f64 * gain))
        .collect()
}

#[test]
fn spectrum_lines_at_h_times_fs_within_one_bin_and_0p5_percent() {
    let mut spec = wheel();
    spec.harmonics = example_harmonics();
    let m = spec.build().unwrap();
    let dt = 1e-4;
    let n = 20_000; // 2 s → 0.5 Hz bins
    let samples: Vec<DisturbanceSample> = (0..n).map(|k| m.evaluate(k as f64 * dt)).collect();
    let fx = amplitude_spectrum(&samples.iter().map(|s| s.force_n.x).collect::<Vec<_>>());
    let fz = amplitude_spectrum(&samples.iter().map(|s| s.force_n.z).collect::<Vec<_>>());
    let tx = amplitude_spectrum(&samples.iter().map(|s| s.torque_n_m.x).collect::<Vec<_>>());
    let df = 1.0 / (n as f64 * dt);
    let lines = m.lines_at(6000.0 * TAU / 60.0);
    assert_eq!(lines.len(), 14);
    for line in &lines {
        let spectrum = match line.kind {
            HarmonicKind::RadialForce => &fx,
            HarmonicKind::AxialForce => &fz,
            HarmonicKind::RadialTorque => &tx,
        };
        let k0 = (line.frequency_hz / df).round() as usize;
        let (k, peak) = (k0 - 1..=k0 + 1)
            .map(|k| (k, spectrum[k]))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        assert!(
            (k as f64 * df - line.frequency_hz).abs() <= df,
            "{line:?}: peak at {} Hz",
            k as f64 * df
        );
        // A rotating radial vector puts its full amplitude on each in-plane axis.
        assert!(
            (peak / line.amplitude - 1.0).abs() < 5e-3,
            "{line:?}: {peak}"
        );
    }
}

#[test]
fn gimbal_rotation_carries_the_rotor_plane_and_gives_omega_g_cross_h() {
    let mut spec = CmgSpec::cmg_example(Vector3::zeros());
    spec.gimbal_rate = GimbalRate::Constant(0.4);
    let m = spec.build().unwrap();
    for t in [0.0_f64, 0.7, 2.5, 3.9269908] {
        let s = m.evaluate(t);
        let theta: f64 = 0.4 * t;
        // Spin axis z turned about x by θ: (0, −sin θ, cos θ).
        let a = Vector3::new(0.0, -theta.sin(), theta.cos());
        assert!((s.spin_axis - a).norm() < 1e-12, "t = {t}");
        assert!(
            s.force_n.dot(&a).abs() < 1e-12 * s.force_n.norm(),
            "force stays in the rotor plane"
        );
        // ḣ_rel = ω_g × h (constant spin), |ω_g × h| = ω_g·J_s·Ω.
        let wg: Vector3<f64> = Vector3::x() * 0.4;
        assert!((s.momentum_rate_n_m - wg.cross(&s.momentum_n_m_s)).norm() < 1e-12);
        assert!(
            (s.momentum_rate_n_m.norm() - 0.4 * 20.0).abs() < 1e-9,
            "output torque 0.4 rad/s × 20 N·m·s"
        );
    }
    // A rate profile integrates exactly: 0 → 1 rad/s over 2 s gives 1 rad.
    let mut spec = CmgSpec::cmg_example(Vector3::zeros());
    spec.gimbal_rate = GimbalRate::Profile(vec![(0.0, 0.0), (2.0, 1.0)]);
    let s = spec.build().unwrap().evaluate(2.0);
    assert!((s.gimbal_angle_rad - 1.0).abs() < 1e-12 && (s.gimbal_rate_rad_s - 1.0).abs() < 1e-12);
}

#[test]
fn run_up_is_continuous_and_linear_in_speed() {
    let mut spec = wheel();
    spec.spin = SpinProfile::Ramp {
        from_rpm: 1000.0,
        to_rpm: 6000.0,
        start_s: 0.5,
        duration_s: 4.0,
    };
    let m = spec.build().unwrap();
    let rpm = |t: f64| m.evaluate(t).spin_rate_rad_s * 60.0 / TAU;
    assert!(
        (rpm(0.2) - 1000.0).abs() < 1e-9
            && (rpm(2.5) - 3500.0).abs() < 1e-9
            && (rpm(9.0) - 6000.0).abs() < 1e-9
    );
    // φ is the integral of Ω: check by the trapezoid rule.
    let (mut phi, dt) = (0.0, 1e-4);
    for k in 0..60_000 {
        let t = k as f64 * dt;
        phi += 0.5 * dt * (m.evaluate(t).spin_rate_rad_s + m.evaluate(t + dt).spin_rate_rad_s);
    }
    assert!((phi - m.evaluate(6.0).spin_angle_rad).abs() < 1e-6, "{phi}");
}

#[test]
fn broadband_power_matches_psd_times_band() {
    let mut spec = wheel();
    spec.static_imbalance_kg_m = 0.0;
    spec.dynamic_imbalance_kg_m2 = 0.0;
    spec.broadband = Some(Broadband {
        force_psd_n2_per_hz: 1e-6,
        torque_psd_n2m2_per_hz: 4e-8,
        band_hz: (10.0, 500.0),
        lines: 64,
    });
    let m = spec.build().unwrap();
    // Lines at 7.65625 Hz spacing, offset by half a spacing from 10 Hz: a 16/7.65625 s window
    // is not needed; average over 40 s so cross terms vanish to < 1 %.
    let (dt, n) = (2e-4, 200_000);
    let (mut fx2, mut tz2) = (0.0, 0.0);
    for k in 0..n {
        let s = m.evaluate(k as f64 * dt);
        fx2 += s.force_n.x.powi(2);
        tz2 += s.torque_n_m.z.powi(2);
    }
    let (fx2, tz2) = (fx2 / n as f64, tz2 / n as f64);
    assert!(
        (fx2 / (1e-6 * 490.0) - 1.0).abs() < 0.01,
        "force variance {fx2}"
    );
    assert!(
        (tz2 / (4e-8 * 490.0) - 1.0).abs() < 0.01,
        "torque variance {tz2}"
    );
}

#[test]
fn same_seed_same_bits_other_seed_other_phases_only() {
    let mut spec = wheel();
    spec.harmonics = example_harmonics();
    let a = spec.build().unwrap();
    let b = spec.build().unwrap();
    spec.seed = 2;
    let c = spec.build().unwrap();
    let mut differs = false;
    for k in 0..1000 {
        let t = k as f64 * 3.7e-4;
        let (sa, sb, sc) = (a.evaluate(t), b.evaluate(t), c.evaluate(t));
        assert_eq!(sa.force_n.x.to_bits(), sb.force_n.x.to_bits());
        assert_eq!(sa.torque_n_m.z.to_bits(), sb.torque_n_m.z.to_bits());
        differs |= (sa.force_n - sc.force_n).norm() > 1e-6;
    }
    assert!(differs, "another seed changes the time history");
    assert_ne!(a.phases, c.phases);
    let fa = |v: Vec<mvis_cmg::Line>| -> Vec<(u64, u64, &'static str)> {
        v.iter()
            .map(|l| {
                (
                    l.frequency_hz.to_bits(),
                    l.amplitude.to_bits(),
                    l.kind.as_str(),
                )
            })
            .collect()
    };
    assert_eq!(
        fa(a.lines_at(600.0)),
        fa(c.lines_at(600.0)),
        "but not the lines (frequencies, amplitudes)"
    );
    // Fixed phases, on every platform: SplitMix64 of seed 1.
    assert_eq!(
        mvis_cmg::rng::SplitMix64::new(1).next_u64(),
        0x910A_2DEC_8902_5CC1
    );
}

#[test]
fn harmonic_table_errors_name_the_line() {
    let e = parse_harmonics_csv(
        "harmonic,coefficient,kind\n2.0,1e-6,radial_force\n3.0,abc,axial_force\n",
    )
    .unwrap_err();
    assert_eq!(e.to_string(), "line 3: coefficient `abc` is not a number");
    let e = parse_harmonics_csv("h,c,k\n").unwrap_err();
    assert!(e.to_string().contains("line 1: expected header"));
    let e = parse_harmonics_csv("harmonic,coefficient,kind\n2.0,1e-6,sideways\n").unwrap_err();
    assert!(e.to_string().contains("sideways"));
    let e = CmgSpec {
        gimbal_axis: Vector3::z(),
        ..wheel()
    }
    .build()
    .unwrap_err();
    assert!(e.to_string().contains("perpendicular"), "{e}");
}

#[test]
fn fast_sin_cos_matches_libm() {
    let mut worst: f64 = 0.0;
    let mut x = -1.0e6;
    while x < 1.0e6 {
        let (s, c) = mvis_cmg::fastmath::sin_cos(x);
        let (s0, c0) = x.sin_cos();
        worst = worst.max((s - s0).abs()).max((c - c0).abs());
        x += 0.7389;
    }
    for x in [
        0.0,
        1e-300,
        -0.3,
        std::f64::consts::FRAC_PI_4,
        1.0e7,
        f64::NAN,
    ] {
        let (s, c) = mvis_cmg::fastmath::sin_cos(x);
        let (s0, c0) = x.sin_cos();
        assert!((s - s0).abs() < 1e-14 || (s.is_nan() && s0.is_nan()), "{x}");
        assert!((c - c0).abs() < 1e-14 || (c.is_nan() && c0.is_nan()), "{x}");
    }
    assert!(worst < 1e-14, "{worst:e}");
}

#[test]
fn stepper_equals_exact_evaluation_over_a_million_steps() {
    let mut spec = CmgSpec::cmg_example(Vector3::new(0.0, 0.0, 0.1));
    spec.harmonics = example_harmonics();
    let m = spec.build().unwrap();
    let dt = 1e-5;
    let mut stepper = CmgStepper::new(&m, 0.0, dt);
    let mut worst: f64 = 0.0;
    for k in 0..1_000_000u64 {
        let a = stepper.next_sample();
        if k % 997 == 0 {
            let b = m.evaluate(k as f64 * dt);
            worst = worst
                .max((a.force_n - b.force_n).norm() / 1.0)
                .max((a.torque_n_m - b.torque_n_m).norm());
            assert!((a.momentum_rate_n_m - b.momentum_rate_n_m).norm() < 1e-12);
        }
    }
    // Forces ~1 N: agreement to 1e-11 N after 10 s.
    assert!(worst < 1e-11, "{worst:e}");
}
