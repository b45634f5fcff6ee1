//! Waterfalls of a speed ramp (issue 15), end to end: `mvis disturbance` on a run-up whose
//! force has two lines (the static imbalance at f_s and a 3× harmonic) and `mvis run` on the
//! default isolator running up. The ridge of each line follows h·f_s(t) within one bin; a
//! constant-speed stretch reads the steady line amplitude (U_s·Ω², C·f_s²) within 3 %; the
//! files, columns and the summary's statement of window, overlap and correction are there.

#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;
use std::f64::consts::TAU;

use mvis_test_support::{repo_path, run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

const U_S: f64 = 1e-5; // kg·m
const C_3: f64 = 1e-4; // N/Hz²

fn runup() -> String {
    format!(
        r#"title = "two-line run-up"
[disturbance]
kind = "cmg"
[disturbance.rotor]
center_m = [0.0, 0.0, 0.1]
spin_inertia_kg_m2 = 0.02
ramp_from_rpm = 1200.0
ramp_to_rpm = 4800.0
ramp_start_s = 1.0
ramp_duration_s = 4.0
[disturbance.gimbal]
rate_deg_s = 0.0
[disturbance.imbalance]
static_kg_m = {U_S:e}
dynamic_kg_m2 = 0.0
[[disturbance.harmonic]]
harmonic = 3.0
coefficient = {C_3:e}
kind = "radial_force"
[simulation]
dt_s = 5e-4
duration_s = 8.0
"#
    )
}

/// One spectrum of a waterfall: (time, speed, [(f, amplitude)]).
type Segment = (f64, f64, Vec<(f64, f64)>);

/// `waterfall.csv` by channel, segment by segment.
fn read_waterfall(path: &std::path::Path) -> BTreeMap<String, Vec<Segment>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "channel,speed_rpm,frequency_hz,amplitude,time_s"
    );
    let mut out: BTreeMap<String, Vec<Segment>> = BTreeMap::new();
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        let (speed, f, a, t): (f64, f64, f64, f64) = (
            c[1].parse().unwrap(),
            c[2].parse().unwrap(),
            c[3].parse().unwrap(),
            c[4].parse().unwrap(),
        );
        let segs = out.entry(c[0].to_string()).or_default();
        if segs.last().is_none_or(|s| s.0 != t) {
            segs.push((t, speed, Vec::new()));
        }
        segs.last_mut().unwrap().2.push((f, a));
    }
    out
}

/// The bin of largest amplitude within [lo, hi] Hz.
fn peak_in(bins: &[(f64, f64)], lo: f64, hi: f64) -> (f64, f64) {
    bins.iter()
        .copied()
        .filter(|(f, _)| (lo..=hi).contains(f))
        .fold((0.0, -1.0), |a, b| if b.1 > a.1 { b } else { a })
}

/// `mvis disturbance SCENARIO --json --quiet --out OUT`, which must succeed: its summary.
fn disturbance(scenario: &std::path::Path, out: &std::path::Path) -> Value {
    let o = run_mvis(
        EXE,
        &[
            "disturbance",
            scenario.to_str().unwrap(),
            "--json",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap()
}

#[test]
fn a_run_up_waterfall_follows_its_lines_and_reads_their_amplitudes() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("runup.toml");
    std::fs::write(&sc, runup()).unwrap();
    let out = dir.path().join("out");
    let v = disturbance(&sc, &out);
    let w = &v["waterfall"];
    assert_eq!(w["window"], "flat_top");
    assert_eq!(w["overlap"], 0.75);
    assert!(
        w["amplitude_correction"]
            .as_str()
            .unwrap()
            .contains("coherent gain")
    );
    // T = 1/√(h_top·ḟ_s) = 1/√(3 · 15 Hz/s).
    let segment_s = w["segment_s"].as_f64().unwrap();
    assert!(
        (segment_s - 1.0 / 45f64.sqrt()).abs() < 1e-12,
        "{segment_s}"
    );
    let bin = w["bin_hz"].as_f64().unwrap();
    for c in w["channels"].as_array().unwrap() {
        let png = std::fs::read(out.join(c["plot"].as_str().unwrap())).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{c}");
    }
    let wf = read_waterfall(&out.join("waterfall.csv"));
    assert_eq!(wf.keys().collect::<Vec<_>>(), ["force", "torque"]);
    let force = &wf["force"];
    assert_eq!(force.len() as u64, w["segments"].as_u64().unwrap());
    let half = 0.5 * segment_s;
    let (mut ramp_checked, mut steady_checked) = (0, 0);
    for (t, speed, bins) in force {
        let f_s = speed / 60.0;
        // The speed column is the profile's at the segment's centre.
        let expected_rpm = if *t < 1.0 {
            1200.0
        } else if *t > 5.0 {
            4800.0
        } else {
            1200.0 + 900.0 * (t - 1.0)
        };
        assert!((speed - expected_rpm).abs() < 1e-6, "{t}: {speed}");
        // The ridges: the spin line is the largest bin; the 3× line the largest between 2.5×
        // and 3.5× (clear of the spin line's main lobe, ±5 bins). Each within one bin of
        // h·f_s at the segment's centre.
        let (f1, a1) = peak_in(bins, 0.0, f64::INFINITY);
        let (f3, a3) = peak_in(bins, 2.5 * f_s, 3.5 * f_s);
        assert!(
            (f1 - f_s).abs() <= bin,
            "{t} s: spin ridge at {f1} Hz, f_s = {f_s} Hz"
        );
        assert!(
            (f3 - 3.0 * f_s).abs() <= bin,
            "{t} s: 3× ridge at {f3} Hz, 3·f_s = {} Hz",
            3.0 * f_s
        );
        if *t - half > 1.0 && *t + half < 5.0 {
            ramp_checked += 1;
        }
        // Constant-speed stretches (the segment wholly before or after the ramp): the line
        // amplitudes U_s·Ω² and C·f_s² within 3 %.
        if *t + half < 1.0 || (*t - half > 5.0 && *t + half < 8.0) {
            let omega = speed * TAU / 60.0;
            let (want1, want3) = (U_S * omega * omega, C_3 * f_s * f_s);
            assert!((a1 / want1 - 1.0).abs() < 0.03, "{t} s: {a1} vs {want1} N");
            assert!((a3 / want3 - 1.0).abs() < 0.03, "{t} s: {a3} vs {want3} N");
            steady_checked += 1;
        }
    }
    assert!(
        ramp_checked > 50 && steady_checked > 30,
        "{ramp_checked} {steady_checked}"
    );
}

#[test]
fn a_constant_speed_has_no_waterfall() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let v = disturbance(&repo_path("scenarios/disturbance/hr16_wheel.toml"), &out);
    assert!(v.get("waterfall").is_none());
    assert!(!out.join("waterfall.csv").exists());
}

/// The default isolator with its gimbal held and its rotor running up 3000 → 6000 rpm from
/// 0.3 s to the end (4 s), so that the step in J_s·Ω̇ at the ramp's start has rung down by the
/// settle time (1 s).
pub fn isolator_runup(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml")).unwrap();
    let text = text[..text.find("[transmissibility]").unwrap()]
        .replace(
            "\"../models/",
            &format!("\"{}/", repo_path("models").display()),
        )
        .replace(
            "[disturbance.rotor]\n",
            "[disturbance.rotor]\nramp_from_rpm = 3000.0\nramp_to_rpm = 6000.0\nramp_start_s = 0.3\nramp_duration_s = 3.7\n",
        )
        .replace("[simulation]", "[disturbance.gimbal]\nrate_deg_s = 0.0\n\n[simulation]");
    let p = dir.join("runup.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_run_with_a_speed_ramp_writes_the_transmitted_force_and_acceleration_waterfalls() {
    let dir = tempfile::tempdir().unwrap();
    let sc = isolator_runup(dir.path());
    let out = dir.path().join("out");
    let o = run_mvis(
        EXE,
        &[
            "run",
            sc.to_str().unwrap(),
            "--json",
            "--quiet",
            "--no-mcap",
            "--no-rerun",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let w = &v["cmg_run"]["waterfall"];
    let names: Vec<&str> = w["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["channel"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["base_force", "payload_acceleration"]);
    for n in &names {
        assert!(out.join(format!("waterfall_{n}.png")).exists());
    }
    let bin = w["bin_hz"].as_f64().unwrap();
    let wf = read_waterfall(&out.join("waterfall.csv"));
    // The segments start after the settle time.
    let settle = v["cmg_run"]["settle_s"].as_f64().unwrap();
    let base = &wf["base_force"];
    assert!(base[0].0 > settle);
    // The spin line's ridge in the transmitted force (between 0.75 and 1.5 f_s, clear of
    // the 0.57× harmonic and the isolator's modes below 20 Hz) follows f_s within one bin.
    for (t, speed, bins) in base {
        let f_s = speed / 60.0;
        let (f, _) = peak_in(bins, 0.75 * f_s, 1.5 * f_s);
        assert!((f - f_s).abs() <= bin, "{t} s: {f} Hz vs f_s {f_s} Hz");
    }
}

/// Pins two review findings: a near-step ramp asked for a 44 µs segment and wrote no
/// waterfall; a later run without a waterfall left the previous run's files beside its own
/// summary.
#[test]
fn a_step_in_speed_still_has_a_waterfall_and_a_later_run_leaves_no_stale_one() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("step.toml");
    std::fs::write(
        &sc,
        runup().replace("ramp_duration_s = 4.0", "ramp_duration_s = 1e-6"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let v = disturbance(&sc, &out);
    assert!(
        (v["waterfall"]["segment_s"].as_f64().unwrap() - 8.0 / 256.0).abs() < 1e-12,
        "{v}"
    );
    assert!(out.join("waterfall.csv").exists());
    let v = disturbance(&repo_path("scenarios/disturbance/hr16_wheel.toml"), &out);
    assert!(v.get("waterfall").is_none());
    assert!(!out.join("waterfall.csv").exists());
    assert!(!out.join("waterfall_force.png").exists());
}
