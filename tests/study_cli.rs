//! `mvis study` from the command line: the shipped example studies, the file contracts
//! (study.csv columns, study.json keys, plots), exit codes for bad input, Ctrl-C keeping
//! every finished row with `--resume` completing the same bytes, merge naming missing
//! designs, and the Slurm scripts.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::Path;
use std::time::{Duration, Instant};

use mvis_test_support::{repo_path, run_mvis, stderr, stdout};

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn the_grid_example_writes_its_csv_json_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("grid");
    let o = run_mvis(
        EXE,
        &[
            "study",
            s(&repo_path("studies/orifice_viscosity_grid.toml")),
            "--out",
            s(&out),
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "design,strut.damper.orifice_diameter_m,strut.damper.kinematic_viscosity_cst,peak_z_db,peak_z_hz,att_100_db,mode1_hz,status,error"
    );
    assert_eq!(csv.lines().count(), 50);
    let designs: Vec<u64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(designs, (0..49).collect::<Vec<_>>());
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in [
        "title",
        "kind",
        "counts",
        "wall_time_s",
        "designs_per_second",
    ] {
        assert!(json.get(key).is_some(), "study.json lacks {key}");
    }
    assert_eq!(json["kind"], "grid");
    assert_eq!(json["counts"]["ok"], 49);
    for f in [
        "study.json",
        "metric_peak_z_db.svg",
        "heatmap_att_100_db.svg",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // The grid's last parameter varies fastest.
    let second: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(second[1], "0.0007");
}

#[test]
fn a_study_metric_equals_mvis_transmissibility_for_the_same_design() {
    // Design 24 of the grid is (0.001 m, 948.68… cSt): the same numbers as the summary of
    // `mvis transmissibility` on the scenario with those values (to round-off: the study
    // reuses the modes' eigen-decomposition for its FRF).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("grid");
    let o = run_mvis(
        EXE,
        &[
            "study",
            s(&repo_path("studies/orifice_viscosity_grid.toml")),
            "--out",
            s(&out),
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let row: Vec<&str> = csv.lines().nth(25).unwrap().split(',').collect();
    let (d, nu): (f64, f64) = (row[1].parse().unwrap(), row[2].parse().unwrap());
    let base = std::fs::read_to_string(repo_path("scenarios/default.toml")).unwrap();
    let edited = base
        .replace(
            "orifice_diameter_m = 0.00093",
            &format!("orifice_diameter_m = {d:?}"),
        )
        .replace(
            "kinematic_viscosity_cst = 1000.0",
            &format!("kinematic_viscosity_cst = {nu:?}"),
        )
        .replace(
            "methods = [\"linear\", \"time_domain\"]",
            "methods = [\"linear\"]",
        )
        .replace("../models/", &format!("{}/", repo_path("models").display()));
    let sc = dir.path().join("design24.toml");
    std::fs::write(&sc, edited).unwrap();
    let t = dir.path().join("t");
    let o = run_mvis(
        EXE,
        &[
            "transmissibility",
            s(&sc),
            "--out",
            s(&t),
            "--no-mcap",
            "--no-rerun",
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let curves = summary["transmissibility"]["pairs"].as_array().unwrap();
    let fz = curves
        .iter()
        .find(|c| c["input"] == "fz" && c["output"] == "fz" && c["method"] == "linear")
        .unwrap();
    let peak_db: f64 = row[3].parse().unwrap();
    let want = fz["peak_db"].as_f64().unwrap();
    assert!(
        (peak_db - want).abs() < 1e-9,
        "study {peak_db} dB vs transmissibility {want} dB"
    );
    let peak_hz: f64 = row[4].parse().unwrap();
    assert!((peak_hz / fz["peak_frequency_hz"].as_f64().unwrap() - 1.0).abs() < 1e-9);
}

#[test]
fn bad_study_input_exits_2_naming_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("bad.toml");
    let base = repo_path("scenarios/reference/three_parameter_cubic.toml");
    std::fs::write(
        &study,
        format!(
            "[study]\nscenario = {:?}\nkind = \"grid\"\n[[parameter]]\nkey = \"strut.dampign_n_s_per_m\"\nvalues = [1.0]\n[[metric]]\nname = \"p\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n",
            base.display().to_string()
        ),
    )
    .unwrap();
    let o = run_mvis(
        EXE,
        &["study", s(&study), "--out", s(&dir.path().join("o"))],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("bad.toml:5:") && e.contains("parameter[0].key") && e.contains("dampign"),
        "{e}"
    );
    assert!(!dir.path().join("o/study.csv").exists());
    // A shard of an optimize study, and a shard index out of range.
    let o = run_mvis(
        EXE,
        &[
            "study",
            s(&repo_path("studies/damping_optimization.toml")),
            "--shard",
            "0/2",
            "--out",
            s(&dir.path().join("p")),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot be sharded"), "{}", stderr(&o));
    let o = run_mvis(
        EXE,
        &[
            "study",
            s(&repo_path("studies/orifice_viscosity_grid.toml")),
            "--shard",
            "3/3",
            "--out",
            s(&dir.path().join("q")),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--shard 3/3"), "{}", stderr(&o));
}

#[test]
fn merge_names_the_missing_designs_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sh");
    let study = repo_path("studies/orifice_viscosity_grid.toml");
    for i in [0, 2] {
        let o = run_mvis(
            EXE,
            &[
                "study",
                s(&study),
                "--shard",
                &format!("{i}/3"),
                "--out",
                s(&out),
                "-q",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = run_mvis(EXE, &["study", "merge", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("16 of 49 designs are missing") && stderr(&o).contains("1, 4, 7"),
        "{}",
        stderr(&o)
    );
    assert!(!out.join("study.csv").exists());
    // Not while a whole study writes the folder (it held .mvis.lock; merge took none and
    // wrote study.csv, study.json and the plots beside it).
    {
        let held = std::fs::File::create(out.join(".mvis.lock")).unwrap();
        held.try_lock().unwrap();
        let o = run_mvis(EXE, &["study", "merge", s(&out)]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("another mvis process"),
            "{}",
            stderr(&o)
        );
    }
    let o = run_mvis(
        EXE,
        &["study", s(&study), "--shard", "1/3", "--out", s(&out), "-q"],
    );
    assert!(o.status.success());
    let o = run_mvis(EXE, &["study", "merge", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let whole = dir.path().join("whole");
    assert!(
        run_mvis(
            EXE,
            &[
                "study",
                s(&study),
                "--out",
                s(&whole),
                "-q",
                "--threads",
                "1"
            ]
        )
        .status
        .success()
    );
    assert_eq!(
        std::fs::read(out.join("study.csv")).unwrap(),
        std::fs::read(whole.join("study.csv")).unwrap()
    );
}

#[test]
fn ctrl_c_twice_keeps_every_finished_row_and_resume_completes_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    // 3000 linear designs (a few seconds): interrupted after a moment.
    let bench = repo_path("crates/mvis-study/benches");
    let study = dir.path().join("long.toml");
    let text = std::fs::read_to_string(bench.join("linear_1000.toml"))
        .unwrap()
        .replace("samples = 1000", "samples = 3000")
        .replace(
            "scenario = \"fluid_hexapod.toml\"",
            &format!(
                "scenario = {:?}",
                bench.join("fluid_hexapod.toml").display().to_string()
            ),
        );
    std::fs::write(&study, text).unwrap();
    let out = dir.path().join("run");
    let child = std::process::Command::new(EXE)
        .args(["study", s(&study), "--out", s(&out)])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first rows, then SIGINT.
    let csv = out.join("study.csv");
    let start = Instant::now();
    loop {
        let partial = std::fs::read_dir(&out).ok().and_then(|rd| {
            rd.flatten()
                .find(|e| {
                    e.file_name()
                        .to_string_lossy()
                        .starts_with(".study.csv.mvis-partial")
                })
                .map(|e| e.path())
        });
        if partial.is_some_and(|p| {
            std::fs::read_to_string(p)
                .unwrap_or_default()
                .lines()
                .count()
                > 200
        }) {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no rows after 60 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // Two signals, queued while the study is stopped so that both arrive at once: a study
    // does not stop at once on the second (run and transmissibility do), so the finished
    // rows are still kept. The exit is the last signal's (the two may be handled on
    // different threads, in either order).
    for signal in ["-STOP", "-INT", "-TERM", "-CONT"] {
        let _ = std::process::Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status();
    }
    let o = child.wait_with_output().unwrap();
    assert!(
        matches!(o.status.code(), Some(130 | 143)),
        "{:?} {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    let kept = std::fs::read_to_string(&csv).unwrap();
    let n = kept.lines().count() - 1;
    assert!((200..3000).contains(&n), "{n} rows kept");
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--resume"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("study.json")).unwrap()).unwrap();
    assert_eq!(summary["complete"], false);
    let o = run_mvis(
        EXE,
        &["study", s(&study), "--out", s(&out), "--resume", "--json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(json["counts"]["resumed"].as_u64().unwrap() as usize, n);
    let fresh = dir.path().join("fresh");
    assert!(
        run_mvis(EXE, &["study", s(&study), "--out", s(&fresh), "-q"])
            .status
            .success()
    );
    assert_eq!(
        std::fs::read(&csv).unwrap(),
        std::fs::read(fresh.join("study.csv")).unwrap()
    );
}

#[test]
fn the_optimisation_example_meets_its_constraint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("opt");
    let o = run_mvis(
        EXE,
        &[
            "study",
            s(&repo_path("studies/damping_optimization.toml")),
            "--out",
            s(&out),
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let best = &json["best"];
    assert!(
        best["metrics"]["att_100_db"].as_f64().unwrap() <= -32.0 + 1e-6,
        "{best}"
    );
    let history = json["optimum"]["history"].as_array().unwrap();
    assert!(!history.is_empty() && history.len() <= 60);
    assert!(out.join("convergence.svg").exists());
}

#[test]
fn a_study_whose_every_design_fails_or_whose_constraints_cannot_be_met_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    // The default design's payload comes from its URDF: payload.mass_kg fails every design.
    let study = dir.path().join("mass.toml");
    std::fs::write(
        &study,
        format!(
            "[study]\nscenario = {:?}\nkind = \"grid\"\n[[parameter]]\nkey = \"payload.mass_kg\"\nvalues = [20.0, 30.0]\n[[metric]]\nname = \"p\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n",
            repo_path("scenarios/default.toml").display().to_string()
        ),
    )
    .unwrap();
    let o = run_mvis(
        EXE,
        &["study", s(&study), "--out", s(&dir.path().join("m"))],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("every design failed"), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.path().join("m/study.csv")).unwrap();
    assert_eq!(csv.matches(",failed,").count(), 2, "{csv}");
    // An attenuation the damping cannot reach.
    let text = std::fs::read_to_string(repo_path("studies/damping_optimization.toml"))
        .unwrap()
        .replace("max = -32.0", "max = -60.0")
        .replace(
            "../scenarios/",
            &format!("{}/", repo_path("scenarios").display()),
        );
    let study = dir.path().join("impossible.toml");
    std::fs::write(&study, text).unwrap();
    let o = run_mvis(
        EXE,
        &["study", s(&study), "--out", s(&dir.path().join("i"))],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no evaluated design meets the constraints"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn the_slurm_scripts_carry_the_site_options_and_cancel_the_merge_on_a_failed_task() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sl");
    let o = run_mvis(
        EXE,
        &[
            "study",
            "slurm",
            s(&repo_path("studies/tolerance_monte_carlo.toml")),
            "--shards",
            "8",
            "--out",
            s(&out),
            "--sbatch=--time=01:00:00",
            "--sbatch=--partition=cpu",
            "--cpus-per-task",
            "2",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let submit = std::fs::read_to_string(out.join("submit.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-7",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=01:00:00",
        "#SBATCH --partition=cpu",
        "#SBATCH --job-name=mvis-tolerance_monte_carlo",
        "--threads 2",
    ] {
        assert!(submit.contains(line), "{line} missing:\n{submit}");
    }
    let merge = std::fs::read_to_string(out.join("merge.sbatch")).unwrap();
    assert!(
        merge.contains("#SBATCH --kill-on-invalid-dep=yes") && merge.contains("study merge"),
        "{merge}"
    );
    assert!(
        stdout(&o).contains("--dependency=afterok:"),
        "{}",
        stdout(&o)
    );
    // More shards than designs, and an --array override, are bad input; nothing is written.
    let o = run_mvis(
        EXE,
        &[
            "study",
            "slurm",
            s(&repo_path("studies/orifice_viscosity_grid.toml")),
            "--shards",
            "50",
            "--out",
            s(&dir.path().join("x")),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!dir.path().join("x").exists());
    let o = run_mvis(
        EXE,
        &[
            "study",
            "slurm",
            s(&repo_path("studies/orifice_viscosity_grid.toml")),
            "--shards",
            "4",
            "--sbatch=--array=0-1",
            "--out",
            s(&dir.path().join("y")),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// The range warnings reach both the console (before the run) and study.json, from one
/// evaluation (oil at 2000 °C: its rows are `ok` all the same).
#[test]
fn range_warnings_are_printed_and_kept_in_study_json() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("hot.toml");
    std::fs::write(
        &study,
        format!(
            "[study]\nscenario = {:?}\nkind = \"grid\"\n[[parameter]]\nkey = \"strut.damper.temperature_c\"\nvalues = [25.0, 2000.0]\n[[metric]]\nname = \"f1\"\nkind = \"mode_hz\"\nindex = 1\n",
            repo_path("scenarios/default.toml").display().to_string()
        ),
    )
    .unwrap();
    let out = dir.path().join("o");
    let o = run_mvis(EXE, &["study", s(&study), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("study.json")).unwrap()).unwrap();
    let kept: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert!(
        kept[0].starts_with("at strut.damper.temperature_c = 2000: "),
        "{kept:?}"
    );
    assert!(
        stderr(&o).contains(&format!("warning: {}: {}", s(&study), kept[0])),
        "{}",
        stderr(&o)
    );
}
