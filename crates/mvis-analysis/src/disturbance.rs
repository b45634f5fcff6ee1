//! `mvis disturbance`: the disturbance alone over the scenario's duration.

use mvis_cmg::{CmgError, CmgModel, CmgStepper, DisturbanceSample, Line};
use mvis_model::Disturbance;
use nalgebra::Vector3;

use crate::spectrum::{amplitude_spectrum, peak_near};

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
    /// Expected lines at the initial spin rate, with the measured amplitude of the rotating
    /// (or axial) vector.
    pub lines: Vec<(Line, f64)>,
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
pub fn expected_lines(d: &Disturbance) -> Result<Vec<Line>, CmgError> {
    Ok(match d {
        Disturbance::None => Vec::new(),
        Disturbance::Cmg(spec) => {
            let (_, w, _) = spec.spin.at(0.0);
            spec.build()?.lines_at(w)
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
    })
}

/// Evaluates a disturbance over `duration_s` at `dt_s` and analyses its spectrum.
pub fn evaluate_disturbance(
    d: &Disturbance,
    duration_s: f64,
    dt_s: f64,
) -> Result<DisturbanceRun, CmgError> {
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
            (s, expected_lines(d)?)
        }
        Disturbance::Cmg(spec) => {
            let model: CmgModel = spec.build()?;
            let mut stepper = CmgStepper::new(&model, 0.0, dt_s);
            let s = (0..n).map(|_| stepper.next_sample()).collect();
            (s, expected_lines(d)?)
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
    let mut freqs = Vec::new();
    let spectra: [Vec<f64>; 6] = std::array::from_fn(|i| {
        let (f, a) = amplitude_spectrum(&chans[i], dt_s);
        freqs = f;
        a
    });
    // Measured amplitude of each line, from channels that separate the line kinds: the
    // axial force F·a, and the in-plane force and torque (F − (F·a)·a). A rotating in-plane
    // vector of amplitude A puts A on two orthogonal axes, so A = √(Σ A_k²/2); a fixed-
    // direction line (axial, or a sine wrench) has A = √(Σ A_k²).
    let axial: Vec<f64> = samples
        .iter()
        .map(|s| s.force_n.dot(&s.spin_axis))
        .collect();
    let planar = |f: fn(&DisturbanceSample) -> Vector3<f64>, k: usize| -> Vec<f64> {
        samples
            .iter()
            .map(|s| {
                let v = f(s);
                (v - s.spin_axis * v.dot(&s.spin_axis))[k]
            })
            .collect()
    };
    let spec = |x: &[f64]| amplitude_spectrum(x, dt_s).1;
    let radial_force: [Vec<f64>; 3] = std::array::from_fn(|k| spec(&planar(|s| s.force_n, k)));
    let radial_torque: [Vec<f64>; 3] = std::array::from_fn(|k| spec(&planar(|s| s.torque_n_m, k)));
    let axial = spec(&axial);
    let measured = |line: &Line| {
        let at = |a: &[f64]| {
            peak_near(&freqs, a, line.frequency_hz, 2)
                .map(|p| p.1)
                .unwrap_or(0.0)
        };
        let sum_sq = |chans: &[Vec<f64>]| chans.iter().map(|c| at(c).powi(2)).sum::<f64>();
        match (line.kind, line.source) {
            (_, "sine_force") => (0..3).map(|k| at(&spectra[k]).powi(2)).sum::<f64>().sqrt(),
            (_, "sine_torque") => (3..6).map(|k| at(&spectra[k]).powi(2)).sum::<f64>().sqrt(),
            (mvis_cmg::HarmonicKind::AxialForce, _) => at(&axial),
            (mvis_cmg::HarmonicKind::RadialForce, _) => (sum_sq(&radial_force) / 2.0).sqrt(),
            (mvis_cmg::HarmonicKind::RadialTorque, _) => (sum_sq(&radial_torque) / 2.0).sqrt(),
        }
    };
    let lines = lines
        .into_iter()
        .map(|l| {
            let m = measured(&l);
            (l, m)
        })
        .collect();
    Ok(DisturbanceRun {
        dt_s,
        samples,
        frequencies_hz: freqs,
        spectra,
        lines,
    })
}
