//! The coupled run: the disturbance drives the time-domain isolator every step, as the
//! payload's applied wrench (at the rotor centre) and its internal angular momentum.

use mvis_cmg::{CmgModel, CmgStepper, DisturbanceSample};
use mvis_model::Disturbance;
use mvis_sim::{Inputs, SimError, SimModel, SimState, StepOutput, step};

use crate::disturbance::sine_sample;

/// Runs `steps` steps from the current state, calling `each(step_output, disturbance)` after
/// every step. Returns the number of steps run.
pub fn run_coupled(
    model: &SimModel,
    state: &mut SimState,
    disturbance: &Disturbance,
    steps: u64,
    mut each: impl FnMut(&StepOutput, &DisturbanceSample) -> std::ops::ControlFlow<()>,
) -> Result<u64, SimError> {
    let dt = model.dt_s;
    let t0 = state.output.t_s;
    let cmg: Option<CmgModel> = match disturbance {
        Disturbance::Cmg(spec) => Some(spec.build().map_err(|e| SimError::InvalidInput {
            t_s: t0,
            reason: e.to_string(),
        })?),
        _ => None,
    };
    let mut stepper = cmg.as_ref().map(|m| CmgStepper::new(m, t0, dt));
    let (point, rotor) = match disturbance {
        Disturbance::Sine { point_m, .. } => (Some(*point_m), false),
        Disturbance::Cmg(spec) => (Some(spec.rotor_center_m), true),
        Disturbance::None => (None, false),
    };
    for k in 0..steps {
        let t = t0 + k as f64 * dt;
        let d = match (disturbance, stepper.as_mut()) {
            (Disturbance::Cmg(_), Some(s)) => s.next_sample(),
            (
                Disturbance::Sine {
                    force_n,
                    torque_n_m,
                    frequency_hz,
                    ..
                },
                _,
            ) => sine_sample(force_n, torque_n_m, *frequency_hz, t),
            _ => DisturbanceSample::default(),
        };
        // The CMG's wrench is in payload axes (it turns with the payload); a sine wrench is
        // given in base axes.
        let r = state.output.payload_pose.rotation;
        let (force, torque) = if rotor {
            (r * d.force_n, r * d.torque_n_m)
        } else {
            (d.force_n, d.torque_n_m)
        };
        let inputs = Inputs {
            force_n: force,
            torque_n_m: torque,
            application_point_m: point,
            internal_momentum_n_m_s: d.momentum_n_m_s,
            internal_momentum_rate_n_m: d.momentum_rate_n_m,
            ..Inputs::default()
        };
        let out = step(model, state, &inputs)?;
        if each(&out, &d).is_break() {
            return Ok(k + 1);
        }
    }
    Ok(steps)
}

/// The longest record analysed for the spectra (the most recent samples): 2^15 samples, a
/// resolution of 1/(2^15·Δt) (0.075 Hz at 2.4 kHz sampling); memory stays flat with run length.
pub const SPECTRUM_SAMPLES: usize = 1 << 15;

/// One CMG line in the transmitted spectra.
#[derive(Clone, Debug, PartialEq)]
pub struct LineAttenuation {
    /// The line.
    pub line: mvis_cmg::Line,
    /// Transmitted force amplitude at the base, √(Σ axis amplitudes²) \[N\].
    pub transmitted_force_n: f64,
    /// The same on a rigid mount \[N\].
    pub rigid_force_n: f64,
    /// 20·log10(transmitted/rigid) \[dB\].
    pub force_attenuation_db: f64,
    /// Transmitted moment about the base origin [N·m].
    pub transmitted_moment_n_m: f64,
    /// The same on a rigid mount [N·m].
    pub rigid_moment_n_m: f64,
    /// \[dB\].
    pub moment_attenuation_db: f64,
}

/// RMS of a channel group in a band.
#[derive(Clone, Debug, PartialEq)]
pub struct BandRms {
    /// [low, high] \[Hz\].
    pub band_hz: [f64; 2],
    /// Transmitted force RMS (all three axes) \[N\].
    pub force_n: f64,
    /// Transmitted moment RMS [N·m].
    pub moment_n_m: f64,
    /// Payload COM acceleration RMS [m/s²].
    pub acceleration_m_s2: f64,
}

/// What a CMG run produced.
#[derive(Clone, Debug)]
pub struct CmgRunResult {
    /// Sample step of the stored series \[s\].
    pub sample_dt_s: f64,
    /// Simulation step \[s\].
    pub dt_s: f64,
    /// Steps run.
    pub steps: u64,
    /// Time of the first analysed sample \[s\] (after the settle time).
    pub settle_s: f64,
    /// Spectrum frequencies \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// Transmitted wrench spectra fx fy fz mx my mz (base reaction about the base origin).
    pub transmitted: [Vec<f64>; 6],
    /// Rigid-mount wrench spectra.
    pub rigid: [Vec<f64>; 6],
    /// Payload COM acceleration spectra ax ay az [m/s²].
    pub acceleration: [Vec<f64>; 3],
    /// The lines.
    pub lines: Vec<LineAttenuation>,
    /// Band RMS values.
    pub bands: Vec<BandRms>,
    /// Peak orifice Reynolds number over all fluid struts and the whole run.
    pub peak_reynolds: f64,
    /// Peak c − 1 (entrance-effect resistance increase) over all fluid struts.
    pub peak_resistance_factor_minus_one: f64,
    /// Peak |elongation| / chamber length over all fluid struts: the model assumes a small
    /// stroke (V1 = V2 = V0), so values above ~0.2 are doubtful.
    pub peak_stroke_fraction: f64,
}

/// Runs the isolator under its disturbance for `steps` steps and analyses the transmitted
/// wrench against a rigid mount. `sink` sees every step (for recorders).
pub fn cmg_analysis(
    model: &SimModel,
    disturbance: &Disturbance,
    steps: u64,
    settle_s: f64,
    bands_hz: &[[f64; 2]],
    mut sink: impl FnMut(&StepOutput, &DisturbanceSample) -> std::ops::ControlFlow<()>,
) -> Result<CmgRunResult, SimError> {
    let dt = model.dt_s;
    let lines =
        crate::disturbance::expected_lines(disturbance).map_err(|e| SimError::InvalidInput {
            t_s: 0.0,
            reason: e.to_string(),
        })?;
    let point = match disturbance {
        Disturbance::Cmg(spec) => spec.rotor_center_m,
        Disturbance::Sine { point_m, .. } => *point_m,
        Disturbance::None => nalgebra::Vector3::zeros(),
    };
    // Store at ≤ 20 kHz (and at least 4 samples per period of the top line).
    let f_top = lines.iter().map(|l| l.frequency_hz).fold(0.0, f64::max);
    let target = (1.0 / 20_000.0f64)
        .max(dt)
        .min(if f_top > 0.0 { 0.25 / f_top } else { 1.0 });
    let stride = ((target / dt).floor() as u64).max(1);
    let settle_steps = (settle_s / dt).round() as u64;
    let mut series: [std::collections::VecDeque<f64>; 15] = Default::default();
    let mut state = SimState::new(model);
    let mut prev_v = state.output.payload_velocity_m_s;
    // (strut, entrance law, 1 / chamber length) of the fluid struts.
    let fluid: Vec<Option<(usize, mvis_damper::EntranceLaw, f64)>> = model
        .isolator
        .struts
        .iter()
        .enumerate()
        .map(|(i, s)| match s.law {
            mvis_hexapod::DamperLaw::FluidEntrance(p) | mvis_hexapod::DamperLaw::FluidLinear(p) => {
                Some((
                    i,
                    mvis_damper::EntranceLaw::new(&p),
                    1.0 / p.chamber_length_m,
                ))
            }
            _ => None,
        })
        .collect();
    let mut peak_speed = [0.0f64; 6];
    let mut peak_stroke_fraction = 0.0f64;
    let mut k = 0u64;
    run_coupled(model, &mut state, disturbance, steps, |out, d| {
        k += 1;
        for (i, law, inv_length) in fluid.iter().flatten() {
            peak_speed[*i] = peak_speed[*i]
                .max(out.struts[*i].flow_m3_s.abs() * law.inverse_orifice_area_per_m2);
            peak_stroke_fraction =
                peak_stroke_fraction.max(out.struts[*i].elongation_m.abs() * inv_length);
        }
        let accel = (out.payload_velocity_m_s - prev_v) / dt;
        prev_v = out.payload_velocity_m_s;
        if k > settle_steps && k.is_multiple_of(stride) {
            let f = out.base_reaction_force_n;
            let m = out.base_reaction_torque_n_m;
            // Rigid mount: the payload does not move, so the base carries the disturbance
            // wrench moved to its origin (payload frame = base frame).
            let fr = d.force_n;
            let mr = d.torque_n_m + point.cross(&d.force_n);
            for (slot, v) in series.iter_mut().zip([
                f.x, f.y, f.z, m.x, m.y, m.z, fr.x, fr.y, fr.z, mr.x, mr.y, mr.z, accel.x, accel.y,
                accel.z,
            ]) {
                if slot.len() == SPECTRUM_SAMPLES {
                    slot.pop_front();
                }
                slot.push_back(v);
            }
        }
        sink(out, d)
    })?;
    let sdt = stride as f64 * dt;
    let mut freqs = Vec::new();
    let spectra: Vec<Vec<f64>> = series
        .iter()
        .map(|s| {
            let s: Vec<f64> = s.iter().copied().collect();
            let (f, a) = crate::spectrum::amplitude_spectrum(&s, sdt);
            freqs = f;
            a
        })
        .collect();
    let grab =
        |r: std::ops::Range<usize>| -> Vec<Vec<f64>> { r.map(|i| spectra[i].clone()).collect() };
    let (tr, rg, ac) = (grab(0..6), grab(6..12), grab(12..15));
    let amp = |chans: &[Vec<f64>], f: f64| -> f64 {
        chans
            .iter()
            .map(|c| {
                crate::spectrum::peak_near(&freqs, c, f, 2)
                    .map(|p| p.1)
                    .unwrap_or(0.0)
                    .powi(2)
            })
            .sum::<f64>()
            .sqrt()
    };
    // Attenuation only where the rigid mount carries the line (≥ 1e-6 of the largest line);
    // elsewhere the ratio compares noise with noise.
    let db = |a: f64, b: f64, floor: f64| {
        if a > 0.0 && b > floor {
            20.0 * (a / b).log10()
        } else {
            f64::NAN
        }
    };
    // Lines at one frequency (static and dynamic imbalance both at 1×) are one spectral
    // line: keep the first, joined by source.
    let mut merged: Vec<mvis_cmg::Line> = Vec::new();
    for l in lines {
        if let Some(m) = merged
            .iter_mut()
            .find(|m| (m.frequency_hz - l.frequency_hz).abs() < 1e-9 * l.frequency_hz.max(1.0))
        {
            m.amplitude = m.amplitude.max(l.amplitude);
        } else {
            merged.push(l);
        }
    }
    let rigid_max_f = merged
        .iter()
        .map(|l| amp(&rg[0..3], l.frequency_hz))
        .fold(0.0, f64::max);
    let rigid_max_m = merged
        .iter()
        .map(|l| amp(&rg[3..6], l.frequency_hz))
        .fold(0.0, f64::max);
    let line_table = merged
        .into_iter()
        .map(|line| {
            let (tf, rf) = (
                amp(&tr[0..3], line.frequency_hz),
                amp(&rg[0..3], line.frequency_hz),
            );
            let (tm, rm) = (
                amp(&tr[3..6], line.frequency_hz),
                amp(&rg[3..6], line.frequency_hz),
            );
            LineAttenuation {
                line,
                transmitted_force_n: tf,
                rigid_force_n: rf,
                force_attenuation_db: db(tf, rf, 1e-6 * rigid_max_f),
                transmitted_moment_n_m: tm,
                rigid_moment_n_m: rm,
                moment_attenuation_db: db(tm, rm, 1e-6 * rigid_max_m),
            }
        })
        .collect();
    let band = |chans: &[Vec<f64>], b: [f64; 2]| {
        chans
            .iter()
            .map(|c| crate::spectrum::band_rms(&freqs, c, b[0], b[1]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let bands = bands_hz
        .iter()
        .map(|&b| BandRms {
            band_hz: b,
            force_n: band(&tr[0..3], b),
            moment_n_m: band(&tr[3..6], b),
            acceleration_m_s2: band(&ac, b),
        })
        .collect();
    let (mut re, mut cm1) = (0.0f64, 0.0f64);
    for (i, law, _) in fluid.iter().flatten() {
        re = re.max(law.reynolds(peak_speed[*i]));
        cm1 = cm1.max(law.factor(peak_speed[*i]) - 1.0);
    }
    let to6 = |v: Vec<Vec<f64>>| -> [Vec<f64>; 6] {
        let mut it = v.into_iter();
        std::array::from_fn(|_| it.next().unwrap_or_default())
    };
    let mut acc_it = ac.into_iter();
    Ok(CmgRunResult {
        sample_dt_s: sdt,
        dt_s: dt,
        steps: k,
        settle_s,
        frequencies_hz: freqs,
        transmitted: to6(tr),
        rigid: to6(rg),
        acceleration: std::array::from_fn(|_| acc_it.next().unwrap_or_default()),
        lines: line_table,
        bands,
        peak_reynolds: re,
        peak_resistance_factor_minus_one: cm1,
        peak_stroke_fraction,
    })
}
