//! The flexible wheel end to end (`scenarios/wheel/flexible_wheel.toml`): `mvis modes` lists
//! the rotor's bearing modes with their whirl, the whirl pair brackets the rigid-housing
//! closed form's split, the commands whose time domain does not model the wheel refuse it
//! before writing anything, and a bad wheel key is located.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{repo_path, run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");
const SCENARIO: &str = "scenarios/wheel/flexible_wheel.toml";

fn modes_of(scenario: &std::path::Path, out: &std::path::Path) -> Vec<Value> {
    let o = run_mvis(
        EXE,
        &[
            "modes",
            scenario.to_str().unwrap(),
            "--json",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    v["modes"].as_array().unwrap().clone()
}

fn frequencies(modes: &[Value], whirl: &str) -> Vec<f64> {
    modes
        .iter()
        .filter(|m| m["whirl"] == whirl)
        .map(|m| m["frequency_hz"].as_f64().unwrap())
        .collect()
}

#[test]
fn modes_list_the_wheel_modes_with_their_whirl() {
    let dir = tempfile::tempdir().unwrap();
    let modes = modes_of(&repo_path(SCENARIO), &dir.path().join("a"));
    // Six payload modes and five bearing modes (radial ×2, axial, the whirl pair).
    assert_eq!(modes.len(), 11, "{modes:#?}");
    assert!(modes.iter().all(|m| m["whirl"].is_string()
        && m["wheel_shape_magnitude"].as_array().unwrap().len() == 5
        && m["shape"].as_array().unwrap().len() == 6));
    // With 100 N·m·s on board the payload's own rocking whirls too (precession backward,
    // nutation forward), and so does the rotor's: two of each.
    assert_eq!(frequencies(&modes, "forward").len(), 2, "{modes:#?}");
    assert_eq!(frequencies(&modes, "backward").len(), 2, "{modes:#?}");
    // The radial modes near 300 Hz do not whirl.
    let radial: Vec<&Value> = modes
        .iter()
        .filter(|m| (m["frequency_hz"].as_f64().unwrap() / 320.0 - 1.0).abs() < 0.05)
        .collect();
    assert_eq!(radial.len(), 2, "{modes:#?}");
    assert!(radial.iter().all(|m| m["whirl"] == "none"));
    // The same wheel in a payload 1e6 times heavier (a rigid housing): the whirl pair is the
    // closed form with the scenario's J_s (the preset's 100 N·m·s at 6000 rpm), J_t and k_θ.
    let text = std::fs::read_to_string(repo_path(SCENARIO))
        .unwrap()
        .replace("mass_kg = 24.0", "mass_kg = 2.4e7")
        .replace(
            "inertia_kg_m2 = [[0.42, 0.008, -0.004], [0.008, 0.45, 0.006], [-0.004, 0.006, 0.36]]",
            "inertia_kg_m2 = [[4.2e5, 8e3, -4e3], [8e3, 4.5e5, 6e3], [-4e3, 6e3, 3.6e5]]",
        );
    let heavy = dir.path().join("heavy.toml");
    std::fs::write(&heavy, text).unwrap();
    let modes = modes_of(&heavy, &dir.path().join("b"));
    let h = 100.0;
    let root = (h * h + 4.0 * 0.095 * 3.75e4f64).sqrt();
    let closed = |sign: f64| (sign * h + root) / (2.0 * 0.095) / std::f64::consts::TAU;
    let near = |list: &[f64], target: f64| list.iter().any(|f| (f - target).abs() / target < 1e-3);
    let (fwd, back) = (
        frequencies(&modes, "forward"),
        frequencies(&modes, "backward"),
    );
    assert!(
        near(&fwd, closed(1.0)),
        "forward {fwd:?} vs {}",
        closed(1.0)
    );
    assert!(
        near(&back, closed(-1.0)),
        "backward {back:?} vs {}",
        closed(-1.0)
    );
    // Without the wheel, no whirl key at all (outputs unchanged for every other scenario).
    let modes = modes_of(
        &repo_path("scenarios/hexapod/cubic_dashpot.toml"),
        &dir.path().join("c"),
    );
    assert!(modes[0].get("whirl").is_none());
}

#[test]
fn the_time_domain_refuses_a_flexible_wheel_before_writing_anything() {
    let dir = tempfile::tempdir().unwrap();
    for args in [vec!["run", SCENARIO], vec!["disturbance", SCENARIO]] {
        let out = dir.path().join(args[0]);
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = run_mvis(EXE, &a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("disturbance.wheel") && e.contains("flexible wheel"),
            "{e}"
        );
        // Located at the table (file:line:column).
        assert!(e.contains("flexible_wheel.toml:"), "{e}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // The linear transmissibility runs.
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            SCENARIO,
            "--quiet",
            "--no-rerun",
            "--out",
            dir.path().join("t").to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_bad_wheel_value_names_its_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_path(SCENARIO))
        .unwrap()
        .replace("damping_ratio = 0.02", "damping_ratio = 1.5");
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, &text).unwrap();
    let o = run_mvis(EXE, &["modes", p.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    let line = text
        .lines()
        .position(|l| l.starts_with("damping_ratio = 1.5"))
        .unwrap()
        + 1;
    assert!(
        e.contains("disturbance.wheel.damping_ratio") && e.contains(&format!(":{line}:")),
        "{e}"
    );
}
