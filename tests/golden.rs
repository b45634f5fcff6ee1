//! Transmissibility regression tests: every reference design in `scenarios/reference/` and
//! the default scenario against the curves the code produced when they were blessed
//! (`tests/golden/`), through `mvis transmissibility` and `mvis compare` exactly as a user's
//! CI would run them. These compare the code with its own earlier output (the physics is
//! checked against independent references elsewhere); a difference is a change of model or
//! design.
//!
//! Tolerances: 0.01 dB, 0.1° and 0.001 THD above the 80 dB floor (the linear FRF is
//! deterministic to rounding; the stepped sine to its settling tolerance). Regenerate on
//! purpose only: `MVIS_BLESS=1 cargo test --release --test golden` writes the files and
//! fails with "blessed, re-run"; then add a line to tests/golden/README.md saying why.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{repo_path, run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

fn regression(scenario: &str, golden: &str, extra: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec![
        "transmissibility",
        scenario,
        "--out",
        dir.path().to_str().unwrap(),
        "--quiet",
        "--no-mcap",
        "--no-rerun",
    ];
    args.extend_from_slice(extra);
    let o = run_mvis(EXE, &args);
    assert!(o.status.success(), "{scenario}: {}", stderr(&o));
    let new = dir.path().join("transmissibility.csv");
    let golden = repo_path(golden);
    if std::env::var_os("MVIS_BLESS").is_some() {
        // The file must be one `compare` accepts (finite, no duplicates) before it is kept.
        let o = run_mvis(
            EXE,
            &[
                "compare",
                new.to_str().unwrap(),
                new.to_str().unwrap(),
                "--quiet",
            ],
        );
        assert!(
            o.status.success(),
            "refusing to bless {}: {}",
            new.display(),
            stderr(&o)
        );
        std::fs::copy(&new, &golden).unwrap();
        panic!(
            "blessed {}, re-run without MVIS_BLESS (and say why in tests/golden/README.md)",
            golden.display()
        );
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
            "--tolerance-thd",
            "0.001",
            "--strict",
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
fn regression_dashpot_cubic() {
    regression(
        "scenarios/reference/dashpot_cubic.toml",
        "tests/golden/dashpot_cubic.csv",
        &[],
    );
}

#[test]
fn regression_three_parameter_cubic() {
    regression(
        "scenarios/reference/three_parameter_cubic.toml",
        "tests/golden/three_parameter_cubic.csv",
        &[],
    );
}

#[test]
fn regression_fluid_linear_cubic() {
    regression(
        "scenarios/reference/fluid_linear_cubic.toml",
        "tests/golden/fluid_linear_cubic.csv",
        &[],
    );
}

#[test]
fn regression_fluid_entrance_cubic() {
    regression(
        "scenarios/reference/fluid_entrance_cubic.toml",
        "tests/golden/fluid_entrance_cubic.csv",
        &[],
    );
}

#[test]
fn regression_fluid_linear_general() {
    regression(
        "scenarios/reference/fluid_linear_general.toml",
        "tests/golden/fluid_linear_general.csv",
        &[],
    );
}

#[test]
fn regression_three_parameter_general() {
    regression(
        "scenarios/reference/three_parameter_general.toml",
        "tests/golden/three_parameter_general.csv",
        &[],
    );
}

/// Motion kind, linear spacing, an input subset, a reference point off the COM, two
/// amplitudes, the stepped sine: and on one thread (the results do not depend on it).
#[test]
fn regression_motion_three_parameter_cubic_single_thread() {
    regression(
        "scenarios/reference/motion_three_parameter_cubic.toml",
        "tests/golden/motion_three_parameter_cubic.csv",
        &["--threads", "1"],
    );
}

/// Explicit frequencies, an input subset, a reference point, two amplitudes of the
/// equivalent-linear entrance law.
#[test]
fn regression_fluid_entrance_explicit_frequencies_two_amplitudes() {
    regression(
        "scenarios/reference/fluid_entrance_explicit.toml",
        "tests/golden/fluid_entrance_explicit.csv",
        &[],
    );
}

/// The default scenario's [transmissibility]: the linear FRF and the time-domain stepped
/// sine (deterministic whatever the thread count).
#[test]
fn regression_default_scenario_linear_and_time_domain() {
    regression("scenarios/default.toml", "tests/golden/default.csv", &[]);
}

fn compare_json(golden: &str, new: &str, extra: &[&str]) -> (Option<i32>, Value) {
    let mut args = vec!["compare", golden, new, "--json"];
    args.extend_from_slice(extra);
    let o = run_mvis(EXE, &args);
    (
        o.status.code(),
        serde_json::from_str(&stdout(&o)).unwrap_or(Value::Null),
    )
}

/// A 5 % damping change fails, and the report names the physically changed pairs first
/// (diagonal and rocking terms, compared in dB), never a round-off row.
#[test]
fn compare_fails_on_a_changed_design_with_the_changed_pairs_first() {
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
            "--no-mcap",
            "--no-rerun",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let golden = repo_path("tests/golden/three_parameter_cubic.csv");
    let new = dir.path().join("transmissibility.csv");
    let (code, v) = compare_json(golden.to_str().unwrap(), new.to_str().unwrap(), &[]);
    assert_eq!(code, Some(1), "a 5 % damping change must fail at 0.1 dB");
    assert_eq!(v["pass"], false);
    assert!(v["failures"].as_u64().unwrap() > 0);
    let worst = v["worst"].as_array().unwrap();
    for w in worst.iter().take(5) {
        assert_eq!(w["compared"], "db", "{w}");
        assert!(w["significance"].as_f64().unwrap() > 1.0, "{w}");
        let pair = w["pair"].as_str().unwrap();
        // A translation pair of the same axis, or the rotational pair it couples to.
        assert!(pair.starts_with("force linear "), "{pair}");
    }
    // The table: the summary line and the FAIL flag on the first row.
    let o = run_mvis(
        EXE,
        &["compare", golden.to_str().unwrap(), new.to_str().unwrap()],
    );
    let out = stdout(&o);
    let first = out.lines().nth(2).unwrap();
    assert!(first.ends_with("FAIL"), "{out}");
    assert!(
        out.contains("FAILED:") && out.contains("rows beyond tolerance"),
        "{out}"
    );
}
