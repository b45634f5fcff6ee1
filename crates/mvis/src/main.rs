//! `mvis`: the command-line front end.
//!
//! Exit codes: 0 success, 1 failed analysis, 2 bad input (scenario, model or arguments).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use mvis_model::{DamperScenario, ModelError};

/// The scenario `mvis damper` runs when none is given.
const DEFAULT_DAMPER_SCENARIO: &str = "scenarios/paper/table4.toml";

#[derive(Parser, Debug)]
#[command(
    name = "mvis",
    version,
    about = "Satellite micro-vibration isolation: fluid-damper struts, hexapods, CMG disturbances",
    after_help = "Examples:\n  mvis damper                                  # paper Table 4, into out/damper/table4\n  mvis damper scenarios/paper/table5_case1_diameter.toml --out out/fig27\n  mvis damper my_damper.toml --json            # print summary.json to stdout\n\nExit codes: 0 ok, 1 failed analysis, 2 bad input."
)]
struct Cli {
    /// Print nothing but errors (and --json output).
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate harmonic cases of one fluid damper: linear and equivalent-linear closed forms
    /// and the entrance-effect law in the time domain; writes summary.json, CSV histories and
    /// SVG plots.
    Damper {
        /// Scenario TOML with a [damper] table and [[case]] tables
        /// (default: scenarios/paper/table4.toml).
        scenario: Option<PathBuf>,
        /// Output folder (default: out/damper/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also print summary.json to stdout.
        #[arg(long)]
        json: bool,
    },
}

/// A failure with its exit code.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl From<ModelError> for Failure {
    fn from(e: ModelError) -> Self {
        Self {
            code: 2,
            error: e.into(),
        }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        Self { code: 1, error }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}

fn run(cli: &Cli) -> Result<(), Failure> {
    match &cli.command {
        Command::Damper {
            scenario,
            out,
            json,
        } => damper(cli, scenario.as_deref(), out.as_deref(), *json),
    }
}

/// Resolves a default scenario path: relative to the working directory, else to the
/// repository this binary was built from.
fn default_scenario(rel: &str) -> PathBuf {
    let here = PathBuf::from(rel);
    if here.exists() {
        return here;
    }
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    if repo.exists() { repo } else { here }
}

fn progress(cli: &Cli, len: u64, what: &str) -> ProgressBar {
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

fn damper(
    cli: &Cli,
    scenario: Option<&Path>,
    out: Option<&Path>,
    json: bool,
) -> Result<(), Failure> {
    let path = scenario
        .map(Path::to_path_buf)
        .unwrap_or_else(|| default_scenario(DEFAULT_DAMPER_SCENARIO));
    let sc = DamperScenario::load(&path)?;
    let out_dir = out.map(Path::to_path_buf).unwrap_or_else(|| {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "damper".into());
        PathBuf::from("out").join("damper").join(stem)
    });
    for w in &sc.warnings {
        if !cli.quiet {
            eprintln!("warning: {}: {w}", path.display());
        }
    }
    let bar = progress(cli, sc.cases.len() as u64, "damper cases");
    let results = mvis_analysis::damper_cases::evaluate_cases(&sc.cases, &sc.time_domain, |name| {
        bar.set_message(name.to_string());
        bar.inc(1);
    })
    .map_err(|e| Failure {
        code: 2,
        error: anyhow::Error::new(e).context(path.display().to_string()),
    })?;
    bar.finish_and_clear();
    mvis_report::damper_report::write_damper_outputs(&out_dir, &sc, &results)
        .with_context(|| format!("writing outputs into {}", out_dir.display()))?;
    let summary = mvis_report::damper_report::summary(&sc, &results);
    if json {
        let text = serde_json::to_string_pretty(&summary).context("serialising summary")?;
        println!("{text}");
    } else if !cli.quiet {
        print_damper_table(&summary);
        println!(
            "\nwrote {} (summary.json, per-case CSV and SVG plots)",
            out_dir.display()
        );
    }
    Ok(())
}

fn print_damper_table(s: &mvis_report::damper_report::DamperSummary) {
    println!("{}", s.title);
    println!(
        "{:<28} {:>8} {:>9} {:>13} | {:>10} {:>11} {:>11} | {:>10} {:>11} {:>7} | {:>10} {:>11} {:>9}",
        "case",
        "f [Hz]",
        "x0 [mm]",
        "roots",
        "lin F [N]",
        "k [N/m]",
        "c [N·s/m]",
        "eql F [N]",
        "c [N·s/m]",
        "c(U)",
        "td F [N]",
        "E/cyc [J]",
        "Re peak"
    );
    for c in &s.cases {
        println!(
            "{:<28} {:>8.2} {:>9.3} {:>13} | {:>10.1} {:>11.4e} {:>11.4e} | {:>10.1} {:>11.4e} {:>7.3} | {:>10.1} {:>11.4e} {:>9.1}",
            c.name,
            c.frequency_hz,
            c.amplitude_m * 1e3,
            c.root_case,
            c.linear.force_amplitude_n,
            c.linear.stiffness_n_per_m,
            c.linear.damping_n_s_per_m,
            c.equivalent_linear.steady.force_amplitude_n,
            c.equivalent_linear.steady.damping_n_s_per_m,
            c.equivalent_linear.resistance_factor,
            c.time_domain.force_amplitude_n,
            c.time_domain.energy_per_cycle_j,
            c.time_domain.peak_reynolds,
        );
    }
}
