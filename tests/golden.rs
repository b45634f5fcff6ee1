//! Transmissibility regression tests: every reference design in `scenarios/reference/` and the
//! default scenario's linear FRF, against the golden CSVs in `tests/golden/`, through
//! `mvis transmissibility` and `mvis compare` exactly as a user's CI would run them.
//!
//! Tolerances: 0.01 dB and 0.1° (the linear FRF is deterministic to rounding; anything
//! larger is a change of model or design). Regenerate on purpose only, with
//! `MVIS_BLESS=1 cargo test --release --test golden` and a note in tests/golden/README.md.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{repo_path, run_mvis, stderr, stdout};

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

fn check(scenario: &str, golden: &str, extra: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec![
        "transmissibility",
        scenario,
        "--out",
        dir.path().to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = run_mvis(EXE, &args);
    assert!(o.status.success(), "{scenario}: {}", stderr(&o));
    let new = dir.path().join("transmissibility.csv");
    let golden = repo_path(golden);
    if std::env::var_os("MVIS_BLESS").is_some() {
        std::fs::copy(&new, &golden).unwrap();
        eprintln!("blessed {}", golden.display());
        return;
    }
    assert!(
        golden.exists(),
        "{} is missing: run MVIS_BLESS=1 cargo test --release --test golden",
        golden.display()
    );
    let o = run_mvis(
        EXE,
        &[
            "compare",
            golden.to_str().unwrap(),
            new.to_str().unwrap(),
            "--tolerance-db",
            "0.01",
            "--tolerance-deg",
            "0.1",
        ],
    );
    assert!(
        o.status.success(),
        "{scenario} drifted from {}:\n{}",
        golden.display(),
        stdout(&o)
    );
}

#[test]
fn golden_dashpot_cubic() {
    check(
        "scenarios/reference/dashpot_cubic.toml",
        "tests/golden/dashpot_cubic.csv",
        &[],
    );
}

#[test]
fn golden_three_parameter_cubic() {
    check(
        "scenarios/reference/three_parameter_cubic.toml",
        "tests/golden/three_parameter_cubic.csv",
        &[],
    );
}

#[test]
fn golden_fluid_linear_cubic() {
    check(
        "scenarios/reference/fluid_linear_cubic.toml",
        "tests/golden/fluid_linear_cubic.csv",
        &[],
    );
}

#[test]
fn golden_fluid_entrance_cubic() {
    check(
        "scenarios/reference/fluid_entrance_cubic.toml",
        "tests/golden/fluid_entrance_cubic.csv",
        &[],
    );
}

#[test]
fn golden_fluid_linear_general() {
    check(
        "scenarios/reference/fluid_linear_general.toml",
        "tests/golden/fluid_linear_general.csv",
        &[],
    );
}

#[test]
fn golden_three_parameter_general() {
    check(
        "scenarios/reference/three_parameter_general.toml",
        "tests/golden/three_parameter_general.csv",
        &[],
    );
}

#[test]
fn golden_default_scenario_linear() {
    // The default scenario's [transmissibility] includes the time domain; its golden file
    // holds the full result (linear and stepped sine), compared at the same tolerance: the
    // stepped sine is deterministic whatever the thread count.
    check("scenarios/default.toml", "tests/golden/default.csv", &[]);
}

#[test]
fn compare_fails_with_a_readable_table_on_a_changed_design() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_path("scenarios/reference/three_parameter_cubic.toml"))
        .unwrap()
        .replace("damping_n_s_per_m = 400.0", "damping_n_s_per_m = 380.0");
    let p = dir.path().join("changed.toml");
    std::fs::write(&p, text).unwrap();
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            p.to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let golden = repo_path("tests/golden/three_parameter_cubic.csv");
    let o = run_mvis(
        EXE,
        &[
            "compare",
            golden.to_str().unwrap(),
            dir.path().join("transmissibility.csv").to_str().unwrap(),
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "a 5 % damping change must fail at 0.1 dB"
    );
    let out = stdout(&o);
    assert!(
        out.contains("FAIL") && out.contains("rows beyond tolerance") && out.contains("Δ dB"),
        "{out}"
    );
    // Malformed CSV: exit 2 with the line.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "kind,method,input,output,frequency_hz,excitation_amplitude,magnitude,phase_deg,thd\nforce,linear,fx,fx,abc,1,1,0,0\n").unwrap();
    let o = run_mvis(
        EXE,
        &["compare", golden.to_str().unwrap(), bad.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("line 2") && stderr(&o).contains("frequency_hz"),
        "{}",
        stderr(&o)
    );
}
