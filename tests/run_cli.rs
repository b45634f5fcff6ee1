//! `mvis run` on the default scenario: the design targets of the default CMG isolator, the
//! outputs a user gets, and identical results whatever the thread count.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{list_dir, repo_path, run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

#[test]
fn default_run_meets_its_design_targets_and_is_thread_count_independent() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let o = run_mvis(
        EXE,
        &[
            "run",
            "--out",
            a.path().to_str().unwrap(),
            "--json",
            "--quiet",
            "--threads",
            "2",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["command"], "run");
    assert_eq!(v["modes"].as_array().unwrap().len(), 6);
    // A force excitation is said to be one (it read `displacement`, the motion key's default).
    assert_eq!(v["transmissibility"]["excitation"], "force");
    // The recordings hold time series, at the rate the plan chose.
    assert_eq!(v["recording"]["time_series"], true);
    assert_eq!(v["recording"]["rate_hz"].as_f64(), Some(1600.0));
    // CMG run: the 100 Hz spin line is attenuated by ≥ 20 dB against a rigid mount, and the
    // run is in the micro-vibration regime.
    let c = &v["cmg_run"];
    // The step's rule gives the count it makes (it said 40 per period for 41.97).
    assert!(
        c["dt_rule"]
            .as_str()
            .unwrap()
            .contains("40 steps per period of the top line (610.0 Hz), made a whole number of steps per record interval: now 41.97"),
        "{}",
        c["dt_rule"]
    );
    assert!(c["regime"].as_str().unwrap().starts_with("micro-vibration"));
    // `mvis check` states the dt this run uses.
    let check = run_mvis(EXE, &["check", "scenarios/default.toml"]);
    let said = format!("mvis run uses {:.3e} s", c["dt_s"].as_f64().unwrap());
    assert!(stdout(&check).contains(&said), "{said}: {}", stdout(&check));
    // … and the record rate it gives (check named the snap to the record interval only).
    assert!(
        stdout(&check).contains("it records at 1600.0 Hz, every 16 steps"),
        "{}",
        stdout(&check)
    );
    // summary.json's dt block describes the run's step (it paired it with the modal
    // check's 200 steps per period of the recommended step).
    let d = &v["dt"];
    let per_period =
        1.0 / (d["dt_s"].as_f64().unwrap() * d["highest_frequency_hz"].as_f64().unwrap());
    assert!(
        (d["steps_per_period"].as_f64().unwrap() / per_period - 1.0).abs() < 1e-12,
        "{d}"
    );
    assert!(c["peak_resistance_factor_minus_one"].as_f64().unwrap() < 0.01);
    let spin = c["lines"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| (l["frequency_hz"].as_f64().unwrap() - 100.0).abs() < 1e-6)
        .unwrap();
    assert!(
        spin["force_attenuation_db"].as_f64().unwrap() <= -20.0,
        "{spin}"
    );
    assert!(
        spin["moment_attenuation_db"].as_f64().unwrap() <= -20.0,
        "{spin}"
    );
    // Transmissibility: translations have their corner in 5–20 Hz and peak ≤ 10 dB; every
    // diagonal pair is ≤ 10 dB at its peak.
    let pairs = v["transmissibility"]["pairs"].as_array().unwrap();
    for p in pairs
        .iter()
        .filter(|p| p["input"] == p["output"] && p["method"] == "linear")
    {
        assert!(p["peak_db"].as_f64().unwrap() <= 10.0, "{p}");
        if ["fx", "fy", "fz"].contains(&p["input"].as_str().unwrap()) {
            let corner = p["corner_frequency_hz"].as_f64().unwrap();
            assert!((5.0..=20.0).contains(&corner), "{p}");
            let at100 = p["attenuation_db"][0]["magnitude_db"].as_f64().unwrap();
            assert!(at100 <= -20.0, "{p}");
        }
    }
    let files = list_dir(a.path());
    for f in [
        "summary.json",
        "transmissibility.csv",
        "bode_force.svg",
        "bode_force_fx.svg",
        "cmg_spectra.csv",
        "cmg_spectrum.svg",
    ] {
        assert!(files.contains(&f.to_string()), "{f} in {files:?}");
    }
    let o = run_mvis(
        EXE,
        &[
            "run",
            "--out",
            b.path().to_str().unwrap(),
            "--quiet",
            "--threads",
            "1",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["summary.json", "transmissibility.csv", "cmg_spectra.csv"] {
        assert_eq!(
            std::fs::read(a.path().join(f)).unwrap(),
            std::fs::read(b.path().join(f)).unwrap(),
            "{f} depends on the thread count"
        );
    }
}

#[test]
fn run_rejects_a_scenario_without_an_isolator() {
    let o = run_mvis(EXE, &["run", "scenarios/paper/table4.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("table4.toml") && stderr(&o).contains("unknown field"),
        "{}",
        stderr(&o)
    );
}

/// An acceleration-specified amplitude family through `mvis transmissibility`: every row of
/// the table names its level and unit, the regime lines too, and summary.json states the
/// excitation.
#[test]
fn an_acceleration_amplitude_family_prints_each_level_with_its_unit() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(repo_path("scenarios/reference/fluid_entrance_cubic.toml"))
        .unwrap();
    let head = base.split("[transmissibility]").next().unwrap();
    let text = format!(
        "{head}[base]\nkind = \"prescribed\"\n\n[transmissibility]\nkind = \"motion\"\nexcitation = \"acceleration\"\nexcitation_amplitudes = [0.5, 20.0]\nmethods = [\"linear\", \"equivalent_linear\"]\ninputs = [\"z\"]\nstart_hz = 1.0\nstop_hz = 100.0\npoints = 30\n"
    );
    let sc = dir.path().join("acc.toml");
    std::fs::write(&sc, text).unwrap();
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            sc.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
            "--no-mcap",
            "--no-rerun",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("amp. [m/s²|rad/s²]"), "{out}");
    assert!(
        out.lines()
            .any(|l| l.trim_start().starts_with("20 ") && l.contains("equivalent_linear")),
        "{out}"
    );
    assert!(
        out.contains("regime (equivalent_linear at amplitude 20 m/s²|rad/s²)"),
        "{out}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("o/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["transmissibility"]["excitation"], "acceleration");
}

/// Pins review findings on `mvis run`'s console: the modes table gave f_n and ζ only (mode 1,
/// the rotor's precession, read as one more 3.4 Hz mode; `mvis modes` has the shapes), the
/// regime printed the default's orifice Re 1.8e-3 as "0.000", and the line table's dB
/// columns did not say what they divide.
#[test]
fn the_run_console_says_what_each_mode_moves() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml")).unwrap();
    let head = text.split("[transmissibility]").next().unwrap();
    let text = head
        .replace("duration_s = 4.0", "duration_s = 1.5")
        .replace("models/", &format!("{}/", repo_path("models").display()))
        .replace("../", "");
    let sc = dir.path().join("short.toml");
    std::fs::write(&sc, &text).unwrap();
    let o = run_mvis(
        EXE,
        &[
            "run",
            sc.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
            "--no-mcap",
            "--no-rerun",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let mode = |n: usize| {
        out.lines()
            .find(|l| l.trim_start().starts_with(&format!("{n} ")))
            .unwrap_or_default()
            .to_string()
    };
    assert!(mode(1).ends_with("rx ry (whirl)"), "{out}");
    assert!(mode(3).ends_with(" z"), "{out}");
    assert!(mode(6).ends_with(" rz"), "{out}");
    assert!(!out.contains("orifice Re 0.000,"), "{out}");
    assert!(out.contains("20·log10(isolated/rigid)"), "{out}");
    // The spectrum figure says what its curves and markers are (a marker √2 below its curve's
    // peak read as an error).
    let svg = std::fs::read_to_string(dir.path().join("o/cmg_spectrum.svg")).unwrap();
    assert!(
        svg.contains("(RSS of the axes)") && svg.contains("(vector amplitude"),
        "cmg_spectrum.svg"
    );
}

/// Pins a review finding: the starter scenario `mvis init` writes failed its own check
/// (`settle_s = 0.5 s` against four decay times, 5.5 s, of its 0.97 Hz rocking mode): the
/// first thing a newcomer runs warned about the template.
#[test]
fn the_starter_scenario_passes_its_own_check() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("starter");
    let o = run_mvis(EXE, &["init", d.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run_mvis(
        EXE,
        &["check", d.join("scenario.toml").to_str().unwrap(), "--json"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["warnings"], serde_json::json!([]), "{}", v["warnings"]);
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("warning"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
