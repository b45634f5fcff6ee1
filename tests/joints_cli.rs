//! Flexure joints end to end (issue 16): `scenarios/hexapod/flexure_joints.toml` stiffens the
//! default design's rocking modes in `mvis modes` and its static stiffness in `mvis check`,
//! runs in the time domain, and a negative joint stiffness is refused at its key
//! (file:line:column), in `[strut]` and in `[[strut.override]]`.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::Path;

use mvis_test_support::{assert_refused_at, repo_path, run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");
const JOINTS: &str = "scenarios/hexapod/flexure_joints.toml";

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn lowest_mode_hz(scenario: &Path, out: &Path) -> f64 {
    let o = run_mvis(
        EXE,
        &["modes", s(scenario), "--json", "--quiet", "--out", s(out)],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    v["modes"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|m| m["frequency_hz"].as_f64())
        .filter(|f| *f > 0.0)
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn flexure_joints_stiffen_the_rocking_modes_and_run_in_the_time_domain() {
    let dir = tempfile::tempdir().unwrap();
    let with = lowest_mode_hz(&repo_path(JOINTS), &dir.path().join("a"));
    let without = lowest_mode_hz(&repo_path("scenarios/default.toml"), &dir.path().join("b"));
    assert!(
        with > 1.05 * without,
        "{with} Hz with joints, {without} Hz without"
    );
    let out = dir.path().join("run");
    let o = run_mvis(
        EXE,
        &[
            "run",
            s(&repo_path(JOINTS)),
            "--quiet",
            "--no-mcap",
            "--no-rerun",
            "--out",
            s(&out),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("summary.json").exists());
}

#[test]
fn a_negative_joint_stiffness_is_refused_at_its_key() {
    let dir = tempfile::tempdir().unwrap();
    let models = repo_path("models");
    let base = std::fs::read_to_string(repo_path(JOINTS))
        .unwrap()
        .replace("\"../../models/", &format!("\"{}/", models.display()));
    for (i, (from, to, key)) in [
        (
            "joint_bending_stiffness_n_m_per_rad = 50.0",
            "joint_bending_stiffness_n_m_per_rad = -50.0",
            "strut.joint_bending_stiffness_n_m_per_rad",
        ),
        (
            "[base]",
            "[[strut.override]]\nindex = 2\njoint_torsion_stiffness_n_m_per_rad = -1.0\n\n[base]",
            "strut.override[0].joint_torsion_stiffness_n_m_per_rad",
        ),
        // A clamp, not a flexure (review finding: 1e30 was blamed on simulation.duration_s,
        // 1e200 ended in the eigensolver with exit 1).
        (
            "joint_bending_stiffness_n_m_per_rad = 50.0",
            "joint_bending_stiffness_n_m_per_rad = 1e30",
            "strut.joint_bending_stiffness_n_m_per_rad",
        ),
    ]
    .iter()
    .enumerate()
    {
        assert!(base.contains(from), "{from}");
        let text = base.replacen(from, to, 1);
        let line = text
            .lines()
            .position(|l| l.starts_with(key.rsplit('.').next().unwrap()) && to.contains(l))
            .unwrap()
            + 1;
        assert_refused_at(EXE, "run", dir.path(), i, &text, key, line);
    }
}
