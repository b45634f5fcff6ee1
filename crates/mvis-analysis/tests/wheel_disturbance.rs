//! `mvis disturbance` with a flexible wheel: the disturbance at the housing is the rotor's,
//! through its bearings on a rigid housing. Every line's measured amplitude equals the
//! frequency-domain response of the wheel's own matrices (`Wheel::matrices`, an independent
//! complex solve of (K − ω²M + jω(C + G))·X = U, housing wrench (K + jωC)·X) within 0.1 %.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_analysis::disturbance::evaluate_disturbance;
use mvis_analysis::lines::vector_amplitude;
use mvis_cmg::HarmonicKind;
use mvis_model::{Disturbance, DisturbanceScenario};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

fn repo(rel: &str) -> std::path::PathBuf {
    std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap())
        .join("../..")
        .join(rel)
}

fn flexible_wheel(extra: &str) -> DisturbanceScenario {
    let path = repo("scenarios/wheel/flexible_wheel.toml");
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "preset = \"hr16_100\"",
        "preset = \"hr16_100\"\nharmonics_csv = \"../../models/wheel_harmonics_example.csv\"",
        1,
    ) + extra;
    DisturbanceScenario::from_toml(&path, &text).unwrap()
}

#[test]
fn housing_lines_through_the_bearings_equal_the_wheel_frf() {
    let sc = flexible_wheel("");
    let wheel = sc.wheel.unwrap();
    let Disturbance::Cmg(cmg) = &sc.disturbance else {
        panic!()
    };
    let run = evaluate_disturbance(&sc.disturbance, Some(&wheel), sc.duration_s, sc.dt_s);
    assert!(run.housing_note.is_some());
    let (a, e1, e2) = cmg.frame(0.0);
    let [w1, w2, ws] = wheel.axes();
    let dirs = [w1, w2, ws, w1, w2];
    let mats = wheel.wheel.matrices(wheel.spin_rate_rad_s);
    let c = |m: &DMatrix<f64>| m.map(|v| Complex64::new(v, 0.0));
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for (line, measured) in &run.lines {
        let w = std::f64::consts::TAU * line.frequency_hz;
        let p = Complex64::from_polar(line.amplitude, line.phase_rad);
        // The line's wrench phasor: radial vectors rotate in (e1, e2), axial ones along a.
        let v: [Complex64; 3] = match line.kind {
            HarmonicKind::AxialForce => std::array::from_fn(|k| p * a[k]),
            _ => std::array::from_fn(|k| p * Complex64::new(e1[k], -e2[k])),
        };
        let torque = line.kind == HarmonicKind::RadialTorque;
        let mut u = DVector::<Complex64>::zeros(5);
        for (k, d) in dirs.iter().enumerate() {
            if (k >= 3) == torque {
                u[k] = (0..3).map(|i| v[i] * d[i]).sum();
            }
        }
        let jw = Complex64::new(0.0, w);
        let z = c(&mats.stiffness) - c(&(&mats.mass * (w * w)))
            + (c(&mats.damping) + c(&mats.gyroscopic)) * jw;
        let x = z.lu().solve(&u).unwrap();
        let y = (c(&mats.stiffness) + c(&mats.damping) * jw) * x;
        let range = if torque { 3..5 } else { 0..3 };
        let housing: Vec<Complex64> = (0..3)
            .map(|i| range.clone().map(|k| y[k] * dirs[k][i]).sum())
            .collect();
        let expected = vector_amplitude(&housing);
        let err = measured / expected - 1.0;
        eprintln!(
            "{:8.3} Hz {:?}: rotor {:.4e}, housing {:.5e} (expected {:.5e}, {err:+.2e}), amplification {:.3}",
            line.frequency_hz,
            line.kind,
            line.amplitude,
            measured,
            expected,
            expected / line.amplitude
        );
        worst = worst.max(err.abs());
        checked += 1;
    }
    assert!(checked >= 10, "{checked} lines");
    assert!(worst < 1e-3, "worst {worst:e}");
    // The check has teeth: the bearings change the housing's lines against the rotor's
    // (the 3× line at 300 Hz sits on the radial mode).
    let amplified = run
        .lines
        .iter()
        .map(|(l, m)| m / l.amplitude)
        .fold(0.0, f64::max);
    assert!(amplified > 3.0, "largest amplification {amplified}");
}

/// The run-up's waterfall at the housing (`scenarios/wheel/flexible_wheel_runup.toml`): the
/// 5.69× radial-force line brightens where it crosses the radial bearing mode (300 Hz on a
/// rigid housing, at 60·300/5.69 = 3163 rpm): its ridge, divided by the line's own amplitude
/// at each speed, peaks within 2 % of that speed at more than 0.8 × the single-degree-of-
/// freedom 1/(2ζ) (the sweep and the bin average take a little), and away from the mode it
/// follows the steady transmissibility |k + jωc| / |k − ω²m + jωc| within 3 %.
#[test]
fn run_up_waterfall_brightens_where_a_line_crosses_the_radial_mode() {
    let path = repo("scenarios/wheel/flexible_wheel_runup.toml");
    let sc = DisturbanceScenario::load(&path).unwrap();
    let wheel = sc.wheel.unwrap();
    let run = evaluate_disturbance(&sc.disturbance, Some(&wheel), sc.duration_s, sc.dt_s);
    let wf = run
        .waterfalls
        .iter()
        .find(|w| w.channel == "force")
        .unwrap();
    let w = &wheel.wheel;
    let radial_hz = (w.radial_stiffness_n_per_m / w.rotor_mass_kg).sqrt() / std::f64::consts::TAU;
    let (h, coefficient) = (5.69, 4.0e-7);
    let bin = wf.frequencies_hz[1] - wf.frequencies_hz[0];
    let (m, kr) = (w.rotor_mass_kg, w.radial_stiffness_n_per_m);
    let c = 2.0 * w.damping_ratio * (kr * m).sqrt();
    let mut best = (0.0, 0.0);
    let mut far = 0;
    for (s, rpm) in wf.speeds_rpm.iter().enumerate() {
        let fs = rpm / 60.0;
        let f = h * fs;
        let k = (f / bin).round() as usize;
        let ridge = (k.saturating_sub(1)..=k + 1)
            .filter_map(|i| wf.amplitude[s].get(i))
            .fold(0.0_f64, |m, a| m.max(*a));
        let ratio = ridge / (coefficient * fs * fs);
        if ratio > best.1 {
            best = (*rpm, ratio);
        }
        // Away from the mode, inside the ramp (its ends are a step in the spin rate), and
        // clear of the other force lines by six bins (the flat-top's main lobe and the sweep).
        let t = wf.times_s[s];
        let clear = [0.57, 1.0, 1.99, 2.0, 2.98, 3.0, 4.18, 4.2]
            .iter()
            .all(|o| (o * fs - f).abs() > 6.0 * bin);
        if clear && (f - radial_hz).abs() > 60.0 && (1.5..8.5).contains(&t) {
            let omega = std::f64::consts::TAU * f;
            let jw = Complex64::new(0.0, omega);
            let steady = (kr + jw * c).norm() / (kr - omega * omega * m + jw * c).norm();
            assert!(
                (ratio / steady - 1.0).abs() < 0.03,
                "{rpm:.0} rpm, {f:.1} Hz: ratio {ratio:.4}, steady {steady:.4}"
            );
            far += 1;
        }
    }
    let crossing_rpm = 60.0 * radial_hz / h;
    eprintln!(
        "peak ratio {:.2} at {:.0} rpm (crossing {crossing_rpm:.0} rpm, 1/(2ζ) = {:.1}); {far} segments off resonance checked",
        best.1,
        best.0,
        0.5 / w.damping_ratio
    );
    assert!(far > 100, "{far}");
    assert!(
        (best.0 / crossing_rpm - 1.0).abs() < 0.02,
        "{best:?} vs {crossing_rpm}"
    );
    assert!(best.1 > 0.8 * 0.5 / w.damping_ratio, "{best:?}");
}
