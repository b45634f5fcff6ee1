//! `mvis transmissibility`: the transmissibility of a scenario alone (CSV, Bode plots,
//! recordings).

use std::path::Path;

use anyhow::Context;

use mvis_model::IsolatorScenario;
use mvis_record::Recorder as _;
use serde::Serialize;

use crate::run::*;
use crate::{Cli, Failure, out_dir_for, write_json};

#[derive(Serialize)]
struct TransmissibilityOnly<'a> {
    command: &'static str,
    scenario: String,
    title: &'a str,
    mvis_version: &'static str,
    transmissibility: &'a mvis_report::transmissibility_report::TransmissibilitySummary,
    warnings: &'a [String],
}

pub fn transmissibility(
    cli: &Cli,
    scenario: &Path,
    out: Option<&Path>,
    json: bool,
    sinks: Sinks,
) -> Result<(), Failure> {
    install_signal_handlers();
    let sc = IsolatorScenario::load(scenario)?;
    if sc.transmissibility.is_none() {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{}: transmissibility: the scenario has no [transmissibility] section",
            scenario.display()
        )));
    }
    // The same modal checks as `mvis modes` (`mvis run` has made them in its plan): a model
    // whose eigenvalues are round-off has no meaningful frequency response either. The
    // stepped sine chooses its own dt, so the scenario's is not checked here.
    mvis_analysis::analyse_modes(&sc.isolator, None)
        .map_err(|e| Failure::from_analysis(scenario, e))?;
    let dir = out_dir_for("transmissibility", scenario, out);
    let _out_lock = crate::create_out_dir(&dir)?;
    remove_stale_outputs(&dir)?;
    let mut rec = open_recorders(&dir, sinks)?;
    rec.begin(&run_meta(&sc, None, &dir))
        .context("starting the recordings")?;
    let t = match transmissibility_part(cli, &sc, &dir) {
        Ok(t) => t.context("no transmissibility requested")?,
        Err(e) => return Err(abort(cli, &mut rec, e)),
    };
    if let Err(e) = rec.transmissibility(&transmissibility_record(&t)) {
        return Err(abort(
            cli,
            &mut rec,
            Failure::analysis(anyhow::Error::new(e).context("recording transmissibility")),
        ));
    }
    close_recorders(cli, &mut rec, &mvis_record::RunStatus::Complete)?;
    let mut warnings = sc.warnings.clone();
    warnings.extend(t.summary.warnings.iter().cloned());
    if !cli.quiet {
        for w in &warnings {
            eprintln!("warning: {}: {w}", scenario.display());
        }
    }
    let doc = TransmissibilityOnly {
        command: "transmissibility",
        scenario: scenario.display().to_string(),
        title: &sc.title,
        mvis_version: env!("CARGO_PKG_VERSION"),
        transmissibility: &t.summary,
        warnings: &warnings,
    };
    write_json(&dir.join("summary.json"), &doc)?;
    if json {
        crate::print_json(&doc)?;
    } else if !cli.quiet {
        print_transmissibility(&t.summary);
        outln!(
            "wrote {} (transmissibility.csv, summary.json, Bode plots)",
            dir.display()
        );
    }
    Ok(())
}
