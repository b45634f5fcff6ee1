//! The CMG run's line table against independent values: every transmitted line against the
//! linear frequency response applied to the line's own phasor (the dt `mvis run` chooses
//! must keep every line within 0.1 dB: the automatic dt of 40 steps per period of the top
//! line was +4.5 % on the 100 Hz line of cmg_urdf_fluid), and the free-bus rigid-mount
//! reference against its closed form (the bus carries m_b/(m_b + m_p) of a force at the
//! combined COM, not all of it).

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_analysis::cmg_run::{CmgRunSettings, cmg_analysis};
use mvis_analysis::lines::vector_amplitude;
use mvis_analysis::run_plan::plan_run;
use mvis_model::{Disturbance, IsolatorScenario};
use nalgebra::Vector3;
use num_complex::Complex64;

fn repo(rel: &str) -> std::path::PathBuf {
    std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap())
        .join("../..")
        .join(rel)
}

fn load(rel: &str, extra: &str, edits: &[(&str, &str)]) -> IsolatorScenario {
    let path = repo(rel);
    let mut text = std::fs::read_to_string(&path).unwrap();
    for (a, b) in edits {
        assert!(text.contains(a), "{a}");
        text = text.replacen(a, b, 1);
    }
    text.push_str(extra);
    IsolatorScenario::from_toml(&path, &text).unwrap()
}

/// The 20 N·m·s CMG on `scenarios/hexapod/cmg_urdf_fluid.toml` (gimbal held, so every line
/// keeps its direction) at the dt `mvis run` chooses: each line's transmitted force and moment
/// equal the linear FRF's response to the line's phasor within 0.1 dB.
#[test]
fn every_line_matches_the_frf_at_the_chosen_dt() {
    let sc = load(
        "scenarios/hexapod/cmg_urdf_fluid.toml",
        "\n[disturbance]\nkind = \"cmg\"\npreset = \"cmg_example\"\nharmonics_csv = \"../../models/wheel_harmonics_example.csv\"\n[disturbance.gimbal]\nrate_deg_s = 0.0\n",
        &[(
            "dt_s = 1e-5\nduration_s = 1.0",
            "duration_s = 7.0\nsettle_s = 5.0",
        )],
    );
    let (checked, _) = check_lines_against_the_frf(&sc);
    assert!(checked >= 15, "{checked}");
}

/// `scenarios/wheel/flexible_wheel.toml`: the HR16's lines act on the rotor, which sits on
/// its bearings (radial pair at 321 Hz, whirl at 78 and 217 Hz at 6000 rpm): each line's
/// transmitted force and moment equal the linear model's response to a wrench on the rotor
/// within 0.1 dB (the 3× line at 300 Hz is amplified by the radial mode; a wrench put on the
/// housing instead misses it by several dB).
#[test]
fn flexible_wheel_lines_match_the_rotor_frf_at_the_chosen_dt() {
    let sc = load(
        "scenarios/wheel/flexible_wheel.toml",
        "",
        &[(
            "preset = \"hr16_100\"",
            "preset = \"hr16_100\"\nharmonics_csv = \"../../models/wheel_harmonics_example.csv\"",
        )],
    );
    assert!(sc.isolator.wheel.is_some());
    let (checked, r) = check_lines_against_the_frf(&sc);
    assert!(checked >= 8, "{checked}");
    // The rigid-mount reference keeps the wheel flexible: the static imbalance's 100 Hz force
    // reaches the hard-mounted housing amplified by the radial mode (300 Hz on a rigid
    // housing), |k + jωc| / |k − ω²m + jωc| (review finding: it was the rotor's own force,
    // which overstated the moment attenuation by 3 dB).
    let w = sc.isolator.wheel.unwrap().wheel;
    let line = r
        .lines
        .iter()
        .find(|l| (l.frequency_hz - 100.0).abs() < 1e-9)
        .unwrap();
    let (m, k) = (w.rotor_mass_kg, w.radial_stiffness_n_per_m);
    let c = 2.0 * w.damping_ratio * (k * m).sqrt();
    let omega = std::f64::consts::TAU * 100.0;
    let jw = Complex64::new(0.0, omega);
    let amplification = (k + jw * c).norm() / (k - omega * omega * m + jw * c).norm();
    let static_imbalance = line
        .lines
        .iter()
        .find(|d| d.source == "static_imbalance")
        .unwrap();
    let expected = static_imbalance.amplitude * amplification;
    assert!(
        (line.rigid_force_n / expected - 1.0).abs() < 2e-3,
        "rigid force {} N, expected {expected} N",
        line.rigid_force_n
    );
}

/// Runs the scenario at the plan's dt and checks every line of its table against the linear
/// model's response to the line's phasor on the rotor (the payload at the rotor centre
/// without a flexible wheel); returns the number of checks.
fn check_lines_against_the_frf(
    sc: &IsolatorScenario,
) -> (usize, mvis_analysis::cmg_run::CmgRunResult) {
    let plan = plan_run(sc).unwrap();
    // A fair test: the start-up transient has decayed by the settle time.
    assert!(
        plan.warnings.iter().all(|w| w.topic != "settle"),
        "{:?}",
        plan.warnings
    );
    assert!(
        plan.max_line_error_db().unwrap() <= mvis_analysis::run_plan::LINE_ERROR_TARGET_DB,
        "{:?}",
        plan.line_accuracy
    );
    let model = mvis_sim::SimModel::new(sc.isolator.clone(), plan.dt_s).unwrap();
    let settings = CmgRunSettings {
        steps: plan.steps,
        settle_s: sc.settle_s,
        bands_hz: plan.bands_hz.clone(),
        sample_dt_s: plan.sample_dt_s,
        transient_modes: plan.transient_modes.clone(),
        sensors: Vec::new(),
    };
    let r = cmg_analysis(
        &model,
        &sc.disturbance,
        &plan.line_table_lines,
        &settings,
        |_, _| std::ops::ControlFlow::Continue(()),
    )
    .unwrap();
    let Disturbance::Cmg(cmg) = &sc.disturbance else {
        panic!()
    };
    let (a, e1, e2) = cmg.frame(0.0);
    let lin = sc.isolator.linearise().unwrap();
    let point = cmg.spec.rotor_center_m;
    let mut checked = 0;
    for l in &r.lines {
        // The line's wrench phasor at the rotor centre: radial vectors rotate in (e1, e2),
        // axial ones act along a.
        let mut u = [Complex64::new(0.0, 0.0); 6];
        for d in &l.lines {
            let p = Complex64::from_polar(d.amplitude, d.phase_rad);
            let rot = |v: &mut [Complex64]| {
                for k in 0..3 {
                    v[k] += p * Complex64::new(e1[k], -e2[k]);
                }
            };
            match d.kind {
                mvis_cmg::HarmonicKind::RadialForce => rot(&mut u[0..3]),
                mvis_cmg::HarmonicKind::AxialForce => {
                    for k in 0..3 {
                        u[k] += p * a[k];
                    }
                }
                mvis_cmg::HarmonicKind::RadialTorque => rot(&mut u[3..6]),
            }
        }
        let t = lin
            .rotor_force_transmissibility(std::f64::consts::TAU * l.frequency_hz, &point)
            .unwrap();
        let y: Vec<Complex64> = (0..6)
            .map(|r| (0..6).map(|c| t[(r, c)] * u[c]).sum())
            .collect();
        let (f, m) = (vector_amplitude(&y[0..3]), vector_amplitude(&y[3..6]));
        let db = |a: f64, b: f64| 20.0 * (a / b).log10();
        if l.carries_force {
            let e = db(l.transmitted_force_n, f);
            eprintln!("{} Hz force: {e:+.4} dB", l.frequency_hz);
            assert!(e.abs() < 0.1, "{} Hz force: {e:+.3} dB", l.frequency_hz);
            checked += 1;
        }
        // The moment where the isolator does not cancel it (an axial force through the
        // rotor centre, 2 mm off the axis, leaves 1e-5 of its rigid-mount moment).
        if m > 1e-3 * l.rigid_moment_n_m {
            let e = db(l.transmitted_moment_n_m, m);
            eprintln!("{} Hz moment: {e:+.4} dB", l.frequency_hz);
            assert!(e.abs() < 0.1, "{} Hz moment: {e:+.3} dB", l.frequency_hz);
            checked += 1;
        }
    }
    (checked, r)
}

/// The free-bus rigid-mount reference: the payload welded to a free bus, a sine force at the
/// combined COM. The bus carries m_b/(m_b + m_p) of it (the bare wrench flattered the
/// attenuation by 0.34 dB on cmg_free_bus).
#[test]
fn free_bus_rigid_reference_carries_the_bus_share() {
    let base = load("scenarios/hexapod/cmg_free_bus.toml", "", &[]);
    let iso = &base.isolator;
    let mvis_hexapod::BaseKind::Free(bus) = iso.base else {
        panic!()
    };
    let (mp, mb) = (iso.payload.mass_kg, bus.mass_kg);
    let c = (iso.payload.com_m * mp + bus.com_m * mb) / (mp + mb);
    let sine = format!(
        "\n[disturbance]\nkind = \"sine\"\nforce_n = [0.3, -0.2, 0.5]\nfrequency_hz = 40.0\npoint_m = [{}, {}, {}]\n",
        c.x, c.y, c.z
    );
    let sc = load(
        "scenarios/hexapod/cmg_free_bus.toml",
        &sine,
        &[("duration_s = 1.0", "duration_s = 0.6\nsettle_s = 0.1")],
    );
    let plan = plan_run(&sc).unwrap();
    let model = mvis_sim::SimModel::new(sc.isolator.clone(), plan.dt_s).unwrap();
    let settings = CmgRunSettings {
        steps: plan.steps,
        settle_s: sc.settle_s,
        bands_hz: Vec::new(),
        sample_dt_s: plan.sample_dt_s,
        transient_modes: plan.transient_modes.clone(),
        sensors: Vec::new(),
    };
    let r = cmg_analysis(
        &model,
        &sc.disturbance,
        &plan.line_table_lines,
        &settings,
        |_, _| std::ops::ControlFlow::Continue(()),
    )
    .unwrap();
    let f = Vector3::new(0.3, -0.2, 0.5).norm();
    let want: f64 = f * mb / (mp + mb);
    let got: f64 = r.lines[0].rigid_force_n;
    assert!((got / want - 1.0).abs() < 1e-6, "rigid {got} vs {want}");
}

/// Pins a review finding: `[recording] rate_hz = 1700` was planned, stated in summary.json
/// and in run.mcap as 1700.0000000000002 Hz (1/(stride·dt) of the snapped step); the rate is
/// the one asked for whenever the stride keeps it, and the stride's own where it cannot.
#[test]
fn a_record_rate_the_stride_keeps_is_stated_as_given() {
    let line = "channels = [";
    // The default design at `rate_hz`, with an explicit `dt_s` or not.
    let plan = |rate: f64, dt_s: Option<f64>| {
        let rate_line = format!("rate_hz = {rate:?}\n{line}");
        let dt_line = dt_s.map(|dt| format!("settle_s = 1.0\ndt_s = {dt:e}"));
        let mut edits = vec![(line, rate_line.as_str())];
        if let Some(d) = &dt_line {
            edits.push(("settle_s = 1.0", d.as_str()));
        }
        plan_run(&load("scenarios/default.toml", "", &edits)).unwrap()
    };
    let messages = |p: &mvis_analysis::run_plan::RunPlan| -> Vec<String> {
        p.warnings.iter().map(|w| w.message.clone()).collect()
    };
    for (rate, want) in [(1700.0, 1700.0), (1600.0, 1600.0), (3000.0, 3000.0)] {
        let plan = plan(rate, None);
        assert_eq!(plan.record_rate_hz, want, "rate_hz = {rate}");
        let stride_rate = 1.0 / (plan.record_stride as f64 * plan.dt_s);
        assert!(
            (stride_rate - want).abs() <= 1e-9 * want,
            "{rate}: the stride gives {stride_rate} Hz"
        );
    }
    // An explicit step that no stride fits: the stride's rate (every 3rd step of 1e-4 s).
    let p = plan(3000.0, Some(1e-4));
    assert_eq!(p.record_stride, 3);
    assert!(
        (p.record_rate_hz - 1.0 / 3e-4).abs() < 1e-9,
        "{}",
        p.record_rate_hz
    );
    // and says so (it was only in mvis check's text and the summary's numbers).
    assert!(
        messages(&p)
            .iter()
            .any(|m| m.contains("one step in 3 is recorded (3333.3 Hz)")),
        "{:?}",
        messages(&p)
    );
    // Every step (stride 1) of a slower rate, and a raised rate, are said too.
    for (rate, says) in [
        (
            7000.0,
            "recording.rate_hz = 7000 Hz is not a whole number of steps",
        ),
        (
            1000.0,
            "the record rate 1600 Hz (raised from recording.rate_hz = 1000 Hz) is not a whole number of steps",
        ),
    ] {
        let p = plan(rate, Some(1e-4));
        assert!(
            messages(&p).iter().any(|m| m.contains(says)),
            "{rate}: {:?}",
            messages(&p)
        );
    }
    // A rate the step fits is not warned about.
    let p = plan(2000.0, Some(1e-4));
    assert_eq!(p.record_rate_hz, 2000.0);
    assert!(
        !messages(&p)
            .iter()
            .any(|m| m.contains("whole number of steps"))
    );
}
