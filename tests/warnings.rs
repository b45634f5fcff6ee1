//! Physically doubtful inputs are warned about (stderr, and `warnings` in summary.json),
//! not rejected: an orifice Reynolds number out of the laminar range, a stroke comparable to
//! the chamber length, and a dt near the stability limit. `--quiet` silences the stderr
//! lines but not the summary.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::Path;

use mvis_test_support::{repo_path, run_mvis};

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn summary_warnings(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .collect()
}

/// The paper's Table 4 damper (scenarios/paper/table4.toml) driven at 12 mm (24 % of the
/// 50 mm chamber) and 50 Hz: the mean orifice speed (A_P/A_g)·x0·ω ≈ 590 m/s gives Re ≈ 5900;
/// and a small case inside both ranges.
fn big_stroke_damper() -> String {
    let table4 = std::fs::read_to_string(repo_path("scenarios/paper/table4.toml")).unwrap();
    let damper = table4.split("[[case]]").next().unwrap();
    format!(
        "{damper}[[case]]\nname = \"big\"\namplitude_m = 0.012\nfrequency_hz = 50.0\n\n[[case]]\nname = \"small\"\namplitude_m = 1e-4\nfrequency_hz = 5.0\n"
    )
}

#[test]
fn damper_cases_out_of_the_laminar_small_stroke_range_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("big_stroke.toml");
    std::fs::write(&scenario, big_stroke_damper()).unwrap();
    let out = dir.path().join("out");
    let o = run_mvis(
        EXE,
        &[
            "damper",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    let stroke = "amplitude_m = 0.012 m is 24 % of chamber_length_m";
    let laminar = "above the laminar limit 2300";
    for needle in [stroke, laminar] {
        assert!(
            err.lines()
                .any(|l| l.starts_with("warning: ") && l.contains("big") && l.contains(needle)),
            "no warning with {needle:?} in:\n{err}"
        );
    }
    // The small case is inside both ranges: exactly two warnings, both about "big".
    let w = summary_warnings(&out);
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(w.iter().all(|w| w.contains("\"big\"")), "{w:?}");

    let quiet = run_mvis(
        EXE,
        &[
            "--quiet",
            "damper",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(quiet.status.code(), Some(0));
    assert!(!stderr(&quiet).contains("warning"), "{}", stderr(&quiet));
    assert_eq!(summary_warnings(&out).len(), 2);
}

/// The default design with `[simulation] dt_s` set to `dt`.
fn default_with_dt(dt: f64) -> String {
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml")).unwrap();
    let text = text.replace("../models/", &format!("{}/", repo_path("models").display()));
    text.replace("[simulation]\n", &format!("[simulation]\ndt_s = {dt:e}\n"))
}

#[test]
fn a_dt_near_the_stability_limit_is_warned_about_and_a_safe_one_is_not() {
    let dir = tempfile::tempdir().unwrap();
    let check = |dt: f64| {
        let p = dir.path().join(format!("dt_{dt:e}.toml"));
        std::fs::write(&p, default_with_dt(dt)).unwrap();
        let o = run_mvis(EXE, &["check", p.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "dt = {dt}: {}", stderr(&o));
        stderr(&o)
    };
    // The default design's fastest rigid-body-coupled mode is at 35 Hz: dt = 2e-5 s gives
    // about 1400 steps per period, 5e-4 s gives 57 (warned below 100, rejected below 10).
    let safe = check(2e-5);
    assert!(!safe.contains("stable above π"), "{safe}");
    let near = check(5e-4);
    assert!(
        near.lines().any(|l| l.starts_with("warning: ")
            && l.contains("simulation.dt_s = 5.000e-4 s")
            && l.contains("stable above π steps per period")),
        "{near}"
    );
}

#[test]
fn a_run_whose_response_leaves_the_laminar_small_stroke_range_is_warned_about() {
    // The default design at 2 cSt (so the orifice flow is fast enough to leave the laminar
    // range) under a 2 kN, 2 Hz sine on the payload: about 30 mm of stroke in 39 mm chambers.
    let text = default_with_dt(1e-5);
    let head = text.split("[disturbance]").next().unwrap();
    let text = format!(
        "{}[disturbance]\nkind = \"sine\"\nforce_n = [0.0, 0.0, 2000.0]\nfrequency_hz = 2.0\n\n[simulation]\ndt_s = 1e-5\nduration_s = 0.5\nsettle_s = 0.1\n",
        head.replace(
            "kinematic_viscosity_cst = 1000.0",
            "kinematic_viscosity_cst = 2.0"
        )
    );
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("big_response.toml");
    std::fs::write(&p, &text).unwrap();
    let out = dir.path().join("out");
    let o = run_mvis(
        EXE,
        &[
            "run",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-mcap",
            "--no-rerun",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    for needle in ["above the laminar limit 2300", "of its chamber length"] {
        assert!(
            err.lines()
                .any(|l| l.starts_with("warning: ") && l.contains(needle)),
            "no warning with {needle:?} in:\n{err}"
        );
    }
    let w = summary_warnings(&out);
    assert!(
        w.iter().any(|w| w.contains("laminar")) && w.iter().any(|w| w.contains("stroke")),
        "{w:?}"
    );
}

/// The default design with 4 linear points (and no disturbance if `quiet`).
fn short_default(quiet: bool) -> String {
    let text = std::fs::read_to_string(repo_path("scenarios/default.toml"))
        .unwrap()
        .replace(
            "\"../models/",
            &format!("\"{}/", repo_path("models").display()),
        )
        .replace("points = 50", "points = 4")
        .replace(
            "methods = [\"linear\", \"time_domain\"]",
            "methods = [\"linear\"]",
        );
    if !quiet {
        return text;
    }
    let (a, b) = (
        text.find("[disturbance]").unwrap(),
        text.find("[simulation]").unwrap(),
    );
    format!(
        "{}[disturbance]\nkind = \"none\"\n\n{}",
        &text[..a],
        &text[b..]
    )
}

/// `mvis <command>` of `text` with each `[recording] channels` line of `cases`: whether the
/// warning holding `needle` is printed and in summary.json.
fn warned_with_channels(command: &str, text: &str, needle: &str, cases: &[(&str, bool)]) {
    let dir = tempfile::tempdir().unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("channels = "))
        .unwrap()
        .to_string();
    for &(channels, warned) in cases {
        let scenario = dir.path().join("s.toml");
        std::fs::write(&scenario, text.replace(&line, channels)).unwrap();
        let out = dir.path().join("out");
        let o = run_mvis(
            EXE,
            &[
                command,
                scenario.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert_eq!(
            stderr(&o).contains(needle),
            warned,
            "{channels}: {}",
            stderr(&o)
        );
        assert_eq!(
            summary_warnings(&out).iter().any(|w| w.contains(needle)),
            warned,
            "{channels}"
        );
    }
}

/// Pins a review finding: `mvis transmissibility` with `[recording] channels` leaving out
/// "transmissibility" wrote recordings holding none of its results, without a word.
#[test]
fn a_transmissibility_run_whose_channels_leave_out_its_results_is_warned_about() {
    warned_with_channels(
        "transmissibility",
        &short_default(false),
        "leaves out \"transmissibility\"",
        &[
            ("channels = [\"poses\", \"scene\"]", true),
            ("channels = [\"scene\", \"transmissibility\"]", false),
        ],
    );
}

/// Pins a review finding: `mvis run` of a scenario without a disturbance, whose channels
/// leave out the transmissibility, wrote recordings holding nothing but the static scene,
/// without a word.
#[test]
fn a_run_whose_recordings_would_hold_only_the_static_scene_is_warned_about() {
    warned_with_channels(
        "run",
        &short_default(true),
        "hold the static scene only",
        &[
            ("channels = [\"struts\", \"twist\"]", true),
            ("channels = [\"struts\", \"transmissibility\"]", false),
        ],
    );
}

/// Pins a review finding: `--seed` given for a disturbance that draws nothing from it (none,
/// or a sine) was accepted without a word, by `mvis run` and by `mvis disturbance`; a CMG's
/// is not warned about.
#[test]
fn a_seed_that_changes_nothing_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let needle = "--seed 5 has no effect";
    let quiet = dir.path().join("quiet.toml");
    std::fs::write(&quiet, short_default(true)).unwrap();
    let sine = dir.path().join("sine.toml");
    std::fs::write(
        &sine,
        "title = \"sine\"\n[disturbance]\nkind = \"sine\"\nforce_n = [1.0, 0.0, 0.0]\nfrequency_hz = 10.0\n[simulation]\ndt_s = 1e-3\nduration_s = 0.5\n",
    )
    .unwrap();
    // A seed written in the file for no disturbance: warned about too, by its key.
    let seeded = dir.path().join("seeded.toml");
    std::fs::write(
        &seeded,
        short_default(true).replace("kind = \"none\"\n", "kind = \"none\"\nseed = 4\n"),
    )
    .unwrap();
    let out = dir.path().join("seeded-out");
    let o = run_mvis(
        EXE,
        &[
            "run",
            seeded.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-rerun",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("disturbance.seed = 4 has no effect"),
        "{}",
        stderr(&o)
    );
    // A sine's run is not called a CMG run on the console ("CMG run: …; seed -").
    let sine_run = dir.path().join("sine_run.toml");
    std::fs::write(
        &sine_run,
        short_default(true)
            .replace(
                "kind = \"none\"\n",
                "kind = \"sine\"\nforce_n = [0.1, 0.0, 0.0]\nfrequency_hz = 20.0\n",
            )
            .replace("duration_s = 4.0", "duration_s = 1.5"),
    )
    .unwrap();
    let out = dir.path().join("sine-run-out");
    let o = run_mvis(
        EXE,
        &[
            "run",
            sine_run.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-rerun",
            "--no-mcap",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let console = String::from_utf8_lossy(&o.stdout);
    assert!(console.contains("\nsine disturbance run: "), "{console}");
    assert!(
        !console.contains("CMG run") && !console.contains("seed -"),
        "{console}"
    );
    let cmg = repo_path("scenarios/disturbance/hr16_wheel.toml");
    for (command, scenario, warned) in [
        ("run", quiet.as_path(), true),
        ("disturbance", sine.as_path(), true),
        ("disturbance", cmg.as_path(), false),
    ] {
        let out = dir.path().join(format!("out-{command}-{warned}"));
        let o = run_mvis(
            EXE,
            &[
                command,
                scenario.to_str().unwrap(),
                "--seed",
                "5",
                "--out",
                out.to_str().unwrap(),
                "--no-rerun",
            ]
            .into_iter()
            .filter(|a| command == "run" || *a != "--no-rerun")
            .collect::<Vec<_>>(),
        );
        assert_eq!(o.status.code(), Some(0), "{command}: {}", stderr(&o));
        assert_eq!(
            stderr(&o).contains(needle),
            warned,
            "{command} {}: {}",
            scenario.display(),
            stderr(&o)
        );
        if command == "run" {
            assert!(summary_warnings(&out).iter().any(|w| w.contains(needle)));
        }
    }
}
