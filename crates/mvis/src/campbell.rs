//! `mvis campbell`: the modes against the rotor's speed, with the disturbance's lines and
//! their crossings.

use std::path::Path;

use anyhow::Context;
use mvis_analysis::campbell::{
    Rotor, campbell_with_line_responses, cmg_lines, speed_grid, top_speed_rpm,
};

use crate::{Cli, Failure, create_out_dir, load_options, out_dir_for, progress, write_json};

/// The speed range and grid of `mvis campbell`.
/// The files `mvis campbell` writes (`summary.json` last: a folder without it holds an
/// unfinished run's).
const CAMPBELL_OUTPUTS: [&str; 5] = [
    "campbell.csv",
    "campbell.svg",
    "campbell_lines.csv",
    "campbell.png",
    "summary.json",
];

pub(crate) struct SpeedRange {
    pub(crate) from_rpm: Option<f64>,
    pub(crate) to_rpm: Option<f64>,
    pub(crate) points: usize,
}

fn bad_flag(flag: &str, value: impl std::fmt::Display, reason: &str) -> Failure {
    Failure::bad_input(anyhow::anyhow!("{flag} {value}: {reason}"))
}

pub(crate) fn campbell(
    cli: &Cli,
    scenario: &Path,
    range: &SpeedRange,
    out: Option<&Path>,
    json: bool,
) -> Result<(), Failure> {
    let sc = mvis_model::IsolatorScenario::load_with(scenario, &load_options(cli))?;
    if !cli.quiet {
        for w in &sc.warnings {
            eprintln!("warning: {}: {w}", scenario.display());
        }
    }
    let mvis_model::Disturbance::Cmg(model) = &sc.disturbance else {
        return Err(mvis_model::ModelError::Invalid {
            path: sc.path.clone(),
            field: "disturbance".into(),
            reason: "a Campbell diagram needs a rotor: give a [disturbance] with a preset or a [disturbance.rotor] (kind = \"cmg\")".into(),
            location: None,
        }
        .located(&sc.path, &sc.source_text)
        .into());
    };
    let spec = &model.spec;
    let top_rpm = top_speed_rpm(spec);
    let from_rpm = range.from_rpm.unwrap_or(0.0);
    if !from_rpm.is_finite() || from_rpm < 0.0 {
        return Err(bad_flag(
            "--from-rpm",
            from_rpm,
            "must be a finite speed ≥ 0 rpm",
        ));
    }
    let to_rpm = match range.to_rpm {
        Some(v) => v,
        None if top_rpm > from_rpm => top_rpm,
        None => {
            return Err(bad_flag(
                "--from-rpm",
                from_rpm,
                &format!("is not below the scenario's top speed ({top_rpm} rpm): give --to-rpm"),
            ));
        }
    };
    if !to_rpm.is_finite() || to_rpm <= from_rpm {
        return Err(bad_flag(
            "--to-rpm",
            to_rpm,
            &format!("must be a finite speed above --from-rpm ({from_rpm} rpm)"),
        ));
    }
    if to_rpm > 1e6 {
        return Err(bad_flag(
            "--to-rpm",
            to_rpm,
            "above 1e6 rpm is not a rotor speed",
        ));
    }
    if !(2..=100_000).contains(&range.points) {
        return Err(bad_flag("--points", range.points, "must be 2 to 100000"));
    }
    let rotor = if sc.isolator.wheel.is_some() {
        Rotor::Flexible
    } else {
        Rotor::Rigid {
            spin_inertia_kg_m2: spec.spin_inertia_kg_m2,
            spin_axis: model.evaluate(0.0).spin_axis,
        }
    };
    let speeds = speed_grid(from_rpm, to_rpm, range.points);
    let lines = cmg_lines(spec);
    let bar = progress(
        cli,
        1,
        &format!("Campbell diagram: modes at {} speeds", speeds.len()),
    );
    let (diagram, responses) =
        campbell_with_line_responses(&sc.isolator, rotor, &speeds, &lines, &sc.disturbance)
            .map_err(|e| Failure::from_analysis(scenario, e))?;
    bar.finish_and_clear();
    let rotor_name = match rotor {
        Rotor::Flexible => "flexible",
        Rotor::Rigid { .. } => "rigid",
    };
    let summary = mvis_report::campbell_report::summary(
        scenario, &sc.title, rotor_name, &diagram, &responses,
    );
    let svg =
        mvis_report::campbell_report::svg(&sc.title, &diagram).context("plotting campbell.svg")?;
    let dir = out_dir_for("campbell", scenario, out);
    let _out_lock = create_out_dir(&dir)?;
    mvis_pipeline::remove_previous_outputs(&dir, |name| CAMPBELL_OUTPUTS.contains(&name))?;
    // The error names the file already ("<path>: cannot write: <reason>").
    let write = |name: &str, bytes: &[u8]| {
        mvis_report::write_atomic(&dir.join(name), bytes).map_err(Failure::analysis)
    };
    write(
        "campbell.csv",
        mvis_report::campbell_report::csv(&diagram).as_bytes(),
    )?;
    write("campbell.svg", svg.as_bytes())?;
    write(
        "campbell_lines.csv",
        mvis_report::campbell_report::lines_csv(&responses).as_bytes(),
    )?;
    mvis_report::campbell_report::png(&sc.title, &diagram, &dir.join("campbell.png"))
        .context("plotting campbell.png")?;
    write_json(&dir.join("summary.json"), &summary)?;
    if json {
        crate::print_json(&summary)?;
    } else if !cli.quiet {
        outln!(
            "{}: {} rotor, {} speeds {from_rpm}–{to_rpm} rpm, {} mode tracks; lines h·f_s with h = {}",
            summary.title,
            rotor_name,
            summary.speeds,
            diagram.points.iter().map(|p| p.mode).max().unwrap_or(0),
            lines
                .iter()
                .map(|h| format!("{h}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if diagram.crossings.is_empty() {
            outln!("no line crosses a mode in this speed range");
        } else {
            outln!(
                "{:>12} {:>6} {:>6} {:>12} {:>9}",
                "speed [rpm]",
                "line",
                "mode",
                "f [Hz]",
                "whirl"
            );
            for x in &summary.crossings {
                outln!(
                    "{:>12.1} {:>6} {:>6} {:>12.3} {:>9}",
                    x.speed_rpm,
                    format!("{}×", x.line),
                    x.mode,
                    x.frequency_hz,
                    x.whirl
                );
            }
        }
        outln!(
            "each line's largest steady transmitted force (moment for torque lines) at the base:"
        );
        for p in &summary.line_peaks {
            outln!(
                "  {:>5}× {:<18} {:>9.1} rpm {:>9.2} Hz  {:.4e} {}  ({:.2}× the line's own amplitude)",
                p.line,
                p.source,
                p.speed_rpm,
                p.frequency_hz,
                p.transmitted,
                if p.kind == "radial_torque" {
                    "N·m"
                } else {
                    "N"
                },
                p.transmitted_per_disturbance
            );
        }
        outln!("wrote {}", dir.display());
    }
    Ok(())
}
