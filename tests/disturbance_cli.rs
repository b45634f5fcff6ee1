//! `mvis disturbance` end to end: the lines of summary.json against the model, the CSV and
//! plot files, determinism, and bad input.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{list_dir, run_mvis, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

fn run(scenario: &str, dir: &std::path::Path) -> Value {
    let o = run_mvis(
        EXE,
        &[
            "disturbance",
            scenario,
            "--out",
            dir.to_str().unwrap(),
            "--json",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap()
}

#[test]
fn hr16_lines_are_measured_at_their_expected_amplitudes() {
    let dir = tempfile::tempdir().unwrap();
    let v = run("scenarios/disturbance/hr16_wheel.toml", dir.path());
    assert_eq!(v["kind"], "cmg");
    assert!((v["spin_rate_rpm"].as_f64().unwrap() - 6000.0).abs() < 1e-9);
    let lines = v["lines"].as_array().unwrap();
    assert_eq!(
        lines.len(),
        14,
        "imbalance terms plus the 12 harmonics of the table"
    );
    for l in lines {
        for k in ["frequency_hz", "kind", "amplitude"] {
            assert!(!l[k].is_null(), "{k}");
        }
        let (a, m) = (
            l["amplitude"].as_f64().unwrap(),
            l["measured_amplitude"].as_f64().unwrap(),
        );
        assert!((m / a - 1.0).abs() < 5e-3, "{l}");
    }
    let fund = lines
        .iter()
        .find(|l| l["source"] == "static_imbalance")
        .unwrap();
    assert!((fund["frequency_hz"].as_f64().unwrap() - 100.0).abs() < 1e-9);
    assert!((fund["amplitude"].as_f64().unwrap() / 1.90 - 1.0).abs() < 5e-3);
    let files = list_dir(dir.path());
    for f in [
        "disturbance.csv",
        "spectrum.csv",
        "summary.json",
        "disturbance_spectrum.svg",
        "disturbance_time.svg",
    ] {
        assert!(files.contains(&f.to_string()), "{f} in {files:?}");
    }
    let csv = std::fs::read_to_string(dir.path().join("disturbance.csv")).unwrap();
    assert!(csv.starts_with("t_s,fx_n,fy_n,fz_n,mx_n_m,my_n_m,mz_n_m,"));
    assert_eq!(csv.lines().count(), 1 + 20_000);
}

/// Pins a review finding: lines sharing a frequency and kind (an h = 1 harmonic beside the
/// static imbalance, a table's repeated row) each showed the fit's combined amplitude as
/// their "measured" one (1.886 N against the imbalance's 1.895 N, 1.52e-2 against a repeated
/// row's 1.0e-2), reading as errors. Such lines now carry the expected amplitude of them
/// all together (the phasor sum with their phases), which the measurement matches.
#[test]
fn coincident_lines_are_measured_together_and_said_so() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("h.csv"),
        "harmonic,coefficient,kind\n1,1e-6,radial_force\n2.0,1e-6,radial_force\n2.0,1e-6,radial_force\n3.0,1e-6,axial_force\n",
    )
    .unwrap();
    let sc = dir.path().join("coincident.toml");
    std::fs::write(
        &sc,
        "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\nseed = 3\nharmonics_csv = \"h.csv\"\n[simulation]\ndt_s = 1e-4\nduration_s = 1.0\n",
    )
    .unwrap();
    let v = run(sc.to_str().unwrap(), &dir.path().join("o"));
    let lines = v["lines"].as_array().unwrap();
    let at = |f: f64, kind: &str| -> Vec<&Value> {
        lines
            .iter()
            .filter(|l| (l["frequency_hz"].as_f64().unwrap() - f).abs() < 1e-6 && l["kind"] == kind)
            .collect()
    };
    let fundamental = at(100.0, "radial_force");
    let second = at(200.0, "radial_force");
    assert_eq!((fundamental.len(), second.len()), (2, 2), "{lines:?}");
    for l in fundamental.iter().chain(&second) {
        assert_eq!(l["coincident_lines"], 2, "{l}");
        let (c, m) = (
            l["combined_amplitude"].as_f64().unwrap(),
            l["measured_amplitude"].as_f64().unwrap(),
        );
        assert!((m / c - 1.0).abs() < 5e-3, "{l}");
    }
    // Two equal rows at one frequency: their phases differ (seeded), so together they are
    // not twice one, and not one.
    let one = second[0]["amplitude"].as_f64().unwrap();
    let together = second[0]["combined_amplitude"].as_f64().unwrap();
    assert!(
        together > 0.05 * one && together < 1.999 * one,
        "{together} vs {one}"
    );
    // A line of its own has no combined amplitude.
    let axial = at(300.0, "axial_force");
    assert_eq!(axial[0]["coincident_lines"], 1);
    assert!(axial[0].get("combined_amplitude").is_none());
    // The console says it.
    let o = run_mvis(
        EXE,
        &[
            "disturbance",
            sc.to_str().unwrap(),
            "--out",
            dir.path().join("o2").to_str().unwrap(),
        ],
    );
    assert!(
        stdout(&o).contains("(2 radial_force lines at this frequency, measured together:"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn same_scenario_same_bytes() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    run("scenarios/disturbance/cmg_runup.toml", a.path());
    run("scenarios/disturbance/cmg_runup.toml", b.path());
    for f in list_dir(a.path()) {
        assert_eq!(
            std::fs::read(a.path().join(&f)).unwrap(),
            std::fs::read(b.path().join(&f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn bad_disturbance_input_is_rejected_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr99\"\n",
            vec!["disturbance.preset", "hr99"],
        ),
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\n[disturbance.gimbal]\naxis = [0.0, 0.0, 1.0]\n",
            vec!["disturbance.gimbal.axis", "perpendicular"],
        ),
        (
            "[disturbance]\nkind = \"sine\"\nforce_n = [1.0, 0.0, 0.0]\n",
            vec!["disturbance.frequency_hz", "required"],
        ),
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\nspeed = 3\n",
            vec!["unknown field `speed`"],
        ),
        (
            "[disturbance]\nkind = \"cmg\"\n[disturbance.rotor]\nspin_inertia_kg_m2 = 0.1\n",
            vec!["disturbance.rotor.speed_rpm", "required"],
        ),
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\n[[disturbance.harmonic]]\nharmonic = 2.0\ncoefficient = 1e-6\nkind = \"sideways\"\n",
            vec!["disturbance.harmonic[0].kind", "sideways"],
        ),
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\nharmonics_csv = \"nope.csv\"\n",
            vec!["disturbance.harmonics_csv", "nope.csv"],
        ),
        (
            "[simulation]\ndt_s = 1e-4\n",
            vec!["no [disturbance] section"],
        ),
        (
            "[disturbanse]\nkind = \"none\"\n",
            vec!["disturbanse", "unknown field"],
        ),
        // Pins review findings: a value of a harmonics_csv was blamed on the scenario's
        // disturbance.harmonic entry, without the table's line; a coefficient that overflows
        // wrote the CSVs and figures, then failed on summary.json.
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\nharmonics_csv = \"h.csv\"\n",
            vec![
                "h.csv",
                "line 3",
                "harmonic `-2` must be a finite number > 0",
            ],
        ),
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\n[[disturbance.harmonic]]\nharmonic = 2.0\ncoefficient = 1e300\nkind = \"radial_force\"\n",
            vec![
                "disturbance.harmonic",
                "1.000e304 N or N·m at the top speed",
            ],
        ),
        // A second review: 1e150 (a 1e154 N line) still squared finitely and overflowed the
        // fit after the CSVs were written; broadband noise of 1e300 N²/Hz was not bounded.
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\n[[disturbance.harmonic]]\nharmonic = 2.0\ncoefficient = 1e150\nkind = \"radial_force\"\n",
            vec!["disturbance.harmonic", "beyond the 1e6 of any wheel"],
        ),
        // The sine's twin of the bound (it was only a finite sum of squares, which 1e150 N
        // passed, to overflow the fit after the CSVs were written).
        (
            "[disturbance]\nkind = \"sine\"\nfrequency_hz = 50.0\nforce_n = [1e150, 0.0, 0.0]\n",
            vec!["disturbance.force_n", "beyond the 1e6 of any disturbance"],
        ),
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\n[disturbance.broadband]\nforce_psd_n2_per_hz = 1e300\nband_hz = [10.0, 100.0]\n",
            vec![
                "disturbance.broadband.force_psd_n2_per_hz",
                "beyond the 1e6 of any wheel",
            ],
        ),
        // Pins a review finding: broadband noise above Nyquist was written as an aliased
        // spectrum (`mvis run` refused the same band).
        (
            "[disturbance]\nkind = \"cmg\"\npreset = \"hr16_100\"\n[disturbance.broadband]\nforce_psd_n2_per_hz = 1e-6\nband_hz = [10.0, 6000.0]\n[simulation]\ndt_s = 1e-4\n",
            vec![
                "disturbance.broadband.band_hz",
                "Nyquist frequency 5000.0 Hz",
            ],
        ),
    ];
    std::fs::write(
        dir.path().join("h.csv"),
        "harmonic,coefficient,kind\n2.0,1e-6,radial_force\n-2,1e-6,radial_force\n",
    )
    .unwrap();
    for (i, (text, needles)) in cases.iter().enumerate() {
        let p = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let o = run_mvis(
            EXE,
            &[
                "disturbance",
                p.to_str().unwrap(),
                "--out",
                dir.path().join("o").to_str().unwrap(),
            ],
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "case {i}: {err}");
        assert!(
            !dir.path().join("o").join("disturbance.csv").exists(),
            "case {i} wrote outputs"
        );
        assert!(
            // (or the table it reads, which holds the bad value)
            err.contains(&format!("bad{i}.toml")) || err.contains("h.csv: harmonic table"),
            "case {i} names the file: {err}"
        );
        for n in needles {
            assert!(err.contains(n), "case {i} lacks {n:?}: {err}");
        }
        // `mvis check` refuses what `mvis disturbance` refuses.
        let o = run_mvis(EXE, &["check", p.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "check, case {i}: {}", stdout(&o));
    }
}
