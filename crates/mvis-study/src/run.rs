//! Running a study on this machine: the designs of one shard (all of them by default), in
//! parallel, streamed to the CSV in ascending design order.
//!
//! The designs run in chunks of [`CHUNK_DESIGNS`] consecutive indices on a rayon pool; each
//! chunk's rows are written in order once it is done, so the file is the same bytes for any
//! thread count and memory does not grow with the number of designs. The rows go to a
//! temporary sibling that replaces the CSV when the run ends, finished or stopped: a stopped
//! run (the observer's `keep_going` turns false, as on Ctrl-C) keeps every finished row, and
//! `resume` copies an existing file's rows and runs only the designs it lacks.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use crate::StudyError;
use crate::design::{Strata, values};
use crate::evaluate::evaluate;
use crate::file::{Study, StudyKind};
use crate::table::{ExistingRows, Format, Row, status_ok};

/// Designs per parallel chunk (the rows waiting to be written are at most this many).
pub const CHUNK_DESIGNS: usize = 64;

/// A shard: the designs with `design % count == index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// I.
    pub index: u64,
    /// N.
    pub count: u64,
}

impl Shard {
    /// The output folder's lock a study takes (every front end the same): a shard's own,
    /// `.mvis-shard-I-of-N.lock` (shards share the folder but not files), else the
    /// folder's `.mvis.lock`.
    pub fn lock_name(shard: Option<&Self>) -> String {
        match shard {
            Some(s) => format!(".mvis-shard-{}-of-{}.lock", s.index, s.count),
            None => ".mvis.lock".to_string(),
        }
    }

    /// Parses `I/N` (0 ≤ I < N).
    pub fn parse(s: &str) -> Result<Self, StudyError> {
        let bad = || {
            StudyError::Request(format!(
                "--shard {s}: expected I/N with 0 ≤ I < N, for example 0/4"
            ))
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// The CSV this shard writes: `shard-I-of-N.csv`.
    pub fn csv_name(&self) -> String {
        format!("shard-{}-of-{}.csv", self.index, self.count)
    }
}

/// How to run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The output folder (created by the caller).
    pub out_dir: PathBuf,
    /// Only this shard's designs.
    pub shard: Option<Shard>,
    /// Keep the rows of an existing CSV and run only the missing designs.
    pub resume: bool,
    /// Worker threads (default: rayon's, one per core).
    pub threads: Option<usize>,
}

/// What a run reports as it goes (progress bars, Ctrl-C).
pub trait Observer: Sync {
    /// Before the first design: the designs in this run's scope and those already in the
    /// file (resumed).
    fn started(&self, _total: u64, _resumed: u64) {}
    /// A design finished (`ok` or failed).
    fn design_done(&self, _ok: bool) {}
    /// Whether to go on (false stops the run after the designs in progress).
    fn keep_going(&self) -> bool {
        true
    }
}

/// An observer that reports nothing and never stops.
pub struct Silent;
impl Observer for Silent {}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    /// The CSV written.
    pub csv: PathBuf,
    /// Designs in this run's scope (the shard's, or all).
    pub total: u64,
    /// Rows with status ok in the file.
    pub ok: u64,
    /// Rows with status failed in the file.
    pub failed: u64,
    /// Rows kept from the existing file (resume).
    pub resumed: u64,
    /// Designs evaluated by this run.
    pub evaluated: u64,
    /// Whether every design in scope has a row.
    pub complete: bool,
    /// Wall time of this run \[s\].
    pub wall_time_s: f64,
    /// Threads used.
    pub threads: usize,
    /// optimize: the result.
    pub optimum: Option<crate::optimize::Optimum>,
}

impl RunOutcome {
    /// Designs evaluated per second of wall time.
    pub fn designs_per_second(&self) -> f64 {
        if self.wall_time_s > 0.0 {
            self.evaluated as f64 / self.wall_time_s
        } else {
            0.0
        }
    }
}

/// The CSV format of a study.
pub fn format_of(study: &Study) -> Format {
    Format {
        columns: study.columns(),
        parameters: study.parameters.len(),
        metrics: study.metrics.len(),
    }
}

/// A temporary sibling of `path` that replaces it when written.
pub(crate) struct Staged {
    pub(crate) tmp: PathBuf,
    pub(crate) path: PathBuf,
    pub(crate) out: std::io::BufWriter<std::fs::File>,
}

impl Staged {
    pub(crate) fn create(path: &Path) -> Result<Self, StudyError> {
        let tmp = mvis_report::temporary_sibling(path);
        // A run killed outright (SIGKILL) leaves its temporary behind: remove those whose
        // process is gone (best effort; they hold nothing the CSV needs).
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if let Some(dir) = path.parent()
            && let Ok(entries) = std::fs::read_dir(dir)
        {
            for e in entries.flatten() {
                let f = e.file_name().to_string_lossy().into_owned();
                if mvis_report::temporary_of(&f)
                    .is_some_and(|(target, pid)| target == name && !mvis_report::process_alive(pid))
                {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        let file = std::fs::File::create(&tmp).map_err(|source| StudyError::Io {
            path: tmp.clone(),
            source,
        })?;
        Ok(Self {
            tmp,
            path: path.to_path_buf(),
            out: std::io::BufWriter::new(file),
        })
    }

    pub(crate) fn write(&mut self, s: &str) -> Result<(), StudyError> {
        self.out
            .write_all(s.as_bytes())
            .map_err(|source| StudyError::Io {
                path: self.tmp.clone(),
                source,
            })
    }

    pub(crate) fn flush(&mut self) -> Result<(), StudyError> {
        self.out.flush().map_err(|source| StudyError::Io {
            path: self.tmp.clone(),
            source,
        })
    }

    /// Flushes, syncs and renames over the target.
    pub(crate) fn commit(mut self) -> Result<(), StudyError> {
        self.flush()?;
        let io = |source| StudyError::Io {
            path: self.path.clone(),
            source,
        };
        self.out.get_ref().sync_all().map_err(io)?;
        std::fs::rename(&self.tmp, &self.path).map_err(io)
    }

    /// As [`Self::commit`], first recording the study's fingerprint beside the CSV
    /// ([`fingerprint_path`]), so that a later `--resume` can tell whose rows it holds.
    pub(crate) fn commit_for(self, study: &Study) -> Result<(), StudyError> {
        let id = fingerprint_path(&self.path);
        mvis_report::write_atomic(&id, format!("{}\n", study.fingerprint).as_bytes())?;
        self.commit()
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        // After a commit the temporary is gone; after an error it is removed (best effort:
        // the error that stopped the write is the one reported).
        let _ = std::fs::remove_file(&self.tmp);
    }
}

/// The file beside a study CSV that records the fingerprint of the study that wrote it:
/// `.study.csv.fingerprint`.
pub fn fingerprint_path(csv: &Path) -> PathBuf {
    let name = csv
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    csv.with_file_name(format!(".{name}.fingerprint"))
}

/// Checks that an existing CSV was written by this study (its fingerprint file matches).
pub(crate) fn check_fingerprint(csv: &Path, study: &Study) -> Result<(), StudyError> {
    let id = fingerprint_path(csv);
    let found = std::fs::read_to_string(&id)
        .ok()
        .map(|t| t.trim().to_string());
    match found {
        Some(f) if f == study.fingerprint => Ok(()),
        Some(f) => Err(StudyError::Mismatch {
            path: csv.to_path_buf(),
            reason: format!(
                "was written by another version of the study or its base scenario (fingerprint {f}, now {}): its rows cannot be resumed; remove it or choose another --out",
                study.fingerprint
            ),
        }),
        None => Err(StudyError::Mismatch {
            path: csv.to_path_buf(),
            reason: format!(
                "has no {} recording which study wrote it, so its rows cannot be resumed; remove it or choose another --out",
                id.display()
            ),
        }),
    }
}

/// The rayon pool of a run.
pub(crate) fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, StudyError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| StudyError::Request(format!("--threads: {e}")))
}

/// The designs of an existing CSV (resume), ascending; each row's parameters must be the
/// ones this study gives that design (same text in study.csv's number form).
fn designs_in(
    path: &Path,
    format: &Format,
    study: &Study,
    strata: &Strata,
) -> Result<Vec<u64>, StudyError> {
    let mut rows = ExistingRows::open(path, format)?;
    let mut out = Vec::new();
    let mut line_number = 1;
    while let Some((d, line)) = rows.next_row()? {
        line_number += 1;
        let expected = values(study, strata, d);
        let cells: Vec<&str> = line.split(',').skip(1).take(format.parameters).collect();
        let same = expected.as_ref().is_some_and(|v| {
            v.iter()
                .zip(&cells)
                .all(|(x, c)| crate::table::number(*x) == *c)
        });
        if !same {
            return Err(StudyError::Mismatch {
                path: path.to_path_buf(),
                reason: format!(
                    "line {line_number}: design {d} holds other parameters than this study gives it ({}); remove the file or choose another --out",
                    expected
                        .map(|v| v
                            .iter()
                            .map(|x| crate::table::number(*x))
                            .collect::<Vec<_>>()
                            .join(", "))
                        .unwrap_or_else(|| "no such design".into())
                ),
            });
        }
        out.push(d);
    }
    Ok(out)
}

/// Runs the study's designs in scope (see the module docs).
pub fn run(
    study: &Study,
    options: &RunOptions,
    observer: &dyn Observer,
) -> Result<RunOutcome, StudyError> {
    if study.kind == StudyKind::Optimize {
        if options.shard.is_some() {
            return Err(StudyError::Request(
                "--shard: an optimize study is one sequence of evaluations and cannot be sharded (shard a grid or a Monte Carlo instead)".into(),
            ));
        }
        return crate::optimize::run(study, options, observer);
    }
    let started = Instant::now();
    let shard = options.shard.unwrap_or(Shard { index: 0, count: 1 });
    let name = match options.shard {
        Some(s) => s.csv_name(),
        None => "study.csv".into(),
    };
    let path = options.out_dir.join(name);
    let format = format_of(study);
    let resume_from = options.resume && path.exists();
    if resume_from {
        check_fingerprint(&path, study)?;
    }
    let strata = Strata::new(study);
    let done = if resume_from {
        designs_in(&path, &format, study, &strata)?
    } else {
        Vec::new()
    };
    // (designs_in has checked that each row is a design of the study.)
    if let Some(d) = done.iter().find(|d| **d % shard.count != shard.index) {
        return Err(StudyError::Mismatch {
            path: path.clone(),
            reason: format!(
                "design {d} is not a design of this {} (the file belongs to another study or shard)",
                options.shard.map_or("study".to_string(), |s| format!(
                    "shard {}/{}",
                    s.index, s.count
                ))
            ),
        });
    }
    if shard.index >= study.designs {
        return Err(StudyError::Request(format!(
            "--shard {}/{}: the study has {} designs, so this shard holds none (use at most {} shards)",
            shard.index, shard.count, study.designs, study.designs
        )));
    }
    let total = (study.designs - shard.index).div_ceil(shard.count);
    observer.started(total, done.len() as u64);
    let mut old = if resume_from {
        Some(ExistingRows::open(&path, &format)?)
    } else {
        None
    };
    let mut staged = Staged::create(&path)?;
    staged.write(&format.header())?;
    let pool = pool(options.threads)?;
    let (mut ok, mut failed, mut resumed, mut evaluated) = (0u64, 0u64, 0u64, 0u64);
    let mut copy_old_below = |limit: Option<u64>,
                              staged: &mut Staged,
                              ok: &mut u64,
                              failed: &mut u64|
     -> Result<(), StudyError> {
        if let Some(rows) = old.as_mut() {
            while let Some(d) = rows.peek_design()? {
                if limit.is_some_and(|l| d >= l) {
                    break;
                }
                if let Some((_, line)) = rows.next_row()? {
                    if status_ok(&line, &format) {
                        *ok += 1;
                    } else {
                        *failed += 1;
                    }
                    resumed += 1;
                    staged.write(&line)?;
                }
            }
        }
        Ok(())
    };
    let mut pending = (shard.index..study.designs)
        .step_by(shard.count as usize)
        .filter(|d| done.binary_search(d).is_err());
    let mut interrupted = false;
    loop {
        let chunk: Vec<u64> = pending.by_ref().take(CHUNK_DESIGNS).collect();
        if chunk.is_empty() {
            break;
        }
        if !observer.keep_going() {
            interrupted = true;
            break;
        }
        let rows: Vec<Option<Row>> = pool.install(|| {
            chunk
                .par_iter()
                .map(|&d| {
                    if !observer.keep_going() {
                        return None;
                    }
                    let v = values(study, &strata, d)?;
                    let keep_going = || observer.keep_going();
                    let outcome = evaluate(study, &v, &keep_going);
                    // A design stopped by the interrupt is not a failed design: no row.
                    if outcome.is_err() && !observer.keep_going() {
                        return None;
                    }
                    observer.design_done(outcome.is_ok());
                    Some(Row {
                        design: d,
                        values: v,
                        outcome,
                    })
                })
                .collect()
        });
        for row in rows.iter().flatten() {
            copy_old_below(Some(row.design), &mut staged, &mut ok, &mut failed)?;
            staged.write(&format.line(row))?;
            evaluated += 1;
            if row.outcome.is_ok() {
                ok += 1;
            } else {
                failed += 1;
            }
        }
        staged.flush()?;
        if rows.iter().any(Option::is_none) {
            interrupted = true;
            break;
        }
    }
    copy_old_below(None, &mut staged, &mut ok, &mut failed)?;
    staged.commit_for(study)?;
    Ok(RunOutcome {
        csv: path,
        total,
        ok,
        failed,
        resumed,
        evaluated,
        complete: !interrupted && ok + failed == total,
        wall_time_s: started.elapsed().as_secs_f64(),
        threads: pool.current_num_threads(),
        optimum: None,
    })
}
