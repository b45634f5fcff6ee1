//! `mvis transmissibility`: the transmissibility of a scenario alone (CSV, Bode plots,
//! recordings), run by `mvis_pipeline::prepare_transmissibility` and its `execute`.

use std::path::Path;

use mvis_model::IsolatorScenario;
use mvis_pipeline::Sinks;

use crate::run::{Terminal, install_signal_handlers, print_transmissibility};
use crate::{Cli, Failure, out_dir_for};

pub fn transmissibility(
    cli: &Cli,
    scenario: &Path,
    out: Option<&Path>,
    json: bool,
    sinks: Sinks,
) -> Result<(), Failure> {
    install_signal_handlers(true);
    let sc = IsolatorScenario::load(scenario)?;
    let prepared = mvis_pipeline::prepare_transmissibility(&sc, sinks)?;
    let dir = out_dir_for("transmissibility", scenario, out);
    let terminal = Terminal::new(cli, scenario);
    let _out_lock = crate::create_out_dir(&dir)?;
    let doc = prepared.execute(&dir, &terminal)?;
    if json {
        crate::print_json(&doc)?;
    } else if !cli.quiet {
        print_transmissibility(&doc.transmissibility);
        outln!(
            "wrote {} (transmissibility.csv, summary.json, Bode plots)",
            dir.display()
        );
    }
    Ok(())
}
