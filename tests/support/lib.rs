//! Helpers shared by the workspace-level integration tests in `tests/`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
///
/// Read at run time (cargo sets `CARGO_MANIFEST_DIR` for the tests it runs), not baked in at
/// compile time: `.ci/run` shares one target folder between clones, and cargo reuses a test
/// binary built in another clone, whose compile-time path may no longer exist.
pub fn repo_root() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")), PathBuf::from)
}

/// A path under the repository root.
pub fn repo_path(rel: &str) -> PathBuf {
    repo_root().join(rel)
}

/// Runs the `mvis` binary at `exe` with `args` in the repository root.
pub fn run_mvis(exe: &str, args: &[&str]) -> Output {
    Command::new(exe)
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("the mvis binary runs")
}

/// Runs `mvis` with extra environment variables.
pub fn run_mvis_env(exe: &str, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(exe);
    c.args(args).current_dir(repo_root());
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the mvis binary runs")
}

/// stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Names of the files in a folder, sorted.
pub fn list_dir(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// The pinned versions of the independent Python readers.
pub const PY_PACKAGES: [&str; 2] = ["mcap==1.6.0", "rerun-sdk==0.36.3"];

/// A Python interpreter with the pinned readers installed: `$MVIS_PYTHON` if set (the
/// `.ci/run` venv), else a venv created once under `venv_root` (the test's
/// CARGO_TARGET_TMPDIR) from the package registry. Creation is serialised with a lock file so
/// that parallel tests share one venv.
pub fn python_with_readers(venv_root: &Path) -> PathBuf {
    if let Some(p) = std::env::var_os("MVIS_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = venv_root.join("mvis-pyenv");
    let python = venv.join("bin").join("python");
    let marker = venv.join(".mvis-ready");
    std::fs::create_dir_all(venv_root).expect("venv root");
    let lock_path = venv_root.join("mvis-pyenv.lock");
    // A crude cross-process lock: create_new succeeds for exactly one process.
    let mut waited = 0;
    loop {
        if marker.exists() {
            return python;
        }
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&lock_path)
        {
            Ok(_) => break,
            Err(_) => {
                std::thread::sleep(std::time::Duration::from_millis(500));
                waited += 1;
                assert!(
                    waited < 1800,
                    "timed out waiting for {}",
                    lock_path.display()
                );
            }
        }
    }
    let run = |cmd: &mut Command| {
        let o = cmd.output().expect("python3 runs");
        assert!(
            o.status.success(),
            "{cmd:?} failed:\n{}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
    };
    if !python.exists() {
        run(Command::new("python3").args(["-m", "venv"]).arg(&venv));
    }
    run(Command::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .args(PY_PACKAGES));
    std::fs::write(&marker, PY_PACKAGES.join("\n")).expect("marker");
    let _ = std::fs::remove_file(&lock_path);
    python
}

/// Runs a Python script with arguments; returns (success, stdout, stderr).
pub fn run_python(python: &Path, script: &str, args: &[&str]) -> (bool, String, String) {
    let o = Command::new(python)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("python runs");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}
