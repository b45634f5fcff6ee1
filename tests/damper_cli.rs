//! `mvis damper` end to end: the summary.json contract, the paper's numbers through the CLI,
//! the files written, bad input, and determinism across thread counts.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{list_dir, repo_path, run_mvis, run_mvis_env, stderr, stdout};
use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

fn run_json(scenario: &str, out: &std::path::Path) -> Value {
    let o = run_mvis(
        EXE,
        &[
            "damper",
            scenario,
            "--out",
            out.to_str().unwrap(),
            "--json",
            "--quiet",
        ],
    );
    assert!(
        o.status.success(),
        "mvis damper {scenario} failed: {}",
        stderr(&o)
    );
    serde_json::from_str(&stdout(&o)).expect("--json prints summary.json")
}

fn case<'a>(v: &'a Value, name: &str) -> &'a Value {
    v["cases"]
        .as_array()
        .expect("cases is an array")
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("case {name} present"))
}

fn num(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{path:?} is a number in {v}"))
}

#[test]
fn summary_json_has_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    let v = run_json("scenarios/paper/table4.toml", dir.path());
    let on_disk: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(v, on_disk, "--json prints exactly summary.json");
    for c in v["cases"].as_array().unwrap() {
        for k in ["name", "frequency_hz", "amplitude_m", "root_case"] {
            assert!(!c[k].is_null(), "{k}");
        }
        assert!(
            ["complex", "distinct_real", "repeated"].contains(&c["root_case"].as_str().unwrap())
        );
        for block in ["linear", "equivalent_linear"] {
            for k in [
                "force_amplitude_n",
                "stiffness_n_per_m",
                "damping_n_s_per_m",
                "energy_per_cycle_j",
            ] {
                assert!(c[block][k].is_f64(), "{block}.{k}");
            }
        }
        for k in ["force_amplitude_n", "energy_per_cycle_j"] {
            assert!(c["time_domain"][k].is_f64(), "time_domain.{k}");
        }
    }
}

#[test]
fn paper_table4_through_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let v = run_json("scenarios/paper/table4.toml", dir.path());
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    for (name, lin) in [
        ("table4_case1_1hz", 7.0),
        ("table4_case2_5hz", 35.0),
        ("table4_case3_50hz", 361.0),
    ] {
        let f = num(case(&v, name), &["linear", "force_amplitude_n"]);
        assert!(rel(f, lin) < 0.01, "{name}: linear {f}");
    }
    for (name, nl) in [("table4_case2_5hz", 42.0), ("table4_case3_50hz", 751.0)] {
        let f = num(case(&v, name), &["equivalent_linear", "force_amplitude_n"]);
        assert!(rel(f, nl) < 0.01, "{name}: equivalent-linear {f}");
    }
    // Time domain, DESIGN.md §2: 41.7 N and 715.6 N.
    let f = num(
        case(&v, "table4_case3_50hz"),
        &["time_domain", "force_amplitude_n"],
    );
    assert!(rel(f, 715.6) < 2e-3, "time domain {f}");
    // Loop area of the linear steady state is π·c·ω·x0² (the summary reports both).
    let c = case(&v, "table4_case3_50hz");
    let e = num(c, &["linear", "energy_per_cycle_j"]);
    let expected = std::f64::consts::PI
        * num(c, &["linear", "damping_n_s_per_m"])
        * 2.0
        * std::f64::consts::PI
        * 50.0
        * 1e-6;
    assert!(rel(e, expected) < 1e-12);
}

#[test]
fn paper_table2_through_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let v = run_json("scenarios/paper/table2.toml", dir.path());
    for (nu, paper) in [(700, 1772.0), (800, 1812.0), (900, 1841.0), (1000, 1873.0)] {
        let f = num(
            case(&v, &format!("table2_{nu}cst")),
            &["linear", "force_amplitude_n"],
        );
        assert!((f / paper - 1.0).abs() < 0.007, "{nu} cSt: {f}");
    }
}

#[test]
fn every_paper_scenario_runs_and_writes_its_figures() {
    let scenarios = list_dir(&repo_path("scenarios/paper"));
    assert!(scenarios.len() >= 8, "{scenarios:?}");
    for s in scenarios.iter().filter(|s| s.ends_with(".toml")) {
        let dir = tempfile::tempdir().unwrap();
        let v = run_json(&format!("scenarios/paper/{s}"), dir.path());
        let files = list_dir(dir.path());
        let cases = v["cases"].as_array().unwrap();
        for c in cases {
            let name = c["name"].as_str().unwrap();
            for suffix in [".csv", "_force.svg", "_hysteresis.svg"] {
                assert!(
                    files.contains(&format!("{name}{suffix}")),
                    "{s}: {name}{suffix} in {files:?}"
                );
            }
            let csv = std::fs::read_to_string(dir.path().join(format!("{name}.csv"))).unwrap();
            let header = csv.lines().next().unwrap();
            for col in [
                "t_s",
                "x_m",
                "linear_force_n",
                "linear_elastic_n",
                "linear_damping_n",
                "linear_transient_n",
                "entrance_force_n",
                "equivalent_linear_elastic_n",
                "equivalent_linear_damping_n",
                "equivalent_linear_transient_n",
            ] {
                assert!(header.split(',').any(|h| h == col), "{col} in {header}");
            }
            // 5 cycles × 200 rows + the t = 0 row.
            assert_eq!(csv.lines().count(), 1 + 5 * 200 + 1, "{name}");
        }
        if cases.len() > 1 {
            for f in [
                "overlay_hysteresis.svg",
                "overlay_elastic_force.svg",
                "overlay_damping_force.svg",
            ] {
                let text = std::fs::read_to_string(dir.path().join(f)).unwrap();
                assert!(
                    text.starts_with("<svg") && text.contains("<polyline"),
                    "{s}: {f}"
                );
            }
        }
        // Nothing half-written left behind.
        assert!(!files.iter().any(|f| f.contains("partial")), "{files:?}");
    }
}

fn write_bad(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

const GOOD: &str = r#"
[damper]
piston_diameter_m = 0.025
chamber_length_m = 0.05
orifice_diameter_m = 0.002
orifice_length_m = 0.01
density_kg_m3 = 903.0
kinematic_viscosity_cst = 200.0
bulk_modulus_pa = 1e8

[[case]]
name = "a"
amplitude_m = 1e-3
frequency_hz = 50.0
"#;

#[test]
fn bad_input_names_file_field_and_reason_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "unknown_key.toml",
            GOOD.replace(
                "bulk_modulus_pa = 1e8",
                "bulk_modulus_pa = 1e8\nbulk_modulus = 3",
            ),
            vec!["unknown field", "bulk_modulus"],
        ),
        (
            "negative_viscosity.toml",
            GOOD.replace("200.0", "-5.0"),
            vec![
                "negative_viscosity.toml:8:27: damper.kinematic_viscosity_cst",
                "strictly positive",
            ],
        ),
        (
            "bad_override.toml",
            format!("{GOOD}orifice_diameter_m = 0.03\n"),
            vec![
                "bad_override.toml:15:22: case[0]",
                "orifice_diameter_m",
                "smaller than piston_diameter_m",
            ],
        ),
        (
            "zero_frequency.toml",
            GOOD.replace("frequency_hz = 50.0", "frequency_hz = 0.0"),
            vec![
                "zero_frequency.toml:14:16: case[0]",
                "frequency_hz",
                "strictly positive",
            ],
        ),
        (
            "malformed.toml",
            GOOD.replace("name = \"a\"", "name = \"a"),
            vec!["line"],
        ),
        (
            "wrong_type.toml",
            GOOD.replace("amplitude_m = 1e-3", "amplitude_m = \"1 mm\""),
            vec!["amplitude_m"],
        ),
        (
            "missing_field.toml",
            GOOD.replace("density_kg_m3 = 903.0\n", ""),
            vec!["density_kg_m3"],
        ),
        (
            "no_cases.toml",
            GOOD.split("[[case]]").next().unwrap().to_string(),
            vec!["case"],
        ),
    ];
    for (name, text, needles) in cases {
        let path = write_bad(dir.path(), name, &text);
        let out = dir.path().join(format!("out_{name}"));
        let o = run_mvis(EXE, &["damper", &path, "--out", out.to_str().unwrap()]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{name}: exit code; stderr {}",
            stderr(&o)
        );
        let err = stderr(&o);
        assert!(
            err.contains(name),
            "{name}: the message names the file: {err}"
        );
        for n in needles {
            assert!(err.contains(n), "{name}: message lacks {n:?}: {err}");
        }
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(
            !out.join("summary.json").exists(),
            "{name}: no output on bad input"
        );
    }
    let o = run_mvis(EXE, &["damper", "does/not/exist.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("does/not/exist.toml"), "{}", stderr(&o));
}

#[test]
fn outputs_are_identical_whatever_the_thread_count() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let s = "scenarios/paper/table5_case1_diameter.toml";
    for (dir, threads) in [(&a, "1"), (&b, "2")] {
        let o = run_mvis_env(
            EXE,
            &[
                "damper",
                s,
                "--out",
                dir.path().to_str().unwrap(),
                "--quiet",
            ],
            &[("RAYON_NUM_THREADS", threads)],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let files = list_dir(a.path());
    assert_eq!(files, list_dir(b.path()));
    for f in files {
        assert_eq!(
            std::fs::read(a.path().join(&f)).unwrap(),
            std::fs::read(b.path().join(&f)).unwrap(),
            "{f} differs"
        );
    }
}
