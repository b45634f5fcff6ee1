//! `mvis`: the command-line front end.
//!
//! Exit codes: 0 success, 1 failed analysis, 2 bad input (scenario, model or arguments).

// The doc comments of the CLI types are clap's `--help` text, where `[Hz]` units and
// `<scenario name>` placeholders are meant literally, not as intra-doc links or HTML.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use mvis_model::ModelError;

/// `println!` that stops printing, quietly, once stdout is closed (`mvis … | head -1`):
/// a closed pipe is not an error of the run, whose exit code stays what it would be.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if !$crate::STDOUT_CLOSED.load(std::sync::atomic::Ordering::Relaxed) {
            if let Err(e) = writeln!(std::io::stdout().lock(), $($t)*) {
                $crate::stdout_failed(e);
            }
        }
    }};
}

mod campbell;
mod check;
mod compare;
mod damper;
mod disturbance;
mod init;
mod modes;
mod run;
mod study;
mod transmissibility;

/// Set when stdout turned out to be closed.
pub(crate) static STDOUT_CLOSED: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

/// Set when a write to stdout failed for another reason than a closed pipe (a full disk
/// under `--json > summary.json`): the command then exits 1, never 0 with an empty file.
pub(crate) static STDOUT_FAILED: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

/// A failed write to stdout: a broken pipe ends printing quietly; anything else is
/// reported once on stderr and fails the command.
pub(crate) fn stdout_failed(e: std::io::Error) {
    if !STDOUT_CLOSED.swap(true, std::sync::atomic::Ordering::Relaxed)
        && e.kind() != std::io::ErrorKind::BrokenPipe
    {
        STDOUT_FAILED.store(true, std::sync::atomic::Ordering::Relaxed);
        eprintln!("error: cannot write to stdout: {e}");
    }
}

/// The scenario `mvis damper` runs when none is given.
const DEFAULT_DAMPER_SCENARIO: &str = "scenarios/paper/table4.toml";

#[derive(Parser, Debug)]
#[command(
    name = "mvis",
    version,
    about = "Satellite micro-vibration isolation: fluid-damper struts, hexapods, CMG disturbances",
    after_help = "Examples:\n  mvis run                                     # the default CMG isolator → out/run/default\n  mvis check scenarios/default.toml            # validate, print the resolved model\n  mvis init my_design && mvis run my_design/scenario.toml\n  mvis modes scenarios/hexapod/cmg_urdf_fluid.toml --json\n  mvis disturbance scenarios/disturbance/hr16_wheel.toml\n  mvis transmissibility scenarios/reference/fluid_linear_cubic.toml --out new\n  mvis compare tests/golden/fluid_linear_cubic.csv new/transmissibility.csv\n  mvis damper scenarios/paper/table5_case1_diameter.toml   # the damper paper's Fig. 27\n\nExit codes: 0 ok, 1 failed analysis or regression, 2 bad input, 130 interrupted by SIGINT (Ctrl-C) and 143 by SIGTERM (a scheduler's time limit): recordings finalised, marked incomplete; on run and transmissibility a second signal stops at once."
)]
pub(crate) struct Cli {
    /// Print nothing but errors (and --json output).
    #[arg(long, short, global = true)]
    pub(crate) quiet: bool,
    /// The `--seed` of the command, if it has one (filled in after parsing).
    #[arg(skip)]
    pub(crate) seed: Option<u64>,
    #[command(subcommand)]
    command: Command,
}

impl Cli {
    /// The global options with a command's `--seed` filled in (the command itself is not
    /// needed past dispatch).
    fn with_seed(&self, seed: Option<u64>) -> Self {
        Self {
            quiet: self.quiet,
            seed,
            command: Command::Init {
                dir: None,
                force: false,
            },
        }
    }
}

/// `--threads`, on the commands that run parallel sweeps.
#[derive(clap::Args, Debug, Clone, Copy, Default)]
struct Threads {
    /// Worker threads for parallel sweeps, 1 to 256 (default: all cores). Results do not
    /// depend on it.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=256))]
    threads: Option<u16>,
}

/// `--seed`, on the commands that evaluate a disturbance.
#[derive(clap::Args, Debug, Clone, Copy, Default)]
struct Seed {
    /// Override the disturbance seed (harmonic and noise phases) of the scenario.
    #[arg(long)]
    seed: Option<u64>,
}

/// A live viewer protocol (`mvis run --live`).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Live {
    /// The Foxglove WebSocket protocol (the Foxglove SDK's server).
    Foxglove,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate harmonic cases of one fluid damper: linear and equivalent-linear closed forms
    /// and the entrance-effect law in the time domain; writes summary.json, CSV histories and
    /// SVG plots.
    #[command(
        after_help = "Examples:\n  mvis damper                                          # the paper's Table 4 → out/damper/table4\n  mvis damper scenarios/paper/table5_case1_diameter.toml --out fig27\n  mvis damper scenarios/paper/table2.toml --json > table2.json"
    )]
    Damper {
        /// Scenario TOML with a [damper] table and [[case]] tables
        /// (default: scenarios/paper/table4.toml).
        scenario: Option<PathBuf>,
        #[command(flatten)]
        threads: Threads,
        /// Output folder (default: out/damper/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also print summary.json to stdout.
        #[arg(long)]
        json: bool,
    },
    /// The main job: modes, the CMG (or sine) time-domain run and the transmissibility
    /// analyses of a scenario, into one folder, with a printed summary.
    #[command(
        after_help = "Examples:\n  mvis run                                             # the default design → out/run/default\n  mvis run my_design/scenario.toml --out results --no-rerun\n  mvis run scenarios/hexapod/sensor_points.toml --seed 7 --json > summary.json\n  mvis run --live foxglove                             # Foxglove: Open connection → ws://127.0.0.1:8765\n  mvis run --live foxglove --live-wait                 # starts once Foxglove has connected"
    )]
    Run {
        /// Isolator scenario TOML (default: scenarios/default.toml).
        scenario: Option<PathBuf>,
        #[command(flatten)]
        threads: Threads,
        #[command(flatten)]
        seed: Seed,
        /// Output folder (default: out/run/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also print summary.json to stdout.
        #[arg(long)]
        json: bool,
        /// Do not write run.mcap.
        #[arg(long)]
        no_mcap: bool,
        /// Do not write run.rrd.
        #[arg(long)]
        no_rerun: bool,
        /// Serve the run live while it goes: `foxglove` (a Foxglove WebSocket with every
        /// run.mcap topic; in Foxglove: Open connection → Foxglove WebSocket).
        #[arg(long, value_enum, conflicts_with = "no_mcap")]
        live: Option<Live>,
        /// The live server's IP address and port (port 0: any free port; the address is
        /// printed, also with --quiet).
        #[arg(long, default_value = "127.0.0.1:8765", requires = "live")]
        live_addr: std::net::SocketAddr,
        /// Wait for a live client before the run starts (until it subscribes to a topic,
        /// then half a second for its other panels), so that it sees the run from its first
        /// step. Ctrl-C stops the wait.
        #[arg(long, requires = "live")]
        live_wait: bool,
    },
    /// Transmissibility analyses of the scenario's [transmissibility] section:
    /// transmissibility.csv, summary.json and Bode plots.
    #[command(
        after_help = "Examples:\n  mvis transmissibility scenarios/reference/fluid_linear_cubic.toml --out new\n  mvis transmissibility scenarios/default.toml --no-mcap --no-rerun --threads 2"
    )]
    Transmissibility {
        /// Isolator scenario TOML with a [transmissibility] section.
        scenario: PathBuf,
        #[command(flatten)]
        threads: Threads,
        /// Output folder (default: out/transmissibility/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also print summary.json to stdout.
        #[arg(long)]
        json: bool,
        /// Do not write run.mcap.
        #[arg(long)]
        no_mcap: bool,
        /// Do not write run.rrd.
        #[arg(long)]
        no_rerun: bool,
    },
    /// Regression check: compare a new transmissibility.csv against a golden one; exits 1
    /// with a table of the most significant deviations if any row is beyond tolerance.
    ///
    /// Rows match on kind, method, input, output, excitation amplitude and frequency (the
    /// last two within a relative tolerance). A row within --floor-db of its input column's
    /// peak is compared in dB, with its phase, and with its THD if it is within
    /// --thd-floor-db of its input's largest output at that frequency; a row below --floor-db in absolute terms
    /// (|ΔT| ≤ 10^(−floor/20)·peak), without phase or THD. A row that is no steady response
    /// (a stepped sine that did not settle, an unstable or failed harmonic-balance point)
    /// passes only where the golden's row is the same.
    #[command(
        allow_negative_numbers = true,
        after_help = "Examples:\n  mvis compare tests/golden/fluid_linear_cubic.csv new/transmissibility.csv\n  mvis compare reference.csv new/transmissibility.csv --tolerance-db 0.05 --tolerance-deg 0.5 --strict\n\nExit codes: 0 pass, 1 regression (beyond tolerance, missing rows, a row whose status differs from the golden's: settled, did not settle, unstable or failed, kinds differ, extra rows with --strict), 2 bad input (unreadable or malformed files, non-finite values, duplicate rows, bad tolerances)."
    )]
    Compare {
        /// The golden (reference) transmissibility.csv.
        golden: PathBuf,
        /// The new transmissibility.csv.
        new: PathBuf,
        /// Magnitude tolerance above the floor [dB], in (0, 60].
        #[arg(long, default_value_t = 0.1)]
        tolerance_db: f64,
        /// Phase tolerance above the floor [deg], in (0, 180].
        #[arg(long, default_value_t = 1.0)]
        tolerance_deg: f64,
        /// THD tolerance above the floor, absolute (0.01 = one percentage point), in (0, 10].
        #[arg(long, default_value_t = 0.01)]
        tolerance_thd: f64,
        /// Rows more than this below their input column's peak are compared in absolute
        /// terms [dB], in (0, 400].
        #[arg(long, default_value_t = 80.0)]
        floor_db: f64,
        /// Rows more than this below their input's largest output at their frequency have
        /// their THD left out
        /// [dB], in (0, 400]: there a stepped sine's THD is its fit's noise over a tiny
        /// fundamental (summary.json's `max_thd` uses the same 40 dB rule).
        #[arg(long, default_value_t = 40.0)]
        thd_floor_db: f64,
        /// Relative tolerance for matching frequencies and amplitudes, in [0, 1e-3].
        #[arg(long, default_value_t = 1e-9)]
        frequency_tolerance: f64,
        /// Also fail when the new file has rows the golden lacks.
        #[arg(long)]
        strict: bool,
        /// Print the result as JSON (`pass`, counts, the worst rows) instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Validate a scenario (and its URDF files) without running it, and print the resolved
    /// model: geometry, stiffness matrix, modes, recommended dt, disturbance lines.
    #[command(
        after_help = "Examples:\n  mvis check scenarios/default.toml\n  mvis check scenarios/paper/table4.toml"
    )]
    Check {
        /// Scenario TOML (isolator, damper or disturbance).
        scenario: PathBuf,
        /// Print the resolved model as JSON instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Write a commented starter scenario (DIR/scenario.toml) to edit.
    #[command(
        after_help = "Examples:\n  mvis init my_design && mvis check my_design/scenario.toml && mvis run my_design/scenario.toml"
    )]
    Init {
        /// Folder (default: the current one).
        dir: Option<PathBuf>,
        /// Overwrite an existing scenario.toml.
        #[arg(long)]
        force: bool,
    },
    /// Evaluate the scenario's [disturbance] alone over its duration: wrench time history,
    /// amplitude spectrum with the expected lines, summary.json and plots.
    #[command(
        after_help = "Examples:\n  mvis disturbance scenarios/disturbance/hr16_wheel.toml\n  mvis disturbance scenarios/default.toml --seed 3 --out dist"
    )]
    Disturbance {
        /// Scenario TOML with a [disturbance] section (and optionally [simulation]).
        scenario: PathBuf,
        #[command(flatten)]
        seed: Seed,
        /// Output folder (default: out/disturbance/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also print summary.json to stdout.
        #[arg(long)]
        json: bool,
    },
    /// Isolation studies: a grid, a Monte Carlo, a Latin hypercube or an optimisation over
    /// any scenario keys; study.csv (one row per design), study.json and plots. Sharded with
    /// --shard for a Slurm job array (`mvis study slurm`), joined with `mvis study merge`.
    #[command(
        args_conflicts_with_subcommands = true,
        subcommand_negates_reqs = true,
        after_help = "Examples:\n  mvis study studies/orifice_viscosity_grid.toml          # → out/study/orifice_viscosity_grid\n  mvis study studies/tolerance_monte_carlo.toml --threads 2 --json\n  mvis study studies/orifice_viscosity_grid.toml --shard 0/4 --out trade   # one shard\n  mvis study merge trade                                   # join the shards\n  mvis study slurm studies/tolerance_monte_carlo.toml --shards 16 --out mc  # job-array scripts\n\nExit codes: 0 ok (failed designs are rows with status failed), 1 a failed study or missing designs at merge, 2 bad input, 130/143 interrupted (finished rows kept; --resume continues)."
    )]
    Study(study::StudyArgs),
    /// The modes against the rotor's speed (a Campbell diagram): campbell.csv (one row per
    /// mode per speed, with its whirl), campbell.svg (the modes with the disturbance's lines
    /// h·f_s over them) and summary.json with the crossings of lines and modes.
    #[command(
        after_help = "Examples:\n  mvis campbell scenarios/wheel/flexible_wheel.toml\n  mvis campbell scenarios/wheel/flexible_wheel.toml --from-rpm 0 --to-rpm 8000 --points 400 --json"
    )]
    Campbell {
        /// Isolator scenario TOML with a CMG or wheel [disturbance] (a [disturbance.wheel]
        /// makes the rotor flexible; without one the rigid rotor's momentum splits the
        /// payload's modes).
        scenario: PathBuf,
        /// Lowest speed [rpm] (default 0).
        #[arg(long, allow_negative_numbers = true)]
        from_rpm: Option<f64>,
        /// Highest speed [rpm] (default: the scenario's top speed).
        #[arg(long, allow_negative_numbers = true)]
        to_rpm: Option<f64>,
        /// Number of speeds, evenly spaced, 2 to 100000.
        #[arg(long, default_value_t = 200)]
        points: usize,
        #[command(flatten)]
        threads: Threads,
        /// Output folder (default: out/campbell/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also print summary.json ({"points": [...], "crossings": [...], …}) to stdout.
        #[arg(long)]
        json: bool,
    },
    /// Linearise the isolator about equilibrium and list its modes (rigid-body and strut
    /// internal), the stiffness matrix about the payload COM, and the recommended dt.
    #[command(
        after_help = "Examples:\n  mvis modes scenarios/default.toml\n  mvis modes scenarios/hexapod/cmg_urdf_fluid.toml --json"
    )]
    Modes {
        /// Isolator scenario TOML ([payload], [hexapod], [strut], [base], [simulation]).
        scenario: PathBuf,
        /// Output folder (default: out/modes/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also print summary.json to stdout.
        #[arg(long)]
        json: bool,
    },
}

/// A failure with its exit code.
/// Built only by the constructors below, one per exit code (0 is success; 1 a failed
/// analysis; 2 bad input; 130/143 an interrupt).
pub(crate) struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl Failure {
    /// Bad input (exit 2).
    pub(crate) fn bad_input(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 2,
            error: error.into(),
        }
    }

    /// A failed analysis (exit 1).
    pub(crate) fn analysis(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 1,
            error: error.into(),
        }
    }

    /// Interrupted by the user (SIGINT: exit 130) or the scheduler (SIGTERM: exit 143).
    pub(crate) fn interrupted(message: impl Into<String>) -> Self {
        let signal = run::stop_signal();
        let (code, name) = if signal == signal_hook::consts::SIGTERM as usize {
            (143, "SIGTERM")
        } else {
            (130, "SIGINT")
        };
        Self {
            code,
            error: anyhow::anyhow!("{}; stopped by {name}", message.into()),
        }
    }

    /// An analysis error about `path`: a located scenario error or a dt that cannot resolve
    /// the model is bad input (2); a solver that fails on valid input is an analysis failure
    /// (1).
    pub(crate) fn from_analysis(path: &Path, e: mvis_analysis::AnalysisError) -> Self {
        mvis_pipeline::RunError::from_analysis(path, e).into()
    }
}

impl From<ModelError> for Failure {
    fn from(e: ModelError) -> Self {
        Self::bad_input(e)
    }
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        Self::analysis(error)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        // Everything went to its files, but what stdout was to carry is lost.
        Ok(()) if STDOUT_FAILED.load(std::sync::atomic::Ordering::Relaxed) => ExitCode::from(1),
        // A signal that came once the work was done (while the outputs were written): they
        // are complete, but the caller asked to stop (a shell loop under Ctrl-C goes on after
        // an exit 0).
        Ok(()) if run::stop_signal() != 0 => {
            let f = Failure::interrupted("the outputs had been written and are complete");
            eprintln!("note: {:#}", f.error);
            ExitCode::from(f.code)
        }
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", readable_numbers(&format!("{:#}", f.error)));
            ExitCode::from(f.code)
        }
    }
}

/// Rewrites the numbers of a message that Rust's `{}` printed as long fixed-point digit runs
/// (`-1e300` as 301 digits, `1e-300` as 300 zeros) in scientific notation.
fn readable_numbers(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut run = String::new();
    let flush = |run: &mut String, out: &mut String| {
        let digits = run.chars().filter(char::is_ascii_digit).count();
        match run.parse::<f64>() {
            Ok(v) if digits > 20 => out.push_str(&format!("{v:e}")),
            _ => out.push_str(run),
        }
        run.clear();
    };
    for ch in message.chars() {
        if ch.is_ascii_digit() || (ch == '.' && !run.is_empty()) {
            run.push(ch);
        } else {
            flush(&mut run, &mut out);
            out.push(ch);
        }
    }
    flush(&mut run, &mut out);
    out
}

fn set_threads(t: Threads) -> Result<(), Failure> {
    if let Some(n) = t.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(usize::from(n))
            .build_global()
            .map_err(|e| Failure::bad_input(anyhow::anyhow!("--threads {n}: {e}")))?;
    }
    Ok(())
}

fn run(cli: &Cli) -> Result<(), Failure> {
    match &cli.command {
        Command::Check { scenario, json } => check::check(cli, scenario, *json),
        Command::Init { dir, force } => init::init(cli, dir.as_deref(), *force),
        Command::Run {
            scenario,
            threads,
            seed,
            out,
            json,
            no_mcap,
            no_rerun,
            live,
            live_addr,
            live_wait,
        } => {
            set_threads(*threads)?;
            let cli = &cli.with_seed(seed.seed);
            run::run(
                cli,
                scenario.as_deref(),
                out.as_deref(),
                *json,
                mvis_pipeline::Sinks {
                    mcap: !no_mcap,
                    rerun: !no_rerun,
                    live: live.map(|Live::Foxglove| *live_addr),
                    live_wait: *live_wait,
                },
            )
        }
        Command::Transmissibility {
            scenario,
            threads,
            out,
            json,
            no_mcap,
            no_rerun,
        } => {
            set_threads(*threads)?;
            transmissibility::transmissibility(
                cli,
                scenario,
                out.as_deref(),
                *json,
                mvis_pipeline::Sinks {
                    mcap: !no_mcap,
                    rerun: !no_rerun,
                    live: None,
                    live_wait: false,
                },
            )
        }
        Command::Compare {
            golden,
            new,
            tolerance_db,
            tolerance_deg,
            tolerance_thd,
            floor_db,
            thd_floor_db,
            frequency_tolerance,
            strict,
            json,
        } => compare::compare(
            cli,
            golden,
            new,
            &compare::CompareFlags {
                tolerance_db: *tolerance_db,
                tolerance_deg: *tolerance_deg,
                tolerance_thd: *tolerance_thd,
                floor_db: *floor_db,
                thd_floor_db: *thd_floor_db,
                frequency_tolerance: *frequency_tolerance,
                strict: *strict,
            },
            *json,
        ),
        Command::Damper {
            scenario,
            threads,
            out,
            json,
        } => {
            set_threads(*threads)?;
            damper::damper(cli, scenario.as_deref(), out.as_deref(), *json)
        }
        Command::Modes {
            scenario,
            out,
            json,
        } => modes::modes(cli, scenario, out.as_deref(), *json),
        Command::Campbell {
            scenario,
            from_rpm,
            to_rpm,
            points,
            threads,
            out,
            json,
        } => {
            set_threads(*threads)?;
            campbell::campbell(
                cli,
                scenario,
                &campbell::SpeedRange {
                    from_rpm: *from_rpm,
                    to_rpm: *to_rpm,
                    points: *points,
                },
                out.as_deref(),
                *json,
            )
        }
        Command::Study(args) => study::study(cli, args),
        Command::Disturbance {
            scenario,
            seed,
            out,
            json,
        } => {
            let cli = &cli.with_seed(seed.seed);
            disturbance::disturbance(cli, scenario, out.as_deref(), *json)
        }
    }
}

/// Resolves a default scenario path: relative to the working directory, else to the
/// repository this binary was built from.
pub(crate) fn default_scenario(rel: &str) -> PathBuf {
    let here = PathBuf::from(rel);
    if here.exists() {
        return here;
    }
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    if repo.exists() { repo } else { here }
}

pub(crate) fn progress(cli: &Cli, len: u64, what: &str) -> ProgressBar {
    if cli.quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    bar
}

/// Warns when a requested dt is near the explicit step's limit (fewer than 100 steps per
/// period of the highest rigid-body-coupled pole; below 10 it is rejected).
pub(crate) fn warn_dt(cli: &Cli, path: &Path, a: &mvis_analysis::ModesAnalysis) -> Option<String> {
    if !(a.dt_requested && a.dt.steps_per_period < 100.0) {
        return None;
    }
    let w = format!(
        "simulation.dt_s = {:.3e} s gives only {:.0} steps per period of {} (stable above π steps per period, but below 100 the mode's frequency and damping carry integrator error); {:.3e} s is recommended",
        a.dt_s,
        a.dt.steps_per_period,
        a.dt.limiting_pole(),
        a.dt.recommended_dt_s
    );
    if !cli.quiet {
        eprintln!("warning: {}: {w}", path.display());
    }
    Some(w)
}

/// The load options of the command line (`--seed`), applied while the scenario is built.
pub(crate) fn load_options(cli: &Cli) -> mvis_model::LoadOptions {
    mvis_model::LoadOptions { seed: cli.seed }
}

/// Creates the output folder and takes its lock; failing to is bad input (exit 2: `--out`
/// names a file, a folder that cannot be created, or one that another mvis process is
/// writing). The lock is released when the guard drops.
/// The output folder's lock (see [`mvis_pipeline::OutLock`]).
pub(crate) use mvis_pipeline::OutLock;

/// Creates the output folder and takes its lock.
pub(crate) fn create_out_dir(dir: &Path) -> Result<OutLock, Failure> {
    Ok(mvis_pipeline::create_out_dir(dir)?)
}

/// Creates the output folder (bad input if it cannot be).
pub(crate) fn make_out_dir(dir: &Path) -> Result<(), Failure> {
    Ok(mvis_pipeline::make_out_dir(dir)?)
}

pub(crate) fn out_dir_for(kind: &str, scenario: &Path, out: Option<&Path>) -> PathBuf {
    out.map(Path::to_path_buf).unwrap_or_else(|| {
        let stem = scenario
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| kind.into());
        PathBuf::from("out").join(kind).join(stem)
    })
}

/// Prints `value` as pretty JSON on stdout (`--json`).
pub(crate) fn print_json(value: &impl serde::Serialize) -> Result<(), Failure> {
    outln!(
        "{}",
        serde_json::to_string_pretty(value).context("serialising the JSON output")?
    );
    Ok(())
}

pub(crate) fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), Failure> {
    Ok(mvis_pipeline::write_json(path, value)?)
}

#[cfg(test)]
mod message_tests {
    use super::readable_numbers;

    /// Pins a bug: `mass_kg = -1e300` printed a 301-digit number.
    #[test]
    fn long_digit_runs_print_in_scientific_notation() {
        let huge = format!("mass {} kg must be positive", -1e300);
        assert_eq!(readable_numbers(&huge), "mass -1e300 kg must be positive");
        let tiny = format!("dt {} s", 1e-300);
        assert_eq!(readable_numbers(&tiny), "dt 1e-300 s");
        let plain = "file.toml:12:3: 0.25 m at 6000 rpm, 1.5e-3";
        assert_eq!(readable_numbers(plain), plain);
    }
}
