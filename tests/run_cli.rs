//! `mvis run` on the default scenario: the design targets of the default CMG isolator, the
//! outputs a user gets, and identical results whatever the thread count.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{list_dir, run_mvis, stderr, stdout};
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
    // CMG run: the 100 Hz spin line is attenuated by ≥ 20 dB against a rigid mount, and the
    // run is in the micro-vibration regime.
    let c = &v["cmg_run"];
    assert!(c["regime"].as_str().unwrap().starts_with("micro-vibration"));
    // `mvis check` states the dt this run uses.
    let check = run_mvis(EXE, &["check", "scenarios/default.toml"]);
    let said = format!("mvis run uses {:.3e} s", c["dt_s"].as_f64().unwrap());
    assert!(stdout(&check).contains(&said), "{said}: {}", stdout(&check));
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
