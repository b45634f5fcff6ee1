//! `--json` on `check` and `compare` (every subcommand that prints a result has it): the
//! output is one JSON document on stdout with the documented keys, and the exit code is the
//! same as without `--json`.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{run_mvis, stderr};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

fn json(args: &[&str], code: i32) -> Value {
    let o = run_mvis(EXE, args);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{args:?}: not JSON: {e}"))
}

#[test]
fn check_json_describes_each_kind_of_scenario() {
    let v = json(&["check", "scenarios/default.toml", "--json"], 0);
    assert_eq!(v["kind"], "isolator");
    assert_eq!(v["modes"].as_array().unwrap().len(), 6);
    let dt = v["run_dt_s"].as_f64().unwrap();
    assert!(dt > 0.0 && dt <= v["dt"]["recommended_dt_s"].as_f64().unwrap());
    // The record rate and stride the text states (the JSON had neither): the default
    // records every 16th step of 3.906e-5 s, at 1600 Hz.
    assert_eq!(v["record_rate_hz"], 1600.0);
    let stride = v["record_stride"].as_u64().unwrap();
    assert!(
        (1.0 / (stride as f64 * dt) - 1600.0).abs() < 1e-9,
        "{stride}"
    );
    // Without a disturbance `mvis run` simulates no time series: no run step, rule or work
    // (it stated a 2.5e-4 s step and 4000 steps for nothing).
    let v = json(&["check", "scenarios/launch/force_sine.toml", "--json"], 0);
    assert!(
        v["run_dt_s"].is_null() && v["run_dt_rule"].is_null(),
        "{}",
        v["run_dt_s"]
    );
    assert!(v["expected_work"]["cmg_run_steps"].is_null());
    assert!(v["record_rate_hz"].is_null() && v["record_stride"].is_null());
    let v = json(&["check", "scenarios/paper/table4.toml", "--json"], 0);
    assert_eq!(v["kind"], "damper");
    assert_eq!(v["cases"].as_array().unwrap().len(), 3);
    assert!(v["cases"][0]["oil_stiffness_n_per_m"].as_f64().unwrap() > 0.0);
    let v = json(
        &["check", "scenarios/disturbance/hr16_wheel.toml", "--json"],
        0,
    );
    assert_eq!(v["kind"], "disturbance");
    assert!(!v["lines"].as_array().unwrap().is_empty());
}

#[test]
fn compare_json_reports_pass_and_keeps_the_exit_code() {
    let golden = "tests/golden/fluid_linear_cubic.csv";
    let v = json(&["compare", golden, golden, "--json"], 0);
    assert_eq!(v["pass"], true);
    assert_eq!(v["failures"], 0);
    assert!(v["compared"].as_u64().unwrap() > 100);
    // Against a different design: a regression, exit 1, with the worst rows.
    let v = json(
        &[
            "compare",
            golden,
            "tests/golden/dashpot_cubic.csv",
            "--json",
        ],
        1,
    );
    assert_eq!(v["pass"], false);
    assert!(!v["worst"].as_array().unwrap().is_empty());
}
