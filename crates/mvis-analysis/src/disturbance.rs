//! `mvis disturbance`: the disturbance alone over the scenario's duration.

use mvis_cmg::{CmgStepper, DisturbanceSample, Line};
use mvis_model::Disturbance;
use nalgebra::Vector3;

use crate::spectrum::amplitude_spectrum;

/// An evaluated disturbance.
#[derive(Clone, Debug)]
pub struct DisturbanceRun {
    /// Sample step \[s\].
    pub dt_s: f64,
    /// Samples at k·dt.
    pub samples: Vec<DisturbanceSample>,
    /// Spectrum frequencies \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// Amplitude spectra of fx, fy, fz \[N\] and mx, my, mz [N·m] (payload axes).
    pub spectra: [Vec<f64>; 6],
    /// Expected lines (constant speed), with the measured vector amplitude (least squares
    /// over the whole record).
    pub lines: Vec<(Line, f64)>,
    /// Why there is no line table (a run-up), if there is none.
    pub line_table_note: Option<String>,
    /// The top line's frequency at the top speed \[Hz\] (the spectrum plot's range).
    pub top_line_hz: f64,
    /// Waterfalls of the force and the torque, for a speed ramp (empty at constant speed).
    pub waterfalls: Vec<crate::waterfall::Waterfall>,
    /// Why a speed ramp has no waterfall (the record too short for a segment), if so.
    pub waterfall_note: Option<String>,
    /// With a flexible wheel: how the samples were obtained (the rotor's disturbance through
    /// its bearings on a rigid housing).
    pub housing_note: Option<String>,
    /// With a flexible wheel: whether its start-up transient had decayed by t = 0 (false for
    /// undamped or very lightly damped bearings).
    pub bearings_settled: Option<bool>,
}

fn top_line_hz(d: &Disturbance) -> f64 {
    crate::run_plan::lines_at_top_speed(d)
        .iter()
        .map(|l| l.frequency_hz)
        .fold(0.0, f64::max)
}

/// A sine disturbance as a sample (force and torque at t).
pub fn sine_sample(
    force_n: &Vector3<f64>,
    torque_n_m: &Vector3<f64>,
    frequency_hz: f64,
    t_s: f64,
) -> DisturbanceSample {
    let s = (std::f64::consts::TAU * frequency_hz * t_s).sin();
    DisturbanceSample {
        force_n: force_n * s,
        torque_n_m: torque_n_m * s,
        ..Default::default()
    }
}

/// The lines a disturbance should show: a CMG's at its initial spin rate, a sine wrench's
/// force and torque lines.
pub fn expected_lines(d: &Disturbance) -> Vec<Line> {
    match d {
        Disturbance::None => Vec::new(),
        Disturbance::Cmg(model) => {
            let (_, w, _) = model.spec.spin.at(0.0);
            // A wheel at rest has no lines (their frequency and amplitude are zero).
            model
                .lines_at(w)
                .into_iter()
                .filter(|l| l.frequency_hz > 0.0)
                .collect()
        }
        Disturbance::Sine {
            force_n,
            torque_n_m,
            frequency_hz,
            ..
        } => {
            let line = |kind, amplitude, source| Line {
                frequency_hz: *frequency_hz,
                kind,
                amplitude,
                harmonic: 1.0,
                source,
                // F·sin ωt: the phase of sin against cos.
                phase_rad: -std::f64::consts::FRAC_PI_2,
            };
            let mut lines = Vec::new();
            if force_n.norm() > 0.0 {
                lines.push(line(
                    mvis_cmg::HarmonicKind::RadialForce,
                    force_n.norm(),
                    "sine_force",
                ));
            }
            if torque_n_m.norm() > 0.0 {
                lines.push(line(
                    mvis_cmg::HarmonicKind::RadialTorque,
                    torque_n_m.norm(),
                    "sine_torque",
                ));
            }
            lines
        }
    }
}

/// Steps per period of a flexible wheel's fastest bearing mode in [`through_bearings`].
pub const BEARING_STEPS_PER_PERIOD: f64 = 200.0;

/// A CMG's samples at the housing through a flexible wheel's bearings (the rotor on a rigid
/// housing, [`mvis_sim::BlockedRotor`]): the wrench on the rotor drives it, and each sample's
/// force and torque (about the rotor centre) become the bearings' wrench on the housing. The
/// rotor is integrated at a substep that gives [`BEARING_STEPS_PER_PERIOD`] steps per period
/// of its fastest mode on a rigid housing at the top speed (radial, axial or forward whirl);
/// the CMG is evaluated at every substep. The rotor starts [`BEARING_SETTLE_DECAYS`] decay
/// times of its slowest bearing mode before t = 0 (a wheel at speed has been spinning: its
/// start-up transient leaked into the least-squares lines by up to 150 % on the small ones),
/// at most [`MAX_BEARING_PREROLL_S`].
pub fn through_bearings(
    model: &mvis_cmg::CmgModel,
    wheel: &mvis_hexapod::MountedWheel,
    n: usize,
    dt_s: f64,
) -> BearingSamples {
    let w = &wheel.wheel;
    let substeps = bearing_substeps(model, wheel, dt_s);
    let dt_sub = dt_s / substeps as f64;
    // The slowest decay of the bearing modes at the starting speed.
    let slowest_decay_s = w
        .modes_on_rigid_housing(wheel.spin_rate_rad_s)
        .ok()
        .and_then(|modes| {
            modes
                .iter()
                .map(|m| {
                    // An undamped bearing (ζ = 0, or its rounding below it) never settles.
                    if m.damping_ratio > 0.0 {
                        1.0 / (m.damping_ratio * std::f64::consts::TAU * m.frequency_hz)
                    } else {
                        f64::INFINITY
                    }
                })
                .reduce(f64::max)
        })
        .unwrap_or(f64::INFINITY);
    // Undamped bearings never settle: no pre-roll then (the note says so).
    let preroll_s = if slowest_decay_s.is_finite() {
        (BEARING_SETTLE_DECAYS * slowest_decay_s).min(MAX_BEARING_PREROLL_S)
    } else {
        0.0
    };
    let preroll_steps = (preroll_s / dt_sub).ceil() as usize;
    let mut rotor = mvis_sim::BlockedRotor::new(wheel);
    let mut stepper = CmgStepper::new(model, -(preroll_steps as f64) * dt_sub, dt_sub);
    let mut current = stepper.next_sample();
    let mut wrench = (Vector3::zeros(), Vector3::zeros());
    // One substep: the rotor under the sample at its start, then the next sample.
    let mut advance = |current: &mut DisturbanceSample,
                       wrench: &mut (Vector3<f64>, Vector3<f64>)| {
        *wrench = rotor.step(
            &current.force_n,
            &current.torque_n_m,
            &current.momentum_n_m_s,
            dt_sub,
        );
        *current = stepper.next_sample();
    };
    for _ in 0..preroll_steps {
        advance(&mut current, &mut wrench);
    }
    let mut samples = Vec::with_capacity(n);
    for _ in 0..n {
        samples.push(DisturbanceSample {
            force_n: wrench.0,
            torque_n_m: wrench.1,
            ..current
        });
        for _ in 0..substeps {
            advance(&mut current, &mut wrench);
        }
    }
    BearingSamples {
        samples,
        substeps,
        preroll_s: preroll_steps as f64 * dt_sub,
        settled: slowest_decay_s * BEARING_SETTLE_DECAYS <= MAX_BEARING_PREROLL_S,
    }
}

/// Rotor substeps per sample of `dt_s` in [`through_bearings`]: [`BEARING_STEPS_PER_PERIOD`]
/// per period of the fastest bearing mode at the CMG's top speed.
pub fn bearing_substeps(
    model: &mvis_cmg::CmgModel,
    wheel: &mvis_hexapod::MountedWheel,
    dt_s: f64,
) -> usize {
    let top_rad_s = model.spec.spin.top_speed_rpm() * std::f64::consts::TAU / 60.0;
    let fastest_rad_s = wheel.wheel.fastest_mode_rad_s(top_rad_s);
    let needed = std::f64::consts::TAU / (BEARING_STEPS_PER_PERIOD * fastest_rad_s);
    (dt_s / needed).ceil().max(1.0) as usize
}

/// The most rotor substeps `mvis disturbance` takes (about 30 s on one core).
pub const MAX_BEARING_SUBSTEPS: f64 = 5e7;

/// What `mvis disturbance` refuses before it evaluates anything, as bad input located at the
/// key: a line at or above the Nyquist frequency of `simulation.dt_s` (it would alias, and
/// its least-squares amplitude is undefined), broadband noise reaching it, and a flexible wheel whose bearings need more
/// than [`MAX_BEARING_SUBSTEPS`] rotor substeps.
pub fn check_disturbance(
    sc: &mvis_model::DisturbanceScenario,
) -> Result<(), mvis_model::ModelError> {
    let locate = |key: &str, reason: String| {
        mvis_model::ModelError::invalid(&sc.path, key, reason).located(&sc.path, &sc.source_text)
    };
    let nyquist_hz = 0.5 / sc.dt_s;
    let top_line_hz = top_line_hz(&sc.disturbance);
    if top_line_hz >= nyquist_hz {
        return Err(locate(
            "simulation.dt_s",
            format!(
                "{} s samples at {:.1} Hz: the disturbance's top line at {top_line_hz:.1} Hz is at or above the Nyquist frequency {nyquist_hz:.1} Hz (it would alias); use dt_s ≤ {:.3e} s",
                sc.dt_s,
                1.0 / sc.dt_s,
                1.0 / (10.0 * top_line_hz)
            ),
        ));
    }
    // Broadband noise above Nyquist folds into the band below it, as `mvis run` refuses
    // (the spectrum of a 10–6000 Hz band at 10 kHz read √2 too high over 4–5 kHz).
    if let Disturbance::Cmg(m) = &sc.disturbance
        && let Some(b) = &m.spec.broadband
        && b.band_hz.1 >= nyquist_hz
    {
        return Err(locate(
            "disturbance.broadband.band_hz",
            format!(
                "reaches {} Hz, at or above the Nyquist frequency {nyquist_hz:.1} Hz of simulation.dt_s = {} s: the noise above it would alias into the spectrum; lower the band's upper edge or give dt_s ≤ {:.3e} s",
                b.band_hz.1,
                sc.dt_s,
                0.5 / b.band_hz.1 * 0.8
            ),
        ));
    }
    if let (Disturbance::Cmg(m), Some(w)) = (&sc.disturbance, &sc.wheel) {
        let substeps = bearing_substeps(m, w, sc.dt_s) as f64;
        let samples = (sc.duration_s / sc.dt_s).round();
        if substeps * samples > MAX_BEARING_SUBSTEPS {
            let wh = &w.wheel;
            let top_rad_s = m.spec.spin.top_speed_rpm() * std::f64::consts::TAU / 60.0;
            let radial = (wh.radial_stiffness_n_per_m / wh.rotor_mass_kg).sqrt();
            let axial = wh
                .axial_stiffness_n_per_m
                .map_or(0.0, |k| (k / wh.rotor_mass_kg).sqrt());
            let fastest = wh.fastest_mode_rad_s(top_rad_s);
            let key = if fastest == radial {
                "disturbance.wheel.radial_stiffness_n_per_m"
            } else if fastest == axial {
                "disturbance.wheel.axial_stiffness_n_per_m"
            } else {
                "disturbance.wheel.rocking_stiffness_n_m_per_rad"
            };
            return Err(locate(
                key,
                format!(
                    "the fastest bearing mode, {:.4e} Hz at the top speed, needs {substeps:.0} rotor substeps per sample: {:.3e} over {} s, more than the {MAX_BEARING_SUBSTEPS:e} mvis disturbance takes; soften the bearing, or shorten simulation.duration_s",
                    fastest / std::f64::consts::TAU,
                    substeps * samples,
                    sc.duration_s
                ),
            ));
        }
    }
    Ok(())
}

/// Decay times of the slowest bearing mode the blocked rotor runs before t = 0.
pub const BEARING_SETTLE_DECAYS: f64 = 10.0;

/// The longest pre-roll \[s\] (undamped or nearly undamped bearings never settle).
pub const MAX_BEARING_PREROLL_S: f64 = 20.0;

/// [`through_bearings`]' result.
#[derive(Clone, Debug)]
pub struct BearingSamples {
    /// The housing's samples at k·dt.
    pub samples: Vec<DisturbanceSample>,
    /// Rotor substeps per sample.
    pub substeps: usize,
    /// How long the rotor ran before t = 0 \[s\].
    pub preroll_s: f64,
    /// Whether that was [`BEARING_SETTLE_DECAYS`] decay times (false: the start-up transient
    /// is still in the record).
    pub settled: bool,
}

/// Evaluates a disturbance over `duration_s` at `dt_s` and analyses its spectrum; with a
/// flexible `wheel`, at the housing, through its bearings ([`through_bearings`]).
pub fn evaluate_disturbance(
    d: &Disturbance,
    wheel: Option<&mvis_hexapod::MountedWheel>,
    duration_s: f64,
    dt_s: f64,
) -> DisturbanceRun {
    let n = (duration_s / dt_s).round().max(1.0) as usize;
    let mut housing_note = None;
    let mut bearings_settled = None;
    let (samples, lines): (Vec<DisturbanceSample>, Vec<Line>) = match d {
        Disturbance::None => (vec![DisturbanceSample::default(); n], Vec::new()),
        Disturbance::Sine {
            force_n,
            torque_n_m,
            frequency_hz,
            ..
        } => {
            let s = (0..n)
                .map(|k| sine_sample(force_n, torque_n_m, *frequency_hz, k as f64 * dt_s))
                .collect();
            (s, expected_lines(d))
        }
        Disturbance::Cmg(model) => match wheel {
            None => {
                let mut stepper = CmgStepper::new(model, 0.0, dt_s);
                let s = (0..n).map(|_| stepper.next_sample()).collect();
                (s, expected_lines(d))
            }
            Some(w) => {
                let b = through_bearings(model, w, n, dt_s);
                bearings_settled = Some(b.settled);
                let settle = if b.settled {
                    format!(
                        "run for {:.3} s before t = 0 so that its start-up transient has decayed",
                        b.preroll_s
                    )
                } else {
                    format!(
                        "run for {:.3} s before t = 0, which does not settle its undamped or lightly damped bearings: their start-up transient is in the record",
                        b.preroll_s
                    )
                };
                housing_note = Some(format!(
                    "at the housing through the flexible wheel's bearings (the rotor on a rigid housing, {} substeps per sample, {settle}); a line's expected amplitude is the rotor's own, its measured one the housing's",
                    b.substeps
                ));
                (b.samples, expected_lines(d))
            }
        },
    };
    let channel = |f: fn(&DisturbanceSample) -> f64| samples.iter().map(f).collect::<Vec<f64>>();
    let chans = [
        channel(|s| s.force_n.x),
        channel(|s| s.force_n.y),
        channel(|s| s.force_n.z),
        channel(|s| s.torque_n_m.x),
        channel(|s| s.torque_n_m.y),
        channel(|s| s.torque_n_m.z),
    ];
    let mut spectrum_freqs = Vec::new();
    let spectra: [Vec<f64>; 6] = std::array::from_fn(|i| {
        let (f, a) = amplitude_spectrum(&chans[i], dt_s);
        spectrum_freqs = f;
        a
    });
    // Measured amplitude of each line, by least squares on the known frequencies over the
    // whole record ([`crate::lines`]), from channels that separate the line kinds: the axial
    // force F·a, the in-plane force and torque (their parts ⟂ a), and the raw wrench (a sine
    // wrench). Amplitudes are vector amplitudes (a rotating vector of magnitude A reads A).
    // A run-up has no fixed-frequency lines: its table is left empty (`line_table_note`).
    let ramp = matches!(d, Disturbance::Cmg(m) if matches!(m.spec.spin, mvis_cmg::SpinProfile::Ramp { .. }));
    let line_table_note = if ramp {
        Some("the spin speed varies (a run-up): lines move in frequency, so there is no fixed-frequency line table; the spectrum plot covers the top speed's lines".to_string())
    } else {
        None
    };
    let groups = crate::cmg_run::merge_lines(&lines);
    let freqs: Vec<f64> = groups.iter().map(|g| g[0].frequency_hz).collect();
    let lines = if ramp || freqs.is_empty() {
        Vec::new()
    } else {
        let t_end = (n.saturating_sub(1)) as f64 * dt_s;
        let mut fit = crate::lines::LineFit::new(&freqs, 13, 0.0, t_end);
        for (k, s) in samples.iter().enumerate() {
            let a = s.spin_axis;
            let pf = s.force_n - a * s.force_n.dot(&a);
            let pt = s.torque_n_m - a * s.torque_n_m.dot(&a);
            fit.push(
                k as f64 * dt_s,
                &[
                    s.force_n.dot(&a),
                    pf.x,
                    pf.y,
                    pf.z,
                    pt.x,
                    pt.y,
                    pt.z,
                    s.force_n.x,
                    s.force_n.y,
                    s.force_n.z,
                    s.torque_n_m.x,
                    s.torque_n_m.y,
                    s.torque_n_m.z,
                ],
            );
        }
        match fit.solve() {
            Ok(r) => lines
                .into_iter()
                .map(|l| {
                    let li = freqs
                        .iter()
                        .position(|f| (f - l.frequency_hz).abs() < 1e-9 * f.max(1.0))
                        .unwrap_or(0);
                    let amp = |chans: std::ops::Range<usize>| {
                        let c: Vec<num_complex::Complex64> =
                            chans.map(|ch| r.phasors[ch][li]).collect();
                        crate::lines::vector_amplitude(&c)
                    };
                    let m = match (l.kind, l.source) {
                        (_, "sine_force") => amp(7..10),
                        (_, "sine_torque") => amp(10..13),
                        (mvis_cmg::HarmonicKind::AxialForce, _) => r.phasors[0][li].norm(),
                        (mvis_cmg::HarmonicKind::RadialForce, _) => amp(1..4),
                        (mvis_cmg::HarmonicKind::RadialTorque, _) => amp(4..7),
                    };
                    (l, m)
                })
                .collect(),
            Err(_) => lines.into_iter().map(|l| (l, f64::NAN)).collect(),
        }
    };
    // A run-up's waterfalls; one that cannot be computed is said, not dropped.
    let (waterfalls, waterfall_note) =
        match crate::waterfall::disturbance_waterfalls(d, &samples, dt_s) {
            None => (Vec::new(), None),
            Some(Ok(w)) => (w, None),
            Some(Err(e)) => (Vec::new(), Some(e.to_string())),
        };
    DisturbanceRun {
        housing_note,
        bearings_settled,
        waterfalls,
        waterfall_note,
        dt_s,
        samples,
        frequencies_hz: spectrum_freqs,
        spectra,
        lines,
        line_table_note,
        top_line_hz: top_line_hz(d),
    }
}
