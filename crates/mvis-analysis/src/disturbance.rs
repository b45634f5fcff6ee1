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
            model.lines_at(w)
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

/// Evaluates a disturbance over `duration_s` at `dt_s` and analyses its spectrum.
pub fn evaluate_disturbance(d: &Disturbance, duration_s: f64, dt_s: f64) -> DisturbanceRun {
    let n = (duration_s / dt_s).round().max(1.0) as usize;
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
        Disturbance::Cmg(model) => {
            let mut stepper = CmgStepper::new(model, 0.0, dt_s);
            let s = (0..n).map(|_| stepper.next_sample()).collect();
            (s, expected_lines(d))
        }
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
