//! `mvis study merge DIR`: joins `shard-I-of-N.csv` files into `study.csv`.
//!
//! Each shard's run also writes `shard-I-of-N.json` (the study file, the design count, the
//! columns). Merge checks that every shard describes the same study, streams the shards'
//! rows into one file in ascending design order (a k-way merge: memory holds one row per
//! shard), and requires every design 0..designs exactly once. If any is missing it writes
//! nothing and names them; a duplicate (two shards holding one design) is an error too.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::StudyError;
use crate::run::Staged;
use crate::table::{ExistingRows, Format, status_ok};

/// What a shard's run records beside its CSV.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ShardRecord {
    /// The study file (absolute).
    pub study: PathBuf,
    /// The study's fingerprint ([`crate::Study::fingerprint`]): every shard must share it.
    pub fingerprint: String,
    /// Title.
    pub title: String,
    /// The study's kind.
    pub kind: String,
    /// Designs in the whole study.
    pub designs: u64,
    /// This shard, I.
    pub shard_index: u64,
    /// Of N.
    pub shard_count: u64,
    /// The CSV columns.
    pub columns: Vec<String>,
    /// Parameters.
    pub parameters: usize,
    /// Metrics.
    pub metrics: usize,
    /// Whether the shard finished all its designs.
    pub complete: bool,
    /// Its wall time \[s\].
    pub wall_time_s: f64,
    /// Designs it evaluated.
    pub evaluated: u64,
}

/// The record's file name for shard I of N.
pub fn record_name(index: u64, count: u64) -> String {
    format!("shard-{index}-of-{count}.json")
}

/// What a merge did.
#[derive(Clone, Debug)]
pub struct MergeOutcome {
    /// The merged CSV.
    pub csv: PathBuf,
    /// The study file the shards ran.
    pub study: PathBuf,
    /// Its fingerprint when they ran.
    pub fingerprint: String,
    /// Shards merged.
    pub shards: u64,
    /// Designs.
    pub designs: u64,
    /// Rows with status ok.
    pub ok: u64,
    /// Rows with status failed.
    pub failed: u64,
    /// The shards' summed wall time \[s\].
    pub shard_wall_time_s: f64,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The shard records in `dir`, all of one study and one shard count.
pub fn records(dir: &Path) -> Result<Vec<ShardRecord>, StudyError> {
    if !dir.is_dir() {
        return Err(StudyError::Request(format!(
            "{}: not a folder of study shards",
            dir.display()
        )));
    }
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io(dir))? {
        let entry = entry.map_err(io(dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with("shard-") && name.ends_with(".json") {
            let text = std::fs::read_to_string(entry.path()).map_err(io(&entry.path()))?;
            let r: ShardRecord = serde_json::from_str(&text).map_err(|e| StudyError::Mismatch {
                path: entry.path(),
                reason: format!("not a shard record: {e}"),
            })?;
            found.push((entry.path(), r));
        }
    }
    if found.is_empty() {
        return Err(StudyError::Request(format!(
            "{}: no shard-I-of-N.json records (run `mvis study STUDY --shard I/N --out {}` first)",
            dir.display(),
            dir.display()
        )));
    }
    found.sort_by_key(|(_, r)| r.shard_index);
    let first = found[0].1.clone();
    for (path, r) in &found {
        let same = r.study == first.study
            && r.fingerprint == first.fingerprint
            && r.designs == first.designs
            && r.shard_count == first.shard_count
            && r.columns == first.columns;
        if !same {
            return Err(StudyError::Mismatch {
                path: path.clone(),
                reason: format!(
                    "this shard ({} of {}, {} designs of {}, fingerprint {}) is not of the same study as {} ({} of {}, {} designs of {}, fingerprint {}){}",
                    r.shard_index,
                    r.shard_count,
                    r.designs,
                    r.study.display(),
                    r.fingerprint,
                    found[0].0.display(),
                    first.shard_index,
                    first.shard_count,
                    first.designs,
                    first.study.display(),
                    first.fingerprint,
                    if r.shard_count != first.shard_count {
                        ": the shard counts differ; remove the stale shard files of the other count"
                    } else {
                        ""
                    }
                ),
            });
        }
    }
    found.dedup_by_key(|(_, r)| r.shard_index);
    Ok(found.into_iter().map(|(_, r)| r).collect())
}

/// Merges the shards in `dir` into `dir/study.csv` (see the module docs).
pub fn merge(dir: &Path) -> Result<MergeOutcome, StudyError> {
    let recs = records(dir)?;
    let first = &recs[0];
    let format = Format {
        columns: first.columns.clone(),
        parameters: first.parameters,
        metrics: first.metrics,
    };
    let count = first.shard_count;
    let mut readers: Vec<Option<ExistingRows>> = Vec::new();
    for i in 0..count {
        let csv = dir.join(format!("shard-{i}-of-{count}.csv"));
        readers.push(if csv.exists() {
            Some(ExistingRows::open(&csv, &format)?)
        } else {
            None
        });
    }
    // Pass 1: the missing designs, without writing anything.
    let mut missing = Vec::new();
    let mut missing_count = 0u64;
    {
        let mut next: Vec<Option<u64>> = Vec::new();
        let mut fresh: Vec<Option<ExistingRows>> = Vec::new();
        for i in 0..count {
            let csv = dir.join(format!("shard-{i}-of-{count}.csv"));
            let mut r = if csv.exists() {
                Some(ExistingRows::open(&csv, &format)?)
            } else {
                None
            };
            next.push(match r.as_mut() {
                Some(r) => r.next_row()?.map(|x| x.0),
                None => None,
            });
            fresh.push(r);
        }
        for d in 0..first.designs {
            let s = (d % count) as usize;
            if next[s] == Some(d) {
                next[s] = match fresh[s].as_mut() {
                    Some(r) => r.next_row()?.map(|x| x.0),
                    None => None,
                };
            } else {
                missing_count += 1;
                if missing.len() < 20 {
                    missing.push(d);
                }
            }
        }
        if let Some((s, Some(d))) = next.iter().enumerate().find(|(_, d)| d.is_some()) {
            return Err(StudyError::Mismatch {
                path: dir.join(format!("shard-{s}-of-{count}.csv")),
                reason: format!("design {d} is not a design of this shard of the study"),
            });
        }
    }
    if missing_count > 0 {
        return Err(StudyError::Missing {
            dir: dir.to_path_buf(),
            count: missing_count,
            total: first.designs,
            first: missing,
        });
    }
    // Pass 2: write.
    let path = dir.join("study.csv");
    let mut staged = Staged::create(&path)?;
    staged.write(&format.header())?;
    let (mut ok, mut failed) = (0u64, 0u64);
    for d in 0..first.designs {
        let s = (d % count) as usize;
        let row = match readers[s].as_mut() {
            Some(r) => r.next_row()?,
            None => None,
        };
        let Some((got, line)) = row else {
            return Err(StudyError::Mismatch {
                path: dir.join(format!("shard-{s}-of-{count}.csv")),
                reason: format!("design {d} vanished while merging"),
            });
        };
        if got != d {
            return Err(StudyError::Mismatch {
                path: dir.join(format!("shard-{s}-of-{count}.csv")),
                reason: format!("design {got} where {d} was expected"),
            });
        }
        if status_ok(&line, &format) {
            ok += 1;
        } else {
            failed += 1;
        }
        staged.write(&line)?;
    }
    let id = crate::run::fingerprint_path(&path);
    mvis_report::write_atomic(&id, format!("{}\n", first.fingerprint).as_bytes())?;
    staged.commit()?;
    Ok(MergeOutcome {
        csv: path,
        study: first.study.clone(),
        fingerprint: first.fingerprint.clone(),
        shards: count,
        designs: first.designs,
        ok,
        failed,
        shard_wall_time_s: recs.iter().map(|r| r.wall_time_s).sum(),
    })
}
