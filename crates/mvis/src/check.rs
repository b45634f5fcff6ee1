//! `mvis check` and `mvis init`.

use std::path::Path;

use anyhow::Context;
use mvis_model::{DamperScenario, Disturbance, IsolatorScenario, ScenarioKind};

use crate::{Cli, Failure, print_json};

/// Which loader `check` uses for a file: the explicit rule of `mvis_model::kind` (a file
/// that cannot be read goes to the isolator loader, which reports why).
fn kind_of_file(path: &Path) -> Result<ScenarioKind, Failure> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(mvis_model::kind_of(path, &text)?),
        Err(_) => Ok(ScenarioKind::Isolator),
    }
}

/// `mvis check`: validates and prints the resolved model (as JSON with `json`: `kind`
/// `isolator` with the `mvis modes` summary and `run_dt_s`, `damper` with the derived
/// quantities of every case, or `disturbance` with its lines).
pub fn check(cli: &Cli, path: &Path, json: bool) -> Result<(), Failure> {
    let kind = kind_of_file(path)?;
    if kind == ScenarioKind::Disturbance {
        let sc = mvis_model::DisturbanceScenario::load(path)?;
        // What `mvis disturbance` refuses, check refuses (it said "valid" to an aliasing band).
        mvis_analysis::disturbance::check_disturbance(&sc)?;
        let lines = mvis_analysis::run_plan::lines_at_top_speed(&sc.disturbance);
        if json {
            return print_json(&serde_json::json!({
                "command": "check", "kind": "disturbance", "scenario": path.display().to_string(),
                "title": sc.title, "duration_s": sc.duration_s, "dt_s": sc.dt_s,
                "lines": lines.iter().map(|l| serde_json::json!({"frequency_hz": l.frequency_hz, "amplitude": l.amplitude, "kind": l.kind.as_str(), "source": l.source})).collect::<Vec<_>>(),
            }));
        }
        if !cli.quiet {
            let f_max = lines.iter().map(|l| l.frequency_hz).fold(0.0, f64::max);
            outln!(
                "{}: valid disturbance scenario {:?} (for mvis disturbance): {} line(s) up to {:.1} Hz; {} s at dt = {:.3e} s",
                path.display(),
                sc.title,
                lines.len(),
                f_max,
                sc.duration_s,
                sc.dt_s
            );
        }
        return Ok(());
    }
    if kind == ScenarioKind::Damper {
        let sc = DamperScenario::load(path)?;
        if json {
            let cases: Vec<serde_json::Value> = sc
                .cases
                .iter()
                .map(|c| {
                    let d = c.params.derived();
                    serde_json::json!({
                        "name": c.name, "amplitude_m": c.amplitude_m, "frequency_hz": c.frequency_hz,
                        "kinematic_viscosity_cst": c.params.kinematic_viscosity_cst,
                        "temperature_c": c.oil.map(|o| o.temperature_c),
                        "oil_stiffness_n_per_m": d.oil_stiffness_n_per_m,
                        "low_frequency_damping_n_s_per_m": d.low_frequency_damping_n_s_per_m,
                        "fluid_natural_frequency_hz": d.fluid_natural_frequency_rad_s / std::f64::consts::TAU,
                        "root_case": d.root_case.to_string(),
                    })
                })
                .collect();
            return print_json(&serde_json::json!({
                "command": "check", "kind": "damper", "scenario": path.display().to_string(),
                "cases": cases, "warnings": sc.warnings,
            }));
        }
        if !cli.quiet {
            outln!(
                "{}: valid damper scenario, {} case(s)",
                path.display(),
                sc.cases.len()
            );
            for c in &sc.cases {
                let d = c.params.derived();
                let oil = c
                    .oil
                    .map_or(String::new(), |o| format!(" at {} °C", o.temperature_c));
                outln!(
                    "  {:<28} x0 = {:.3e} m, f = {} Hz; ν = {:.5} cSt{oil}, K0 = {:.4e} N/m, c0 = {:.4e} N·s/m, Ω_F/2π = {:.1} Hz, roots {}",
                    c.name,
                    c.amplitude_m,
                    c.frequency_hz,
                    c.params.kinematic_viscosity_cst,
                    d.oil_stiffness_n_per_m,
                    d.low_frequency_damping_n_s_per_m,
                    d.fluid_natural_frequency_rad_s / std::f64::consts::TAU,
                    d.root_case
                );
            }
            for w in &sc.warnings {
                outln!("warning: {w}");
            }
        }
        return Ok(());
    }
    let sc = IsolatorScenario::load(path)?;
    let plan =
        mvis_analysis::run_plan::plan_run(&sc).map_err(|e| Failure::from_analysis(path, e))?;
    let sweep_work = mvis_analysis::run_plan::transmissibility_work(&sc)
        .map_err(|e| Failure::from_analysis(path, e))?;
    let analysis = &plan.modes;
    let run_dt = plan.dt_s;
    // Without a disturbance `mvis run` simulates no time series: no step, rule or work.
    let runs = sc.has_time_series();
    let mut warnings = sc.warnings.clone();
    warnings.extend(plan.warnings.iter().map(|w| w.message.clone()));
    if let Err(mvis_pipeline::RunError::BadInput(e)) =
        mvis_pipeline::refuse_wheel_on_moving_gimbal(&sc, "mvis run's time-domain CMG run")
    {
        warnings.push(format!("mvis run would refuse this: {e:#}"));
    }
    if let Some(problem) = mvis_analysis::run_plan::recording_size_problem(&sc, &plan) {
        warnings.push(format!("mvis run would refuse to record this: {problem}"));
    }
    if json {
        let summary = mvis_report::modes_report::modes_summary(&sc, analysis);
        let mut v = serde_json::to_value(&summary).context("serialising the resolved model")?;
        if let Some(o) = v.as_object_mut() {
            o.insert("command".into(), "check".into());
            o.insert("kind".into(), "isolator".into());
            o.insert("run_dt_s".into(), runs.then_some(run_dt).into());
            o.insert(
                "expected_work".into(),
                serde_json::json!({
                    "cmg_run_steps": runs.then_some(plan.steps),
                    "time_domain_sweep_steps": sweep_work.map(|w| w.expected_steps),
                    "time_domain_sweep_worst_steps": sweep_work.map(|w| w.worst_steps),
                    "seconds_per_step_estimate": mvis_analysis::run_plan::SECONDS_PER_STEP,
                }),
            );
            o.insert(
                "run_dt_rule".into(),
                runs.then(|| plan.dt_rule.clone()).into(),
            );
            // What the text states of the recording (null without time series).
            o.insert(
                "record_rate_hz".into(),
                runs.then_some(plan.record_rate_hz).into(),
            );
            o.insert(
                "record_stride".into(),
                runs.then_some(plan.record_stride).into(),
            );
            o.insert(
                "warnings".into(),
                serde_json::to_value(&warnings).context("serialising")?,
            );
            o.insert(
                "predicted_max_line_error_db".into(),
                serde_json::to_value(plan.max_line_error_db()).context("serialising")?,
            );
        }
        return print_json(&v);
    }
    if cli.quiet {
        return Ok(());
    }
    let iso = &sc.isolator;
    outln!(
        "{}: valid isolator scenario \"{}\"",
        path.display(),
        sc.title
    );
    let p = &iso.payload;
    outln!(
        "payload: {:.3} kg, COM [{:.4}, {:.4}, {:.4}] m",
        p.mass_kg,
        p.com_m.x,
        p.com_m.y,
        p.com_m.z
    );
    outln!(
        "\n{:>3} {:>28} {:>28} {:>10} {:>24} {:>16}",
        "#",
        "base anchor [m]",
        "payload anchor [m]",
        "L0 [m]",
        "unit vector",
        "law"
    );
    let l0 = iso.hexapod.rest_lengths_m();
    for i in 0..6 {
        let (b, q) = (
            iso.hexapod.base_anchors_m[i],
            iso.hexapod.payload_anchors_m[i],
        );
        let s = (q - b) / l0[i];
        outln!(
            "{:>3} {:>28} {:>28} {:>10.5} {:>24} {:>16}",
            i,
            format!("[{:.4}, {:.4}, {:.4}]", b.x, b.y, b.z),
            format!("[{:.4}, {:.4}, {:.4}]", q.x, q.y, q.z),
            l0[i],
            format!("[{:+.3}, {:+.3}, {:+.3}]", s.x, s.y, s.z),
            iso.struts[i].law.name()
        );
    }
    // The oil's viscosity in use (at its temperature), once per distinct damper table.
    let mut described: Vec<(String, Vec<usize>)> = Vec::new();
    for (i, t) in sc.damper_tables.iter().enumerate() {
        if let Some(t) = t {
            let d = t.describe_viscosity();
            match described.iter_mut().find(|(s, _)| *s == d) {
                Some((_, idx)) => idx.push(i),
                None => described.push((d, vec![i])),
            }
        }
    }
    for (d, idx) in &described {
        let which = if idx.len() == 6 {
            "every strut".to_string()
        } else {
            format!(
                "strut{} {}",
                if idx.len() > 1 { "s" } else { "" },
                idx.iter()
                    .map(|i| i.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        outln!("damper oil ({which}): {d}");
    }
    for se in &sc.sensors {
        outln!(
            "sensor {}: on the {} at [{}, {}, {}] m ({} frame)",
            se.name,
            se.body.as_str(),
            se.point_m.x,
            se.point_m.y,
            se.point_m.z,
            se.body.as_str()
        );
    }
    // The modes are not √(k/m) of this matrix: a fluid or three-parameter strut's damper
    // branch (K0 in series with c0) stiffens it at frequency (a newcomer's hand check of
    // 6.50 Hz against the printed 7.06 Hz).
    outln!(
        "\nstatic stiffness about the COM [N/m | N/rad | N·m/m | N·m/rad] (the struts' k_a and the joints: every damper relaxes at zero frequency; the modes below add each damper's branch)"
    );
    let k = &analysis.stiffness_about_com;
    for r in 0..6 {
        let row: Vec<String> = (0..6).map(|c| format!("{:>11.4e}", k[(r, c)])).collect();
        outln!("  {}", row.join(" "));
    }
    outln!(
        "\nmodes (linearised{})",
        if iso.internal_momentum_n_m_s.norm() > 0.0 {
            ", with the rotor momentum"
        } else {
            ""
        }
    );
    for (i, m) in analysis.modes.rigid.iter().enumerate() {
        outln!(
            "  {:>2}: {:>9.3} Hz, ζ = {:.4}",
            i + 1,
            m.frequency_hz,
            m.damping_ratio
        );
    }
    if let Some(f) = analysis
        .modes
        .strut
        .iter()
        .map(|m| m.frequency_hz)
        .reduce(f64::min)
    {
        outln!(
            "  strut internal modes from {f:.1} Hz ({} in all)",
            analysis.modes.strut.len()
        );
    }
    outln!(
        "\ndt: recommended {:.3e} s (200 steps per period of {})",
        analysis.dt.recommended_dt_s,
        analysis.dt.limiting_pole()
    );
    if let Some(w) = &sc.isolator.wheel {
        outln!(
            "wheel: flexible rotor {} kg, J_t {} kg·m², at {:.0} rpm: its bearing coordinates are in the modes, the linear methods and the time domain",
            w.wheel.rotor_mass_kg,
            w.wheel.transverse_inertia_kg_m2,
            w.spin_rate_rad_s * 60.0 / std::f64::consts::TAU
        );
    }
    match plan.max_line_error_db() {
        _ if !runs => outln!(
            "    mvis run simulates no time series (no [disturbance]): {}",
            if sc.transmissibility.is_some() {
                "the modes and the transmissibility only"
            } else {
                "the modes only (no [transmissibility] either)"
            }
        ),
        Some(e) => outln!(
            "    mvis run uses {run_dt:.3e} s ({}); predicted integrator error on the lines ≤ {} dB",
            plan.dt_rule,
            crate::run::sig(Some(e))
        ),
        None => outln!(
            "    mvis run uses {run_dt:.3e} s ({}); no line table to predict the integrator error on (no lines, or a run-up whose lines move)",
            plan.dt_rule
        ),
    }
    if runs {
        outln!(
            "    it records at {:.1} Hz, every {} steps ({})",
            plan.record_rate_hz,
            plan.record_stride,
            plan.record_rule
        );
        outln!(
            "work: the CMG run is {}",
            mvis_analysis::run_plan::describe_work(plan.steps as f64, 1)
        );
    }
    if let Some(w) = sweep_work {
        outln!(
            "{}the time_domain sweep is {} (at most {:.2e} steps if no point settles before max_windows)",
            if runs { "      " } else { "work: " },
            mvis_analysis::run_plan::describe_work(w.expected_steps, rayon::current_num_threads()),
            w.worst_steps
        );
    }
    match &sc.disturbance {
        Disturbance::None => outln!("disturbance: none"),
        Disturbance::Sine {
            force_n,
            torque_n_m,
            frequency_hz,
            ..
        } => outln!(
            "disturbance: sine at {frequency_hz} Hz, |F| = {:.3e} N, |T| = {:.3e} N·m",
            force_n.norm(),
            torque_n_m.norm()
        ),
        Disturbance::Cmg(model) => {
            let spec = &model.spec;
            let (_, w, _) = spec.spin.at(0.0);
            outln!(
                "disturbance: CMG, {:.0} rpm at t = 0, h = {:.3} N·m·s",
                w * 60.0 / std::f64::consts::TAU,
                spec.spin_inertia_kg_m2 * w
            );
            let top = mvis_analysis::campbell::top_speed_rpm(spec);
            if matches!(spec.spin, mvis_cmg::SpinProfile::Ramp { .. }) {
                outln!(
                    "  its lines at the top speed {top:.0} rpm (a run-up: they sweep up to these):"
                );
            }
            for l in &plan.lines_at_top_speed {
                let unit = if l.kind == mvis_cmg::HarmonicKind::RadialTorque {
                    "N·m"
                } else {
                    "N"
                };
                outln!(
                    "  line {:>9.3} Hz {:>14} {:>18} {:.4e} {unit}",
                    l.frequency_hz,
                    l.kind.as_str(),
                    l.source,
                    l.amplitude
                );
            }
        }
    }
    if let Some(t) = &sc.transmissibility {
        outln!(
            "transmissibility: {} via {}, {} frequencies, {} input(s)",
            t.kind,
            t.methods
                .iter()
                .map(|m| m.as_str())
                .collect::<Vec<_>>()
                .join(" + "),
            t.frequencies_hz.len(),
            t.inputs.len()
        );
        if t.methods
            .contains(&mvis_model::transmissibility::Method::HarmonicBalance)
        {
            outln!(
                "  harmonic_balance: harmonics 1…{} (odd ones solved), Floquet stability per point",
                t.harmonics
            );
        }
        if t.excitation_amplitudes.len() > 1 {
            outln!(
                "  amplitude family: {} levels ({}), excitation = {}",
                t.excitation_amplitudes.len(),
                t.excitation_amplitudes
                    .iter()
                    .map(|a| a.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                t.excitation.name_for(t.kind)
            );
        }
    }
    for w in &warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(())
}
