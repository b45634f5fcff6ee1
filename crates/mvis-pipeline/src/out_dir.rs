//! The output folder and its lock, for every front end that writes one (the CLI, the Python
//! package).

use std::path::{Path, PathBuf};

use crate::RunError;

/// Creates the output folder and takes its lock (held until the lock is dropped).
pub fn create_out_dir(dir: &Path) -> Result<OutLock, RunError> {
    make_out_dir(dir)?;
    OutLock::take(dir)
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
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path)
                        .ok()
                        .and_then(|t| t.trim().parse::<u32>().ok());
                    let alive = match holder {
                        Some(pid) => {
                            !Path::new("/proc").is_dir()
                                || Path::new(&format!("/proc/{pid}")).exists()
                        }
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

impl Drop for OutLock {
    fn drop(&mut self) {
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
