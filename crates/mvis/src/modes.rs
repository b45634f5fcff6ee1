//! `mvis modes`: the linearised modes, the strut modes and the dt check.

use std::path::Path;

use crate::{Cli, Failure, create_out_dir, out_dir_for, warn_dt, write_json};

pub(crate) fn modes(
    cli: &Cli,
    scenario: &Path,
    out: Option<&Path>,
    json: bool,
) -> Result<(), Failure> {
    let sc = mvis_model::IsolatorScenario::load(scenario)?;
    for w in &sc.warnings {
        if !cli.quiet {
            eprintln!("warning: {}: {w}", scenario.display());
        }
    }
    let analysis = mvis_analysis::run_plan::analyse_scenario_modes(&sc)
        .map_err(|e| Failure::from_analysis(scenario, e))?;
    let mut summary = mvis_report::modes_report::modes_summary(&sc, &analysis);
    summary.warnings.extend(warn_dt(cli, scenario, &analysis));
    let dir = out_dir_for("modes", scenario, out);
    let _out_lock = create_out_dir(&dir)?;
    write_json(&dir.join("summary.json"), &summary)?;
    if json {
        crate::print_json(&summary)?;
    } else if !cli.quiet {
        outln!("{}", summary.title);
        outln!(
            "payload {:.3} kg, COM [{:.4}, {:.4}, {:.4}] m, struts: {}",
            summary.payload_mass_kg,
            summary.payload_com_m[0],
            summary.payload_com_m[1],
            summary.payload_com_m[2],
            summary.strut_laws.join(", ")
        );
        let wheel = summary
            .modes
            .iter()
            .any(|m| m.wheel_shape_magnitude.is_some());
        if wheel {
            outln!(
                "\nrigid-body and wheel modes (the payload's shape, then `wheel` with the largest of the rotor's bearing coordinates and its whirl; the largest of all = 1)"
            );
        } else {
            outln!("\nrigid-body modes");
        }
        outln!(
            "{:>3} {:>12} {:>10} {:>10}   shape |x y z| [m], |rx ry rz| [rad] ∠ phase [deg], largest = 1",
            "#",
            "f_n [Hz]",
            "zeta",
            "f_d [Hz]"
        );
        let wheel_part = |m: &mvis_report::modes_report::ModeJson| -> String {
            match &m.wheel_shape_magnitude {
                Some(w) => format!(
                    "   wheel {:.3} whirl {}",
                    w.iter().copied().fold(0.0, f64::max),
                    m.whirl.unwrap_or("none")
                ),
                None => String::new(),
            }
        };
        let shape = |m: &mvis_report::modes_report::ModeJson| -> String {
            m.shape_magnitude
                .iter()
                .zip(&m.shape_phase_deg)
                .map(|(a, p)| {
                    if *a < 5e-4 {
                        "      0     ".to_string()
                    } else {
                        format!("{a:5.3}∠{p:+5.0}°")
                    }
                })
                .collect::<Vec<_>>()
                .join(" ")
        };
        for (i, m) in summary.modes.iter().enumerate() {
            match m.time_constant_s {
                Some(tau) => outln!(
                    "{:>3} {:>12} {:>10.4} {:>10}   {}   (real pole, τ = {tau:.3e} s)",
                    i + 1,
                    "-",
                    m.damping_ratio,
                    "-",
                    shape(m)
                ),
                None => outln!(
                    "{:>3} {:>12.4} {:>10.4} {:>10.4}   {}{}",
                    i + 1,
                    m.frequency_hz,
                    m.damping_ratio,
                    m.damped_frequency_hz,
                    shape(m),
                    wheel_part(m)
                ),
            }
        }
        if !summary.strut_modes.is_empty() {
            outln!("\nstrut internal modes");
            outln!(
                "{:>3} {:>12} {:>10} {:>10} {:>12}",
                "#",
                "f_n [Hz]",
                "zeta",
                "f_d [Hz]",
                "τ [s]"
            );
            for (i, m) in summary.strut_modes.iter().enumerate() {
                outln!(
                    "{:>3} {:>12.4} {:>10.4} {:>10.4} {:>12}",
                    i + 1,
                    m.frequency_hz,
                    m.damping_ratio,
                    m.damped_frequency_hz,
                    m.time_constant_s
                        .map(|t| format!("{t:.3e}"))
                        .unwrap_or_else(|| "-".into())
                );
            }
        }
        outln!("\nstatic stiffness about the payload COM [N/m | N/rad | N·m/m | N·m/rad]");
        for row in &summary.stiffness_matrix_about_com {
            let r: Vec<String> = row.iter().map(|v| format!("{v:>11.4e}")).collect();
            outln!("  {}", r.join(" "));
        }
        // The recommended step is named once (it read "1.421e-4 s (recommended) gives …;
        // recommended 1.421e-4 s"); `mvis run` may take a smaller one (`mvis check` says).
        let recommended = if summary.dt.requested {
            format!("; recommended {:.3e} s", summary.dt.recommended_dt_s)
        } else {
            String::new()
        };
        outln!(
            "\ndt: {:.3e} s{} gives {:.0} steps per period of {} (the fastest rigid-body-coupled pole){recommended}; `mvis check` gives the step `mvis run` takes",
            summary.dt.dt_s,
            if summary.dt.requested {
                " (simulation.dt_s)"
            } else {
                " (recommended)"
            },
            summary.dt.steps_per_period,
            analysis.dt.limiting_pole(),
        );
        outln!("wrote {}", dir.join("summary.json").display());
    }
    Ok(())
}
