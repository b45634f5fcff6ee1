//! The run policy of `mvis run` (and what `mvis check` states about it), in one place: the
//! step, the record and analysis rates, the expected lines, the RMS bands, the predicted
//! accuracy of every line, and the warnings, as data.
//!
//! **The step.** A scenario's `simulation.dt_s` is used as given. Otherwise the step starts
//! from the modal recommendation (200 steps per period of the fastest rigid-body-coupled
//! pole) made fine enough for ≥ 40 steps per period of the top disturbance line, and is then
//! halved until the integrator's predicted error ([`mvis_sim::accuracy`]) on every reported
//! line is at most [`LINE_ERROR_TARGET_DB`] (half the project's 0.1 dB rule). It is finally
//! snapped so that the record interval is a whole number of steps. The predicted error of
//! every line at the chosen step is reported, and a warning is given if any exceeds 0.1 dB.

use mvis_cmg::{HarmonicKind, Line};
use mvis_hexapod::LinearModel;
use mvis_model::{Disturbance, IsolatorScenario, ModelError};
use nalgebra::Vector3;
use num_complex::Complex64;

use crate::{AnalysisError, ModesAnalysis, analyse_modes};

/// The predicted-error target of the automatic step \[dB\].
pub const LINE_ERROR_TARGET_DB: f64 = 0.05;
/// The project's accuracy rule \[dB\]: a reported line beyond it is warned about.
pub const LINE_ERROR_RULE_DB: f64 = 0.1;
/// The most steps one run may take (the same cap for a given and a chosen dt).
pub const MAX_STEPS: f64 = 1e10;
/// The analysed record is sampled at most this often \[Hz\].
pub const MAX_ANALYSIS_RATE_HZ: f64 = 20_000.0;
/// The record rate when `[recording] rate_hz` is not given \[Hz\] (raised for fast lines).
pub const DEFAULT_RECORD_RATE_HZ: f64 = 1000.0;
/// Recorded channels are sampled at least this many times the top line they carry, so that
/// no line aliases (decimation keeps every n-th step, with no filter).
pub const RECORD_LINE_FACTOR: f64 = 2.5;

/// A doubtful but accepted condition, as data (printed by the front end, kept in
/// `summary.json`).
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    /// What it is about: `dt`, `accuracy`, `settle`, `bands`, `lines`, `regime`, `stroke`,
    /// `recording`, `scenario`.
    pub topic: &'static str,
    /// The message.
    pub message: String,
}

/// The payload's predicted largest motion relative to its base: the quasi-static
/// deflection under the CMG's momentum torque (twice, for the start-up overshoot) plus the
/// sum of the lines' amplitudes, from the linear model.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionEstimate {
    /// Largest rotation \[rad\].
    pub rotation_rad: f64,
    /// Largest displacement of a payload anchor \[m\].
    pub displacement_m: f64,
    /// Largest strut tension \[N\]: the quasi-static one (from the strut Jacobian, without the
    /// start-up overshoot) plus the lines'.
    pub tension_n: f64,
    /// The struts' mean rest length \[m\].
    pub strut_length_m: f64,
}

impl MotionEstimate {
    /// The 3D scene's magnification: the largest "nice" factor (1, 2 or 5 × 10^k) that shows
    /// the largest rotation at most 0.1 rad and the largest displacement at most a tenth of
    /// the strut length (1 without motion).
    pub fn magnification(&self) -> f64 {
        let mut e = f64::INFINITY;
        if self.rotation_rad > 0.0 {
            e = e.min(0.1 / self.rotation_rad);
        }
        if self.displacement_m > 0.0 {
            e = e.min(0.1 * self.strut_length_m / self.displacement_m);
        }
        if !(e.is_finite() && e > 0.0) {
            return 1.0;
        }
        let e = e.clamp(1e-3, 1e7);
        let p = 10f64.powf(e.log10().floor());
        let m = e / p;
        let nice = if m >= 5.0 {
            5.0
        } else if m >= 2.0 {
            2.0
        } else {
            1.0
        };
        nice * p
    }
}

/// Estimates the payload's largest motion and strut tension relative to the base.
pub fn motion_estimate(
    lin: &LinearModel,
    iso: &mvis_hexapod::Isolator,
    d: &Disturbance,
    lines: &[Line],
) -> MotionEstimate {
    let l0 = iso.hexapod.rest_lengths_m();
    let strut_length_m = l0.iter().sum::<f64>() / 6.0;
    let c = iso.payload.com_m;
    let r_max = iso
        .hexapod
        .payload_anchors_m
        .iter()
        .map(|p| (p - c).norm())
        .fold(0.0, f64::max);
    let mut rot = 0.0;
    let mut disp = 0.0;
    let mut tension = 0.0;
    // Quasi-static: the momentum torque −ḣ (gimbal output torque, J_s·Ω̇ of a ramp).
    if let Disturbance::Cmg(model) = d {
        let spec = &model.spec;
        let h = spec.spin_inertia_kg_m2 * spec.spin.max_rad_s();
        let gimbal = match &spec.gimbal_rate {
            mvis_cmg::GimbalRate::Constant(r) => r.abs(),
            mvis_cmg::GimbalRate::Profile(p) => p.iter().map(|(_, r)| r.abs()).fold(0.0, f64::max),
        };
        let spin_acc = match spec.spin {
            mvis_cmg::SpinProfile::Ramp {
                from_rpm,
                to_rpm,
                duration_s,
                ..
            } => ((to_rpm - from_rpm) * std::f64::consts::TAU / 60.0 / duration_s).abs(),
            _ => 0.0,
        };
        let torque = h * gimbal + spec.spin_inertia_kg_m2 * spin_acc;
        let k = iso.static_stiffness_about_com();
        if torque > 0.0
            && let Some(ki) = k.try_inverse()
        {
            // The worst direction of a torque of this size.
            let block = |r0: usize| nalgebra::Matrix3::from_fn(|r, cc| ki[(r0 + r, 3 + cc)]);
            let th = block(3).norm() * torque;
            let x = block(0).norm() * torque + th * r_max;
            rot += 2.0 * th;
            disp += 2.0 * x;
            // Strut tensions k_i·(J·K⁻¹·w)_i of a torque in the worst direction for each
            // strut (the steady value: the colour scale saturates only in the start-up
            // overshoot).
            let jk = iso.hexapod.jacobian_at_rest(&c) * ki;
            tension += (0..6)
                .map(|i| {
                    let row = nalgebra::RowVector3::new(jk[(i, 3)], jk[(i, 4)], jk[(i, 5)]);
                    iso.struts[i].parallel_stiffness_n_per_m * row.norm() * torque
                })
                .fold(0.0, f64::max);
        }
    }
    // The lines, from the linear state response to each line's wrench.
    let point = point_of(d);
    for group in crate::cmg_run::merge_lines(lines) {
        let mut u = [Complex64::new(0.0, 0.0); 6];
        for l in &group {
            for (a, b) in u.iter_mut().zip(line_phasor(d, l)) {
                *a += b;
            }
        }
        let w = std::f64::consts::TAU * group[0].frequency_hz;
        let Some(x) = lin.wrench_state_response(w, &point) else {
            continue;
        };
        let q: Vec<Complex64> = (0..x.nrows())
            .map(|r| (0..6).map(|cc| x[(r, cc)] * u[cc]).sum())
            .collect();
        let th = (q[3].norm_sqr() + q[4].norm_sqr() + q[5].norm_sqr()).sqrt();
        let xx = (q[0].norm_sqr() + q[1].norm_sqr() + q[2].norm_sqr()).sqrt();
        rot += th;
        disp += xx + th * r_max;
        let f: f64 = (0..6)
            .map(|i| {
                (0..x.nrows())
                    .map(|k| q[k] * lin.c_tension[(i, k)])
                    .sum::<Complex64>()
                    .norm()
            })
            .fold(0.0, f64::max);
        tension += f;
    }
    MotionEstimate {
        rotation_rad: rot,
        displacement_m: disp,
        tension_n: tension,
        strut_length_m,
    }
}

/// The predicted integrator error of one line at the run's step.
#[derive(Clone, Debug, PartialEq)]
pub struct LineAccuracy {
    /// \[Hz\].
    pub frequency_hz: f64,
    /// Transmitted force error \[dB\] (force lines).
    pub force_error_db: Option<f64>,
    /// Transmitted moment error \[dB\].
    pub moment_error_db: Option<f64>,
}

impl LineAccuracy {
    /// The larger magnitude of the two \[dB\].
    pub fn worst_db(&self) -> f64 {
        self.force_error_db
            .map(f64::abs)
            .unwrap_or(0.0)
            .max(self.moment_error_db.map(f64::abs).unwrap_or(0.0))
    }
}

/// Everything `mvis run` decides before stepping.
#[derive(Clone, Debug)]
pub struct RunPlan {
    /// Modes, stiffness and the dt check.
    pub modes: ModesAnalysis,
    /// The step \[s\].
    pub dt_s: f64,
    /// Why this step (in words).
    pub dt_rule: String,
    /// Steps to run.
    pub steps: u64,
    /// Record rate of the recordings \[Hz\]: `1 / (record_stride · dt_s)`, at least
    /// [`RECORD_LINE_FACTOR`] × the top line.
    pub record_rate_hz: f64,
    /// Why this record rate (in words).
    pub record_rule: String,
    /// Steps between recorded frames.
    pub record_stride: u64,
    /// Sample step of the analysed record \[s\] (a multiple of dt).
    pub sample_dt_s: f64,
    /// The disturbance's expected lines at its top speed, by frequency.
    pub lines_at_top_speed: Vec<Line>,
    /// The lines the run's line table measures (empty for a run-up).
    pub line_table_lines: Vec<Line>,
    /// RMS bands [[low, high), …] \[Hz\].
    pub bands_hz: Vec<[f64; 2]>,
    /// The predicted integrator error of each line at `dt_s`.
    pub line_accuracy: Vec<LineAccuracy>,
    /// The colour scale of strut tensions in the 3D scenes: the predicted largest steady
    /// |tension| (quasi-static and lines; the start-up overshoot saturates it) \[N\].
    pub tension_scale_n: f64,
    /// The predicted largest motion of the payload relative to its base (for the 3D scene's
    /// magnification).
    pub motion: MotionEstimate,
    /// The disturbance seed in effect.
    pub seed: Option<u64>,
    /// The oscillating rigid-body modes (Re λ, Im λ), whose start-up transient the line fit
    /// removes.
    pub transient_modes: Vec<(f64, f64)>,
    /// Warnings.
    pub warnings: Vec<Warning>,
}

impl RunPlan {
    /// The largest predicted line error \[dB\].
    pub fn max_line_error_db(&self) -> Option<f64> {
        self.line_accuracy
            .iter()
            .map(LineAccuracy::worst_db)
            .reduce(f64::max)
    }
}

/// The lines of a disturbance at its top speed (a CMG's at the highest speed of its
/// profile, a sine wrench's force and torque lines), by frequency.
pub fn lines_at_top_speed(d: &Disturbance) -> Vec<Line> {
    match d {
        Disturbance::Cmg(model) => model.lines_at(model.spec.spin.max_rad_s()),
        _ => crate::disturbance::expected_lines(d),
    }
}

/// The complex wrench amplitude [F; T] (payload axes, at the line's point) of a line, for
/// the accuracy prediction: a radial vector rotates in the rotor plane, an axial one acts
/// along the spin axis; a sine wrench is F·sin ωt.
pub(crate) fn line_phasor(d: &Disturbance, line: &Line) -> [Complex64; 6] {
    let mut u = [Complex64::new(0.0, 0.0); 6];
    let mut put = |off: usize, v: [Complex64; 3]| {
        for k in 0..3 {
            u[off + k] += v[k];
        }
    };
    match d {
        Disturbance::Cmg(model) => {
            let (a, e1, e2) = model.frame(model.spec.gimbal_initial_angle_rad);
            let p = Complex64::from_polar(line.amplitude, line.phase_rad);
            let rot = |p: Complex64| -> [Complex64; 3] {
                std::array::from_fn(|k| p * Complex64::new(e1[k], -e2[k]))
            };
            match line.kind {
                HarmonicKind::RadialForce => put(0, rot(p)),
                HarmonicKind::AxialForce => put(0, std::array::from_fn(|k| p * a[k])),
                HarmonicKind::RadialTorque => put(3, rot(p)),
            }
        }
        Disturbance::Sine {
            force_n,
            torque_n_m,
            ..
        } => {
            let sine = |v: &Vector3<f64>| -> [Complex64; 3] {
                std::array::from_fn(|k| Complex64::new(0.0, -v[k]))
            };
            if line.source == "sine_force" {
                put(0, sine(force_n));
            } else {
                put(3, sine(torque_n_m));
            }
        }
        Disturbance::None => {}
    }
    u
}

fn point_of(d: &Disturbance) -> Vector3<f64> {
    match d {
        Disturbance::Cmg(model) => model.spec.rotor_center_m,
        Disturbance::Sine { point_m, .. } => *point_m,
        Disturbance::None => Vector3::zeros(),
    }
}

/// The predicted error of every line group (lines at one frequency together) at `dt`.
pub fn predict_line_accuracy(
    lin: &LinearModel,
    d: &Disturbance,
    lines: &[Line],
    dt_s: f64,
) -> Vec<LineAccuracy> {
    let point = point_of(d);
    // A CMG's wrench acts on its rotor (a flexible wheel's, or the payload at its centre).
    let scheme = match d {
        Disturbance::Cmg(_) => {
            mvis_sim::accuracy::DiscreteScheme::for_rotor_wrench(lin, dt_s, &point)
        }
        _ => mvis_sim::accuracy::DiscreteScheme::for_wrench(lin, dt_s, &point),
    };
    let Some(scheme) = scheme else {
        return Vec::new();
    };
    crate::cmg_run::merge_lines(lines)
        .iter()
        .map(|group| {
            let mut u = [Complex64::new(0.0, 0.0); 6];
            for l in group {
                for (a, b) in u.iter_mut().zip(line_phasor(d, l)) {
                    *a += b;
                }
            }
            let w = std::f64::consts::TAU * group[0].frequency_hz;
            let (f, m) = mvis_sim::accuracy::line_error_db(lin, &scheme, w, &u);
            let has_force = group.iter().any(|l| l.kind != HarmonicKind::RadialTorque);
            LineAccuracy {
                frequency_hz: group[0].frequency_hz,
                force_error_db: if has_force { f } else { None },
                moment_error_db: m,
            }
        })
        .collect()
}

/// Default RMS bands: the decades 1–10, 10–100 and 100–1000 Hz, an edge moved down by 10 %
/// where an expected line lies within 2 % of it (so that no line sits on an edge).
pub fn default_bands(lines: &[Line]) -> Vec<[f64; 2]> {
    let nudge = |e: f64| {
        if lines.iter().any(|l| (l.frequency_hz - e).abs() <= 0.02 * e) {
            0.9 * e
        } else {
            e
        }
    };
    let edges: Vec<f64> = [1.0, 10.0, 100.0, 1000.0]
        .iter()
        .map(|e| nudge(*e))
        .collect();
    edges.windows(2).map(|w| [w[0], w[1]]).collect()
}

fn invalid(sc: &IsolatorScenario, field: &str, reason: String) -> AnalysisError {
    AnalysisError::Scenario(
        ModelError::Invalid {
            path: sc.path.clone(),
            field: field.into(),
            reason,
            location: None,
        }
        .located(&sc.path, &sc.source_text),
    )
}

/// The modes of a scenario at its `simulation.dt_s`; a dt that cannot resolve them is bad
/// input located at that key.
pub fn analyse_scenario_modes(sc: &IsolatorScenario) -> Result<ModesAnalysis, AnalysisError> {
    analyse_isolator_modes(sc, &sc.isolator)
}

/// A flexible wheel's modes at the CMG's top speed \[rpm\] (its forward whirl rises with
/// speed, so a run-up's step must resolve them there too); `None` without a wheel or when the
/// speed never changes.
pub fn wheel_modes_at_top_speed(
    sc: &IsolatorScenario,
) -> Result<Option<(f64, ModesAnalysis)>, AnalysisError> {
    let (Some(wheel), Disturbance::Cmg(m)) = (&sc.isolator.wheel, &sc.disturbance) else {
        return Ok(None);
    };
    let rpm = crate::campbell::top_speed_rpm(&m.spec);
    let at_start = wheel.spin_rate_rad_s.abs() * 60.0 / std::f64::consts::TAU;
    if (rpm - at_start).abs() <= 1e-9 * rpm.max(1.0) {
        return Ok(None);
    }
    let iso =
        crate::campbell::isolator_at_speed(&sc.isolator, crate::campbell::Rotor::Flexible, rpm);
    analyse_isolator_modes(sc, &iso).map(|a| Some((rpm, a)))
}

fn analyse_isolator_modes(
    sc: &IsolatorScenario,
    isolator: &mvis_hexapod::Isolator,
) -> Result<ModesAnalysis, AnalysisError> {
    analyse_modes(isolator, sc.dt_s).map_err(|e| match e {
        AnalysisError::DtTooLarge {
            dt_s,
            frequency_hz,
            steps,
            min,
            suggested,
        } => invalid(
            sc,
            "simulation.dt_s",
            crate::modes::dt_too_large_reason(dt_s, frequency_hz, steps, min, suggested),
        ),
        other => other,
    })
}

/// The fewest samples after the settle time that a disturbance run analyses.
pub const MIN_ANALYSED_SAMPLES: f64 = 16.0;

/// Seconds of one core per simulated step, for the expected-work notes (measured: a dashpot
/// hexapod with recording 5 µs, a fluid hexapod's stepped sine 2–3 µs, on this project's
/// two-core CI machine). An estimate for messages, never a limit.
pub const SECONDS_PER_STEP: f64 = 3e-6;

/// Work above this many seconds is announced before it starts.
pub const ANNOUNCE_WORK_S: f64 = 60.0;

/// "1.2e9 steps (≈ 1.0 h on 2 threads)", "1.0e5 steps (< 1 s on 1 thread)".
pub fn describe_work(steps: f64, threads: usize) -> String {
    let secs = steps * SECONDS_PER_STEP / threads.max(1) as f64;
    let time = if secs < 1.0 {
        "< 1 s".to_string()
    } else if secs < 120.0 {
        format!("≈ {secs:.0} s")
    } else if secs < 7200.0 {
        format!("≈ {:.0} min", secs / 60.0)
    } else {
        format!("≈ {:.1} h", secs / 3600.0)
    };
    format!(
        "{steps:.2e} steps ({time} on {} thread{})",
        threads.max(1),
        if threads > 1 { "s" } else { "" }
    )
}

/// The work of the scenario's time-domain transmissibility sweep, `None` without one.
/// A sweep whose bound exceeds [`MAX_STEPS`] is bad input, located at the frequencies.
pub fn transmissibility_work(
    sc: &IsolatorScenario,
) -> Result<Option<crate::transmissibility::SteppedSineWork>, AnalysisError> {
    let Some(req) = &sc.transmissibility else {
        return Ok(None);
    };
    if !req
        .methods
        .contains(&crate::transmissibility::Method::TimeDomain)
    {
        return Ok(None);
    }
    let spec = crate::transmissibility::spec_from_request(&sc.isolator, req);
    let mut work = crate::transmissibility::stepped_sine_work(&sc.isolator, &spec)
        .map_err(|e| invalid(sc, "transmissibility", e.to_string()))?;
    let families = req.excitation_amplitudes.len().max(1) as f64;
    work.expected_steps *= families;
    work.worst_steps *= families;
    if !(work.worst_steps <= MAX_STEPS) {
        let field = if req.frequencies_given {
            "transmissibility.frequencies_hz"
        } else {
            "transmissibility.start_hz"
        };
        return Err(invalid(
            sc,
            field,
            format!(
                "the time_domain sweep may take {:.3e} steps (a stepped sine costs ∝ 1/f: {:.3e} steps at {} Hz), more than the {MAX_STEPS:.0e} a run may take; start the time_domain sweep higher (the linear methods cost nothing at low frequency) or lower transmissibility.max_windows",
                work.worst_steps, work.costliest_steps, work.costliest_hz
            ),
        ));
    }
    Ok(Some(work))
}

/// The most time-series samples `run.mcap` and `run.rrd` may hold (about 1 kB per sample:
/// 5 GB).
pub const MAX_RECORDED_SAMPLES: f64 = 5e6;

/// Why `mvis run` would refuse to record this plan (more than [`MAX_RECORDED_SAMPLES`] time
/// series samples), if it would; `None` when the recordings fit or hold no time series
/// (`[recording] channels` without poses, scene, struts, twist, disturbance, base_wrench).
pub fn recording_size_problem(sc: &IsolatorScenario, plan: &RunPlan) -> Option<String> {
    let time_series = sc.recording.channels.as_ref().is_none_or(|c| {
        c.iter()
            .any(|c: &mvis_model::isolator_scenario::RecordingChannel| c.is_time_series())
    });
    let samples = plan.steps as f64 / plan.record_stride.max(1) as f64;
    (time_series && samples > MAX_RECORDED_SAMPLES).then(|| {
        format!(
            "recording: {samples:.3e} samples at {:.4e} Hz ({}) over simulation.duration_s = {} s is more than the {MAX_RECORDED_SAMPLES:.0e} samples a recording may hold (about 1 kB each); shorten the run, remove the line, record only transmissibility and spectra, or run with --no-mcap --no-rerun",
            plan.record_rate_hz, plan.record_rule, sc.duration_s
        )
    })
}

/// Plans the run of a scenario: dt, steps, the record rate (`[recording] rate_hz`, default
/// [`DEFAULT_RECORD_RATE_HZ`], raised to [`RECORD_LINE_FACTOR`] × the top line), lines,
/// bands and warnings.
pub fn plan_run(sc: &IsolatorScenario) -> Result<RunPlan, AnalysisError> {
    let modes = analyse_scenario_modes(sc)?;
    // The step resolves a flexible wheel's modes at the top speed too.
    let top_speed = wheel_modes_at_top_speed(sc)?;
    let (limit, limit_where) = match &top_speed {
        Some((rpm, t)) if t.dt.recommended_dt_s < modes.dt.recommended_dt_s => {
            (&t.dt, format!(" at the top speed {rpm:.0} rpm"))
        }
        _ => (&modes.dt, String::new()),
    };
    let mut warnings = Vec::new();
    let d = &sc.disturbance;
    let top = lines_at_top_speed(d);
    let ramp = matches!(d, Disturbance::Cmg(m) if matches!(m.spec.spin, mvis_cmg::SpinProfile::Ramp { .. }));
    let line_table_lines = if ramp { Vec::new() } else { top.clone() };
    let f_lines = top.iter().map(|l| l.frequency_hz).fold(0.0, f64::max);
    // Broadband noise has content up to its band's upper edge: the record rate and the step
    // must follow it like a line (a 10–5000 Hz band recorded at 1.6 kHz aliased silently).
    let f_broadband = match d {
        Disturbance::Cmg(m) => m.spec.broadband.as_ref().map_or(0.0, |b| {
            if b.force_psd_n2_per_hz > 0.0 || b.torque_psd_n2m2_per_hz > 0.0 {
                b.band_hz.1
            } else {
                0.0
            }
        }),
        _ => 0.0,
    };
    let (f_top, top_what) = if f_broadband > f_lines {
        (f_broadband, "the broadband band's upper edge")
    } else {
        (f_lines, "the top line")
    };
    let lin = &modes.linear;
    // The record rate: never below 2.5× the top line (the recorders keep every n-th step).
    let requested_rate = sc.recording.rate_hz;
    let mut record_rate_hz = requested_rate.unwrap_or(DEFAULT_RECORD_RATE_HZ);
    let needed_rate = RECORD_LINE_FACTOR * f_top;
    let mut record_rule = match requested_rate {
        Some(r) => format!("recording.rate_hz = {r} Hz"),
        None => format!("default {DEFAULT_RECORD_RATE_HZ} Hz"),
    };
    if needed_rate > record_rate_hz {
        let raised = (needed_rate / 100.0).ceil() * 100.0;
        record_rule = format!(
            "{RECORD_LINE_FACTOR} × {top_what} ({f_top:.1} Hz), rounded up to 100 Hz (recording every n-th step without a filter, a slower rate would alias it)"
        );
        if let Some(r) = requested_rate {
            warnings.push(Warning {
                topic: "recording",
                message: format!(
                    "recording.rate_hz = {r} Hz is below {RECORD_LINE_FACTOR} × {top_what} ({f_top:.1} Hz): it would alias; recording at {raised} Hz"
                ),
            });
        }
        record_rate_hz = raised;
    }
    // The step.
    // The step, why, and the period its rule counts steps per (none for a given or halved
    // step).
    let (mut dt, mut rule, rule_period_s) = match sc.dt_s {
        Some(dt) => (dt, "simulation.dt_s".to_string(), None),
        None => {
            let mut dt = limit.recommended_dt_s;
            let mut rule = format!(
                "200 steps per period of {}{limit_where}",
                limit.limiting_pole()
            );
            let mut period_s = Some(200.0 * dt);
            if f_top > 0.0 && 1.0 / (40.0 * f_top) < dt {
                dt = 1.0 / (40.0 * f_top);
                rule = format!("40 steps per period of {top_what} ({f_top:.1} Hz)");
                period_s = Some(1.0 / f_top);
            }
            if !line_table_lines.is_empty() {
                for _ in 0..6 {
                    let acc = predict_line_accuracy(lin, d, &line_table_lines, dt);
                    let worst = acc.iter().map(LineAccuracy::worst_db).fold(0.0, f64::max);
                    if worst <= LINE_ERROR_TARGET_DB {
                        break;
                    }
                    dt *= 0.5;
                    rule = format!(
                        "halved until every line's predicted integrator error ≤ {LINE_ERROR_TARGET_DB} dB"
                    );
                    period_s = None;
                }
            }
            (dt, rule, period_s)
        }
    };
    // An explicit dt must sample every line: one above Nyquist would alias into the history
    // and be "measured" at a frequency where the disturbance has none.
    if sc.dt_s.is_some() {
        let nyquist_hz = 0.5 / dt;
        if let Some(l) = top
            .iter()
            .filter(|l| l.frequency_hz >= nyquist_hz)
            .max_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz))
        {
            return Err(invalid(
                sc,
                "simulation.dt_s",
                format!(
                    "{dt:.3e} s samples at {:.1} Hz (Nyquist {nyquist_hz:.1} Hz), below the disturbance's {:.1} Hz line (harmonic {} {} at top speed): it would alias into the history; use dt_s ≤ {:.3e} s (40 steps per period) or leave dt_s out",
                    1.0 / dt,
                    l.frequency_hz,
                    l.harmonic,
                    l.kind.as_str(),
                    1.0 / (40.0 * l.frequency_hz)
                ),
            ));
        }
    }
    // Broadband noise above Nyquist folds into the band below it (a [1, 1e9] Hz band made the
    // 90–1000 Hz RMS 349 N instead of 0.8 N).
    if let Disturbance::Cmg(model) = d
        && let Some(b) = &model.spec.broadband
        && b.band_hz.1 >= 0.5 / dt
    {
        return Err(invalid(
            sc,
            "disturbance.broadband.band_hz",
            format!(
                "reaches {} Hz, above the Nyquist frequency {:.1} Hz of dt = {dt:.3e} s: the noise above it would alias into the analysed bands; lower the band's upper edge or give a smaller simulation.dt_s",
                b.band_hz.1,
                0.5 / dt
            ),
        ));
    }
    // Snap so that the record interval is a whole number of steps.
    let interval = 1.0 / record_rate_hz;
    if sc.dt_s.is_none() && interval > dt {
        let snapped = interval / (interval / dt).ceil();
        if snapped < dt * (1.0 - 1e-9) {
            // Say what the step gives now: "40 steps per period" read as the count.
            let per_period = rule_period_s
                .map(|p| format!(": now {:.2}", p / snapped))
                .unwrap_or_default();
            rule = format!("{rule}, made a whole number of steps per record interval{per_period}");
        }
        dt = snapped;
    }
    let steps_f = (sc.duration_s / dt).round();
    if !(steps_f <= MAX_STEPS) {
        let field = if sc.dt_s.is_some() {
            "simulation.dt_s"
        } else if f_broadband > f_lines && f_top > 0.0 && dt <= 1.0 / (40.0 * f_top) {
            // The automatic step followed the broadband band's upper edge.
            "disturbance.broadband.band_hz"
        } else {
            "simulation.duration_s"
        };
        return Err(invalid(
            sc,
            field,
            format!(
                "{:.3e} s over duration_s = {} s is {steps_f:.3e} steps, more than the {MAX_STEPS:.0e} a run may take ({rule})",
                dt, sc.duration_s
            ),
        ));
    }
    let steps = steps_f as u64;
    // The largest whole stride that keeps the rate (a rate faster than 1/dt records every step).
    let record_stride = ((1.0 / (record_rate_hz * dt) + 1e-9).floor() as u64).max(1);
    // The step was snapped so that the interval is whole steps: the rate is then the one
    // asked for, up to the round-off of 1/(stride·dt) (1700.0000000000002 for 1700).
    let stride_rate_hz = 1.0 / (record_stride as f64 * dt);
    let kept = (stride_rate_hz - record_rate_hz).abs() <= 1e-9 * record_rate_hz;
    // An explicit step that no whole stride fits records faster than asked, at the stride's
    // rate: said (it was only in mvis check's text and the summary's numbers). A rate above
    // the step rate is warned about below.
    if let Some(r) = requested_rate
        && !kept
        && stride_rate_hz > record_rate_hz
    {
        let asked = if (r - record_rate_hz).abs() <= 1e-9 * r {
            format!("recording.rate_hz = {r} Hz")
        } else {
            format!("the record rate {record_rate_hz} Hz (raised from recording.rate_hz = {r} Hz)")
        };
        warnings.push(Warning {
            topic: "recording",
            message: format!(
                "{asked} is not a whole number of steps of simulation.dt_s = {dt:.3e} s: one step in {record_stride} is recorded ({stride_rate_hz:.1} Hz); give a rate_hz of 1/(n·dt_s), or leave dt_s out"
            ),
        });
    }
    let record_rate_hz = if kept { record_rate_hz } else { stride_rate_hz };
    if let Some(r) = requested_rate
        && r > record_rate_hz * (1.0 + 1e-9)
        && record_stride == 1
    {
        warnings.push(Warning {
            topic: "recording",
            message: format!(
                "recording.rate_hz = {r} Hz is above the step rate: every step is recorded ({record_rate_hz:.1} Hz at dt = {dt:.3e} s); give a smaller simulation.dt_s for a faster record"
            ),
        });
    }
    if needed_rate > 0.0 && record_rate_hz < needed_rate * (1.0 - 1e-9) {
        warnings.push(Warning {
            topic: "recording",
            message: format!(
                "recording every step (dt = {dt:.3e} s, {record_rate_hz:.1} Hz) is below {RECORD_LINE_FACTOR} × {top_what} ({f_top:.1} Hz): recorded content above {:.1} Hz alias; use a smaller simulation.dt_s",
                0.5 * record_rate_hz
            ),
        });
    }
    // The analysed record: ≤ 20 kHz, ≥ 4 samples per period of the top line.
    let target =
        (1.0 / MAX_ANALYSIS_RATE_HZ)
            .max(dt)
            .min(if f_top > 0.0 { 0.25 / f_top } else { 1.0 });
    let stride = ((target / dt).floor() as u64).max(1);
    let sample_dt_s = stride as f64 * dt;
    let nyquist = 0.5 / sample_dt_s;
    // A disturbance run needs a record to analyse: a spectrum of a few samples is empty.
    if !matches!(sc.disturbance, Disturbance::None) {
        let analysed = ((sc.duration_s - sc.settle_s) / sample_dt_s).floor();
        if !(analysed >= MIN_ANALYSED_SAMPLES) {
            return Err(invalid(
                sc,
                "simulation.duration_s",
                format!(
                    "{} s with settle_s = {} s leaves {analysed:.0} analysed samples (every {sample_dt_s:.3e} s): the spectra and the line table need at least {MIN_ANALYSED_SAMPLES}; lengthen the run",
                    sc.duration_s, sc.settle_s
                ),
            ));
        }
    }
    // Bands.
    let bands_hz = match &sc.rms_bands_hz {
        Some(b) => b.clone(),
        None => default_bands(&top)
            .into_iter()
            .filter(|b| b[0] < nyquist)
            .map(|b| [b[0], b[1].min(nyquist)])
            .collect(),
    };
    for b in &bands_hz {
        if b[1] > nyquist * (1.0 + 1e-12) {
            return Err(invalid(
                sc,
                "simulation.rms_bands_hz",
                format!(
                    "band [{}, {}] Hz reaches above the analysed Nyquist frequency {nyquist:.1} Hz (dt = {dt:.3e} s): lower its upper edge or give a smaller simulation.dt_s",
                    b[0], b[1]
                ),
            ));
        }
        for l in &line_table_lines {
            for e in b {
                if (l.frequency_hz - e).abs() <= 0.005 * e && *e > 0.0 {
                    warnings.push(Warning {
                        topic: "bands",
                        message: format!(
                            "the {:.2} Hz line lies on the edge {e} Hz of an RMS band; bands are half-open [low, high), so it is counted once, in the band above it",
                            l.frequency_hz
                        ),
                    });
                }
            }
        }
    }
    // Lines above the Nyquist frequency of the step itself would alias into the run.
    for l in &top {
        if l.frequency_hz >= 0.5 / dt {
            return Err(invalid(
                sc,
                if sc.dt_s.is_some() {
                    "simulation.dt_s"
                } else {
                    "disturbance"
                },
                format!(
                    "the {} line at {:.1} Hz is above the Nyquist frequency {:.1} Hz of dt = {dt:.3e} s and would alias into the run",
                    l.kind.as_str(),
                    l.frequency_hz,
                    0.5 / dt
                ),
            ));
        }
    }
    // Accuracy at the chosen step.
    let line_accuracy = predict_line_accuracy(lin, d, &line_table_lines, dt);
    for a in &line_accuracy {
        if a.worst_db() > LINE_ERROR_RULE_DB {
            warnings.push(Warning {
                topic: "accuracy",
                message: format!(
                    "at dt = {dt:.3e} s the integrator's predicted error on the {:.2} Hz line is {:.2} dB (the rule is {LINE_ERROR_RULE_DB} dB); use a smaller simulation.dt_s (or leave it out: mvis chooses one)",
                    a.frequency_hz,
                    a.worst_db()
                ),
            });
        }
    }
    // dt near the explicit step's limit (at the top speed for a flexible wheel's run-up).
    let check = match &top_speed {
        Some((_, t)) if !limit_where.is_empty() => t.linear.dt_check_with(&t.modes, dt),
        _ => lin.dt_check_with(&modes.modes, dt),
    };
    if check.steps_per_period < 100.0 {
        warnings.push(Warning {
            topic: "dt",
            message: format!(
                "{} = {dt:.3e} s gives only {:.0} steps per period of {} (stable above π steps per period, but below 100 the mode's frequency and damping carry integrator error); {:.3e} s is recommended",
                if sc.dt_s.is_some() { "simulation.dt_s" } else { "dt" },
                check.steps_per_period,
                check.limiting_pole(),
                check.recommended_dt_s
            ),
        });
    }
    // The start-up transient.
    if !matches!(d, Disturbance::None) {
        let slowest = modes
            .modes
            .rigid
            .iter()
            .filter(|m| m.frequency_hz > 0.0)
            .max_by(|a, b| a.decay_time_s().total_cmp(&b.decay_time_s()));
        if let Some(m) = slowest {
            let tau = m.decay_time_s();
            if !tau.is_finite() {
                // An undamped mode never settles: say so, not "use settle_s ≥ inf s".
                warnings.push(Warning {
                    topic: "settle",
                    message: format!(
                        "the {:.2} Hz mode is undamped (ζ = {:.1e}): its start-up transient never decays, so the analysed record holds it at full amplitude whatever simulation.settle_s is; add damping to the struts",
                        m.frequency_hz, m.damping_ratio
                    ),
                });
            } else if sc.settle_s < 4.0 * tau
                && m.frequency_hz * (sc.duration_s - sc.settle_s) < 1.0
                && 4.0 * tau > 100.0 * sc.duration_s
            {
                // A mode slower than the whole record that no settle time can wait out (a free
                // spacecraft's nutation about its rotor's momentum, which the isolator barely
                // damps): say what it does to the results, not "settle for days".
                // To 12 digits: 0.2, not 0.19999999999999998.
                let record_s = ((sc.duration_s - sc.settle_s) * 1e12).round() / 1e12;
                warnings.push(Warning {
                    topic: "settle",
                    message: format!(
                        "the {:.3} Hz mode (ζ = {:.4}, decay time {tau:.3e} s) is slower than the analysed record ({record_s} s) and far too slow to settle: its start-up transient stays in the record as a slow drift, which the line fit (mean and trend) and the spectra's detrending remove to first order; the lowest band (below about {:.2} Hz) holds what remains",
                        m.frequency_hz,
                        m.damping_ratio,
                        2.0 / record_s
                    ),
                });
            } else if sc.settle_s < 4.0 * tau {
                warnings.push(Warning {
                    topic: "settle",
                    message: format!(
                        "simulation.settle_s = {} s is shorter than four decay times (4 × {tau:.3} s) of the least-damped mode ({:.2} Hz, ζ = {:.4}): the start-up transient may dominate the low-frequency results; use settle_s ≥ {:.2} s{}",
                        sc.settle_s,
                        m.frequency_hz,
                        m.damping_ratio,
                        4.0 * tau,
                        if 4.0 * tau >= sc.duration_s {
                            format!(
                                " and a longer duration_s (now {} s; at least the settle time plus the analysed record)",
                                sc.duration_s
                            )
                        } else {
                            String::new()
                        }
                    ),
                });
            }
        }
    }
    if ramp {
        warnings.push(Warning {
            topic: "lines",
            message: "the rotor speed ramps: there is no fixed-frequency line table (the lines move); the spectra and bands cover the whole analysed record".into(),
        });
    }
    let motion = motion_estimate(lin, &sc.isolator, d, &top);
    // A magnification given in the file that shows the predicted rotation beyond the scene's
    // cap (0.25 rad) draws capped frames: say so before the run.
    if let Some(e) = sc.recording.exaggeration {
        let shown = e * motion.rotation_rad;
        if shown > 0.25 {
            warnings.push(Warning {
                topic: "recording",
                message: format!(
                    "recording.exaggeration = {e} shows the predicted {:.3e} rad rotation as {shown:.2} rad, above the 3D scene's 0.25 rad cap: those scene frames are drawn capped (leave exaggeration out for the automatic ×{})",
                    motion.rotation_rad,
                    motion.magnification()
                ),
            });
        }
    }
    let transient_modes = modes
        .modes
        .rigid
        .iter()
        .filter(|m| m.eigenvalue.im > 0.0)
        .map(|m| (m.eigenvalue.re, m.eigenvalue.im))
        .collect();
    Ok(RunPlan {
        modes,
        dt_s: dt,
        dt_rule: rule,
        steps,
        record_rate_hz,
        record_rule,
        record_stride,
        sample_dt_s,
        lines_at_top_speed: top,
        line_table_lines,
        bands_hz,
        line_accuracy,
        tension_scale_n: motion.tension_n.max(1e-9),
        motion,
        seed: match d {
            Disturbance::Cmg(m) => Some(m.spec.seed),
            _ => None,
        },
        transient_modes,
        warnings,
    })
}
