//! The oil's temperature end to end (issue 16, DESIGN.md §11): `temperature_c` sets the
//! viscosity the model uses by Andrade's law (checked here against the law written out
//! independently), `mvis check` prints it, a design at −20 °C gives the same transmissibility
//! as the same design with that viscosity typed in, the thermal study runs, and impossible
//! temperatures and coefficients are refused at their key.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::Path;

use mvis_test_support::{assert_refused_at, repo_path, run_mvis, stderr, stdout};

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// ν(T) of PDMS (VTC 0.6) from 1000 cSt at 25 °C, written out from DESIGN.md §11.
fn andrade_cst(t_c: f64) -> f64 {
    let b = (1.0_f64 - 0.6).ln() / (1.0 / 372.05 - 1.0 / 310.95);
    1000.0 * (b * (1.0 / (t_c + 273.15) - 1.0 / 298.15)).exp()
}

fn default_with(from: &str, to: &str) -> String {
    // Written elsewhere: its relative paths made absolute.
    let models = repo_path("models");
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml"))
        .unwrap()
        .replace("\"../models/", &format!("\"{}/", models.display()));
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

#[test]
fn check_prints_the_viscosity_at_the_oils_temperature() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cold.toml");
    std::fs::write(
        &p,
        default_with("temperature_c = 25.0", "temperature_c = -20.0"),
    )
    .unwrap();
    let o = run_mvis(EXE, &["check", s(&p)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let line = out
        .lines()
        .find(|l| l.starts_with("damper oil (every strut):"))
        .unwrap_or_else(|| panic!("{out}"));
    let nu: f64 = line
        .split("ν = ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let expected = andrade_cst(-20.0);
    assert!(
        (nu / expected - 1.0).abs() < 1e-4,
        "{line}: expected {expected}"
    );
    assert!((expected / 1000.0 - 2.8).abs() < 0.05, "{expected}");
    assert!(line.contains("at -20 °C"), "{line}");
}

/// The temperature only sets the viscosity: a design at −20 °C and the same design with
/// ν(−20 °C) typed in (at its reference) give the same transmissibility to the last digit.
#[test]
fn a_cold_design_equals_the_design_with_its_cold_viscosity() {
    let dir = tempfile::tempdir().unwrap();
    let nu = andrade_cst(-20.0);
    let cold = default_with("temperature_c = 25.0", "temperature_c = -20.0");
    // Typed in: ν(−20 °C) at the reference temperature (the temperature keys at 25 °C).
    let typed = default_with(
        "kinematic_viscosity_cst = 1000.0",
        &format!("kinematic_viscosity_cst = {nu:?}"),
    );
    let warm = default_with("temperature_c = 25.0", "temperature_c = 25.0");
    let mut csv = Vec::new();
    for (name, text) in [("cold", &cold), ("typed", &typed), ("warm", &warm)] {
        let p = dir.path().join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        let out = dir.path().join(name);
        let o = run_mvis(
            EXE,
            &[
                "transmissibility",
                s(&p),
                "--quiet",
                "--no-rerun",
                "--out",
                s(&out),
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        csv.push(out.join("transmissibility.csv"));
    }
    // mvis compare: the cold design equals the typed one (the linear and time-domain rows;
    // Andrade's exponential and the typed decimal differ in the last bits at most) ...
    let o = run_mvis(EXE, &["compare", s(&csv[1]), s(&csv[0])]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    let report = stdout(&o);
    assert!(report.contains("ok: 0 of"), "{report}");
    // ... and the temperature matters: the 25 °C design fails against it.
    let o = run_mvis(EXE, &["compare", s(&csv[2]), s(&csv[0])]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
}

#[test]
fn the_thermal_study_runs_and_the_temperature_moves_the_design() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("thermal");
    let o = run_mvis(
        EXE,
        &[
            "study",
            s(&repo_path("studies/thermal_sweep.toml")),
            "--out",
            s(&out),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[1], "strut.damper.temperature_c");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 17);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let peak: Vec<f64> = rows
        .iter()
        .map(|r| r[col("peak_z_db")].parse().unwrap())
        .collect();
    let (lo, hi) = peak
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(*p), b.max(*p))
        });
    assert!(hi - lo > 0.5, "the axial peak barely moves: {peak:?}");
    assert!(out.join("metric_peak_z_db.svg").exists());
}

#[test]
fn impossible_temperatures_and_coefficients_are_refused_at_their_key() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (from, to, key)) in [
        (
            "temperature_c = 25.0",
            "temperature_c = -300.0",
            "strut.damper.temperature_c",
        ),
        (
            "viscosity_temperature_coefficient = 0.6",
            "viscosity_temperature_coefficient = 1.5",
            "strut.damper.viscosity_temperature_coefficient",
        ),
        (
            "reference_temperature_c = 25.0",
            "reference_temperature_c = -274.0",
            "strut.damper.reference_temperature_c",
        ),
        // Above absolute zero but far beyond the law (ν infinite): named at the temperature,
        // not at the viscosity the file gives (review finding).
        (
            "temperature_c = 25.0",
            "temperature_c = -270.0",
            "strut.damper.temperature_c",
        ),
    ]
    .iter()
    .enumerate()
    {
        let text = default_with(from, to);
        let line = text.lines().position(|l| l.starts_with(to)).unwrap() + 1;
        assert_refused_at(EXE, "run", dir.path(), i, &text, key, line);
    }
    // A damper scenario's case temperature too.
    let text =
        std::fs::read_to_string(repo_path("scenarios/paper/table5_case1_diameter.toml")).unwrap();
    let first_case = text.find("[[case]]").unwrap();
    let name_end = first_case + text[first_case..].find('\n').unwrap() + 1;
    let mut bad = text.clone();
    bad.insert_str(name_end, "temperature_c = -280.0\n");
    let p = dir.path().join("damper.toml");
    std::fs::write(&p, &bad).unwrap();
    let o = run_mvis(EXE, &["damper", s(&p), "--out", s(&dir.path().join("d"))]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("temperature_c"), "{}", stderr(&o));
}

/// Accepted but doubtful, said (review findings): a temperature no damper oil sees, a VTC no
/// damper oil has, and a damper table that a non-fluid law never reads.
#[test]
fn doubtful_oil_values_and_an_unused_damper_table_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to, says) in [
        (
            "temperature_c = 25.0",
            "temperature_c = 200.0",
            "strut.damper.temperature_c = 200 °C is outside",
        ),
        (
            "viscosity_temperature_coefficient = 0.6",
            "viscosity_temperature_coefficient = 0.05",
            "strut.damper.viscosity_temperature_coefficient = 0.05 is outside",
        ),
        (
            "law = \"fluid_entrance\"",
            "law = \"dashpot\"\ndamping_n_s_per_m = 400.0",
            "does not use the [strut.damper] table",
        ),
    ] {
        let p = dir.path().join("w.toml");
        std::fs::write(&p, default_with(from, to)).unwrap();
        let o = run_mvis(EXE, &["check", s(&p)]);
        assert!(o.status.success(), "{to}: {}", stderr(&o));
        let all = stdout(&o) + &stderr(&o);
        assert!(all.contains(says), "{to}: {all}");
    }
}
