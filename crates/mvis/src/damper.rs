//! `mvis damper`: the damper cases of a damper scenario (the paper's tables).

use std::path::{Path, PathBuf};

use anyhow::Context;

use mvis_model::DamperScenario;

use crate::{
    Cli, DEFAULT_DAMPER_SCENARIO, Failure, create_out_dir, default_scenario, progress, run,
};

pub(crate) fn damper(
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
    let _out_lock = create_out_dir(&out_dir)?;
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
    .map_err(|e| Failure::bad_input(anyhow::Error::new(e).context(path.display().to_string())))?;
    bar.finish_and_clear();
    mvis_report::damper_report::write_damper_outputs(&out_dir, &sc, &results)
        .with_context(|| format!("writing outputs into {}", out_dir.display()))?;
    let summary = mvis_report::damper_report::summary(&sc, &results);
    if json {
        crate::print_json(&summary)?;
    } else if !cli.quiet {
        print_damper_table(&summary);
        outln!(
            "\nwrote {} (summary.json, per-case CSV and SVG plots)",
            out_dir.display()
        );
    }
    Ok(())
}

fn print_damper_table(s: &mvis_report::damper_report::DamperSummary) {
    outln!("{}", s.title);
    outln!(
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
        outln!(
            "{:<28} {:>8.2} {:>9} {:>13} | {:>10} {:>11.4e} {:>11.4e} | {:>10} {:>11.4e} {:>7.4} | {:>10} {:>11.4e} {:>9}",
            c.name,
            c.frequency_hz,
            run::sig(Some(c.amplitude_m * 1e3)),
            c.root_case,
            run::sig(Some(c.linear.force_amplitude_n)),
            c.linear.stiffness_n_per_m,
            c.linear.damping_n_s_per_m,
            run::sig(Some(c.equivalent_linear.steady.force_amplitude_n)),
            c.equivalent_linear.steady.damping_n_s_per_m,
            c.equivalent_linear.resistance_factor,
            run::sig(Some(c.time_domain.force_amplitude_n)),
            c.time_domain.energy_per_cycle_j,
            run::sig(Some(c.time_domain.peak_reynolds)),
        );
    }
}
