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

/// `mvis run SCENARIO --out DIR --quiet`, which must succeed; returns its stderr (warnings).
pub fn run_quiet(exe: &str, scenario: &Path, dir: &Path) -> String {
    let o = run_mvis(
        exe,
        &[
            "run",
            scenario.to_str().expect("utf-8 path"),
            "--out",
            dir.to_str().expect("utf-8 path"),
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    stderr(&o)
}

/// Runs `f` while holding the file lock `lock` (created exclusively, removed afterwards,
/// also when `f` panics), waiting at most `wait_s` seconds for another holder: one install
/// at a time across test processes.
pub fn with_file_lock<T>(lock: &Path, wait_s: f64, f: impl FnOnce() -> T) -> T {
    struct Guard<'a>(&'a Path);
    impl Drop for Guard<'_> {
        fn drop(&mut self) {
            std::fs::remove_file(self.0).ok();
        }
    }
    if let Some(dir) = lock.parent() {
        std::fs::create_dir_all(dir).expect("lock dir");
    }
    let start = std::time::Instant::now();
    while std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(lock)
        .is_err()
    {
        assert!(
            start.elapsed().as_secs_f64() < wait_s,
            "timed out waiting for {}",
            lock.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let _guard = Guard(lock);
    f()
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

/// The pinned versions of the independent Python readers: `mcap` and its protobuf decoder
/// (`mcap-protobuf-support`, on Google's `protobuf`) for run.mcap, `rerun-sdk` for run.rrd,
/// `websockets` for a Foxglove WebSocket client (`mvis run --live foxglove`).
pub const PY_PACKAGES: [&str; 5] = [
    "mcap==1.6.0",
    "mcap-protobuf-support==0.6.0",
    "protobuf==7.37.1",
    "rerun-sdk==0.36.3",
    "websockets==15.0.1",
];

/// A Python interpreter with the pinned readers installed: `$MVIS_PYTHON` if set (the
/// `.ci/run` venv), else a venv created once under `venv_root` (the test's
/// CARGO_TARGET_TMPDIR) from the package registry. Creation is serialised with a lock file so
/// that parallel tests share one venv; a venv made for other pins is brought up to these.
pub fn python_with_readers(venv_root: &Path) -> PathBuf {
    if let Some(p) = std::env::var_os("MVIS_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = venv_root.join("mvis-pyenv");
    let python = venv.join("bin").join("python");
    let marker = venv.join(".mvis-ready");
    let pins = PY_PACKAGES.join("\n");
    let ready = || std::fs::read_to_string(&marker).is_ok_and(|m| m == pins);
    std::fs::create_dir_all(venv_root).expect("venv root");
    let lock_path = venv_root.join("mvis-pyenv.lock");
    // A crude cross-process lock: create_new succeeds for exactly one process.
    let mut waited = 0;
    loop {
        if ready() {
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
    run(pip_install(&python).args(PY_PACKAGES));
    std::fs::write(&marker, &pins).expect("marker");
    let _ = std::fs::remove_file(&lock_path);
    python
}

/// Writes `text` as `bad{i}.toml` in `dir`, runs `mvis <command>` on it with `--out`, and checks
/// the refusal: exit 2, the message names `key` at `bad{i}.toml:{line}:`, and the output folder
/// is not created. Returns the message.
pub fn assert_refused_at(
    exe: &str,
    command: &str,
    dir: &Path,
    i: usize,
    text: &str,
    key: &str,
    line: usize,
) -> String {
    let p = dir.join(format!("bad{i}.toml"));
    std::fs::write(&p, text).expect("the scenario is written");
    let out = dir.join(format!("o{i}"));
    let path = |p: &Path| p.to_str().expect("a UTF-8 path").to_string();
    let o = run_mvis(exe, &[command, &path(&p), "--out", &path(&out)]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{key}: {e}");
    assert!(
        e.contains(key) && e.contains(&format!("bad{i}.toml:{line}:")),
        "{key} (line {line}): {e}"
    );
    assert!(!out.exists(), "{key}: wrote {}", out.display());
    e
}

/// `python -m pip install --quiet --disable-pip-version-check`, for the caller's arguments.
pub fn pip_install(python: &Path) -> Command {
    let mut c = Command::new(python);
    c.args([
        "-m",
        "pip",
        "install",
        "--quiet",
        "--disable-pip-version-check",
    ]);
    c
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

/// Makes sure the program `bin` is on PATH, installing the Debian packages `packages` with
/// apt-get if it is not (the tests run as root on a machine that reaches Debian's
/// registry). A program that still cannot be found fails the test: nothing is skipped.
pub fn require_program(bin: &str, packages: &[&str], lock_dir: &Path) {
    let bin = bin.to_string();
    require(
        &bin.clone(),
        move || {
            Command::new("sh")
                .arg("-c")
                .arg(format!("command -v {bin}"))
                .output()
                .is_ok_and(|o| o.status.success())
        },
        packages,
        lock_dir,
    );
}

/// Makes sure `present()` holds, installing the Debian packages `packages` if it does not;
/// fails the test (naming `what`) if it still does not.
pub fn require(what: &str, present: impl Fn() -> bool, packages: &[&str], lock_dir: &Path) {
    if present() {
        return;
    }
    with_file_lock(&lock_dir.join("apt-get.lock"), 1200.0, || {
        if present() {
            return; // another test installed it meanwhile
        }
        let run = |args: &[&str]| {
            Command::new("apt-get")
                .args(args)
                .env("DEBIAN_FRONTEND", "noninteractive")
                .output()
                .map(|o| {
                    (
                        o.status.success(),
                        String::from_utf8_lossy(&o.stderr).into_owned(),
                    )
                })
                .unwrap_or_else(|e| (false, e.to_string()))
        };
        let _ = run(&["update", "-qq"]);
        let mut args = vec!["install", "-y", "-qq"];
        args.extend_from_slice(packages);
        let (ok, err) = run(&args);
        assert!(
            ok && present(),
            "{what}: apt-get install {packages:?} failed: {err}"
        );
    });
}
