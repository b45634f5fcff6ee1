//! `mvis campbell`: the isolator's modes against the rotor's speed (a Campbell diagram), each
//! mode followed from speed to speed, and where the disturbance's lines h·f_s cross them.
//!
//! At each speed the isolator is linearised with the rotor spinning at that speed (a flexible
//! wheel's gyroscopic coupling J_s·Ω on its rocking; a rigid rotor's momentum J_s·Ω·a on the
//! payload) and its modes found as `mvis modes` finds them. Only the oscillatory modes of the
//! bodies (payload, bus, rotor) are listed: the strut's internal (fluid) poles and real poles
//! have no frequency to cross.
//!
//! Mode tracking: a mode keeps its number from speed to speed by the modal assurance criterion
//! (MAC) of its complex shape against the previous speed's shapes, pairs taken greedily by the
//! highest MAC. The numbers are given in frequency order at the first speed; a mode that
//! appears later (an overdamped one turning oscillatory) gets the next number. At rest a
//! symmetric rotor's forward and backward whirl are one repeated frequency whose shapes are
//! not unique: which branch keeps which number there is arbitrary, the frequencies are not.
//!
//! Crossings: where h·f_s − f_mode changes sign between two speeds of one track, linearly
//! interpolated (the speed grid sets the accuracy: a crossing is exact to second order in the
//! speed step).
//!
//! Assumptions: the gimbal is held at its angle at t = 0; the operating point (the strut
//! linearisation) does not change with speed.

use mvis_hexapod::{Isolator, LinearModel, Modes, Whirl};
use num_complex::Complex64;
use rayon::prelude::*;

use crate::AnalysisError;

/// One mode at one speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CampbellPoint {
    /// Rotor speed \[rpm\].
    pub speed_rpm: f64,
    /// The mode's track number (1-based, frequency order at the first speed).
    pub mode: usize,
    /// Undamped natural frequency |λ|/2π \[Hz\].
    pub frequency_hz: f64,
    /// Damping ratio −Re λ/|λ| \[-\].
    pub damping_ratio: f64,
    /// Sense of the rotor's (or the payload's) whirl.
    pub whirl: Whirl,
}

/// Where a disturbance line h·f_s meets a mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Rotor speed at the crossing \[rpm\].
    pub speed_rpm: f64,
    /// The line's harmonic number h (1 = the spin line of the imbalances).
    pub line: f64,
    /// The mode's track number.
    pub mode: usize,
    /// Frequency at the crossing, h·f_s \[Hz\].
    pub frequency_hz: f64,
    /// The mode's whirl at the nearer speed.
    pub whirl: Whirl,
}

/// A Campbell diagram.
#[derive(Clone, Debug, PartialEq)]
pub struct Campbell {
    /// The speeds \[rpm\], ascending.
    pub speeds_rpm: Vec<f64>,
    /// The harmonic numbers of the lines drawn, ascending.
    pub lines: Vec<f64>,
    /// Every mode at every speed, by speed then by frequency.
    pub points: Vec<CampbellPoint>,
    /// The crossings, by speed.
    pub crossings: Vec<Crossing>,
}

/// How the rotor's speed enters the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rotor {
    /// The isolator's own flexible wheel ([`Isolator::wheel`]): its spin rate is set.
    Flexible,
    /// A rigid rotor: the payload's internal momentum is J_s·Ω·a.
    Rigid {
        /// J_s \[kg·m²\].
        spin_inertia_kg_m2: f64,
        /// The spin axis a, payload frame \[unit\].
        spin_axis: nalgebra::Vector3<f64>,
    },
}

/// The isolator with its rotor at `speed_rpm`.
pub fn isolator_at_speed(isolator: &Isolator, rotor: Rotor, speed_rpm: f64) -> Isolator {
    let omega = speed_rpm * std::f64::consts::TAU / 60.0;
    let mut iso = isolator.clone();
    match rotor {
        Rotor::Flexible => {
            if let Some(w) = iso.wheel.as_mut() {
                w.spin_rate_rad_s = omega;
            }
        }
        Rotor::Rigid {
            spin_inertia_kg_m2,
            spin_axis,
        } => iso.internal_momentum_n_m_s = spin_inertia_kg_m2 * omega * spin_axis,
    }
    iso
}

/// The oscillatory body modes at one speed (shape, frequency, ζ, whirl).
struct SpeedModes {
    modes: Vec<(Vec<Complex64>, f64, f64, Whirl)>,
}

/// The oscillatory body modes of the model linearised at `speed_rpm`.
fn modes_at(linear: &LinearModel, speed_rpm: f64) -> Result<SpeedModes, AnalysisError> {
    let eig = mvis_hexapod::eigen::eigenvalues(&linear.a)?;
    let modes: Modes = linear.modes_with(&eig)?;
    crate::modes::passive_modes_do_not_grow(&modes).map_err(|e| match e {
        AnalysisError::IllConditioned(m) => {
            AnalysisError::IllConditioned(format!("at {speed_rpm} rpm: {m}"))
        }
        e => e,
    })?;
    Ok(SpeedModes {
        modes: modes
            .rigid
            .iter()
            .filter(|m| !m.is_real() && m.frequency_hz > 0.0)
            .map(|m| {
                (
                    m.shape_complex.clone(),
                    m.frequency_hz,
                    m.damping_ratio,
                    m.whirl,
                )
            })
            .collect(),
    })
}

/// |aᴴb|² / (|a|²|b|²).
fn mac(a: &[Complex64], b: &[Complex64]) -> f64 {
    let dot: Complex64 = a.iter().zip(b).map(|(x, y)| x.conj() * y).sum();
    let na: f64 = a.iter().map(|x| x.norm_sqr()).sum();
    let nb: f64 = b.iter().map(|x| x.norm_sqr()).sum();
    if na > 0.0 && nb > 0.0 {
        dot.norm_sqr() / (na * nb)
    } else {
        0.0
    }
}

/// The Campbell diagram of `isolator` at `speeds_rpm` (ascending, ≥ 0), with the lines
/// `lines` (harmonic numbers h > 0). Speeds are evaluated in parallel; the result does not
/// depend on the thread count.
pub fn campbell(
    isolator: &Isolator,
    rotor: Rotor,
    speeds_rpm: &[f64],
    lines: &[f64],
) -> Result<Campbell, AnalysisError> {
    campbell_with_line_responses(
        isolator,
        rotor,
        speeds_rpm,
        lines,
        &mvis_model::Disturbance::None,
    )
    .map(|(c, _)| c)
}

/// [`campbell`] and [`line_responses`] of `disturbance` from one linearisation per speed.
pub fn campbell_with_line_responses(
    isolator: &Isolator,
    rotor: Rotor,
    speeds_rpm: &[f64],
    lines: &[f64],
    disturbance: &mvis_model::Disturbance,
) -> Result<(Campbell, Vec<LineResponse>), AnalysisError> {
    let (per_speed, responses): (Vec<SpeedModes>, Vec<Vec<LineResponse>>) = speeds_rpm
        .par_iter()
        .map(|&s| {
            let linear = isolator_at_speed(isolator, rotor, s).linearise()?;
            Ok((
                modes_at(&linear, s)?,
                responses_at(&linear, disturbance, s)?,
            ))
        })
        .collect::<Result<Vec<_>, AnalysisError>>()?
        .into_iter()
        .unzip();
    // Track: number the first speed's modes in frequency order; then match by MAC.
    let mut next_id = 0usize;
    let mut previous: Vec<(usize, Vec<Complex64>)> = Vec::new();
    let mut tracks: Vec<Vec<usize>> = Vec::with_capacity(per_speed.len());
    for sm in &per_speed {
        let mut ids = vec![usize::MAX; sm.modes.len()];
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (i, (shape, ..)) in sm.modes.iter().enumerate() {
            for (j, (_, prev)) in previous.iter().enumerate() {
                pairs.push((mac(shape, prev), i, j));
            }
        }
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut taken_prev = vec![false; previous.len()];
        for (m, i, j) in pairs {
            if m < 0.1 || ids[i] != usize::MAX || taken_prev[j] {
                continue;
            }
            ids[i] = previous[j].0;
            taken_prev[j] = true;
        }
        for id in ids.iter_mut() {
            if *id == usize::MAX {
                next_id += 1;
                *id = next_id;
            }
        }
        previous = ids
            .iter()
            .zip(&sm.modes)
            .map(|(&id, (shape, ..))| (id, shape.clone()))
            .collect();
        tracks.push(ids);
    }
    let mut points = Vec::new();
    for ((&speed_rpm, sm), ids) in speeds_rpm.iter().zip(&per_speed).zip(&tracks) {
        for (&mode, &(_, frequency_hz, damping_ratio, whirl)) in ids.iter().zip(&sm.modes) {
            points.push(CampbellPoint {
                speed_rpm,
                mode,
                frequency_hz,
                damping_ratio,
                whirl,
            });
        }
    }
    // Crossings of each line with each track between consecutive speeds.
    let mut crossings = Vec::new();
    for k in 1..speeds_rpm.len() {
        let (s0, s1) = (speeds_rpm[k - 1], speeds_rpm[k]);
        for (i1, &id) in tracks[k].iter().enumerate() {
            let Some(i0) = tracks[k - 1].iter().position(|&p| p == id) else {
                continue;
            };
            let (f0, f1) = (per_speed[k - 1].modes[i0].1, per_speed[k].modes[i1].1);
            for &h in lines {
                let d0 = h * s0 / 60.0 - f0;
                let d1 = h * s1 / 60.0 - f1;
                // A crossing at a grid speed is counted once, in the interval it ends.
                if (d0 < 0.0 && d1 >= 0.0) || (d0 > 0.0 && d1 <= 0.0) {
                    let u = d0 / (d0 - d1);
                    let speed_rpm = s0 + u * (s1 - s0);
                    crossings.push(Crossing {
                        speed_rpm,
                        line: h,
                        mode: id,
                        frequency_hz: h * speed_rpm / 60.0,
                        whirl: if u < 0.5 {
                            per_speed[k - 1].modes[i0].3
                        } else {
                            per_speed[k].modes[i1].3
                        },
                    });
                }
            }
        }
    }
    crossings.sort_by(|a, b| {
        a.speed_rpm
            .total_cmp(&b.speed_rpm)
            .then(a.line.total_cmp(&b.line))
            .then(a.mode.cmp(&b.mode))
    });
    Ok((
        Campbell {
            speeds_rpm: speeds_rpm.to_vec(),
            lines: lines.to_vec(),
            points,
            crossings,
        },
        responses.into_iter().flatten().collect(),
    ))
}

/// One disturbance line's steady transmitted wrench at one speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineResponse {
    /// Rotor speed \[rpm\].
    pub speed_rpm: f64,
    /// The line's harmonic number h.
    pub line: f64,
    /// `static_imbalance`, `dynamic_imbalance` or `harmonic`.
    pub source: &'static str,
    /// What the line is.
    pub kind: mvis_cmg::HarmonicKind,
    /// h·f_s \[Hz\].
    pub frequency_hz: f64,
    /// The line's own amplitude at the rotor [N or N·m] (U_s·Ω², U_d·Ω², C_i·f_s²).
    pub disturbance_amplitude: f64,
    /// The base reaction force it causes, vector amplitude \[N\].
    pub base_force_n: f64,
    /// The base reaction moment about the base origin, vector amplitude [N·m].
    pub base_moment_n_m: f64,
}

/// The steady response of the base to each line of a CMG `disturbance` at each speed (the
/// linear model at that speed, the line's wrench acting on the rotor: through the bearings of
/// a flexible wheel, [`mvis_hexapod::LinearModel::rotor_wrench_map`]). Where a line crosses a
/// bearing mode the transmitted force is amplified by the mode's 1/(2ζ) (Masterson's
/// structural amplification). Lines are taken one at a time (lines at one frequency add
/// with their phases); the gimbal is held at its angle at t = 0.
pub fn line_responses(
    isolator: &Isolator,
    rotor: Rotor,
    disturbance: &mvis_model::Disturbance,
    speeds_rpm: &[f64],
) -> Result<Vec<LineResponse>, AnalysisError> {
    let per_speed: Vec<Vec<LineResponse>> = speeds_rpm
        .par_iter()
        .map(|&s| {
            let linear = isolator_at_speed(isolator, rotor, s).linearise()?;
            responses_at(&linear, disturbance, s)
        })
        .collect::<Result<_, AnalysisError>>()?;
    Ok(per_speed.into_iter().flatten().collect())
}

/// The base's response to each line of a CMG `disturbance` (none for another) at one speed,
/// from the model linearised there.
fn responses_at(
    lin: &LinearModel,
    disturbance: &mvis_model::Disturbance,
    speed_rpm: f64,
) -> Result<Vec<LineResponse>, AnalysisError> {
    let mvis_model::Disturbance::Cmg(model) = disturbance else {
        return Ok(Vec::new());
    };
    let center = model.spec.rotor_center_m;
    let lines = model.lines_at(speed_rpm * std::f64::consts::TAU / 60.0);
    let mut out = Vec::with_capacity(lines.len());
    for l in lines.iter().filter(|l| l.frequency_hz > 0.0) {
        let w = std::f64::consts::TAU * l.frequency_hz;
        let t = lin
            .rotor_force_transmissibility(w, &center)
            .ok_or_else(|| {
                AnalysisError::IllConditioned(format!(
                    "at {speed_rpm} rpm the response at {} Hz is singular",
                    l.frequency_hz
                ))
            })?;
        let u = crate::run_plan::line_phasor(disturbance, l);
        let y: Vec<Complex64> = (0..6)
            .map(|r| (0..6).map(|c| t[(r, c)] * u[c]).sum())
            .collect();
        out.push(LineResponse {
            speed_rpm,
            line: l.harmonic,
            source: l.source,
            kind: l.kind,
            frequency_hz: l.frequency_hz,
            disturbance_amplitude: l.amplitude,
            base_force_n: crate::lines::vector_amplitude(&y[0..3]),
            base_moment_n_m: crate::lines::vector_amplitude(&y[3..6]),
        });
    }
    Ok(out)
}

/// `points` speeds from `from_rpm` to `to_rpm`, evenly spaced.
pub fn speed_grid(from_rpm: f64, to_rpm: f64, points: usize) -> Vec<f64> {
    (0..points)
        .map(|i| {
            if points == 1 {
                from_rpm
            } else {
                from_rpm + (to_rpm - from_rpm) * i as f64 / (points - 1) as f64
            }
        })
        .collect()
}

/// The rotor's top speed over its profile \[rpm\] (the default end of a Campbell diagram).
pub fn top_speed_rpm(spec: &mvis_cmg::CmgSpec) -> f64 {
    spec.spin.top_speed_rpm()
}

/// The harmonic numbers of a CMG's lines: 1 for the imbalances (if any) and each harmonic's
/// h, ascending, without repeats.
pub fn cmg_lines(spec: &mvis_cmg::CmgSpec) -> Vec<f64> {
    let mut h: Vec<f64> = spec
        .harmonics
        .iter()
        .filter(|x| x.coefficient != 0.0)
        .map(|x| x.harmonic)
        .collect();
    if spec.static_imbalance_kg_m != 0.0 || spec.dynamic_imbalance_kg_m2 != 0.0 {
        h.push(1.0);
    }
    h.sort_by(f64::total_cmp);
    h.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mac_is_one_for_a_scaled_shape_and_zero_for_an_orthogonal_one() {
        let a = [Complex64::new(1.0, 0.0), Complex64::new(0.0, 1.0)];
        let b: Vec<Complex64> = a.iter().map(|x| x * Complex64::new(0.3, -2.0)).collect();
        assert!((mac(&a, &b) - 1.0).abs() < 1e-15);
        let c = [Complex64::new(1.0, 0.0), Complex64::new(0.0, -1.0)];
        assert!(mac(&a, &c).abs() < 1e-15);
    }

    #[test]
    fn the_speed_grid_ends_at_both_speeds() {
        let g = speed_grid(0.0, 6000.0, 4);
        assert_eq!(g, vec![0.0, 2000.0, 4000.0, 6000.0]);
    }
}
