//! The output folder and its lock, for every front end that writes one (the CLI, the Python
//! package).

use std::path::{Path, PathBuf};

use mvis_report::process_alive;

use crate::RunError;

/// Creates the output folder and takes its lock (held until the lock is dropped), then
/// removes the temporary files that runs killed before they could clean up left there
/// ([`remove_dead_temporaries`]).
pub fn create_out_dir(dir: &Path) -> Result<OutLock, RunError> {
    make_out_dir(dir)?;
    let lock = OutLock::take(dir)?;
    remove_dead_temporaries(dir);
    Ok(lock)
}

/// Removes what killed runs left in `dir` (a half-written `.summary.json.mvis-partial-<pid>`,
/// a recording's `run.mcap.partial` that filled the disk): every mvis temporary
/// `.<name>.mvis-partial-<pid>` whose process is gone or is this one (an earlier process of
/// the same pid: the caller holds the folder's lock, so no thread of this one writes here),
/// and the recordings' `run.mcap.partial` and `run.rrd.partial`, which only the holder of the
/// lock writes. Best effort: what cannot be removed stays (it is named as partial, and the
/// next run tries again). Left alone: the temporaries of live processes, and a study's
/// (`study*`, `shard-*`: its shards may share a folder across a cluster's nodes, where this
/// machine's `/proc` cannot tell whether they live; the studies take their own locks).
pub fn remove_dead_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let dead = match mvis_report::temporary_of(&name) {
            Some((target, pid)) => {
                !target.starts_with("study")
                    && !target.starts_with("shard-")
                    && (pid == me || !process_alive(pid))
            }
            None => name == "run.mcap.partial" || name == "run.rrd.partial",
        };
        if dead && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Removes the previous run's outputs from `dir`: its regular files that `ours` names. A
/// new run removes those of its own names before writing, so that a failed or interrupted
/// run never leaves another run's results beside its own (a new campbell.csv beside the
/// old summary.json). Only those names are touched.
pub fn remove_previous_outputs(dir: &Path, ours: impl Fn(&str) -> bool) -> Result<(), RunError> {
    let entries = std::fs::read_dir(dir).map_err(|e| {
        RunError::Analysis(
            anyhow::Error::new(e)
                .context(format!("{}: cannot list the output folder", dir.display())),
        )
    })?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if ours(&name) && e.file_type().is_ok_and(|t| t.is_file()) {
            std::fs::remove_file(e.path()).map_err(|err| {
                RunError::Analysis(anyhow::Error::new(err).context(format!(
                    "{}: cannot remove the previous run's file",
                    e.path().display()
                )))
            })?;
        }
    }
    Ok(())
}

/// Creates the output folder (bad input if it cannot be).
pub fn make_out_dir(dir: &Path) -> Result<(), RunError> {
    std::fs::create_dir_all(dir).map_err(|e| {
        RunError::BadInput(anyhow::Error::new(e).context(format!(
            "{}: cannot create the output folder (--out)",
            dir.display()
        )))
    })
}

/// The lock on an output folder: a file `.mvis.lock` holding the writer's pid, created
/// exclusively, so that two runs into one `--out` never interleave their files. A lock left by
/// a process that no longer exists (killed with SIGKILL) is taken over.
pub struct OutLock {
    path: PathBuf,
}

impl OutLock {
    const NAME: &'static str = ".mvis.lock";

    /// Takes `.mvis.lock` in `dir`.
    pub fn take(dir: &Path) -> Result<Self, RunError> {
        Self::take_named(dir, Self::NAME)
    }

    /// A lock of its own name, for writers that share a folder but not files (the shards
    /// of a study, each writing shard-I-of-N.*).
    pub fn take_named(dir: &Path, name: &str) -> Result<Self, RunError> {
        let path = dir.join(name);
        let me = std::process::id();
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    writeln!(f, "{me}").map_err(|e| {
                        RunError::BadInput(anyhow::Error::new(e).context(format!(
                            "{}: cannot write the output folder's lock",
                            path.display()
                        )))
                    })?;
                    held().insert(path.clone());
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path)
                        .ok()
                        .and_then(|t| t.trim().parse::<u32>().ok());
                    let alive = match holder {
                        // This process's pid: held by another of its threads (the Python
                        // package), or left by an earlier process that had the same pid (a
                        // container's runs often do), which is stale.
                        Some(pid) if pid == me => held().contains(&path),
                        Some(pid) => process_alive(pid),
                        // Being written this very moment by a starting process.
                        None => true,
                    };
                    if alive {
                        return Err(RunError::BadInput(anyhow::anyhow!(
                            "{}: another mvis process{} is writing into this output folder (lock {}); wait for it to finish or choose another --out",
                            dir.display(),
                            holder.map(|p| format!(" (pid {p})")).unwrap_or_default(),
                            path.display()
                        )));
                    }
                    // Stale: its writer is gone.
                    if let Err(e) = std::fs::remove_file(&path)
                        && e.kind() != std::io::ErrorKind::NotFound
                    {
                        return Err(RunError::BadInput(anyhow::Error::new(e).context(format!(
                            "{}: cannot remove a stale lock",
                            path.display()
                        ))));
                    }
                }
                Err(e) => {
                    return Err(RunError::BadInput(anyhow::Error::new(e).context(format!(
                        "{}: cannot create the output folder's lock",
                        path.display()
                    ))));
                }
            }
        }
        Err(RunError::BadInput(anyhow::anyhow!(
            "{}: another mvis process keeps taking this output folder's lock; choose another --out",
            dir.display()
        )))
    }
}

/// The locks this process holds (by path), to tell a lock of its own pid held by another of
/// its threads from one an earlier process of the same pid left.
fn held() -> std::sync::MutexGuard<'static, std::collections::BTreeSet<PathBuf>> {
    static HELD: std::sync::Mutex<std::collections::BTreeSet<PathBuf>> =
        std::sync::Mutex::new(std::collections::BTreeSet::new());
    // A poisoned registry is still a set of paths.
    HELD.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Drop for OutLock {
    fn drop(&mut self) {
        held().remove(&self.path);
        // Best effort: a lock that cannot be removed is stale once this process exits, and
        // the next writer takes it over.
        if std::fs::remove_file(&self.path).is_err() {
            eprintln!(
                "note: could not remove the output lock {}",
                self.path.display()
            );
        }
    }
}
