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
        /// An extra `#SBATCH` option for both scripts, e.g. --sbatch=--time=02:00:00 or
        /// --sbatch=--partition=cpu (repeatable).
        #[arg(long = "sbatch", value_name = "OPTION", allow_hyphen_values = true)]
        sbatch: Vec<String>,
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
            sbatch,
        }) => slurm(cli, study, *shards, out.as_deref(), *cpus_per_task, sbatch),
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

/// A progress bar with designs done, failed and the ETA; outside a terminal (a Slurm
/// task's log) a line at every tenth of the designs. Stops on SIGINT/SIGTERM.
struct Progress {
    bar: ProgressBar,
    failed: std::sync::atomic::AtomicU64,
    /// Print lines (not quiet, stderr not a terminal).
    lines: bool,
    total: std::sync::atomic::AtomicU64,
    done: std::sync::atomic::AtomicU64,
    start: std::time::Instant,
}

impl mvis_study::Observer for Progress {
    fn started(&self, total: u64, resumed: u64) {
        use std::sync::atomic::Ordering::Relaxed;
        self.total.store(total, Relaxed);
        self.done.store(resumed, Relaxed);
        self.bar.set_length(total);
        self.bar.set_position(resumed);
        self.bar.reset_eta();
    }
    fn design_done(&self, ok: bool) {
        use std::sync::atomic::Ordering::Relaxed;
        let failed = if ok {
            self.failed.load(Relaxed)
        } else {
            let f = self.failed.fetch_add(1, Relaxed) + 1;
            self.bar.set_message(format!("{f} failed"));
            f
        };
        self.bar.inc(1);
        let done = self.done.fetch_add(1, Relaxed) + 1;
        let total = self.total.load(Relaxed).max(1);
        if self.lines && (done * 10 / total) != ((done - 1) * 10 / total) {
            let t = self.start.elapsed().as_secs_f64();
            eprintln!(
                "designs {done}/{total} ({failed} failed), {t:.1} s, ETA {:.0} s",
                t / done as f64 * (total - done.min(total)) as f64
            );
        }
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
    crate::run::install_signal_handlers(false);
    let study = Study::load(path)?;
    let shard = args
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(failure)?;
    if shard.is_some() && study.objective.is_some() {
        return Err(failure(StudyError::Request(
            "--shard: an optimize study is one sequence of evaluations and cannot be sharded (shard a grid or a Monte Carlo instead)".into(),
        )));
    }
    let dir = out_dir_for("study", path, args.out.as_deref());
    crate::make_out_dir(&dir)?;
    // Shards share the folder but not files: each takes a lock of its own.
    let _lock = crate::OutLock::take_named(&dir, &Shard::lock_name(shard.as_ref()))?;
    if study.objective.is_some() && args.threads.threads.is_some_and(|t| t > 1) && !cli.quiet {
        eprintln!(
            "note: an optimize study evaluates one design at a time: --threads does not apply"
        );
    }
    // What the scenario warns about at the ends of the parameters' ranges (each design's row
    // is `ok` all the same): said before the run, and kept in study.json.
    let range_warnings = mvis_study::evaluate::range_warnings(&study);
    if !cli.quiet {
        for w in &range_warnings {
            eprintln!("warning: {}: {w}", path.display());
        }
        eprintln!(
            "{}: {}{} {}{}{}",
            path.display(),
            if study.objective.is_some() {
                "up to "
            } else {
                ""
            },
            study.designs,
            if study.objective.is_some() {
                "optimize evaluations".to_string()
            } else {
                format!("{} designs", study.kind.as_str())
            },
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
        lines: !cli.quiet && !std::io::IsTerminal::is_terminal(&std::io::stderr()),
        total: std::sync::atomic::AtomicU64::new(0),
        done: std::sync::atomic::AtomicU64::new(0),
        start: std::time::Instant::now(),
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
            fingerprint: study.fingerprint.clone(),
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
        serde_json::to_value(
            mvis_study::plots::summary(&study, &outcome, &files, range_warnings)
                .map_err(failure)?,
        )
        .context("serialising the summary")?
    } else {
        if outcome.complete {
            files.extend(
                mvis_study::plots::write_plots(&study, &outcome.csv, outcome.optimum.as_ref())
                    .map_err(failure)?,
            );
        }
        let summary = mvis_study::plots::summary(&study, &outcome, &files, range_warnings)
            .map_err(failure)?;
        write_json(&dir.join("study.json"), &summary)?;
        serde_json::to_value(&summary).context("serialising the summary")?
    };
    if args.json {
        print_json(&json_doc)?;
    } else if !cli.quiet {
        outln!(
            "{}{}: {} ok, {} failed{} in {:.2} s ({:.1} designs/s, {} thread{})",
            if outcome.complete { "" } else { "stopped: " },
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
            outcome.threads,
            if outcome.threads == 1 { "" } else { "s" }
        );
        if outcome.optimum.is_none()
            && outcome.ok > 1
            && let Some(stats) = json_doc["statistics"].as_object()
        {
            outln!(
                "{:<24} {:>12} {:>10} {:>12} {:>12} {:>12}  unit",
                "metric (ok designs)",
                "mean",
                "std",
                "p05",
                "p50",
                "p95"
            );
            for m in &study.metrics {
                if let Some(s) = stats.get(&m.name) {
                    let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
                    outln!(
                        "{:<24} {:>12.5} {:>10.4} {:>12.5} {:>12.5} {:>12.5}  {}",
                        m.name,
                        f("mean"),
                        f("std"),
                        f("p05"),
                        f("p50"),
                        f("p95"),
                        m.kind.unit()
                    );
                }
            }
        }
        if let Some(opt) = &outcome.optimum {
            match opt.best_design {
                Some(d) => {
                    outln!("best feasible design: {d} ({})", opt.termination);
                    // In the file's order (the map is by key).
                    for p in &study.parameters {
                        if let Some(v) = opt.parameters.get(&p.key) {
                            outln!("  {} = {v}", p.key);
                        }
                    }
                    for (k, v) in &opt.metrics {
                        outln!("  {k} = {v}");
                    }
                }
                None => {
                    outln!(
                        "no evaluated design meets the constraints ({})",
                        opt.termination
                    );
                    if let Some(d) = opt.nearest_infeasible_design {
                        outln!(
                            "  the nearest is design {d} (the least summed violation; its row is in study.csv)"
                        );
                    }
                }
            }
            let which = if opt.best_design.is_some() {
                "best"
            } else {
                "nearest"
            };
            for b in &opt.at_bounds {
                outln!(
                    "note: {b}: the {which} design sits on its box, and the optimum may lie beyond it; widen the parameter's low/high"
                );
            }
        }
        outln!("wrote {}", dir.display());
    }
    if !outcome.complete {
        return Err(Failure::interrupted(if study.objective.is_some() {
            format!(
                "the optimisation stopped after {} evaluations; `--resume` replays them and continues",
                outcome.ok + outcome.failed
            )
        } else {
            format!(
                "the study stopped with {} of {} designs done; `--resume` continues",
                outcome.ok + outcome.failed,
                outcome.total
            )
        }));
    }
    if outcome.ok == 0 && outcome.failed > 0 {
        return Err(Failure::analysis(anyhow::anyhow!(
            "{}: every design failed ({} of {}); study.csv names each reason",
            path.display(),
            outcome.failed,
            outcome.total
        )));
    }
    if let Some(opt) = &outcome.optimum
        && opt.best_design.is_none()
    {
        return Err(Failure::analysis(anyhow::anyhow!(
            "{}: no evaluated design meets the constraints; study.csv holds every evaluation",
            path.display()
        )));
    }
    Ok(())
}

fn merge(cli: &Cli, dir: &Path, json: bool) -> Result<(), Failure> {
    // The study the shards ran, loaded and checked before anything is written (a missing
    // folder is named as such, not as a lock that cannot be created).
    let first = mvis_study::merge::records(dir).map_err(failure)?.remove(0);
    // It writes study.csv, study.json and the plots: not while a whole study writes them.
    let _lock = crate::OutLock::take(dir)?;
    let study = Study::load(&first.study)?;
    if study.fingerprint != first.fingerprint {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{}: the study file or its base scenario changed since the shards ran (fingerprint {} then, {} now); the merged study.csv holds the rows as they ran, but its plots and study.json would describe another study: restore the files or rerun the shards",
            first.study.display(),
            first.fingerprint,
            study.fingerprint
        )));
    }
    let m = mvis_study::merge::merge(dir).map_err(failure)?;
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
    let mut summary = mvis_study::plots::summary(
        &study,
        &outcome,
        &files,
        mvis_study::evaluate::range_warnings(&study),
    )
    .map_err(failure)?;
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
    sbatch: &[String],
) -> Result<(), Failure> {
    let study = Study::load(path)?;
    mvis_study::slurm::check(&study, shards, cpus_per_task, sbatch).map_err(failure)?;
    let dir = out_dir_for("study", path, out);
    crate::make_out_dir(&dir)?;
    let exe = std::env::current_exe().context("locating the mvis executable")?;
    let s = mvis_study::slurm::write_scripts(&study, shards, &dir, &exe, cpus_per_task, sbatch)
        .map_err(failure)?;
    if shards > 1000 && !cli.quiet {
        eprintln!(
            "warning: {shards} array tasks: Slurm's default MaxArraySize is 1001 (task ids up to 1000); ask the site, or use fewer shards with more CPUs each"
        );
    }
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
