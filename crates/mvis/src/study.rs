//! `mvis study`: run a study file (grid, Monte Carlo, Latin hypercube, optimize), one shard
//! of it, join shards (`merge`), or write Slurm job-array scripts (`slurm`).

use std::path::{Path, PathBuf};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use mvis_study::merge::{ShardRecord, record_name};
use mvis_study::{RunOptions, Shard, Study, StudyError};

use crate::{Cli, Failure, Threads, out_dir_for, print_json, write_json};

/// `mvis study …`.
#[derive(clap::Args, Debug)]
pub(crate) struct StudyArgs {
    #[command(subcommand)]
    action: Option<StudyAction>,
    /// Study TOML ([study], [[parameter]], [[metric]]; docs/study.md).
    #[arg(required = true)]
    study: Option<PathBuf>,
    /// Output folder (default: out/study/<study name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only the designs with design % N == I, into shard-I-of-N.csv (I/N, 0 ≤ I < N).
    #[arg(long)]
    shard: Option<String>,
    /// Keep the rows already in the output CSV and run only the missing designs.
    #[arg(long)]
    resume: bool,
    #[command(flatten)]
    threads: Threads,
    /// Also print study.json to stdout.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Subcommand, Debug)]
enum StudyAction {
    /// Join shard-I-of-N.csv files into study.csv; exits 1 naming the designs that are
    /// missing.
    Merge {
        /// The folder holding the shards.
        dir: PathBuf,
        /// Also print study.json to stdout.
        #[arg(long)]
        json: bool,
    },
    /// Write Slurm scripts: submit.sbatch (a job array, one task per shard) and
    /// merge.sbatch (run after the array with --dependency=afterok).
    Slurm {
        /// Study TOML.
        study: PathBuf,
        /// Number of shards (array tasks).
        #[arg(long)]
        shards: u64,
        /// Output folder for the scripts, the shards and the merged study (default:
        /// out/study/<study name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// CPUs per array task (its --threads).
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
    },
}

fn failure(e: StudyError) -> Failure {
    if e.is_bad_input() {
        Failure::bad_input(e)
    } else {
        Failure::analysis(e)
    }
}

pub(crate) fn study(cli: &Cli, args: &StudyArgs) -> Result<(), Failure> {
    match &args.action {
        Some(StudyAction::Merge { dir, json }) => merge(cli, dir, *json),
        Some(StudyAction::Slurm {
            study,
            shards,
            out,
            cpus_per_task,
        }) => slurm(cli, study, *shards, out.as_deref(), *cpus_per_task),
        None => {
            let Some(path) = &args.study else {
                return Err(Failure::bad_input(anyhow::anyhow!(
                    "mvis study: give a study file (or `merge DIR`, `slurm STUDY --shards N`)"
                )));
            };
            run(cli, path, args)
        }
    }
}

/// A progress bar with designs done, failed and the ETA; stops on SIGINT/SIGTERM.
struct Progress {
    bar: ProgressBar,
    failed: std::sync::atomic::AtomicU64,
}

impl mvis_study::Observer for Progress {
    fn started(&self, total: u64, resumed: u64) {
        self.bar.set_length(total);
        self.bar.set_position(resumed);
        self.bar.reset_eta();
    }
    fn design_done(&self, ok: bool) {
        if !ok {
            let f = self
                .failed
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
                + 1;
            self.bar.set_message(format!("{f} failed"));
        }
        self.bar.inc(1);
    }
    fn keep_going(&self) -> bool {
        crate::run::stop_signal() == 0
    }
}

fn progress(cli: &Cli) -> ProgressBar {
    use std::io::IsTerminal;
    if cli.quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("designs [{bar:30}] {pos}/{len} {msg} ({elapsed}, ETA {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message("0 failed");
    bar
}

fn run(cli: &Cli, path: &Path, args: &StudyArgs) -> Result<(), Failure> {
    crate::run::install_signal_handlers();
    let study = Study::load(path)?;
    let shard = args
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(failure)?;
    let dir = out_dir_for("study", path, args.out.as_deref());
    std::fs::create_dir_all(&dir).map_err(|e| {
        Failure::bad_input(anyhow::Error::new(e).context(format!(
            "{}: cannot create the output folder (--out)",
            dir.display()
        )))
    })?;
    // Shards share the folder but not files: each takes a lock of its own.
    let _lock = match shard {
        Some(s) => crate::OutLock::take_named(
            &dir,
            &format!(".mvis-shard-{}-of-{}.lock", s.index, s.count),
        )?,
        None => crate::OutLock::take_named(&dir, ".mvis.lock")?,
    };
    if !cli.quiet {
        eprintln!(
            "{}: {} {} designs{}{}",
            path.display(),
            study.designs,
            study.kind.as_str(),
            shard
                .map(|s| format!(", shard {}/{}", s.index, s.count))
                .unwrap_or_default(),
            study
                .request
                .as_ref()
                .map(|r| format!(
                    ", metrics from the {} transmissibility",
                    r.methods[0].as_str()
                ))
                .unwrap_or_default()
        );
    }
    let observer = Progress {
        bar: progress(cli),
        failed: std::sync::atomic::AtomicU64::new(0),
    };
    let options = RunOptions {
        out_dir: dir.clone(),
        shard,
        resume: args.resume,
        threads: args.threads.threads.map(usize::from),
    };
    let outcome = mvis_study::run::run(&study, &options, &observer).map_err(failure)?;
    observer.bar.finish_and_clear();
    let mut files = vec![outcome.csv.clone()];
    let json_doc = if let Some(s) = shard {
        let record = ShardRecord {
            study: std::path::absolute(&study.path).unwrap_or(study.path.clone()),
            title: study.title.clone(),
            kind: study.kind.as_str().into(),
            designs: study.designs,
            shard_index: s.index,
            shard_count: s.count,
            columns: study.columns(),
            parameters: study.parameters.len(),
            metrics: study.metrics.len(),
            complete: outcome.complete,
            wall_time_s: outcome.wall_time_s,
            evaluated: outcome.evaluated,
        };
        write_json(&dir.join(record_name(s.index, s.count)), &record)?;
        serde_json::to_value(mvis_study::plots::summary(&study, &outcome, &files))
            .context("serialising the summary")?
    } else {
        if outcome.complete {
            files.extend(
                mvis_study::plots::write_plots(&study, &outcome.csv, outcome.optimum.as_ref())
                    .map_err(failure)?,
            );
        }
        let summary = mvis_study::plots::summary(&study, &outcome, &files);
        write_json(&dir.join("study.json"), &summary)?;
        serde_json::to_value(&summary).context("serialising the summary")?
    };
    if args.json {
        print_json(&json_doc)?;
    } else if !cli.quiet {
        outln!(
            "{}: {} ok, {} failed{} in {:.2} s ({:.1} designs/s, {} threads)",
            study.title,
            outcome.ok,
            outcome.failed,
            if outcome.resumed > 0 {
                format!(" ({} kept from the earlier run)", outcome.resumed)
            } else {
                String::new()
            },
            outcome.wall_time_s,
            outcome.designs_per_second(),
            outcome.threads
        );
        if let Some(opt) = &outcome.optimum {
            match opt.best_design {
                Some(d) => {
                    outln!("best feasible design: {d} ({})", opt.termination);
                    for (k, v) in &opt.parameters {
                        outln!("  {k} = {v}");
                    }
                    for (k, v) in &opt.metrics {
                        outln!("  {k} = {v}");
                    }
                }
                None => outln!(
                    "no evaluated design meets the constraints ({})",
                    opt.termination
                ),
            }
        }
        outln!("wrote {}", dir.display());
    }
    if !outcome.complete {
        return Err(Failure::interrupted(format!(
            "the study stopped with {} of {} designs done; `--resume` continues",
            outcome.ok + outcome.failed,
            outcome.total
        )));
    }
    Ok(())
}

fn merge(cli: &Cli, dir: &Path, json: bool) -> Result<(), Failure> {
    let m = mvis_study::merge::merge(dir).map_err(failure)?;
    let study = Study::load(&m.study)?;
    let mut files = vec![m.csv.clone()];
    files.extend(mvis_study::plots::write_plots(&study, &m.csv, None).map_err(failure)?);
    let outcome = mvis_study::RunOutcome {
        csv: m.csv.clone(),
        total: m.designs,
        ok: m.ok,
        failed: m.failed,
        resumed: m.designs,
        evaluated: 0,
        complete: true,
        wall_time_s: m.shard_wall_time_s,
        threads: 0,
        optimum: None,
    };
    let mut summary = mvis_study::plots::summary(&study, &outcome, &files);
    summary.shard = Some(format!("merged from {} shards", m.shards));
    summary.designs_per_second = if m.shard_wall_time_s > 0.0 {
        m.designs as f64 / m.shard_wall_time_s
    } else {
        0.0
    };
    write_json(&dir.join("study.json"), &summary)?;
    if json {
        print_json(&summary)?;
    } else if !cli.quiet {
        outln!(
            "merged {} shards: {} designs ({} ok, {} failed) into {}",
            m.shards,
            m.designs,
            m.ok,
            m.failed,
            m.csv.display()
        );
    }
    Ok(())
}

fn slurm(
    cli: &Cli,
    path: &Path,
    shards: u64,
    out: Option<&Path>,
    cpus_per_task: usize,
) -> Result<(), Failure> {
    let study = Study::load(path)?;
    let dir = out_dir_for("study", path, out);
    std::fs::create_dir_all(&dir).map_err(|e| {
        Failure::bad_input(anyhow::Error::new(e).context(format!(
            "{}: cannot create the output folder (--out)",
            dir.display()
        )))
    })?;
    let exe = std::env::current_exe().context("locating the mvis executable")?;
    let s = mvis_study::slurm::write_scripts(&study, shards, &dir, &exe, cpus_per_task)
        .map_err(failure)?;
    if !cli.quiet {
        outln!(
            "wrote {} and {} ({} designs in {shards} array tasks)",
            s.submit.display(),
            s.merge.display(),
            study.designs
        );
        outln!("submit both with:\n  {}", s.hint);
    }
    Ok(())
}
