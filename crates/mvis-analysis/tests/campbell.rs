//! The Campbell diagram (`mvis_analysis::campbell`): on a very massive payload (an effectively
//! rigid housing) every tracked wheel mode follows its closed form at every speed (so the
//! tracking never swaps a forward whirl for a backward one), and the crossings of the lines
//! h·f_s with the modes are where the closed forms put them:
//!
//! ```text
//! rocking, backward:  ω² (J_t + J_s/h) = k_θ      forward:  ω² (J_t − J_s/h) = k_θ  (h > J_s/J_t)
//! radial:             ω = √(k_r/m_r)               at the speed Ω = ω/h
//! ```

#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::TAU;

use mvis_analysis::campbell::{Rotor, campbell, speed_grid};
use mvis_hexapod::*;
use nalgebra::Vector3;

fn massive_payload_with_wheel(w: Wheel) -> Isolator {
    let mut iso = Isolator::cmg_example(DamperLaw::Dashpot {
        damping_n_s_per_m: 1e-3,
    });
    iso.payload.mass_kg *= 1e7;
    iso.payload.inertia_kg_m2 *= 1e7;
    iso.wheel = Some(MountedWheel {
        wheel: w,
        center_m: Vector3::new(0.004, -0.002, 0.12),
        spin_axis: Vector3::new(0.1, 0.2, 1.0),
        spin_rate_rad_s: 0.0,
    });
    iso
}

/// The wheel's tracks: modes above 1 Hz (the massive payload's own are far below).
fn wheel_points(
    c: &mvis_analysis::campbell::Campbell,
) -> Vec<mvis_analysis::campbell::CampbellPoint> {
    c.points
        .iter()
        .copied()
        .filter(|p| p.frequency_hz > 1.0)
        .collect()
}

#[test]
fn every_tracked_wheel_mode_follows_its_closed_form_at_every_speed() {
    let w = Wheel::example(0.0);
    let iso = massive_payload_with_wheel(w);
    let speeds = speed_grid(0.0, 12000.0, 41);
    let c = campbell(&iso, Rotor::Flexible, &speeds, &[1.0, 2.0]).unwrap();
    let pts = wheel_points(&c);
    let mut tracks: Vec<usize> = pts.iter().map(|p| p.mode).collect();
    tracks.sort_unstable();
    tracks.dedup();
    assert_eq!(
        tracks.len(),
        5,
        "two whirls, two radial, one axial: {tracks:?}"
    );
    let lateral = (w.radial_stiffness_n_per_m / w.rotor_mass_kg).sqrt() / TAU;
    let axial = (w.axial_stiffness_n_per_m.unwrap() / w.rotor_mass_kg).sqrt() / TAU;
    for id in tracks {
        let track: Vec<_> = pts.iter().filter(|p| p.mode == id).collect();
        assert_eq!(track.len(), speeds.len(), "mode {id} is at every speed");
        // The track's identity from its top-speed point: whirl sense or a constant frequency.
        let top = track.last().unwrap();
        for p in &track {
            let omega = p.speed_rpm * TAU / 60.0;
            let (back, fwd) = w.whirl_frequencies_rad_s(omega);
            let want = match top.whirl {
                Whirl::Forward => fwd / TAU,
                Whirl::Backward => back / TAU,
                Whirl::None if (top.frequency_hz - axial).abs() < 1.0 => axial,
                Whirl::None => lateral,
            };
            assert!(
                (p.frequency_hz - want).abs() / want < 1e-4,
                "mode {id} ({:?} at the top) at {} rpm: {} Hz, closed form {want} Hz",
                top.whirl,
                p.speed_rpm,
                p.frequency_hz
            );
            if p.speed_rpm > 0.0
                && (p.frequency_hz - lateral).abs() > 1.0
                && (p.frequency_hz - axial).abs() > 1.0
            {
                assert_eq!(
                    p.whirl, top.whirl,
                    "mode {id} keeps its whirl at {} rpm",
                    p.speed_rpm
                );
            }
        }
    }
}

#[test]
fn the_crossings_are_where_the_closed_forms_put_them() {
    let w = Wheel::example(0.0);
    let iso = massive_payload_with_wheel(w);
    let speeds = speed_grid(0.0, 10000.0, 201);
    let c = campbell(&iso, Rotor::Flexible, &speeds, &[1.0, 2.0]).unwrap();
    let (js, jt, k) = (
        w.spin_inertia_kg_m2,
        w.transverse_inertia_kg_m2,
        w.rocking_stiffness_n_m_per_rad,
    );
    let lateral_hz = (w.radial_stiffness_n_per_m / w.rotor_mass_kg).sqrt() / TAU;
    let rocking = |h: f64, sign: f64| (k / (jt + sign * js / h)).sqrt() / TAU;
    // (line, frequency [Hz], whirl): in 0–10000 rpm, 1× meets the backward whirl; 2× the
    // backward whirl, the forward whirl (J_s/J_t = 1.67 < 2) and both radial modes; 1× never
    // meets the forward whirl and meets the radial modes only at 18000 rpm.
    let mut expected = vec![
        (1.0, rocking(1.0, 1.0), Whirl::Backward),
        (2.0, rocking(2.0, 1.0), Whirl::Backward),
        (2.0, rocking(2.0, -1.0), Whirl::Forward),
        (2.0, lateral_hz, Whirl::None),
        (2.0, lateral_hz, Whirl::None),
    ];
    expected.sort_by(|a, b| (a.1 / a.0).total_cmp(&(b.1 / b.0)));
    let got: Vec<_> = c
        .crossings
        .iter()
        .filter(|x| x.frequency_hz > 1.0)
        .collect();
    assert_eq!(got.len(), expected.len(), "{got:?}");
    for (x, (h, f, whirl)) in got.iter().zip(&expected) {
        let speed = 60.0 * f / h;
        assert_eq!(x.line, *h, "{x:?}");
        // Linear interpolation between speeds 50 rpm apart on a curved track: 1e-4.
        assert!(
            (x.speed_rpm - speed).abs() / speed < 1e-4,
            "{h}× crossing at {} rpm, closed form {speed} rpm",
            x.speed_rpm
        );
        assert!((x.frequency_hz - h * x.speed_rpm / 60.0).abs() < 1e-9);
        assert_eq!(x.whirl, *whirl, "{x:?}");
    }
}

#[test]
fn a_campbell_diagram_does_not_depend_on_the_thread_count() {
    let mut iso = Isolator::cmg_example(DamperLaw::FluidEntrance(
        mvis_damper::DamperParams::DEFAULT_DESIGN,
    ));
    iso.wheel = Some(MountedWheel {
        wheel: Wheel::example(0.02),
        center_m: Vector3::new(0.002, -0.001, 0.12),
        spin_axis: Vector3::z(),
        spin_rate_rad_s: 0.0,
    });
    let speeds = speed_grid(0.0, 8000.0, 24);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| campbell(&iso, Rotor::Flexible, &speeds, &[1.0, 2.0, 3.5]).unwrap())
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn a_rigid_rotors_momentum_lowers_the_payload_precession_with_speed() {
    // The default design with an HR16-size rigid rotor (J_s = 0.159 kg·m², 100 N·m·s at
    // 6000 rpm): the momentum splits the payload's rocking pairs, and the backward branch
    // (the precession) falls monotonically with speed.
    let iso = Isolator::cmg_example(DamperLaw::Dashpot {
        damping_n_s_per_m: 50.0,
    });
    let speeds = speed_grid(0.0, 6000.0, 13);
    let rotor = Rotor::Rigid {
        spin_inertia_kg_m2: 0.159,
        spin_axis: Vector3::z(),
    };
    let c = campbell(&iso, rotor, &speeds, &[1.0]).unwrap();
    let lowest: Vec<f64> = speeds
        .iter()
        .map(|&rpm| {
            let at: Vec<f64> = c
                .points
                .iter()
                .filter(|p| p.speed_rpm == rpm)
                .map(|p| p.frequency_hz)
                .collect();
            assert_eq!(at.len(), 6, "six payload modes at {rpm} rpm");
            at.iter().copied().fold(f64::INFINITY, f64::min)
        })
        .collect();
    for w in lowest.windows(2) {
        assert!(w[1] < w[0], "the precession falls with speed: {lowest:?}");
    }
    assert!(lowest[12] < 0.5 * lowest[0], "{lowest:?}");
    // The falling branch whirls against the spin (backward), its rising partner with it
    // (forward, the nutation), as a rotor's whirl pair does; at rest nothing whirls.
    let at = |rpm: f64| -> Vec<&mvis_analysis::campbell::CampbellPoint> {
        let mut v: Vec<_> = c.points.iter().filter(|p| p.speed_rpm == rpm).collect();
        v.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        v
    };
    assert!(at(0.0).iter().all(|p| p.whirl == mvis_hexapod::Whirl::None));
    let top = at(6000.0);
    assert_eq!(top[0].whirl, mvis_hexapod::Whirl::Backward, "{top:?}");
    let forward: Vec<f64> = top
        .iter()
        .filter(|p| p.whirl == mvis_hexapod::Whirl::Forward)
        .map(|p| p.frequency_hz)
        .collect();
    assert_eq!(forward.len(), 1, "{top:?}");
    // The nutation rises with speed: above every mode at rest.
    let rest_max = at(0.0).iter().map(|p| p.frequency_hz).fold(0.0, f64::max);
    assert!(forward[0] > rest_max, "{forward:?} vs {rest_max}");
}

/// Structural amplification (issue 15): on a stiff isolator (struts of 1e10 N/m, so the
/// housing barely moves) the static imbalance's force reaches the base through the bearings,
/// and against speed it peaks where the spin line crosses the radial mode √(k_r/m_r), at the
/// single-degree-of-freedom amplification 1/(2ζ) of the transmitted force (within 2 %; the
/// exact peak of |k + jcω|/|k − mω² + jcω| is √(1 + 4ζ²)/(2ζ), 0.08 % above).
#[test]
fn the_spin_line_force_is_amplified_by_one_over_two_zeta_at_the_radial_crossing() {
    let zeta = 0.02;
    let w = Wheel::example(zeta);
    let centre = Vector3::new(0.002, -0.001, 0.12);
    let mut iso = Isolator::cmg_example(DamperLaw::Dashpot {
        damping_n_s_per_m: 50.0,
    });
    for s in iso.struts.iter_mut() {
        s.parallel_stiffness_n_per_m = 1e10;
    }
    iso.wheel = Some(MountedWheel {
        wheel: w,
        center_m: centre,
        spin_axis: Vector3::z(),
        spin_rate_rad_s: 0.0,
    });
    let spec = mvis_cmg::CmgSpec {
        dynamic_imbalance_kg_m2: 0.0,
        harmonics: Vec::new(),
        spin_inertia_kg_m2: w.spin_inertia_kg_m2,
        ..mvis_cmg::CmgSpec::hr16_100(centre)
    };
    let d = mvis_model::Disturbance::Cmg(Box::new(spec.build().unwrap()));
    let radial_rpm = 60.0 * (w.radial_stiffness_n_per_m / w.rotor_mass_kg).sqrt() / TAU;
    let speeds = speed_grid(0.9 * radial_rpm, 1.1 * radial_rpm, 2001);
    let r = mvis_analysis::campbell::line_responses(&iso, Rotor::Flexible, &d, &speeds).unwrap();
    assert_eq!(
        r.len(),
        speeds.len(),
        "one line (the static imbalance) per speed"
    );
    // The Campbell command's path (one linearisation per speed for both) gives the same.
    let (_, together) = mvis_analysis::campbell::campbell_with_line_responses(
        &iso,
        Rotor::Flexible,
        &speeds[..50],
        &[1.0],
        &d,
    )
    .unwrap();
    assert_eq!(together, r[..50]);
    let (peak_rpm, amplification) = r
        .iter()
        .map(|x| (x.speed_rpm, x.base_force_n / x.disturbance_amplitude))
        .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let want = 1.0 / (2.0 * zeta);
    assert!(
        (amplification / want - 1.0).abs() < 0.02,
        "peak amplification {amplification}, 1/(2ζ) = {want}"
    );
    assert!(
        (peak_rpm / radial_rpm - 1.0).abs() < 2e-3,
        "peak at {peak_rpm} rpm, the radial crossing at {radial_rpm} rpm"
    );
    // Far below the mode the rotor follows the housing: the base feels the imbalance itself.
    let low =
        mvis_analysis::campbell::line_responses(&iso, Rotor::Flexible, &d, &[0.05 * radial_rpm])
            .unwrap();
    assert!(
        (low[0].base_force_n / low[0].disturbance_amplitude - 1.0).abs() < 0.01,
        "{low:?}"
    );
}
