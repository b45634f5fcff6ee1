//! Isolation studies (`mvis study`, `docs/study.md`): many designs of one base scenario.
//!
//! A design is the base scenario's TOML with some keys replaced ([`mvis_model::edit`]),
//! validated by the same loader as a file, then analysed ([`evaluate`]). The designs of a
//! grid, a Monte Carlo or a Latin hypercube ([`design`]) run in parallel (rayon) in chunks
//! of ascending design index and are streamed to `study.csv` in that order ([`table`],
//! [`run`]), so memory stays flat in the number of designs and the file is the same bytes
//! whatever the thread count. `--shard I/N` runs the designs with `design % N == I` into
//! `shard-I-of-N.csv`, [`merge`] joins shards, and [`slurm`] writes the job-array scripts
//! that run them on a cluster. An optimize study drives COBYLA ([`optimize`]) over the
//! parameters' boxes, one evaluation per design.
//!
//! Assumptions and limits: the base scenario must be an isolator scenario; every metric reads
//! the base scenario's `[transmissibility]` request (its first method as listed and its smallest amplitude)
//! or the linearised modes; design i's draws depend only on (seed, i) (and, for a Latin
//! hypercube, on the study's strata permutation, itself a function of the seed).

use std::path::PathBuf;

pub mod design;
pub mod evaluate;
pub mod file;
pub mod merge;
pub mod optimize;
pub mod plots;
pub mod run;
pub mod slurm;
pub mod table;

pub use file::{Study, StudyKind};
pub use run::{Observer, RunOptions, RunOutcome, Shard};

/// Why a study could not run or finish.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The study file or its base scenario is bad input (located).
    #[error(transparent)]
    Input(#[from] mvis_model::ModelError),
    /// A file could not be read or written.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// An existing output does not belong to this study (resume, merge).
    #[error("{path}: {reason}")]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A bad command-line request (a shard of an optimize study, a shard index ≥ count).
    #[error("{0}")]
    Request(String),
    /// Merge: designs are missing from the shards.
    #[error("{dir}: {count} of {total} designs are missing from the shards: {}{}", list(.first), if *.count > .first.len() as u64 { ", …" } else { "" })]
    Missing {
        /// The folder merged.
        dir: PathBuf,
        /// How many are missing.
        count: u64,
        /// Total designs.
        total: u64,
        /// The first missing ones.
        first: Vec<u64>,
    },
    /// Writing a plot or the summary failed.
    #[error(transparent)]
    Report(#[from] mvis_report::ReportError),
}

fn list(v: &[u64]) -> String {
    v.iter()
        .map(|d| d.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

impl StudyError {
    /// Whether the error is the user's input (exit 2) rather than a failure (exit 1).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            StudyError::Input(_) | StudyError::Request(_) | StudyError::Mismatch { .. }
        )
    }
}
