//! Robustness: truncated, garbage and adversarial scenario and URDF files (the corpus in
//! `tests/corpus/robustness/`) give a clear error and never a panic, through every command;
//! and no summary is left behind by a failed command.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_test_support::{repo_path, run_mvis, stderr};

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

#[test]
fn every_corpus_file_fails_cleanly_in_every_command() {
    let dir = repo_path("tests/corpus/robustness");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 30, "{}", files.len());
    let out = tempfile::tempdir().unwrap();
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        for cmd in [
            "check",
            "modes",
            "disturbance",
            "damper",
            "transmissibility",
            "run",
        ] {
            let o_dir = out.path().join(format!("{name}_{cmd}"));
            let o = run_mvis(
                EXE,
                &[
                    cmd,
                    f.to_str().unwrap(),
                    "--quiet",
                    "--out",
                    o_dir.to_str().unwrap(),
                ]
                .into_iter()
                .filter(|a| !(cmd == "check" && (*a == "--out" || *a == o_dir.to_str().unwrap())))
                .collect::<Vec<_>>(),
            );
            let err = stderr(&o);
            assert!(
                !err.contains("panicked") && o.status.code() != Some(101),
                "{cmd} {name}: panic\n{err}"
            );
            // `mvis disturbance` reads only [disturbance] and [simulation], so a defect elsewhere
            // is not its concern: then it must succeed completely.
            if cmd == "disturbance" && o.status.success() {
                assert!(
                    o_dir.join("summary.json").exists(),
                    "{name}: success without summary.json"
                );
                continue;
            }
            assert_eq!(
                o.status.code(),
                Some(2),
                "{cmd} {name}: expected a bad-input error, got {:?}\n{err}",
                o.status.code()
            );
            assert!(
                err.starts_with("error: ") && err.lines().count() <= 12,
                "{cmd} {name}: unclear message:\n{err}"
            );
            assert!(
                err.contains(".toml") || err.contains(".urdf"),
                "{cmd} {name}: the message names no file:\n{err}"
            );
            assert!(
                !o_dir.join("summary.json").exists(),
                "{cmd} {name}: summary.json written on failure"
            );
        }
    }
}

/// Pins a bug: `--threads 100000` tried to start 100000 workers (panic, then a hang) and
/// `--threads 0` was silently taken as 1. Both are bad input now (exit 2, one clear line).
#[test]
fn out_of_range_thread_counts_are_bad_input() {
    for n in ["0", "257", "100000"] {
        let o = run_mvis(EXE, &["damper", "--threads", n]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "--threads {n}: {err}");
        assert!(
            err.contains("--threads") && err.contains("1..=256") && !err.contains("panicked"),
            "--threads {n}: {err}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let o = run_mvis(
        EXE,
        &[
            "damper",
            "--threads",
            "2",
            "--out",
            dir.path().to_str().unwrap(),
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// `--out` naming an existing file is bad input (exit 2, it was 1), and OS errors are shown
/// once (they were repeated: "File exists (os error 17): File exists (os error 17)").
#[test]
fn an_output_folder_that_is_a_file_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("afile");
    std::fs::write(&file, "x").unwrap();
    let f = file.to_str().unwrap();
    for (cmd, sc) in [
        ("damper", "scenarios/paper/table4.toml"),
        ("disturbance", "scenarios/default.toml"),
        ("modes", "scenarios/default.toml"),
    ] {
        let o = run_mvis(EXE, &[cmd, sc, "--out", f]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
        assert!(
            err.contains("cannot create the output folder") && err.matches("os error").count() == 1,
            "{cmd}: {err}"
        );
    }
    let o = run_mvis(EXE, &["modes", dir.path().to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    // Pins review findings: `mvis init` into a file named --out, which init has not; and a
    // folder at DIR/scenario.toml failed as a write (exit 1), not as bad input.
    let o = run_mvis(EXE, &["init", f]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("is not a folder") && !err.contains("--out"),
        "{err}"
    );
    // A second review: a folder under that file still named --out.
    let o = run_mvis(EXE, &["init", &format!("{f}/sub")]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("afile: is not a folder") && !err.contains("--out"),
        "{err}"
    );
    let init_dir = dir.path().join("init");
    std::fs::create_dir_all(init_dir.join("scenario.toml")).unwrap();
    for force in [false, true] {
        let mut args = vec!["init", init_dir.to_str().unwrap()];
        if force {
            args.push("--force");
        }
        let o = run_mvis(EXE, &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("is not a regular file"), "{err}");
    }
}

/// Pins a bug: `mvis check` rejected the shipped disturbance-only scenarios (it read them as
/// isolator scenarios: "missing field `payload`"). Every shipped scenario must check clean.
#[test]
fn every_shipped_scenario_passes_check() {
    let mut files = Vec::new();
    let mut dirs = vec![repo_path("scenarios")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 20, "{files:?}");
    for f in files {
        let o = run_mvis(EXE, &["check", f.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}: {}", f.display(), stderr(&o));
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("valid"),
            "{}",
            f.display()
        );
    }
}

/// An empty file, and a scenario of the other kind, say so instead of only naming the first
/// missing or unknown key.
#[test]
fn empty_files_and_the_wrong_kind_of_scenario_get_a_hint() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.toml");
    std::fs::write(&empty, "\n  \n").unwrap();
    for cmd in ["run", "damper", "modes"] {
        let o = run_mvis(EXE, &[cmd, empty.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        assert!(
            stderr(&o).contains("the file is empty"),
            "{cmd}: {}",
            stderr(&o)
        );
    }
    let o = run_mvis(EXE, &["run", "scenarios/paper/table2.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("use `mvis damper`"), "{}", stderr(&o));
    let o = run_mvis(EXE, &["damper", "scenarios/default.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("isolator scenario"), "{}", stderr(&o));
}
