//! The Python package (`python/`, issue 20): `pip install ./python` builds it (maturin,
//! PyO3) into the venv of the independent readers, and its pytest suite runs there
//! (`python/tests/test_mvis.py`): the Python results equal the CLI's files to the last digit,
//! errors map to `mvis.ScenarioError` with the CLI's file:line:column message, a long call
//! releases the GIL, a run equals `mvis run`'s summary.json and sensors.csv, a study equals
//! `mvis study`'s study.csv, a damper case equals `mvis damper`'s, and
//! `examples/quickstart.py` runs. Nothing is skipped: a missing Python, pip or registry is a
//! failure.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::Path;
use std::process::Command;

use mvis_test_support::{pip_install, python_with_readers, repo_path, with_file_lock};

/// The pinned packages the tests and the example use beside the package's own.
const TEST_PACKAGES: [&str; 4] = [
    "numpy==2.3.5",
    "pandas==2.3.3",
    "pytest==9.2.0",
    "matplotlib==3.10.9",
];

fn run(cmd: &mut Command) -> String {
    let o = cmd.output().expect("runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{cmd:?} failed:\n{text}");
    text
}

#[test]
fn the_python_package_installs_and_its_tests_pass() {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let python = python_with_readers(tmp);
    // One install at a time (the venv is shared); the native module builds in its own
    // target folder (the main build holds the workspace's lock while the tests run).
    let out = with_file_lock(&tmp.join("mvis-python-package.lock"), 1800.0, || {
        run(pip_install(&python).args(TEST_PACKAGES));
        run(pip_install(&python)
            .arg(repo_path("python"))
            .env("CARGO_TARGET_DIR", tmp.join("python-target")));
        run(Command::new(&python)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(repo_path("python/tests"))
            .env("MVIS_BIN", env!("CARGO_BIN_EXE_mvis"))
            .env("MVIS_REPO", repo_path("."))
            .env("MPLBACKEND", "Agg")
            .current_dir(tmp))
    });
    println!("{out}");
    assert!(
        out.contains(" passed") && !out.contains("failed") && !out.contains("error"),
        "{out}"
    );
}
