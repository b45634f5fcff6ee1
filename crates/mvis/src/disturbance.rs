//! `mvis disturbance`: the disturbance alone, its time history, spectrum and lines.

use std::path::Path;

use anyhow::Context;

use crate::{Cli, Failure, create_out_dir, load_options, out_dir_for, progress};

pub(crate) fn disturbance(
    cli: &Cli,
    scenario: &Path,
    out: Option<&Path>,
    json: bool,
) -> Result<(), Failure> {
    let sc = mvis_model::DisturbanceScenario::load_with(scenario, &load_options(cli))?;
    mvis_analysis::disturbance::check_disturbance(&sc)?;
    if let (Some(w), false) = (
        mvis_model::disturbance::unused_seed(
            &sc.disturbance,
            cli.seed.map(|s| format!("--seed {s}")),
        ),
        cli.quiet,
    ) {
        eprintln!("warning: {}: {w}", scenario.display());
    }
    let bar = progress(cli, 1, "evaluating disturbance");
    let run = mvis_analysis::disturbance::evaluate_disturbance(
        &sc.disturbance,
        sc.wheel.as_ref(),
        sc.duration_s,
        sc.dt_s,
    );
    bar.finish_and_clear();
    let dir = out_dir_for("disturbance", scenario, out);
    let _out_lock = create_out_dir(&dir)?;
    // The previous run's outputs go first (`summary.json` is written last: a folder
    // without it holds an unfinished run's).
    mvis_pipeline::remove_previous_outputs(&dir, mvis_report::disturbance_report::is_output)?;
    mvis_report::disturbance_report::write_disturbance_outputs(&dir, &sc, &run)
        .with_context(|| format!("writing outputs into {}", dir.display()))?;
    let summary = mvis_report::disturbance_report::summary(&sc, &run);
    if let (Some(false), false) = (run.bearings_settled, cli.quiet) {
        eprintln!(
            "warning: {}: disturbance.wheel.damping_ratio = {}: the bearings do not settle before t = 0 (within {} s), so their start-up transient is in the record (and in the lines and spectra)",
            scenario.display(),
            sc.wheel.map_or(0.0, |w| w.wheel.damping_ratio),
            mvis_analysis::disturbance::MAX_BEARING_PREROLL_S
        );
    }
    if let (Some(note), false) = (&summary.waterfall_note, cli.quiet) {
        eprintln!("warning: {}: no waterfall: {note}", scenario.display());
    }
    if json {
        crate::print_json(&summary)?;
    } else if !cli.quiet {
        outln!(
            "{} ({} disturbance, {} s at {} s)",
            summary.title,
            summary.kind,
            summary.duration_s,
            summary.sample_dt_s
        );
        if let Some(rpm) = summary.spin_rate_rpm {
            outln!(
                "spin {rpm:.1} rpm, rotor momentum {:?} N·m·s",
                summary.momentum_n_m_s.unwrap_or_default()
            );
        }
        if let Some(note) = &summary.housing_note {
            outln!("{note}");
        }
        if let Some(note) = &summary.line_table_note {
            outln!("no line table: {note}");
        } else {
            outln!(
                "{:>12} {:>14} {:>18} {:>14} {:>14}   (vector amplitudes [N or N·m])",
                "f [Hz]",
                "kind",
                "source",
                if summary.housing_note.is_some() {
                    "on rotor"
                } else {
                    "expected"
                },
                if summary.housing_note.is_some() {
                    "at housing"
                } else {
                    "measured"
                }
            );
        }
        for l in &summary.lines {
            outln!(
                "{:>12.3} {:>14} {:>18} {:>14.5e} {:>14.5e}{}",
                l.frequency_hz,
                l.kind,
                l.source,
                l.amplitude,
                l.measured_amplitude,
                match l.combined_amplitude {
                    // A fit measures coincident lines together: say so, with what to expect.
                    Some(c) => format!(
                        "  ({} {} lines at this frequency, measured together: {c:.5e} expected with their phases)",
                        l.coincident_lines, l.kind
                    ),
                    None => String::new(),
                }
            );
        }
        outln!(
            "RMS |F| = {:.4e} N, RMS |T| = {:.4e} N·m",
            summary.force_rms_n,
            summary.torque_rms_n_m
        );
        if let Some(w) = &summary.waterfall {
            outln!(
                "waterfall: {} spectra of {:.3} s ({:.3} Hz bins, flat-top window, {:.0} % overlap) → {}, {}",
                w.segments,
                w.segment_s,
                w.bin_hz,
                100.0 * w.overlap,
                w.csv,
                w.channels
                    .iter()
                    .map(|c| c.plot.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        outln!("wrote {}", dir.display());
    }
    Ok(())
}
