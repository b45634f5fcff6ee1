//! Harmonic balance and amplitude families on the launch scenarios (`scenarios/launch/`,
//! issue 14): against the time-domain stepped sine (exact geometry, instantaneous orifice
//! law), the linear FRF, itself with more harmonics, and between the force and base-motion
//! forms of the same isolator.
#![allow(clippy::unwrap_used, missing_docs)]

use std::sync::OnceLock;

use mvis_analysis::transmissibility::*;
use mvis_model::IsolatorScenario;
use num_complex::Complex64;

fn load(name: &str) -> IsolatorScenario {
    let path = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        )
        .join("../../scenarios")
        .join(name);
    IsolatorScenario::load(&path).unwrap()
}

fn spec(sc: &IsolatorScenario, amplitude: f64, inputs: Vec<usize>, harmonics: usize) -> Spec {
    let req = sc.transmissibility.as_ref().unwrap();
    Spec {
        excitation_amplitude: amplitude,
        inputs,
        outputs: (0..6).collect(),
        sensor_outputs: Vec::new(),
        harmonics,
        ..spec_from_request(&sc.isolator, req)
    }
}

fn db(z: Complex64) -> f64 {
    20.0 * z.norm().log10()
}

fn phase_deg(a: Complex64, b: Complex64) -> f64 {
    (a / b).arg().to_degrees()
}

/// The point of `method` matching `p` (same input, output and frequency).
fn find<'a>(points: &'a [Point], method: Method, p: &Point) -> &'a Point {
    points
        .iter()
        .find(|q| {
            q.method == method
                && q.input == p.input
                && q.output == p.output
                && q.frequency_hz == p.frequency_hz
        })
        .unwrap()
}

/// The largest |T| of the column (same method, input and frequency) holding `p`.
fn column_peak(points: &[Point], p: &Point) -> f64 {
    points
        .iter()
        .filter(|q| q.method == p.method && q.input == p.input && q.frequency_hz == p.frequency_hz)
        .map(|q| q.value.norm())
        .fold(0.0, f64::max)
}

/// One level of the base-sine launch scenario: every method, inputs x, z, rx and rz (y and
/// ry mirror x and rx in the cubic design).
struct Level {
    amplitude: f64,
    points: Vec<Point>,
}

/// The base-sine family, computed once for the tests that read it (the stepped sine is the
/// costly part: 800 runs).
fn motion_family() -> &'static [Level] {
    static FAMILY: OnceLock<Vec<Level>> = OnceLock::new();
    FAMILY.get_or_init(|| {
        let sc = load("launch/sine_qualification.toml");
        let req = sc.transmissibility.clone().unwrap();
        assert_eq!(req.kind, Kind::Motion);
        assert!(
            req.excitation_amplitudes.len() >= 3,
            "at least three launch levels"
        );
        req.excitation_amplitudes
            .iter()
            .map(|&a| {
                let s = spec(&sc, a, vec![0, 2, 3, 5], 5);
                let mut points = linear(&sc.isolator, &s).unwrap();
                points.extend(equivalent_linear(&sc.isolator, &s).unwrap());
                points.extend(stepped_sine(&sc.isolator, &s, || true).unwrap());
                points.extend(harmonic_balance(&sc.isolator, &s).unwrap());
                Level {
                    amplitude: a,
                    points,
                }
            })
            .collect()
    })
}

/// Harmonic balance against the stepped sine: within 0.1 dB and 1° on every pair within
/// 20 dB of its column's peak, and within 1 % of the column's peak (0.1 dB of the peak) in
/// absolute terms below that, where the pairs are cross-couplings (structural zeros of the
/// cubic design, or the nonlinearity's own: at the top level x → z at −36 dB differs by
/// 1.2° in phase, growing with level, the exact geometry's share). Every periodic solution
/// is stable where the stepped sine settled. Returns the worst (dB, deg) of the compared
/// pairs.
fn assert_hb_matches_td(points: &[Point], what: &str) -> (f64, f64) {
    let mut worst = (0.0f64, 0.0f64);
    for hb in points
        .iter()
        .filter(|p| p.method == Method::HarmonicBalance)
    {
        let td = find(points, Method::TimeDomain, hb);
        assert!(hb.settled, "{what}: Newton failed at {hb:?}");
        assert!(
            td.settled,
            "{what}: the stepped sine did not settle at {td:?}"
        );
        assert_eq!(
            hb.stable,
            Some(true),
            "{what}: the stepped sine settled on this solution, so it is stable: {hb:?}"
        );
        let peak = column_peak(points, td);
        if td.value.norm() < 0.1 * peak {
            assert!(
                (hb.value - td.value).norm() <= 1e-2 * peak,
                "{what}: {} → {} at {} Hz: HB {} vs TD {} (column peak {peak})",
                hb.input,
                hb.output,
                hb.frequency_hz,
                hb.value,
                td.value
            );
            continue;
        }
        let e_db = (db(hb.value) - db(td.value)).abs();
        let e_deg = phase_deg(hb.value, td.value).abs();
        assert!(
            e_db <= 0.1 && e_deg <= 1.0,
            "{what}: {} → {} at {} Hz: HB {} vs TD {} ({e_db} dB, {e_deg}°)",
            hb.input,
            hb.output,
            hb.frequency_hz,
            hb.value,
            td.value
        );
        worst = (worst.0.max(e_db), worst.1.max(e_deg));
    }
    worst
}

#[test]
fn harmonic_balance_matches_the_stepped_sine_on_the_base_sine_launch_levels() {
    for level in motion_family() {
        let (e_db, e_deg) = assert_hb_matches_td(
            &level.points,
            &format!("base sine at {} m/s²", level.amplitude),
        );
        eprintln!(
            "base sine {} m/s²: HB vs stepped sine within {e_db:.4} dB, {e_deg:.3}°",
            level.amplitude
        );
    }
}

/// The force form at the top level, where the entrance effect moves the translation peak by
/// more than 1 dB (15 % in |T|).
#[test]
fn harmonic_balance_matches_the_stepped_sine_on_the_force_launch_level() {
    let sc = load("launch/force_sine.toml");
    let top = *sc
        .transmissibility
        .as_ref()
        .unwrap()
        .excitation_amplitudes
        .last()
        .unwrap();
    let s = spec(&sc, top, vec![0, 2], 5);
    let mut points = linear(&sc.isolator, &s).unwrap();
    points.extend(stepped_sine(&sc.isolator, &s, || true).unwrap());
    points.extend(harmonic_balance(&sc.isolator, &s).unwrap());
    let (e_db, e_deg) = assert_hb_matches_td(&points, &format!("force at {top} N"));
    eprintln!("force {top} N: HB vs stepped sine within {e_db:.4} dB, {e_deg:.3}°");
    // The entrance effect is large here: the peak moves by more than 1 dB.
    let shift = points
        .iter()
        .filter(|p| p.method == Method::HarmonicBalance && p.input == p.output)
        .map(|p| (db(p.value) - db(find(&points, Method::Linear, p).value)).abs())
        .fold(0.0, f64::max);
    assert!(shift > 1.0, "entrance-effect shift {shift} dB");
}

#[test]
fn an_amplitude_family_starts_at_the_linear_frf_and_moves_away_together() {
    let family = motion_family();
    let lowest = &family[0];
    for p in lowest
        .points
        .iter()
        .filter(|p| p.method != Method::Linear && p.input == p.output)
    {
        let l = find(&lowest.points, Method::Linear, p);
        let e = (db(p.value) - db(l.value)).abs();
        assert!(
            e <= 0.1,
            "{} at {} m/s², {} Hz: {e} dB from linear",
            p.method,
            lowest.amplitude,
            p.frequency_hz
        );
    }
    let top = family.last().unwrap();
    let mut moved = 0;
    for hb in top
        .points
        .iter()
        .filter(|p| p.method == Method::HarmonicBalance && p.input == p.output)
    {
        let lin = db(find(&top.points, Method::Linear, hb).value);
        let shift = |m: Method| db(find(&top.points, m, hb).value) - lin;
        let (s_hb, s_el, s_td) = (
            shift(Method::HarmonicBalance),
            shift(Method::EquivalentLinear),
            shift(Method::TimeDomain),
        );
        if s_hb.abs() > 0.2 {
            moved += 1;
            assert!(
                s_hb.signum() == s_el.signum() && s_hb.signum() == s_td.signum(),
                "{} → {} at {} Hz: shifts from linear HB {s_hb}, EL {s_el}, TD {s_td} dB",
                hb.input,
                hb.output,
                hb.frequency_hz
            );
        }
    }
    assert!(moved >= 5, "only {moved} points move by more than 0.2 dB");
    // The top level is in the nonlinear regime and laminar: c − 1 ≥ 0.2, Re < 2300.
    let (re, c) = top
        .points
        .iter()
        .filter(|p| p.method == Method::TimeDomain)
        .filter_map(|p| p.regime)
        .fold((0.0f64, 0.0f64), |a, r| (a.0.max(r.0), a.1.max(r.1)));
    assert!(
        c >= 0.2 && re < mvis_damper::entrance::LAMINAR_REYNOLDS_LIMIT,
        "Re {re}, c − 1 {c}"
    );
}

/// 5 → 7 harmonics on both launch scenarios, every input and level: below 0.01 dB.
#[test]
fn five_to_seven_harmonics_change_less_than_a_hundredth_of_a_db() {
    let mut worst: f64 = 0.0;
    for name in ["launch/sine_qualification.toml", "launch/force_sine.toml"] {
        let sc = load(name);
        for &a in &sc.transmissibility.as_ref().unwrap().excitation_amplitudes {
            let five = harmonic_balance(&sc.isolator, &spec(&sc, a, (0..6).collect(), 5)).unwrap();
            let seven = harmonic_balance(&sc.isolator, &spec(&sc, a, (0..6).collect(), 7)).unwrap();
            for (p5, p7) in five.iter().zip(&seven) {
                assert!(p5.settled && p7.settled);
                if p5.value.norm() < 1e-2 * column_peak(&five, p5) {
                    continue;
                }
                worst = worst.max((db(p5.value) - db(p7.value)).abs());
            }
        }
    }
    eprintln!("5 → 7 harmonics: largest change {worst:.2e} dB");
    assert!(worst < 0.01, "{worst} dB");
}

/// A rigid payload on massless struts: a force F at the COM reaches the base as a base
/// acceleration F/m reaches the payload (the same relative-motion equation drives both), so
/// the translation blocks of the two harmonic-balance transmissibilities are equal, through
/// two different input maps (a wrench on the payload, a prescribed base).
#[test]
fn a_force_at_the_com_and_a_base_acceleration_of_f_over_m_transmit_alike() {
    let force = load("launch/force_sine.toml");
    let motion = load("launch/sine_qualification.toml");
    let m = force.isolator.payload.mass_kg;
    assert_eq!(m, motion.isolator.payload.mass_kg);
    let tf = harmonic_balance(&force.isolator, &spec(&force, 40.0, vec![0, 1, 2], 5)).unwrap();
    let tx =
        harmonic_balance(&motion.isolator, &spec(&motion, 40.0 / m, vec![0, 1, 2], 5)).unwrap();
    let mut compared = 0;
    for (f, x) in tf.iter().zip(&tx) {
        assert_eq!(
            (f.input, f.output, f.frequency_hz),
            (x.input, x.output, x.frequency_hz)
        );
        if f.output > 2 {
            continue;
        }
        let scale = column_peak(&tf, f);
        assert!(
            (f.value - x.value).norm() <= 1e-9 * scale,
            "{} → {} at {} Hz: T_F {} vs T_X {}",
            f.input,
            f.output,
            f.frequency_hz,
            f.value,
            x.value
        );
        compared += 1;
    }
    assert!(compared > 100);
}

/// With the entrance effect off (fluid_linear struts) harmonic balance is the linear FRF, to
/// 1e-9 of the column's peak, with one harmonic or five, force and motion; no distortion,
/// and every solution stable.
#[test]
fn harmonic_balance_without_the_entrance_effect_equals_the_linear_frf() {
    let sc = load("reference/fluid_linear_cubic.toml");
    for kind in [Kind::Force, Kind::Motion] {
        for harmonics in [1, 5] {
            let s = Spec {
                kind,
                ..spec(&sc, 1.0, (0..6).collect(), harmonics)
            };
            let lin = linear(&sc.isolator, &s).unwrap();
            let hb = harmonic_balance(&sc.isolator, &s).unwrap();
            assert_eq!(lin.len(), hb.len());
            for (l, h) in lin.iter().zip(&hb) {
                assert_eq!(
                    (l.input, l.output, l.frequency_hz),
                    (h.input, h.output, h.frequency_hz)
                );
                let scale = column_peak(&lin, l);
                assert!(
                    (l.value - h.value).norm() <= 1e-9 * scale,
                    "{kind} H = {harmonics}: {} → {} at {} Hz: {} vs {}",
                    l.input,
                    l.output,
                    l.frequency_hz,
                    l.value,
                    h.value
                );
                assert_eq!(h.thd, 0.0);
                assert_eq!(h.stable, Some(true));
            }
        }
    }
}

/// With fluid_linear struts each strut's describing function is the paper's transfer
/// function: k_eq = k_a + Re H(jω), c_eq = Im H(jω)/ω (`mvis_damper::LinearDamper`, the
/// closed form of DESIGN.md §2), to 1e-9 relative, for force and motion inputs.
#[test]
fn strut_equivalents_of_linear_fluid_struts_are_the_papers_transfer_function() {
    let sc = load("reference/fluid_linear_cubic.toml");
    for (kind, input) in [(Kind::Force, 2), (Kind::Force, 3), (Kind::Motion, 0)] {
        for f in [1.0, 7.0, 60.0, 400.0] {
            let s = Spec {
                kind,
                ..spec(&sc, 1.0, vec![input], 5)
            };
            let struts = strut_equivalents(&sc.isolator, &s, input, f)
                .unwrap()
                .unwrap();
            let largest = struts
                .iter()
                .map(|e| e.elongation_amplitude_m)
                .fold(0.0, f64::max);
            for e in struts {
                let strut = &sc.isolator.struts[e.strut];
                let mvis_hexapod::DamperLaw::FluidLinear(p) = strut.law else {
                    panic!("fluid_linear expected");
                };
                let w = 2.0 * std::f64::consts::PI * f;
                let d = mvis_damper::LinearDamper::laminar(&p);
                let k = strut.parallel_stiffness_n_per_m + d.stiffness_n_per_m(w);
                let c = d.damping_n_s_per_m(w);
                if e.elongation_amplitude_m < 1e-6 * largest {
                    continue; // a strut the input does not move (a ratio of round-off)
                }
                assert!(
                    (e.equivalent_stiffness_n_per_m / k - 1.0).abs() < 1e-9
                        && (e.equivalent_damping_n_s_per_m / c - 1.0).abs() < 1e-9,
                    "{kind} {input} at {f} Hz, strut {}: k {} vs {k}, c {} vs {c}",
                    e.strut,
                    e.equivalent_stiffness_n_per_m,
                    e.equivalent_damping_n_s_per_m
                );
            }
        }
    }
}

/// A sweep stops when its callback says so (Ctrl-C or SIGTERM in the CLI), as the stepped
/// sine does: a review found harmonic balance ignoring both.
#[test]
fn harmonic_balance_stops_when_asked() {
    let sc = load("launch/force_sine.toml");
    let s = spec(&sc, 40.0, vec![0], 5);
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let r = harmonic_balance_with(&sc.isolator, &s, || {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed) < 3
    });
    assert!(
        matches!(r, Err(TransmissibilityError::Interrupted)),
        "{r:?}"
    );
    assert_eq!(calls.load(std::sync::atomic::Ordering::Relaxed), 4);
}
