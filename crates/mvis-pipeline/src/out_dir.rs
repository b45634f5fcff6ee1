//! The output folder and its lock, for every front end that writes one (the CLI, the Python
//! package).

use std::path::{Path, PathBuf};

use mvis_report::process_alive;

use crate::RunError;

/// Creates the output folder and takes its lock (held until the lock is dropped), then
/// removes the temporary files that runs killed before they could clean up left there
/// ([`remove_dead_temporaries`]). A folder this call made is removed again when the lock is
/// dropped with nothing written into it (a run refused after it began, such as a live
/// server whose port is taken, left an empty `--out` folder behind).
pub fn create_out_dir(dir: &Path) -> Result<OutLock, RunError> {
    // The topmost folder of `dir` that is not there yet, if any.
    let first_made = dir
        .ancestors()
        .take_while(|a| !a.as_os_str().is_empty() && std::fs::symlink_metadata(a).is_err())
        .last()
        .map(Path::to_path_buf);
    make_out_dir(dir)?;
    let mut lock = OutLock::take(dir)?;
    lock.made = first_made.map(|top| (dir.to_path_buf(), top));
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

/// The lock on an output folder, so that two runs into one `--out` never interleave their
/// files: the operating system's exclusive lock on a file `.mvis.lock` (`flock`), held as
/// long as the lock's file is open, and so released however its process ends (SIGKILL
/// included). The file holds the writer's pid, for the message of a refused second writer;
/// what it holds never decides anything, so an empty or foreign file (a full disk, a crash
/// during the write) blocks nothing, and two writers that find a released lock at once
/// cannot both take it (the pid rule this replaces removed a lock it judged stale, which
/// could be a racing writer's fresh one).
pub struct OutLock {
    path: PathBuf,
    /// The folder and the lock's name ([`folder_key`]): this process's registry of its locks.
    key: String,
    /// The open lock file: the lock lives as long as it.
    _file: std::fs::File,
    /// The output folder and the topmost of its folders that [`create_out_dir`] made: those
    /// left empty are removed with the lock.
    made: Option<(PathBuf, PathBuf)>,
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
        let failed = |what: &str, e: std::io::Error| {
            RunError::BadInput(anyhow::Error::new(e).context(format!("{}: {what}", path.display())))
        };
        let busy = |holder: Option<u32>| {
            RunError::BadInput(anyhow::anyhow!(
                "{}: another mvis process{} is writing into this output folder (lock {}); wait for it to finish or choose another --out",
                dir.display(),
                holder.map(|p| format!(" (pid {p})")).unwrap_or_default(),
                path.display()
            ))
        };
        // This process's own locks, by the folder itself (its device and inode: a folder
        // moved away and made again is another): where the operating system's lock does not
        // tell threads apart (NFS emulates flock with POSIX locks, which are per process),
        // another thread's lock is seen here.
        let key = folder_key(dir, name);
        if held().contains(&key) {
            return Err(busy(Some(std::process::id())));
        }
        let not_own = || {
            RunError::BadInput(anyhow::anyhow!(
                "{}: is not a regular file of its own (a FIFO, a device or a hard link to another file); the output folder's lock must be: remove it",
                path.display()
            ))
        };
        for _ in 0..16 {
            // Not even opened if it is not a regular file (a device's open may act).
            if std::fs::symlink_metadata(&path)
                .is_ok_and(|m| !m.file_type().is_file() && !m.file_type().is_symlink())
            {
                return Err(not_own());
            }
            let mut options = std::fs::OpenOptions::new();
            options.read(true).write(true).create(true).truncate(false);
            // Never through a link: a symlink at the lock's name would have the pid written
            // into (and a dangling one create) a file outside the folder.
            #[cfg(unix)]
            std::os::unix::fs::OpenOptionsExt::custom_flags(
                &mut options,
                libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_NOCTTY,
            );
            let file = options.open(&path).map_err(|e| {
                if std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_symlink()) {
                    RunError::BadInput(anyhow::anyhow!(
                        "{}: is a symbolic link; the output folder's lock must be a regular file: remove it",
                        path.display()
                    ))
                } else {
                    failed("cannot create the output folder's lock", e)
                }
            })?;
            match links(&file) {
                // Opened as its writer removed it, at the end of its run: try again.
                Some(0) => continue,
                Some(1) => {}
                _ => return Err(not_own()),
            }
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    // The pid is the holder's once it has written it; until then the file
                    // may still hold a dead writer's (or nothing).
                    let holder = std::fs::read_to_string(&path)
                        .ok()
                        .and_then(|t| t.trim().parse::<u32>().ok())
                        .filter(|&p| process_alive(p));
                    return Err(busy(holder));
                }
                Err(std::fs::TryLockError::Error(e)) => {
                    return Err(failed(
                        "cannot lock the output folder's lock file (a filesystem without file locks?)",
                        e,
                    ));
                }
            }
            // A writer that finished removed its lock's file before releasing it: if the
            // name now leads elsewhere (or nowhere), this lock guards nothing; try again.
            if !names_file(&path, &file) {
                continue;
            }
            let mut lock = Self {
                path: path.clone(),
                key: key.clone(),
                _file: file,
                made: None,
            };
            held().insert(key);
            use std::io::Write;
            let me = std::process::id();
            let written = lock
                ._file
                .set_len(0)
                .and_then(|()| writeln!(lock._file, "{me}"));
            // On an error the lock is dropped: its file is removed. A full disk is not bad
            // input (exit 1, as for the other files).
            written.map_err(|e| {
                RunError::Analysis(anyhow::Error::new(e).context(format!(
                    "{}: cannot write the output folder's lock",
                    path.display()
                )))
            })?;
            return Ok(lock);
        }
        Err(RunError::BadInput(anyhow::anyhow!(
            "{}: another mvis process keeps taking this output folder's lock; choose another --out",
            dir.display()
        )))
    }
}

/// The names of `file` if it is a regular file (one: its own; more: a hard link to a file
/// elsewhere, whose content the pid would replace; none: removed since it was opened), or
/// `None` for anything else (a FIFO, a device).
fn links(file: &std::fs::File) -> Option<u64> {
    let m = file.metadata().ok().filter(std::fs::Metadata::is_file)?;
    #[cfg(unix)]
    return Some(std::os::unix::fs::MetadataExt::nlink(&m));
    #[cfg(not(unix))]
    Some(1)
}

/// The key of the lock `name` in the folder `dir` in this process's registry: the folder's
/// device and inode (its real path where there are none).
fn folder_key(dir: &Path, name: &str) -> String {
    #[cfg(unix)]
    if let Ok(m) = std::fs::metadata(dir) {
        use std::os::unix::fs::MetadataExt;
        return format!("{}:{}/{name}", m.dev(), m.ino());
    }
    std::fs::canonicalize(dir)
        .unwrap_or_else(|_| dir.to_path_buf())
        .join(name)
        .display()
        .to_string()
}

/// The locks this process holds (by [`folder_key`]).
fn held() -> std::sync::MutexGuard<'static, std::collections::BTreeSet<String>> {
    static HELD: std::sync::Mutex<std::collections::BTreeSet<String>> =
        std::sync::Mutex::new(std::collections::BTreeSet::new());
    // A poisoned registry is still a set of paths.
    HELD.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Whether `path` names the open `file` (the same device and inode).
fn names_file(path: &Path, file: &std::fs::File) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(path), file.metadata()) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = file;
        path.exists()
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        // The file goes first, the lock with it after: a writer that opened it meanwhile
        // finds its name gone and takes a fresh one. Only if the name is still this lock's
        // file: a folder moved or removed during the run may hold another writer's lock
        // now. Best effort: a file that cannot be removed is unlocked all the same, and the
        // next writer takes it.
        if names_file(&self.path, &self._file) && std::fs::remove_file(&self.path).is_err() {
            eprintln!(
                "note: could not remove the output lock {}",
                self.path.display()
            );
        }
        held().remove(&self.key);
        // The folders this run made, if it wrote nothing into them: `remove_dir` removes
        // only an empty folder, so whatever anyone wrote stays.
        if let Some((dir, top)) = &self.made {
            for d in dir.ancestors() {
                if std::fs::remove_dir(d).is_err() || d == top.as_path() {
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    #[cfg(unix)]
    use std::os::unix::fs::FileTypeExt;

    /// Pins a review finding: a run refused after its folder was made (a live server whose
    /// port was taken) left the empty `--out` folder, and its parents, behind. A folder that
    /// was there stays, and so does one written into.
    #[test]
    fn a_folder_made_for_nothing_is_removed_with_the_lock() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("a/b/out");
        drop(create_out_dir(&dir).unwrap());
        assert!(
            !root.path().join("a").exists(),
            "the folders made are removed"
        );

        let lock = create_out_dir(&dir).unwrap();
        std::fs::write(dir.join("summary.json"), "{}").unwrap();
        drop(lock);
        assert!(dir.join("summary.json").is_file(), "a written folder stays");
        assert!(!dir.join(".mvis.lock").exists());

        let there = root.path().join("there");
        std::fs::create_dir(&there).unwrap();
        drop(create_out_dir(&there).unwrap());
        assert!(there.is_dir(), "a folder that was there stays");

        // Only the folders made: the parent that was there stays, emptied or not.
        let inner = there.join("new");
        drop(create_out_dir(&inner).unwrap());
        assert!(!inner.exists() && there.is_dir());
    }

    /// Pins a review finding: a lock that a full disk left empty (created, its pid never
    /// written) was taken for a starting writer's, so every later run into the folder was
    /// refused, the disk freed or not; and so was any foreign file of its name.
    #[test]
    fn an_empty_or_foreign_lock_file_blocks_nothing() {
        let dir = tempfile::tempdir().unwrap();
        for content in ["", "not a pid\n", "4000000000\n"] {
            std::fs::write(dir.path().join(".mvis.lock"), content).unwrap();
            let lock = OutLock::take(dir.path()).unwrap();
            let text = std::fs::read_to_string(dir.path().join(".mvis.lock")).unwrap();
            assert_eq!(text, format!("{}\n", std::process::id()), "{content:?}");
            drop(lock);
            assert!(!dir.path().join(".mvis.lock").exists());
        }
    }

    /// Pins a review finding: the lock's open followed a symlink at its name (a file of
    /// another user's, outside the folder, was truncated to the pid, and a dangling link
    /// created its target), wrote into a hard link's other file, and removed a FIFO it did
    /// not create. Each is refused, named, and left as it was.
    #[cfg(unix)]
    #[test]
    fn a_link_or_fifo_at_the_locks_name_is_refused_and_left_alone() {
        let dir = tempfile::tempdir().unwrap();
        let lock = dir.path().join(".mvis.lock");
        let outside = dir.path().join("outside");
        std::fs::write(&outside, "precious\n").unwrap();
        let check = |what: &str, expect: &str| {
            let err = OutLock::take(dir.path()).err().unwrap().to_string();
            assert!(
                err.contains(expect) && err.contains(".mvis.lock"),
                "{what}: {err}"
            );
            assert_eq!(
                std::fs::read_to_string(&outside).unwrap(),
                "precious\n",
                "{what}"
            );
        };
        std::os::unix::fs::symlink(&outside, &lock).unwrap();
        check("symlink", "symbolic link");
        assert!(
            std::fs::symlink_metadata(&lock)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        std::fs::remove_file(&lock).unwrap();
        let target = dir.path().join("never-created");
        std::os::unix::fs::symlink(&target, &lock).unwrap();
        check("dangling symlink", "symbolic link");
        assert!(!target.exists());
        std::fs::remove_file(&lock).unwrap();
        std::fs::hard_link(&outside, &lock).unwrap();
        check("hard link", "not a regular file of its own");
        std::fs::remove_file(&lock).unwrap();
        assert!(
            std::process::Command::new("mkfifo")
                .arg(&lock)
                .status()
                .unwrap()
                .success()
        );
        check("fifo", "not a regular file of its own");
        assert!(
            std::fs::symlink_metadata(&lock)
                .unwrap()
                .file_type()
                .is_fifo()
        );
    }

    /// A held lock refuses a second writer, in this process too (the Python package's
    /// threads), naming the holder's pid; released, it is free again.
    #[test]
    fn a_held_lock_refuses_a_second_writer_until_released() {
        let dir = tempfile::tempdir().unwrap();
        let lock = OutLock::take(dir.path()).unwrap();
        let err = OutLock::take(dir.path()).err().unwrap().to_string();
        assert!(
            err.contains("another mvis process")
                && err.contains(&format!("(pid {})", std::process::id())),
            "{err}"
        );
        // Another name in the same folder (a study's shard) is another lock.
        let shard = OutLock::take_named(dir.path(), ".mvis-shard-1-of-2.lock").unwrap();
        drop(lock);
        drop(OutLock::take(dir.path()).unwrap());
        drop(shard);
    }

    /// Pins a review finding: a run whose folder was moved away (or removed and made again)
    /// while it ran removed, as it ended, the lock of the run now writing the new folder, and
    /// a third run then took that folder from under it.
    #[test]
    fn a_lock_removes_only_its_own_file() {
        let dir = tempfile::tempdir().unwrap();
        let (out, moved) = (dir.path().join("out"), dir.path().join("out.old"));
        std::fs::create_dir(&out).unwrap();
        let first = OutLock::take(&out).unwrap();
        std::fs::rename(&out, &moved).unwrap();
        std::fs::create_dir(&out).unwrap();
        let second = OutLock::take(&out).unwrap();
        drop(first);
        assert!(
            out.join(".mvis.lock").exists(),
            "the second run's lock stays"
        );
        assert!(OutLock::take(&out).is_err(), "and holds the folder");
        assert!(
            moved.join(".mvis.lock").exists(),
            "the first's moved file is left"
        );
        drop(second);
        assert!(!out.join(".mvis.lock").exists());
    }

    /// Pins the pid rule's race: writers that found a stale lock at once each removed it,
    /// and a slow one removed the fresh lock of a fast one, so both wrote into the folder.
    /// Here threads race for one folder's lock, again and again, over a stale lock file:
    /// never two holders at once.
    #[test]
    fn racing_writers_never_hold_one_folder_at_once() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(".mvis.lock"), "4000000000\n").unwrap();
        let holders = AtomicUsize::new(0);
        let taken = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| {
                    for _ in 0..20_000 {
                        if let Ok(lock) = OutLock::take(dir.path()) {
                            let now = holders.fetch_add(1, Ordering::SeqCst) + 1;
                            assert_eq!(now, 1, "two writers hold the folder");
                            taken.fetch_add(1, Ordering::SeqCst);
                            std::thread::yield_now();
                            holders.fetch_sub(1, Ordering::SeqCst);
                            drop(lock);
                        }
                    }
                });
            }
        });
        assert!(taken.load(Ordering::SeqCst) > 0);
        assert!(!dir.path().join(".mvis.lock").exists());
    }
}
