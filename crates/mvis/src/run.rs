//! `mvis run`, `mvis transmissibility` and `mvis compare`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use mvis_analysis::transmissibility::{Kind, Point, metrics, run_request, spec_from_request};
use mvis_model::{Disturbance, IsolatorScenario};
use serde::Serialize;

use crate::{Cli, Failure, out_dir_for, progress, write_json};

/// The scenario `mvis run` runs when none is given.
pub const DEFAULT_RUN_SCENARIO: &str = "scenarios/default.toml";

fn bad_input(path: &Path, e: impl std::error::Error + Send + Sync + 'static) -> Failure {
    Failure {
        code: 2,
        error: anyhow::Error::new(e).context(path.display().to_string()),
    }
}

/// The transmissibility part of a run.
#[allow(dead_code)] // points and kind feed the recorders
pub struct TransmissibilityOutcome {
    /// Points.
    pub points: Vec<Point>,
    /// Kind.
    pub kind: Kind,
    /// The summary block.
    pub summary: mvis_report::transmissibility_report::TransmissibilitySummary,
}

pub fn transmissibility_part(
    cli: &Cli,
    sc: &IsolatorScenario,
    dir: &Path,
) -> Result<Option<TransmissibilityOutcome>, Failure> {
    let Some(req) = &sc.transmissibility else {
        return Ok(None);
    };
    let spec = spec_from_request(&sc.isolator, req);
    let n_td = if req.methods.iter().any(|m| m == "time_domain") {
        (req.inputs.len() * req.frequencies_hz.len()) as u64
    } else {
        0
    };
    let bar = progress(cli, n_td.max(1), "transmissibility (stepped sine)");
    let points =
        run_request(&sc.isolator, req, || bar.inc(1)).map_err(|e| bad_input(&sc.path, e))?;
    bar.finish_and_clear();
    let m = metrics(&points, &req.attenuation_frequencies_hz);
    let summary = mvis_report::transmissibility_report::summary(spec.kind, &points, &m);
    mvis_report::transmissibility_report::write_transmissibility(
        dir, spec.kind, &points, &sc.title,
    )
    .with_context(|| format!("writing transmissibility outputs into {}", dir.display()))?;
    Ok(Some(TransmissibilityOutcome {
        points,
        kind: spec.kind,
        summary,
    }))
}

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
) -> Result<(), Failure> {
    let sc = IsolatorScenario::load(scenario)?;
    if sc.transmissibility.is_none() {
        return Err(Failure {
            code: 2,
            error: anyhow::anyhow!(
                "{}: transmissibility: the scenario has no [transmissibility] section",
                scenario.display()
            ),
        });
    }
    let dir = out_dir_for("transmissibility", scenario, out);
    let t = transmissibility_part(cli, &sc, &dir)?.context("no transmissibility requested")?;
    let doc = TransmissibilityOnly {
        command: "transmissibility",
        scenario: scenario.display().to_string(),
        title: &sc.title,
        mvis_version: env!("CARGO_PKG_VERSION"),
        transmissibility: &t.summary,
        warnings: &sc.warnings,
    };
    write_json(&dir.join("summary.json"), &doc)?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).context("serialising summary")?
        );
    } else if !cli.quiet {
        print_transmissibility(&t.summary);
        println!(
            "wrote {} (transmissibility.csv, summary.json, Bode plots)",
            dir.display()
        );
    }
    Ok(())
}

fn print_transmissibility(s: &mvis_report::transmissibility_report::TransmissibilitySummary) {
    println!(
        "\n{} transmissibility ({}), diagonal pairs",
        s.kind,
        s.methods.join(", ")
    );
    println!(
        "{:>18} {:>7} {:>10} {:>11} {:>11} {:>18} {:>12}",
        "method", "pair", "peak [dB]", "at [Hz]", "corner [Hz]", "|T| at f [dB]", "slope dB/dec"
    );
    for p in s.pairs.iter().filter(|p| p.input == p.output) {
        let att = p
            .attenuation_db
            .iter()
            .map(|a| {
                format!(
                    "{:.1}@{}",
                    a.magnitude_db.unwrap_or(f64::NAN),
                    a.frequency_hz
                )
            })
            .collect::<Vec<_>>()
            .join(" ");
        println!(
            "{:>18} {:>7} {:>10.2} {:>11.2} {:>11} {:>18} {:>12}",
            p.method,
            format!("{}>{}", p.input, p.output),
            p.peak_db,
            p.peak_frequency_hz,
            p.corner_frequency_hz
                .map(|c| format!("{c:.2}"))
                .unwrap_or_else(|| "-".into()),
            att,
            p.high_frequency_slope_db_per_decade
                .map(|c| format!("{c:.1}"))
                .unwrap_or_else(|| "-".into()),
        );
    }
    if s.unsettled_points > 0 {
        println!(
            "warning: {} stepped-sine points did not settle (raise max_windows)",
            s.unsettled_points
        );
    }
}

#[derive(Serialize)]
struct RunSummary<'a> {
    command: &'static str,
    scenario: String,
    title: &'a str,
    mvis_version: &'static str,
    modes: Vec<mvis_report::modes_report::ModeJson>,
    strut_modes: Vec<mvis_report::modes_report::ModeJson>,
    stiffness_matrix_about_com: Vec<Vec<f64>>,
    dt: mvis_report::modes_report::DtJson,
    #[serde(skip_serializing_if = "Option::is_none")]
    cmg_run: Option<mvis_report::run_report::CmgRunJson>,
    #[serde(skip_serializing_if = "Option::is_none")]
    transmissibility: Option<&'a mvis_report::transmissibility_report::TransmissibilitySummary>,
    warnings: &'a [String],
}

pub fn run(
    cli: &Cli,
    scenario: Option<&Path>,
    out: Option<&Path>,
    json: bool,
) -> Result<(), Failure> {
    let path: PathBuf = scenario
        .map(Path::to_path_buf)
        .unwrap_or_else(|| crate::default_scenario(DEFAULT_RUN_SCENARIO));
    let mut sc = IsolatorScenario::load(&path)?;
    crate::apply_seed(cli, &mut sc.disturbance);
    for w in &sc.warnings {
        if !cli.quiet {
            eprintln!("warning: {}: {w}", path.display());
        }
    }
    let dir = out_dir_for("run", &path, out);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    // 1. Modes and dt.
    let modes =
        mvis_analysis::analyse_modes(&sc.isolator, sc.dt_s).map_err(|e| bad_input(&path, e))?;
    let modes_summary = mvis_report::modes_report::modes_summary(&sc, &modes);
    // 2. CMG (or sine) time-domain run.
    let cmg = if matches!(sc.disturbance, Disturbance::None) {
        None
    } else {
        let mut dt = sc.dt_s.unwrap_or(modes.dt.recommended_dt_s);
        if sc.dt_s.is_none() {
            // Resolve the disturbance's top line with ≥ 40 steps per period.
            let top = match &sc.disturbance {
                Disturbance::Cmg(spec) => spec
                    .build()
                    .map(|m| {
                        m.lines_at(spec.spin.max_rad_s())
                            .iter()
                            .map(|l| l.frequency_hz)
                            .fold(0.0, f64::max)
                    })
                    .unwrap_or(0.0),
                Disturbance::Sine { frequency_hz, .. } => *frequency_hz,
                Disturbance::None => 0.0,
            };
            if top > 0.0 {
                dt = dt.min(1.0 / (40.0 * top));
            }
        }
        let model =
            mvis_sim::SimModel::new(sc.isolator.clone(), dt).map_err(|e| bad_input(&path, e))?;
        let steps = (sc.duration_s / dt).round() as u64;
        let bar = progress(cli, steps, "CMG time-domain run");
        let every = (steps / 200).max(1);
        let mut k = 0u64;
        let r = mvis_analysis::cmg_run::cmg_analysis(
            &model,
            &sc.disturbance,
            steps,
            sc.settle_s,
            &sc.rms_bands_hz,
            |_, _| {
                k += 1;
                if k.is_multiple_of(every) {
                    bar.inc(every);
                }
                std::ops::ControlFlow::Continue(())
            },
        )
        .map_err(|e| Failure {
            code: 1,
            error: anyhow::Error::new(e).context("CMG run"),
        })?;
        bar.finish_and_clear();
        mvis_report::run_report::write_cmg(&dir, &r, &sc.title)
            .context("writing CMG run outputs")?;
        Some(r)
    };
    // 3. Transmissibility.
    let t = transmissibility_part(cli, &sc, &dir)?;
    let summary = RunSummary {
        command: "run",
        scenario: path.display().to_string(),
        title: &sc.title,
        mvis_version: env!("CARGO_PKG_VERSION"),
        modes: modes_summary.modes.clone(),
        strut_modes: modes_summary.strut_modes.clone(),
        stiffness_matrix_about_com: modes_summary.stiffness_matrix_about_com.clone(),
        dt: modes_summary.dt.clone(),
        cmg_run: cmg.as_ref().map(mvis_report::run_report::cmg_json),
        transmissibility: t.as_ref().map(|t| &t.summary),
        warnings: &sc.warnings,
    };
    write_json(&dir.join("summary.json"), &summary)?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).context("serialising summary")?
        );
    } else if !cli.quiet {
        println!("{}", sc.title);
        println!("\nrigid-body modes");
        println!("{:>3} {:>10} {:>8}", "#", "f_n [Hz]", "zeta");
        for (i, m) in summary.modes.iter().enumerate() {
            println!(
                "{:>3} {:>10.3} {:>8.4}",
                i + 1,
                m.frequency_hz,
                m.damping_ratio
            );
        }
        if let Some(c) = &summary.cmg_run {
            println!(
                "\nCMG run: {} steps at dt = {:.2e} s; regime: {} (peak orifice Re {:.3}, c − 1 = {:.2e})",
                c.steps,
                c.dt_s,
                c.regime,
                c.peak_orifice_reynolds,
                c.peak_resistance_factor_minus_one
            );
            println!(
                "{:>10} {:>14} {:>18} {:>12} {:>12} {:>10} {:>12} {:>12} {:>10}",
                "f [Hz]",
                "kind",
                "source",
                "F rigid [N]",
                "F isol [N]",
                "F [dB]",
                "M rigid",
                "M isol",
                "M [dB]"
            );
            for l in &c.lines {
                let fmt =
                    |v: Option<f64>| v.map(|x| format!("{x:.1}")).unwrap_or_else(|| "-".into());
                println!(
                    "{:>10.2} {:>14} {:>18} {:>12.3e} {:>12.3e} {:>10} {:>12.3e} {:>12.3e} {:>10}",
                    l.frequency_hz,
                    l.kind,
                    l.source,
                    l.rigid_force_n,
                    l.transmitted_force_n,
                    fmt(l.force_attenuation_db),
                    l.rigid_moment_n_m,
                    l.transmitted_moment_n_m,
                    fmt(l.moment_attenuation_db)
                );
            }
            for b in &c.bands {
                println!(
                    "band {:>6.1}–{:<7.1} Hz: force RMS {:.3e} N, moment RMS {:.3e} N·m, acceleration RMS {:.3e} m/s²",
                    b.band_hz[0],
                    b.band_hz[1],
                    b.force_rms_n,
                    b.moment_rms_n_m,
                    b.acceleration_rms_m_s2
                );
            }
        }
        if let Some(t) = &t {
            print_transmissibility(&t.summary);
        }
        println!("\nwrote {}", dir.display());
    }
    Ok(())
}

pub fn compare(
    cli: &Cli,
    golden: &Path,
    new: &Path,
    tol_db: f64,
    tol_deg: f64,
) -> Result<(), Failure> {
    if !(tol_db > 0.0 && tol_deg > 0.0) {
        return Err(Failure {
            code: 2,
            error: anyhow::anyhow!("--tolerance-db and --tolerance-deg must be positive"),
        });
    }
    let c = mvis_report::compare::compare(golden, new, tol_db, tol_deg).map_err(|e| Failure {
        code: 2,
        error: e.into(),
    })?;
    let fail = c.failures > 0 || !c.missing.is_empty() || c.compared == 0;
    if !cli.quiet || fail {
        println!(
            "compared {} rows of {} against {} (tolerance {} dB, {}°)",
            c.compared,
            new.display(),
            golden.display(),
            tol_db,
            tol_deg
        );
        println!(
            "{:<34} {:>12} {:>11} {:>11} {:>10} {:>10}",
            "pair", "f [Hz]", "golden dB", "new dB", "Δ dB", "Δ deg"
        );
        for d in c.deviations.iter().take(10) {
            let flag = if d.delta_db.abs() > tol_db || d.delta_deg.abs() > tol_deg {
                "  FAIL"
            } else {
                ""
            };
            println!(
                "{:<34} {:>12.4} {:>11.3} {:>11.3} {:>10.4} {:>10.3}{flag}",
                d.pair, d.frequency_hz, d.golden_db, d.new_db, d.delta_db, d.delta_deg
            );
        }
        for m in c.missing.iter().take(10) {
            println!("missing in new: {m}");
        }
        if c.extra > 0 {
            println!("{} rows in new are not in golden (ignored)", c.extra);
        }
        println!(
            "{}: {} of {} rows beyond tolerance",
            if fail { "FAILED" } else { "ok" },
            c.failures,
            c.compared
        );
    }
    if fail {
        return Err(Failure {
            code: 1,
            error: anyhow::anyhow!(
                "transmissibility regression: {} rows beyond tolerance, {} missing",
                c.failures,
                c.missing.len()
            ),
        });
    }
    Ok(())
}
