//! `mvis transmissibility` on the launch scenarios: the amplitude family's files, the
//! `stable` column, the per-level summary and what it says about the struts (issue 14).

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

#[test]
fn the_launch_family_reports_each_level_with_its_struts_and_stability() {
    let out = tempfile::tempdir().unwrap();
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            "scenarios/launch/sine_qualification.toml",
            "--out",
            out.path().to_str().unwrap(),
            "--no-mcap",
            "--no-rerun",
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let t = &v["transmissibility"];
    assert_eq!(t["excitation"], "acceleration");
    assert!(t["failed_points"].as_array().unwrap().is_empty());
    assert!(t["unstable_points"].as_array().unwrap().is_empty());

    // transmissibility.csv: `stable` is the last column, true for every harmonic-balance row
    // and empty for the methods that do not tell.
    let csv = std::fs::read_to_string(out.path().join("transmissibility.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().ends_with(",thd,settled,stable"));
    let mut hb = 0;
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let stable = *cells.last().unwrap();
        if cells[1] == "harmonic_balance" {
            hb += 1;
            assert_eq!(stable, "true", "{line}");
        } else {
            assert_eq!(stable, "", "{line}");
        }
    }
    assert_eq!(
        hb,
        4 * 6 * 6 * 50,
        "four levels × six inputs × six outputs × 50 frequencies"
    );

    // Per level and input: the translation peak falls and the struts' equivalent damping
    // rises with the level (the entrance effect), the regime turns nonlinear, and the
    // strokes stay inside the small-stroke model (no warning).
    let levels = t["amplitudes"].as_array().unwrap();
    assert_eq!(levels.len(), 4);
    let x_peak = |l: &Value| {
        let p = l["peaks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["input"] == "x")
            .unwrap()
            .clone();
        let damping = p["struts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["equivalent_damping_n_s_per_m"].as_f64().unwrap())
            .fold(0.0, f64::max);
        (p["peak_db"].as_f64().unwrap(), damping)
    };
    for w in levels.windows(2) {
        let (lo, hi) = (x_peak(&w[0]), x_peak(&w[1]));
        assert!(
            hi.0 < lo.0 && hi.1 > lo.1,
            "x peak (dB, c_eq) {lo:?} → {hi:?}"
        );
    }
    for l in levels {
        assert_eq!(l["method"], "harmonic_balance");
        assert_eq!(l["peaks"].as_array().unwrap().len(), 6);
        for p in l["peaks"].as_array().unwrap() {
            assert_eq!(p["struts"].as_array().unwrap().len(), 6, "{p}");
        }
        assert!(l["peak_stroke_fraction"].as_f64().unwrap() < 0.2, "{l}");
    }
    assert!(
        !v["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("stroke")),
        "{}",
        v["warnings"]
    );
    let top = levels.last().unwrap();
    assert!(top["peak_resistance_factor_minus_one"].as_f64().unwrap() >= 0.2);
    assert!(top["regime"].as_str().unwrap().starts_with("nonlinear"));
    assert!(
        levels[0]["regime"]
            .as_str()
            .unwrap()
            .starts_with("micro-vibration")
    );
    // At the lowest level the struts are the linear damper: c_eq within 1 % of
    // A_P²·R_h = 70.3 N·s/m at the 7 Hz peak (its corner K0/c0 is at 640 Hz).
    let c0 = x_peak(&levels[0]).1;
    assert!((70.3..71.0).contains(&c0), "c_eq at the lowest level {c0}");

    // The family's plots.
    for f in [
        "amplitude_family_motion.svg",
        "bode_motion_x.svg",
        "summary.json",
    ] {
        assert!(out.path().join(f).is_file(), "{f}");
    }

    // The human-readable table names each level.
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            "scenarios/launch/force_sine.toml",
            "--out",
            out.path().join("force").to_str().unwrap(),
            "--no-mcap",
            "--no-rerun",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("amplitude family"), "{text}");
    assert!(
        text.contains("regime (harmonic_balance at amplitude 40 N|N·m)"),
        "{text}"
    );
}
