//! The flexible wheel end to end (`scenarios/wheel/flexible_wheel.toml`): `mvis modes` lists
//! the rotor's bearing modes with their whirl, the whirl pair brackets the rigid-housing
//! closed form's split, the time domain runs it (mvis run, and mvis disturbance at the
//! housing through the bearings) and refuses a turning gimbal before writing anything, and a
//! bad wheel key is located.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{assert_refused_at, repo_path, run_mvis, stderr, stdout};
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
fn the_time_domain_runs_a_flexible_wheel_and_refuses_it_on_a_turning_gimbal() {
    let dir = tempfile::tempdir().unwrap();
    // mvis run: the CMG run with the rotor on its bearings, at a step that resolves them.
    let out = dir.path().join("run");
    let o = run_mvis(
        EXE,
        &[
            "run",
            SCENARIO,
            "--quiet",
            "--no-rerun",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rule = summary["cmg_run"]["dt_rule"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    assert!(rule.contains("427.7 Hz"), "{rule}");
    // mvis disturbance: the rotor's disturbance at the housing, through the bearings (the
    // static imbalance's 100 Hz line, 1.895 N on the rotor, reaches the housing amplified by
    // the 300 Hz radial mode: 1/(1 − (1/3)²) = 1.125).
    let out = dir.path().join("disturbance");
    let o = run_mvis(
        EXE,
        &[
            "disturbance",
            SCENARIO,
            "--json",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let d: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(
        d["housing_note"].as_str().unwrap().contains("bearings"),
        "{d}"
    );
    let line = d["lines"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["source"] == "static_imbalance")
        .unwrap();
    let ratio = line["measured_amplitude"].as_f64().unwrap() / line["amplitude"].as_f64().unwrap();
    assert!((ratio / 1.125 - 1.0).abs() < 2e-3, "amplification {ratio}");
    // A turning gimbal would turn the bearing axes, which the time domain holds fixed: both
    // refuse it, located at the rate, before writing anything.
    let text = std::fs::read_to_string(repo_path(SCENARIO)).unwrap()
        + "\n[disturbance.gimbal]\naxis = [1.0, 0.0, 0.0]\nrate_deg_s = 5.73\n";
    let p = dir.path().join("gimbal.toml");
    std::fs::write(&p, &text).unwrap();
    let rate_line = text
        .lines()
        .position(|l| l.starts_with("rate_deg_s"))
        .unwrap()
        + 1;
    for command in ["run", "disturbance"] {
        let out = dir.path().join(format!("g_{command}"));
        let o = run_mvis(
            EXE,
            &[command, p.to_str().unwrap(), "--out", out.to_str().unwrap()],
        );
        assert_eq!(o.status.code(), Some(2), "{command}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("disturbance.gimbal.rate_deg_s")
                && e.contains(&format!("gimbal.toml:{rate_line}:")),
            "{command}: {e}"
        );
        assert!(!out.exists(), "{command} wrote {}", out.display());
    }
    // mvis check plans the run, and says what a turning gimbal would meet.
    let o = run_mvis(EXE, &["check", SCENARIO]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("mvis run uses"), "{}", stdout(&o));
    let o = run_mvis(EXE, &["check", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let all = stdout(&o) + &stderr(&o);
    assert!(all.contains("mvis run would refuse this"), "{all}");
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

/// Review findings pinned: a rotor no rigid body has (J_t < J_s/2), bearings so stiff or soft
/// that no step resolves them (they ran for minutes, or gave NaN in summary.json), and a
/// disturbance line above the Nyquist frequency are refused, located at their key, before
/// anything is written; undamped bearings are run but said not to settle.
#[test]
fn impossible_wheels_are_refused_at_their_key_and_undamped_bearings_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(repo_path(SCENARIO)).unwrap();
    let cases = [
        (
            "transverse_inertia_kg_m2 = 0.095",
            "transverse_inertia_kg_m2 = 0.05",
            "run",
            "disturbance.wheel.transverse_inertia_kg_m2",
        ),
        (
            "radial_stiffness_n_per_m = 1.066e7",
            "radial_stiffness_n_per_m = 1e20",
            "disturbance",
            "disturbance.wheel.radial_stiffness_n_per_m",
        ),
        (
            "radial_stiffness_n_per_m = 1.066e7",
            "radial_stiffness_n_per_m = 1e-300",
            "run",
            "disturbance.wheel.radial_stiffness_n_per_m",
        ),
        (
            "duration_s = 7.0",
            "duration_s = 7.0\ndt_s = 1e-2",
            "disturbance",
            "simulation.dt_s",
        ),
    ];
    for (i, (from, to, command, key)) in cases.iter().enumerate() {
        assert!(base.contains(from), "{from}");
        let text = base.replacen(from, to, 1);
        let line = text
            .lines()
            .position(|l| l.starts_with(key.rsplit('.').next().unwrap()))
            .unwrap()
            + 1;
        assert_refused_at(EXE, command, dir.path(), i, &text, key, line);
    }
    let p = dir.path().join("undamped.toml");
    std::fs::write(
        &p,
        base.replacen("damping_ratio = 0.02", "damping_ratio = 0.0", 1),
    )
    .unwrap();
    let out = dir.path().join("u");
    let o = run_mvis(
        EXE,
        &[
            "disturbance",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("do not settle"), "{}", stderr(&o));
}

fn campbell(args: &[&str]) -> std::process::Output {
    let mut a = vec!["campbell"];
    a.extend_from_slice(args);
    run_mvis(EXE, &a)
}

#[test]
fn campbell_writes_the_diagram_its_csv_and_the_crossings() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let scenario = repo_path(SCENARIO);
    let o = campbell(&[
        scenario.to_str().unwrap(),
        "--points",
        "61",
        "--json",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let printed: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(printed, written);
    assert_eq!(printed["rotor"], "flexible");
    // The default range: 0 to the scenario's top speed (the preset's 6000 rpm).
    assert_eq!(printed["from_rpm"], 0.0);
    assert_eq!(printed["to_rpm"], 6000.0);
    // The CSV: the contract's columns, one row per point of the JSON.
    let csv = std::fs::read_to_string(out.join("campbell.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(
        rows.next().unwrap(),
        "speed_rpm,mode,frequency_hz,damping_ratio,whirl"
    );
    let points = printed["points"].as_array().unwrap();
    assert_eq!(rows.count(), points.len());
    // At the scenario's own speed the diagram's modes are `mvis modes`' (same model, a
    // separate command path), to 1e-9.
    let modes = modes_of(&scenario, &dir.path().join("m"));
    let mut at_top: Vec<(f64, String)> = points
        .iter()
        .filter(|p| p["speed_rpm"] == 6000.0)
        .map(|p| {
            (
                p["frequency_hz"].as_f64().unwrap(),
                p["whirl"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    at_top.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut from_modes: Vec<(f64, String)> = modes
        .iter()
        .filter(|m| m["frequency_hz"].as_f64().unwrap() > 0.0 && m["time_constant_s"].is_null())
        .map(|m| {
            (
                m["frequency_hz"].as_f64().unwrap(),
                m["whirl"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    from_modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(
        at_top.len(),
        from_modes.len(),
        "{at_top:?} vs {from_modes:?}"
    );
    for (a, b) in at_top.iter().zip(&from_modes) {
        assert!((a.0 - b.0).abs() <= 1e-9 * b.0, "{a:?} vs {b:?}");
        assert_eq!(a.1, b.1);
    }
    // Crossings lie on their line, inside the range, and the spin line meets the rotor's
    // backward whirl (it starts at 100 Hz at rest and falls; 1×f_s reaches 100 Hz at 6000).
    let crossings = printed["crossings"].as_array().unwrap();
    assert!(!crossings.is_empty());
    for x in crossings {
        let (s, h, f) = (
            x["speed_rpm"].as_f64().unwrap(),
            x["line"].as_f64().unwrap(),
            x["frequency_hz"].as_f64().unwrap(),
        );
        assert!((f - h * s / 60.0).abs() < 1e-9 * f.max(1.0), "{x}");
        assert!((0.0..=6000.0).contains(&s), "{x}");
    }
    assert!(
        crossings.iter().any(|x| x["line"] == 1.0
            && x["whirl"] == "backward"
            && x["frequency_hz"].as_f64().unwrap() > 40.0),
        "{crossings:#?}"
    );
    // Each line's steady base response at each speed; the dynamic imbalance's moment peaks
    // at the rotor's backward-whirl crossing of the spin line (within two speed steps).
    let lines = std::fs::read_to_string(out.join("campbell_lines.csv")).unwrap();
    let mut rows = lines.lines();
    assert_eq!(
        rows.next().unwrap(),
        "speed_rpm,line,source,kind,frequency_hz,disturbance_amplitude,base_force_n,base_moment_n_m"
    );
    assert_eq!(
        rows.count(),
        2 * 60,
        "two lines (U_s, U_d) at each speed above rest"
    );
    let peaks = printed["line_peaks"].as_array().unwrap();
    let dynamic = peaks
        .iter()
        .find(|p| p["source"] == "dynamic_imbalance")
        .unwrap();
    let backward_crossing = crossings
        .iter()
        .filter(|x| x["line"] == 1.0 && x["whirl"] == "backward")
        .map(|x| x["speed_rpm"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(
        (dynamic["speed_rpm"].as_f64().unwrap() - backward_crossing).abs() <= 2.0 * 100.0,
        "{dynamic} vs the crossing at {backward_crossing} rpm"
    );
    let svg = std::fs::read_to_string(out.join("campbell.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("Campbell diagram") && svg.contains("f_s"));
}

#[test]
fn campbell_is_the_same_on_one_thread_and_two() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = repo_path(SCENARIO);
    let csv = |threads: &str| {
        let out = dir.path().join(threads);
        let o = campbell(&[
            scenario.to_str().unwrap(),
            "--points",
            "30",
            "--to-rpm",
            "9000",
            "--threads",
            threads,
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read(out.join("campbell.csv")).unwrap()
    };
    assert_eq!(csv("1"), csv("2"));
}

#[test]
fn campbell_refuses_bad_speeds_and_a_scenario_without_a_rotor() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = repo_path(SCENARIO);
    for (args, needle) in [
        (vec!["--to-rpm", "-5"], "--to-rpm -5"),
        (vec!["--from-rpm", "nan"], "--from-rpm NaN"),
        (vec!["--from-rpm", "7000"], "--from-rpm 7000"),
        (vec!["--points", "1"], "--points 1"),
    ] {
        let out = dir.path().join("bad");
        let mut a = vec![scenario.to_str().unwrap()];
        a.extend(args.iter().copied());
        a.extend(["--out", out.to_str().unwrap()]);
        let o = campbell(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?}");
    }
    // A disturbance-only file is named as such (it used to stop at "missing field `payload`").
    let o = campbell(&[repo_path("scenarios/disturbance/hr16_wheel.toml")
        .to_str()
        .unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("hint: this is a disturbance scenario"),
        "{}",
        stderr(&o)
    );
    let no_rotor = repo_path("scenarios/launch/sine_qualification.toml");
    let out = dir.path().join("none");
    let o = campbell(&[no_rotor.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("disturbance") && stderr(&o).contains("needs a rotor"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}
