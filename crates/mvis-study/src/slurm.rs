//! `mvis study slurm STUDY --shards N`: the scripts that run a study on a Slurm cluster.
//!
//! `submit.sbatch` is a job array (`--array=0-(N-1)`) whose task I runs
//! `mvis study STUDY --shard I/N --resume --out DIR` (a task that is requeued continues where
//! it stopped); `merge.sbatch` runs `mvis study merge DIR` and is submitted with
//! `--dependency=afterok:<array job id>`, so it starts only when every task succeeded. Slurm
//! does the distribution; mvis only writes the scripts. The paths in them are absolute, so the
//! scripts run from any folder of a cluster that shares the filesystem.

use std::path::{Path, PathBuf};

use crate::StudyError;
use crate::file::{Study, StudyKind};

/// The scripts written.
#[derive(Clone, Debug)]
pub struct SlurmScripts {
    /// The job array.
    pub submit: PathBuf,
    /// The merge job.
    pub merge: PathBuf,
    /// How to submit both (one shell line).
    pub hint: String,
}

/// Quotes a string for a POSIX shell.
fn sh(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn abs(p: &Path) -> Result<PathBuf, StudyError> {
    std::path::absolute(p).map_err(|source| StudyError::Io {
        path: p.to_path_buf(),
        source,
    })
}

/// Checks a request for scripts before anything is written.
pub fn check(
    study: &Study,
    shards: u64,
    cpus_per_task: usize,
    sbatch: &[String],
) -> Result<(), StudyError> {
    if study.kind == StudyKind::Optimize {
        return Err(StudyError::Request(
            "an optimize study is one sequence of evaluations and cannot run as a job array (run it with `mvis study`)".into(),
        ));
    }
    if shards == 0 || shards > study.designs {
        return Err(StudyError::Request(format!(
            "--shards {shards}: must be 1–{} (the study's designs)",
            study.designs
        )));
    }
    if cpus_per_task == 0 {
        return Err(StudyError::Request(
            "--cpus-per-task must be at least 1".into(),
        ));
    }
    if let Some(o) = sbatch
        .iter()
        .find(|o| !o.starts_with("--") || o.contains('\n') || o.starts_with("--array"))
    {
        return Err(StudyError::Request(format!(
            "--sbatch {o:?}: give one long sbatch option such as --time=02:00:00 (not --array, which the shards set)"
        )));
    }
    Ok(())
}

/// Writes `submit.sbatch` and `merge.sbatch` into `out_dir` (see the module docs).
/// `mvis_exe` is the executable the tasks run; `cpus_per_task` sets `--cpus-per-task` and
/// the tasks' `--threads`; `sbatch` are extra `#SBATCH` options for both scripts.
pub fn write_scripts(
    study: &Study,
    shards: u64,
    out_dir: &Path,
    mvis_exe: &Path,
    cpus_per_task: usize,
    sbatch: &[String],
) -> Result<SlurmScripts, StudyError> {
    check(study, shards, cpus_per_task, sbatch)?;
    let name = study
        .path
        .file_stem()
        .map(|s| {
            s.to_string_lossy().replace(
                |c: char| !c.is_ascii_alphanumeric() && c != '_' && c != '-',
                "_",
            )
        })
        .unwrap_or_else(|| "study".into());
    let extra: String = sbatch.iter().map(|o| format!("#SBATCH {o}\n")).collect();
    let (exe, study_path, dir) = (abs(mvis_exe)?, abs(&study.path)?, abs(out_dir)?);
    let q = |p: &Path| sh(&p.to_string_lossy());
    let submit = format!(
        "#!/bin/bash\n\
         # {title}: {designs} designs in {shards} shards (written by `mvis study slurm`).\n\
         # Task I runs the designs with design % {shards} == I into shard-I-of-{shards}.csv;\n\
         # --resume lets a requeued task continue where it stopped.\n\
         #SBATCH --job-name=mvis-{name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task={cpus_per_task}\n\
         #SBATCH --output={log}\n\
         {extra}\
         set -euo pipefail\n\
         exec {exe} study {study} --out {dir} --shard \"${{SLURM_ARRAY_TASK_ID}}/{shards}\" --resume --threads {cpus_per_task}\n",
        title = study.title.replace('\n', " "),
        designs = study.designs,
        last = shards - 1,
        log = dir.join("slurm-%A_%a.out").to_string_lossy(),
        exe = q(&exe),
        study = q(&study_path),
        dir = q(&dir),
    );
    let merge = format!(
        "#!/bin/bash\n\
         # Joins the shards of the array job into study.csv (submit with\n\
         # --dependency=afterok:<array job id>).\n\
         #SBATCH --job-name=mvis-{name}-merge\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --output={log}\n\
         #SBATCH --kill-on-invalid-dep=yes\n\
         {extra}\
         set -euo pipefail\n\
         exec {exe} study merge {dir}\n",
        log = dir.join("slurm-merge-%j.out").to_string_lossy(),
        exe = q(&exe),
        dir = q(&dir),
    );
    let submit_path = dir.join("submit.sbatch");
    let merge_path = dir.join("merge.sbatch");
    for (p, text) in [(&submit_path, &submit), (&merge_path, &merge)] {
        mvis_report::write_atomic(p, text.as_bytes())?;
    }
    let hint = format!(
        "jobid=$(sbatch --parsable {}) && sbatch --dependency=afterok:${{jobid%%;*}} {}",
        q(&submit_path),
        q(&merge_path)
    );
    Ok(SlurmScripts {
        submit: submit_path,
        merge: merge_path,
        hint,
    })
}
