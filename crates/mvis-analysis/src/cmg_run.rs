//! The coupled run: the disturbance drives the time-domain isolator every step, as the
//! payload's applied wrench (at the rotor centre) and its internal angular momentum; the
//! transmitted wrench is analysed against a rigid mount.
//!
//! What is measured, over the whole record after `settle_s` (memory stays flat with run
//! length):
//! - **lines**: every expected line (h_i·f_s and the imbalance lines; lines at one frequency
//!   are one spectral line) by least squares on the known frequencies, with the mean and
//!   the linear trend removed ([`crate::lines`]). Amplitudes are vector amplitudes (the
//!   semi-major axis of the ellipse the line's vector traces). A line's attenuation is given
//!   only for the quantity its rigid-mount reference carries: force for force lines, moment
//!   for torque lines and for force lines with a lever arm about the base origin.
//! - **the rigid-mount reference**: the same disturbance with the payload welded to its
//!   support. On a fixed base it is the whole wrench the CMG exerts on its housing, moved to
//!   the base origin, including its momentum torque −ḣ (the gimbal output torque and
//!   J_s·Ω̇ during a run-up). On a free bus it is the wrench the bus carries when payload and
//!   bus are one rigid body (integrated alongside, with the rotor's momentum): the bus then
//!   takes m_b/(m_b + m_p) of a force, not all of it. A flexible wheel stays flexible in the
//!   reference: the housing feels its rotor through the bearings (`RigidReference`).
//! - **spectra** (for plots and band power): Welch averages of flat-top windowed, detrended
//!   segments ([`crate::welch`]).
//! - **band RMS**: the lines whose frequency lies in [low, high) (each counted once, from
//!   the fit), plus the broadband power of the spectra in the band away from every line's
//!   main lobe.
//! - **quasi-static wrench**: the fit's mean (the gimbal output torque, for example).
//! - **regime**: the peak orifice Reynolds number and c − 1 after `settle_s` (the steady
//!   regime) and their peaks over the start-up transient, separately.
//!
//! A run-up (a speed ramp) has no fixed-frequency lines: its line table is empty and says
//! why (a waterfall is the right view); bands come from the spectra alone.

use mvis_cmg::{CmgStepper, DisturbanceSample, HarmonicKind, Line};
use mvis_hexapod::{BaseKind, MassProperties};
use mvis_model::Disturbance;
use mvis_sim::{Inputs, SimError, SimModel, SimState, StepOutput, step};
use nalgebra::{Matrix3, Vector3};
use num_complex::Complex64;

use crate::disturbance::sine_sample;
use crate::lines::{LineFit, LineFitResult, vector_amplitude};
use crate::welch::{Welch, WelchResult, band_power_excluding_lines};

/// Runs `steps` steps from the current state, calling `each(step_output, disturbance)` after
/// every step. Returns the number of steps run.
pub fn run_coupled(
    model: &SimModel,
    state: &mut SimState,
    disturbance: &Disturbance,
    steps: u64,
    mut each: impl FnMut(&StepOutput, &DisturbanceSample) -> std::ops::ControlFlow<()>,
) -> Result<u64, SimError> {
    let dt = model.dt_s();
    let t0 = state.output().t_s;
    let mut stepper = match disturbance {
        Disturbance::Cmg(m) => Some(CmgStepper::new(m, t0, dt)),
        _ => None,
    };
    let (point, rotor) = match disturbance {
        Disturbance::Sine { point_m, .. } => (Some(*point_m), false),
        Disturbance::Cmg(m) => (Some(m.spec.rotor_center_m), true),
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
        let r = state.output().payload_pose.rotation;
        let (force, torque) = if rotor {
            (r * d.force_n, r * d.torque_n_m)
        } else {
            (d.force_n, d.torque_n_m)
        };
        let inputs = Inputs {
            force_n: force,
            torque_n_m: torque,
            application_point_m: point,
            // A flexible wheel's rotor takes the imbalances and harmonics (and its momentum);
            // the housing feels them through the bearings.
            wrench_on_rotor: rotor,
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

/// The longest Welch segment \[samples\]: a resolution of f_s/2^16 (0.31 Hz at 20 kHz).
pub const MAX_SPECTRUM_SEGMENT: usize = 1 << 16;

/// The degree of the line fit's polynomial under a slewing gimbal
/// ([`LineFit::with_degree`]).
pub const SLEW_TREND_DEGREE: usize = 5;

/// The analysed channels, in order: base reaction force fx fy fz \[N\] and moment mx my mz
/// about the base origin [N·m], the rigid-mount reference's six, the payload COM
/// acceleration ax ay az [m/s²].
pub const CHANNELS: usize = 15;

/// One spectral line of the run.
#[derive(Clone, Debug, PartialEq)]
pub struct LineResult {
    /// Frequency \[Hz\].
    pub frequency_hz: f64,
    /// The disturbance lines at this frequency.
    pub lines: Vec<Line>,
    /// Whether the rigid-mount reference carries a force (a force line).
    pub carries_force: bool,
    /// Whether it carries a moment about the base origin (a torque line, or a force line
    /// with a lever arm).
    pub carries_moment: bool,
    /// Transmitted force at the base, vector amplitude \[N\].
    pub transmitted_force_n: f64,
    /// The rigid-mount force \[N\].
    pub rigid_force_n: f64,
    /// 20·log10(transmitted/rigid) \[dB\], for force lines.
    pub force_attenuation_db: Option<f64>,
    /// Transmitted moment about the base origin, vector amplitude [N·m].
    pub transmitted_moment_n_m: f64,
    /// The rigid-mount moment [N·m].
    pub rigid_moment_n_m: f64,
    /// \[dB\], where the rigid mount carries a moment.
    pub moment_attenuation_db: Option<f64>,
    /// Payload COM acceleration, vector amplitude [m/s²].
    pub acceleration_m_s2: f64,
}

impl LineResult {
    /// `radial_force`, or the kinds joined by `+` when lines share the frequency.
    pub fn kind(&self) -> String {
        let mut v: Vec<&str> = self.lines.iter().map(|l| l.kind.as_str()).collect();
        v.dedup();
        v.join("+")
    }

    /// The sources, joined by `+`.
    pub fn source(&self) -> String {
        let mut v: Vec<&str> = self.lines.iter().map(|l| l.source).collect();
        v.dedup();
        v.join("+")
    }

    /// The largest disturbance amplitude among the lines [N or N·m].
    pub fn disturbance_amplitude(&self) -> f64 {
        self.lines.iter().map(|l| l.amplitude).fold(0.0, f64::max)
    }
}

/// RMS of the channel groups in a band.
#[derive(Clone, Debug, PartialEq)]
pub struct BandRms {
    /// [low, high) \[Hz\].
    pub band_hz: [f64; 2],
    /// Transmitted force RMS (three axes) \[N\].
    pub force_n: f64,
    /// Transmitted moment RMS [N·m].
    pub moment_n_m: f64,
    /// Payload COM acceleration RMS [m/s²].
    pub acceleration_m_s2: f64,
    /// Rigid-mount force RMS \[N\].
    pub rigid_force_n: f64,
    /// Rigid-mount moment RMS [N·m].
    pub rigid_moment_n_m: f64,
    /// Lines counted in the band.
    pub lines: usize,
}

/// Spectra channels per sensor, after the [`CHANNELS`]: its acceleration a xyz [m/s²],
/// angular rate ω xyz [rad/s] and jitter θ xyz \[rad\], then the rigid mount's nine.
pub const SENSOR_CHANNELS: usize = 18;

/// The first spectra channel of sensor `k`.
pub fn sensor_channel(k: usize) -> usize {
    CHANNELS + SENSOR_CHANNELS * k
}

/// A sensor's three quantities (vector amplitudes of a line, or band RMS over the axes),
/// isolated and on the rigid mount.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorLevels {
    /// Acceleration [m/s²].
    pub acceleration_m_s2: f64,
    /// Angular rate [rad/s].
    pub angular_rate_rad_s: f64,
    /// Jitter \[rad\].
    pub jitter_rad: f64,
    /// The rigid mount's acceleration [m/s²].
    pub rigid_acceleration_m_s2: f64,
    /// The rigid mount's angular rate [rad/s].
    pub rigid_angular_rate_rad_s: f64,
    /// The rigid mount's jitter \[rad\].
    pub rigid_jitter_rad: f64,
}

/// What one sensor point read over the analysed record (world axes, DESIGN.md §11).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorResult {
    /// The sensor.
    pub sensor: mvis_hexapod::Sensor,
    /// Whether the rigid-mount reference moves at all: on a fixed base it does not (the
    /// payload welded to the ground), so there is nothing to attenuate against.
    pub rigid_moves: bool,
    /// Per line of the line table, (frequency \[Hz\], levels as vector amplitudes).
    pub lines: Vec<(f64, SensorLevels)>,
    /// Per band of [`CmgRunResult::bands`], the RMS levels (three axes).
    pub bands: Vec<([f64; 2], SensorLevels)>,
}

/// How the lines were measured.
#[derive(Clone, Debug, PartialEq)]
pub enum LineMethod {
    /// Least squares on the known frequencies over the whole post-settle record.
    LeastSquares {
        /// Record length \[s\].
        record_s: f64,
        /// 1/record \[Hz\].
        resolution_hz: f64,
        /// Condition number of the normal equations.
        condition: f64,
    },
    /// No line table (the reason: a speed ramp, no disturbance lines, a record too short).
    None {
        /// Why.
        reason: String,
    },
}

/// The operating regime of the fluid struts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Regime {
    /// Peak orifice Reynolds number after `settle_s` (the steady regime).
    pub steady_peak_reynolds: f64,
    /// Peak c − 1 after `settle_s`.
    pub steady_peak_resistance_factor_minus_one: f64,
    /// Peak |elongation| / chamber length after `settle_s`.
    pub steady_peak_stroke_fraction: f64,
    /// Peak Reynolds number during the start-up transient (before `settle_s`).
    pub transient_peak_reynolds: f64,
    /// Peak c − 1 during the transient.
    pub transient_peak_resistance_factor_minus_one: f64,
    /// When the transient peak occurred \[s\].
    pub transient_peak_time_s: f64,
}

/// The quasi-static (mean) wrench at the base over the analysed record.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuasiStatic {
    /// Transmitted force \[N\].
    pub force_n: Vector3<f64>,
    /// Transmitted moment about the base origin [N·m].
    pub moment_n_m: Vector3<f64>,
    /// Rigid-mount force \[N\].
    pub rigid_force_n: Vector3<f64>,
    /// Rigid-mount moment [N·m] (on a fixed base: −ḣ, the gimbal output torque).
    pub rigid_moment_n_m: Vector3<f64>,
}

/// What a CMG run produced.
#[derive(Clone, Debug)]
pub struct CmgRunResult {
    /// Sample step of the analysed series \[s\].
    pub sample_dt_s: f64,
    /// Simulation step \[s\].
    pub dt_s: f64,
    /// Steps run.
    pub steps: u64,
    /// Time of the first analysed sample \[s\].
    pub settle_s: f64,
    /// Welch spectra of the [`CHANNELS`].
    pub spectrum: WelchResult,
    /// How the lines were measured.
    pub line_method: LineMethod,
    /// The lines, by frequency.
    pub lines: Vec<LineResult>,
    /// Band RMS values.
    pub bands: Vec<BandRms>,
    /// The mean wrench.
    pub quasi_static: QuasiStatic,
    /// The fluid struts' regime.
    pub regime: Regime,
    /// Doubtful results, in words (also printed).
    pub warnings: Vec<String>,
    /// Waterfalls of a speed ramp after the settle time: `base_force` \[N\] (the force the
    /// isolator transmits to its base) and `payload_acceleration` \[m/s²\] (payload COM);
    /// empty at constant speed.
    pub waterfalls: Vec<crate::waterfall::Waterfall>,
    /// Why a speed ramp has no waterfall (the analysed record too short), if so.
    pub waterfall_note: Option<String>,
    /// The sensor points' levels, in the order of [`CmgRunSettings::sensors`]; their spectra
    /// are `spectrum` channels from [`sensor_channel`].
    pub sensors: Vec<SensorResult>,
}

/// The rigid-mount reference: the payload hard-mounted on the base (or welded to a free
/// bus). A flexible wheel stays flexible in it: its rotor, driven by the CMG, reaches the
/// housing through its bearings ([`mvis_sim::BlockedRotor`], the housing wrench that
/// `mvis disturbance` reports), so the attenuation compares the isolator against the same
/// wheel hard-mounted (the rotor's own wrench overstated the moment attenuation by 3 dB).
struct RigidReference {
    mount: RigidMount,
    rotor: Option<mvis_sim::BlockedRotor>,
    dt_s: f64,
}

impl RigidReference {
    fn new(model: &SimModel, point_m: Vector3<f64>, disturbance: &Disturbance) -> Self {
        let rotor = match (disturbance, &model.isolator().wheel) {
            (Disturbance::Cmg(_), Some(w)) => Some(mvis_sim::BlockedRotor::new(w)),
            _ => None,
        };
        Self {
            mount: RigidMount::new(model, point_m),
            rotor,
            dt_s: model.dt_s(),
        }
    }

    /// What a sensor on the rigid mount reads after the step [`Self::wrench`] took.
    fn sensor_reading(&self, s: &mvis_hexapod::Sensor) -> mvis_hexapod::SensorReading {
        self.mount.sensor_reading(s)
    }

    /// (force, moment about the base origin) for the disturbance of one step.
    fn wrench(&mut self, d: &DisturbanceSample) -> (Vector3<f64>, Vector3<f64>) {
        match self.rotor.as_mut() {
            None => self.mount.wrench(d),
            Some(r) => {
                let (force_n, torque_n_m) =
                    r.step(&d.force_n, &d.torque_n_m, &d.momentum_n_m_s, self.dt_s);
                self.mount.wrench(&DisturbanceSample {
                    force_n,
                    torque_n_m,
                    ..*d
                })
            }
        }
    }
}

/// The rigid-mount reference wrench at the base origin, base axes, for one step.
enum RigidMount {
    Fixed {
        point_m: Vector3<f64>,
    },
    /// Payload and bus as one rigid body, integrated with the same step and implicit
    /// gyroscopic rule as the simulation.
    FreeBus(Box<FreeBusMount>),
}

/// The combined rigid body of a payload welded to a free bus.
struct FreeBusMount {
    point_m: Vector3<f64>,
    mass_kg: f64,
    com_m: Vector3<f64>,
    inertia_kg_m2: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    bus: MassProperties,
    omega_rad_s: Vector3<f64>,
    dt_s: f64,
    /// The last step's COM acceleration [m/s²] and angular acceleration [rad/s²], and the
    /// rotation from rest (integrated ω) \[rad\]: what sensors on the welded body read.
    acceleration_m_s2: Vector3<f64>,
    alpha_rad_s2: Vector3<f64>,
    theta_rad: Vector3<f64>,
}

impl RigidMount {
    fn new(model: &SimModel, point_m: Vector3<f64>) -> Self {
        match &model.isolator().base {
            BaseKind::Free(bus) => {
                let p = &model.isolator().payload;
                let m = p.mass_kg + bus.mass_kg;
                let c = (p.com_m * p.mass_kg + bus.com_m * bus.mass_kg) / m;
                let shift = |mp: &MassProperties| {
                    let r = mp.com_m - c;
                    mp.inertia_kg_m2
                        + mp.mass_kg * (Matrix3::identity() * r.norm_squared() - r * r.transpose())
                };
                let i = shift(p) + shift(bus);
                RigidMount::FreeBus(Box::new(FreeBusMount {
                    point_m,
                    mass_kg: m,
                    com_m: c,
                    inertia_kg_m2: i,
                    inertia_inv: i.try_inverse().unwrap_or_else(Matrix3::zeros),
                    bus: *bus,
                    omega_rad_s: Vector3::zeros(),
                    dt_s: model.dt_s(),
                    acceleration_m_s2: Vector3::zeros(),
                    alpha_rad_s2: Vector3::zeros(),
                    theta_rad: Vector3::zeros(),
                }))
            }
            _ => RigidMount::Fixed { point_m },
        }
    }

    /// A sensor on the rigid mount: nothing moves on a fixed base; on a free bus the sensor
    /// rides the welded body, at rest position `point_m` (the payload and base frames
    /// coincide at rest).
    fn sensor_reading(&self, s: &mvis_hexapod::Sensor) -> mvis_hexapod::SensorReading {
        match self {
            RigidMount::Fixed { .. } => mvis_hexapod::SensorReading::default(),
            RigidMount::FreeBus(b) => {
                let r = s.point_m - b.com_m;
                mvis_hexapod::SensorReading {
                    acceleration_m_s2: mvis_hexapod::sensor::point_acceleration(
                        &b.acceleration_m_s2,
                        &b.alpha_rad_s2,
                        &b.omega_rad_s,
                        &r,
                    ),
                    angular_rate_rad_s: b.omega_rad_s,
                    jitter_rad: b.theta_rad,
                }
            }
        }
    }

    /// (force, moment about the base origin) for the disturbance of one step.
    fn wrench(&mut self, d: &DisturbanceSample) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            RigidMount::Fixed { point_m } => (
                d.force_n,
                d.torque_n_m + point_m.cross(&d.force_n) - d.momentum_rate_n_m,
            ),
            RigidMount::FreeBus(b) => {
                let FreeBusMount {
                    point_m,
                    mass_kg,
                    com_m,
                    inertia_kg_m2,
                    inertia_inv,
                    bus,
                    omega_rad_s,
                    dt_s,
                    acceleration_m_s2,
                    alpha_rad_s2,
                    theta_rad,
                } = b.as_mut();
                let tau =
                    d.torque_n_m + (*point_m - *com_m).cross(&d.force_n) - d.momentum_rate_n_m;
                let applied = mvis_sim::gyroscopic_torque(
                    inertia_kg_m2,
                    omega_rad_s,
                    &d.momentum_n_m_s,
                    &tau,
                    *dt_s,
                );
                let alpha = *inertia_inv * applied;
                *omega_rad_s += alpha * *dt_s;
                *theta_rad += *omega_rad_s * *dt_s;
                let a = d.force_n / *mass_kg;
                (*acceleration_m_s2, *alpha_rad_s2) = (a, alpha);
                let r = bus.com_m - *com_m;
                let f_bus = bus.mass_kg * (a + alpha.cross(&r));
                let t_bus = bus.inertia_kg_m2 * alpha;
                (f_bus, t_bus + bus.com_m.cross(&f_bus))
            }
        }
    }
}

/// What the CMG analysis needs besides the model and the disturbance.
#[derive(Clone, Debug, PartialEq)]
pub struct CmgRunSettings {
    /// Steps to run.
    pub steps: u64,
    /// Start of the analysed record \[s\].
    pub settle_s: f64,
    /// Bands for the RMS table [[low, high), …] \[Hz\].
    pub bands_hz: Vec<[f64; 2]>,
    /// Sample step of the analysed record (a multiple of dt) \[s\].
    pub sample_dt_s: f64,
    /// The rigid-body modes (σ = Re λ [1/s], ω_d = Im λ [rad/s]) whose start-up transient
    /// may still ring in the record: fitted out with the lines.
    pub transient_modes: Vec<(f64, f64)>,
    /// Sensor points whose readings are analysed beside the wrench (DESIGN.md §11).
    pub sensors: Vec<mvis_hexapod::Sensor>,
}

/// Lines at one frequency (static and dynamic imbalance both at 1×) are one spectral line.
pub fn merge_lines(lines: &[Line]) -> Vec<Vec<Line>> {
    let mut merged: Vec<Vec<Line>> = Vec::new();
    for l in lines {
        if let Some(m) = merged
            .iter_mut()
            .find(|m| (m[0].frequency_hz - l.frequency_hz).abs() < 1e-9 * l.frequency_hz.max(1.0))
        {
            m.push(*l);
        } else {
            merged.push(vec![*l]);
        }
    }
    merged.sort_by(|a, b| a[0].frequency_hz.total_cmp(&b[0].frequency_hz));
    merged
}

/// Runs the isolator under its disturbance and analyses the transmitted wrench against a
/// rigid mount. `lines` are the expected lines (empty for a run-up: no line table), and
/// `sink` sees every step (for recorders) and may stop the run.
pub fn cmg_analysis(
    model: &SimModel,
    disturbance: &Disturbance,
    lines: &[Line],
    settings: &CmgRunSettings,
    mut sink: impl FnMut(&StepOutput, &DisturbanceSample) -> std::ops::ControlFlow<()>,
) -> Result<CmgRunResult, SimError> {
    let dt = model.dt_s();
    let point = match disturbance {
        Disturbance::Cmg(m) => m.spec.rotor_center_m,
        Disturbance::Sine { point_m, .. } => *point_m,
        Disturbance::None => Vector3::zeros(),
    };
    let stride = ((settings.sample_dt_s / dt).round() as u64).max(1);
    let sdt = stride as f64 * dt;
    let settle_steps = (settings.settle_s / dt).round() as u64;
    let t_start = settle_steps as f64 * dt;
    let t_end = settings.steps as f64 * dt;
    let record_samples = (settings.steps.saturating_sub(settle_steps) / stride) as usize;
    let groups = merge_lines(lines);
    let freqs: Vec<f64> = groups.iter().map(|g| g[0].frequency_hz).collect();
    // A slewing gimbal turns the lines' directions during the record: fit their amplitudes
    // with a linear envelope (see [`LineFit::with_modulation`]).
    let slewing = matches!(disturbance, Disturbance::Cmg(m) if !m.spec.gimbal_rate.is_fixed());
    let n_channels = CHANNELS + SENSOR_CHANNELS * settings.sensors.len();
    let payload_com_m = model.isolator().payload.com_m;
    // The quasi-static moment turns with the gimbal too: a quintic takes it out, where a
    // quadratic's remainder leaked 2 dB into the weak moment lines.
    let mut fit = LineFit::with_transients(
        &freqs,
        &settings.transient_modes,
        n_channels,
        t_start,
        t_end,
        slewing,
    )
    .with_degree(if slewing { SLEW_TREND_DEGREE } else { 2 });
    let mut welch = Welch::new(
        n_channels,
        sdt,
        record_samples,
        MAX_SPECTRUM_SEGMENT,
        &freqs,
        slewing,
    )
    .with_transients(&settings.transient_modes);
    let mut rigid = RigidReference::new(model, point, disturbance);
    let mut state = SimState::new(model);
    // (strut, entrance law, 1 / chamber length) of the fluid struts.
    let fluid: Vec<(usize, mvis_damper::EntranceLaw, f64)> = model
        .isolator()
        .struts
        .iter()
        .enumerate()
        .filter_map(|(i, s)| match s.law {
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
    // A speed ramp's waterfall channels, after the settle time.
    let ramp = crate::waterfall::ramp_of(disturbance, t_end - t_start);
    let (mut wf_force, mut wf_accel): (Vec<[f64; 3]>, Vec<[f64; 3]>) = Default::default();
    let mut steady_speed = [0.0f64; 6];
    let mut transient_speed = (0.0f64, 0.0f64, 0usize); // (speed, time, strut)
    let mut steady_stroke = 0.0f64;
    let mut k = 0u64;
    let mut values: Vec<f64> = Vec::with_capacity(n_channels);
    run_coupled(model, &mut state, disturbance, settings.steps, |out, d| {
        k += 1;
        let (fr, mr) = rigid.wrench(d);
        let after_settle = k > settle_steps;
        for (i, law, inv_length) in &fluid {
            let u = out.struts[*i].flow_m3_s.abs() * law.inverse_orifice_area_per_m2;
            if after_settle {
                steady_speed[*i] = steady_speed[*i].max(u);
                steady_stroke = steady_stroke.max(out.struts[*i].elongation_m.abs() * inv_length);
            } else if u > transient_speed.0 {
                transient_speed = (u, out.t_s, *i);
            }
        }
        if after_settle && (k - settle_steps).is_multiple_of(stride) {
            let f = out.base_reaction_force_n;
            let m = out.base_reaction_torque_n_m;
            let a = out.payload_acceleration_m_s2;
            values.clear();
            values.extend_from_slice(&[
                f.x, f.y, f.z, m.x, m.y, m.z, fr.x, fr.y, fr.z, mr.x, mr.y, mr.z, a.x, a.y, a.z,
            ]);
            for s in &settings.sensors {
                for r in [s.read(out, &payload_com_m), rigid.sensor_reading(s)] {
                    for v in [r.acceleration_m_s2, r.angular_rate_rad_s, r.jitter_rad] {
                        values.extend_from_slice(v.as_slice());
                    }
                }
            }
            fit.push(out.t_s, &values);
            welch.push(&values);
            if ramp.is_some() {
                wf_force.push(f.into());
                wf_accel.push(a.into());
            }
        }
        sink(out, d)
    })?;
    let spectrum = welch.finish();
    let mut warnings = Vec::new();
    let (line_method, fitted): (LineMethod, Option<LineFitResult>) = if groups.is_empty() {
        let reason = if lines.is_empty()
            && matches!(disturbance, Disturbance::Cmg(m) if matches!(m.spec.spin, mvis_cmg::SpinProfile::Ramp { .. }))
        {
            "the spin speed varies (a run-up): lines move in frequency, so there is no fixed-frequency line table; see the spectra (a waterfall is the right view)".to_string()
        } else {
            "the disturbance has no lines".to_string()
        };
        (LineMethod::None { reason }, None)
    } else {
        match fit.solve() {
            Ok(r) => (
                LineMethod::LeastSquares {
                    record_s: r.record_s,
                    resolution_hz: r.resolution_hz,
                    condition: r.condition,
                },
                Some(r),
            ),
            Err(e) => {
                warnings.push(format!(
                    "no line table: {e}; lengthen simulation.duration_s (or shorten settle_s)"
                ));
                (
                    LineMethod::None {
                        reason: e.to_string(),
                    },
                    None,
                )
            }
        }
    };
    // Lines closer than the record resolves are flagged (their fit is ill-conditioned).
    if let LineMethod::LeastSquares { resolution_hz, .. } = &line_method {
        for w in freqs.windows(2) {
            if w[1] - w[0] < 1.5 * resolution_hz {
                warnings.push(format!(
                    "the lines at {:.3} and {:.3} Hz are {:.3} Hz apart, closer than 1.5× the record's resolution ({resolution_hz:.3} Hz = 1/record): their amplitudes are uncertain; lengthen simulation.duration_s",
                    w[0],
                    w[1],
                    w[1] - w[0]
                ));
            }
        }
    }
    let lever = point.norm() > 1e-9;
    let line_results: Vec<LineResult> = match &fitted {
        None => Vec::new(),
        Some(r) => groups
            .iter()
            .enumerate()
            .map(|(li, g)| {
                let amp = |chans: std::ops::Range<usize>| -> f64 {
                    let c: Vec<Complex64> = chans.map(|ch| r.phasors[ch][li]).collect();
                    vector_amplitude(&c)
                };
                let has_force = g.iter().any(|l| l.kind != HarmonicKind::RadialTorque);
                let has_torque = g.iter().any(|l| l.kind == HarmonicKind::RadialTorque);
                let carries_moment = has_torque || (has_force && lever);
                let (tf, rf, tm, rm) = (amp(0..3), amp(6..9), amp(3..6), amp(9..12));
                let db = |a: f64, b: f64| (a > 0.0 && b > 0.0).then(|| 20.0 * (a / b).log10());
                LineResult {
                    frequency_hz: g[0].frequency_hz,
                    lines: g.clone(),
                    carries_force: has_force,
                    carries_moment,
                    transmitted_force_n: tf,
                    rigid_force_n: rf,
                    force_attenuation_db: if has_force { db(tf, rf) } else { None },
                    transmitted_moment_n_m: tm,
                    rigid_moment_n_m: rm,
                    moment_attenuation_db: if carries_moment { db(tm, rm) } else { None },
                    acceleration_m_s2: amp(12..15),
                }
            })
            .collect(),
    };
    // Band RMS: each line once, in the band holding its frequency, plus the broadband
    // power away from the lines.
    let line_power = |li: usize, chans: std::ops::Range<usize>| -> f64 {
        fitted.as_ref().map_or(0.0, |r| {
            chans.map(|ch| 0.5 * r.phasors[ch][li].norm_sqr()).sum()
        })
    };
    let broadband = |chans: std::ops::Range<usize>, b: [f64; 2]| -> f64 {
        chans
            .map(|ch| {
                spectrum.psd.get(ch).map_or(0.0, |p| {
                    band_power_excluding_lines(&spectrum.frequencies_hz, p, b[0], b[1], &freqs)
                })
            })
            .sum()
    };
    // The lines in band `b` (each counted once, in the band holding its frequency).
    let line_freqs = &freqs;
    let in_band = |b: [f64; 2]| {
        (0..line_freqs.len()).filter(move |&i| line_freqs[i] >= b[0] && line_freqs[i] < b[1])
    };
    // The RMS of channels `chans` in band `b` (the wrench's and the sensors' alike).
    let band_rms = |b: [f64; 2], chans: std::ops::Range<usize>| -> f64 {
        let lp: f64 = in_band(b).map(|i| line_power(i, chans.clone())).sum();
        (lp + broadband(chans, b)).sqrt()
    };
    let bands = settings
        .bands_hz
        .iter()
        .map(|&b| {
            let rms = |chans| band_rms(b, chans);
            BandRms {
                band_hz: b,
                force_n: rms(0..3),
                moment_n_m: rms(3..6),
                acceleration_m_s2: rms(12..15),
                rigid_force_n: rms(6..9),
                rigid_moment_n_m: rms(9..12),
                lines: in_band(b).count(),
            }
        })
        .collect();
    let rigid_moves = matches!(model.isolator().base, BaseKind::Free(_));
    let sensors = settings
        .sensors
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let c = sensor_channel(k);
            let levels = |f: &dyn Fn(std::ops::Range<usize>) -> f64| SensorLevels {
                acceleration_m_s2: f(c..c + 3),
                angular_rate_rad_s: f(c + 3..c + 6),
                jitter_rad: f(c + 6..c + 9),
                rigid_acceleration_m_s2: f(c + 9..c + 12),
                rigid_angular_rate_rad_s: f(c + 12..c + 15),
                rigid_jitter_rad: f(c + 15..c + 18),
            };
            let lines = match &fitted {
                None => Vec::new(),
                Some(r) => (0..groups.len())
                    .map(|li| {
                        let amp = |chans: std::ops::Range<usize>| -> f64 {
                            let v: Vec<Complex64> = chans.map(|ch| r.phasors[ch][li]).collect();
                            vector_amplitude(&v)
                        };
                        (freqs[li], levels(&amp))
                    })
                    .collect(),
            };
            let bands = settings
                .bands_hz
                .iter()
                .map(|&b| {
                    (
                        b,
                        levels(&|chans: std::ops::Range<usize>| band_rms(b, chans)),
                    )
                })
                .collect();
            SensorResult {
                sensor: s.clone(),
                rigid_moves,
                lines,
                bands,
            }
        })
        .collect();
    let quasi_static = fitted.as_ref().map_or_else(QuasiStatic::default, |r| {
        let v = |c: usize| Vector3::new(r.mean[c], r.mean[c + 1], r.mean[c + 2]);
        QuasiStatic {
            force_n: v(0),
            moment_n_m: v(3),
            rigid_force_n: v(6),
            rigid_moment_n_m: v(9),
        }
    });
    let mut regime = Regime::default();
    for (i, law, _) in &fluid {
        regime.steady_peak_reynolds = regime
            .steady_peak_reynolds
            .max(law.reynolds(steady_speed[*i]));
        regime.steady_peak_resistance_factor_minus_one = regime
            .steady_peak_resistance_factor_minus_one
            .max(law.factor(steady_speed[*i]) - 1.0);
        if *i == transient_speed.2 {
            regime.transient_peak_reynolds = law.reynolds(transient_speed.0);
            regime.transient_peak_resistance_factor_minus_one = law.factor(transient_speed.0) - 1.0;
            regime.transient_peak_time_s = transient_speed.1;
        }
    }
    regime.steady_peak_stroke_fraction = steady_stroke;
    let (waterfalls, waterfall_note) = match ramp {
        None => (Vec::new(), None),
        Some((spin, settings)) => {
            let at = |t: f64| crate::waterfall::speed_rpm(&spin, t);
            let (mut done, mut note) = (Vec::new(), None);
            for (name, unit, x) in [
                ("base_force", "N", &wf_force),
                ("payload_acceleration", "m/s²", &wf_accel),
            ] {
                match crate::waterfall::waterfall(name, unit, x, sdt, t_start, at, settings) {
                    Ok(w) => done.push(w),
                    Err(e) => note = Some(e.to_string()),
                }
            }
            if note.is_some() {
                done.clear();
            }
            (done, note)
        }
    };
    Ok(CmgRunResult {
        sensors,
        waterfalls,
        waterfall_note,
        sample_dt_s: sdt,
        dt_s: dt,
        steps: k,
        settle_s: t_start,
        spectrum,
        line_method,
        lines: line_results,
        bands,
        quasi_static,
        regime,
        warnings,
    })
}
