//! Transmissibility (DESIGN.md §6): linear FRF, equivalent-linear FRF, and the nonlinear
//! stepped sine in the time domain.
//!
//! - **Force** (fixed base): T_F[o, j] = base reaction wrench about the base origin (o) per
//!   unit disturbance wrench at the reference point (j); axes fx fy fz mx my mz.
//! - **Motion** (prescribed base): T_X[o, j] = payload motion at the reference point per unit
//!   base motion at the base origin; axes x y z rx ry rz.
//!
//! Complex values use the sine convention: an input a·sin ωt produces the output
//! Im(T·a·e^{jωt}).

use std::f64::consts::TAU;

use mvis_damper::EntranceLaw;
use mvis_hexapod::{BaseKind, DamperLaw, HexapodError, Isolator, LinearModel, StrutState};
use mvis_sim::{Inputs, SimError, SimModel, SimState, step};
use nalgebra::{DMatrix, Isometry3, Translation3, UnitQuaternion, Vector3};
use num_complex::Complex64;
use rayon::prelude::*;

mod family;
mod frf;
mod harmonic_balance;
mod metrics;
mod stepped_sine;

pub use family::{AmplitudePeak, InputPeak, amplitude_peaks};
pub use frf::{equivalent_linear, linear, linear_prepared, linear_sensors};
pub use harmonic_balance::{
    DEFAULT_HARMONICS, FLOQUET_STABILITY_MARGIN, FLOQUET_STEPS_PER_HALF_PERIOD, MAX_HARMONICS,
    MAX_STEP_HALVINGS, StrutEquivalent, harmonic_balance, harmonic_balance_with, refine_peak,
    strut_equivalents,
};
pub use metrics::{
    PairMetrics, metrics, parabolic_peak, refine_linear_metrics, refine_linear_metrics_prepared,
};
pub use stepped_sine::{
    STEPPED_SINE_ERROR_TARGET_DB, SteppedSineWork, stepped_sine, stepped_sine_work,
};

pub use mvis_model::transmissibility::{Kind, Method, SensorOutput};

/// What to compute.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// Force or motion.
    pub kind: Kind,
    /// Frequencies \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// Input axes (0–5).
    pub inputs: Vec<usize>,
    /// The output axes (0–5) reported (all six unless `[transmissibility] outputs` names
    /// fewer); the methods compute all six and drop the others.
    pub outputs: Vec<usize>,
    /// Sensor outputs (payload sensors): output index 6 + position. Computed by the linear
    /// and time-domain methods only.
    pub sensor_outputs: Vec<SensorOutput>,
    /// Excitation amplitude per input axis [N, N·m, m or rad; m/s² or rad/s² with
    /// `excitation = Acceleration`].
    pub excitation_amplitude: f64,
    /// Whether a motion amplitude is a displacement or an acceleration.
    pub excitation: mvis_model::transmissibility::Excitation,
    /// Reference point, payload frame \[m\].
    pub reference_point_m: Vector3<f64>,
    /// Stepped sine: relative change of the fundamental between consecutive windows that
    /// counts as settled.
    pub settle_tolerance: f64,
    /// Stepped sine: minimum steps per excitation period.
    pub min_steps_per_cycle: usize,
    /// Stepped sine: cycles per DFT window.
    pub window_cycles: usize,
    /// Stepped sine: maximum windows before giving up settling (the last one is used and
    /// flagged).
    pub max_windows: usize,
    /// Harmonic balance: harmonics 1…H of the excitation frequency kept in every state.
    pub harmonics: usize,
}

impl Spec {
    /// The input's amplitude at `frequency_hz` as the model is driven: the wrench or base
    /// displacement [N, N·m, m or rad]; an acceleration amplitude a becomes a/ω².
    pub fn drive_amplitude(&self, frequency_hz: f64) -> f64 {
        match self.excitation {
            mvis_model::transmissibility::Excitation::Displacement => self.excitation_amplitude,
            mvis_model::transmissibility::Excitation::Acceleration => {
                self.excitation_amplitude / (TAU * frequency_hz).powi(2)
            }
        }
    }
}

/// One input/output pair at one frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Kind.
    pub kind: Kind,
    /// Method.
    pub method: Method,
    /// Input axis.
    pub input: usize,
    /// Output axis.
    pub output: usize,
    /// Frequency \[Hz\].
    pub frequency_hz: f64,
    /// Excitation amplitude [N, N·m, m or rad].
    pub excitation_amplitude: f64,
    /// Complex transmissibility (sine convention).
    pub value: Complex64,
    /// Total harmonic distortion of the output, harmonics 2–5 (0 for the linear methods).
    pub thd: f64,
    /// Whether the stepped sine settled within `max_windows`, or harmonic balance converged
    /// (`false`: a failed point, its `value` and `thd` NaN).
    pub settled: bool,
    /// Stepped sine: the integrator's predicted magnitude error at this point \[dB\] (largest
    /// over the outputs that carry signal; [`mvis_sim::accuracy`]), `None` for the other
    /// methods and for motion transmissibility.
    pub integrator_error_db: Option<f64>,
    /// The fluid struts' regime at this point: (peak orifice Reynolds number, peak c − 1)
    /// over the struts (equivalent-linear: at the fixed point's orifice-speed amplitude;
    /// stepped sine: over the measured window). `None` for the linear method and without
    /// fluid struts.
    pub regime: Option<(f64, f64)>,
    /// Harmonic balance: whether the periodic solution is stable (its Floquet multipliers);
    /// `None` for the methods that do not tell.
    pub stable: Option<bool>,
}

/// Errors.
#[derive(Debug, thiserror::Error)]
pub enum TransmissibilityError {
    /// The model is invalid.
    #[error(transparent)]
    Model(#[from] HexapodError),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A singular frequency response (undamped resonance exactly on a frequency).
    #[error("the frequency response is singular at {0} Hz")]
    Singular(f64),
    /// Bad request.
    #[error("{0}")]
    Invalid(String),
    /// The caller stopped the sweep (its progress callback returned `false`).
    #[error("the sweep was interrupted")]
    Interrupted,
}

fn model_for(isolator: &Isolator, kind: Kind) -> Isolator {
    let mut iso = isolator.clone();
    iso.base = base_for(kind);
    iso
}

/// The many-frequency FRF of `kind` at the reference point (modal, with the Hessenberg
/// fallback: [`mvis_hexapod::Frf`]).
/// `poles`: the state matrix's eigenvalues if already known (as
/// [`crate::ModesAnalysis::eigenvalues`]).
pub fn prepared_frf(
    lin: &LinearModel,
    kind: Kind,
    p: &Vector3<f64>,
    poles: Option<&[Complex64]>,
) -> mvis_hexapod::Frf {
    match kind {
        Kind::Force => lin.force_frf(p, poles),
        Kind::Motion => lin.motion_frf(p, poles),
    }
}

/// The base a transmissibility of `kind` is computed with: fixed for force, prescribed for
/// motion (whatever the scenario's own base).
pub fn base_for(kind: Kind) -> BaseKind {
    match kind {
        Kind::Force => BaseKind::Fixed,
        Kind::Motion => BaseKind::Prescribed,
    }
}

fn check(isolator: &Isolator, spec: &Spec) -> Result<(), TransmissibilityError> {
    if matches!(isolator.base, BaseKind::Free(_)) {
        return Err(TransmissibilityError::Invalid("transmissibility needs base.kind = \"fixed\" or \"prescribed\" (a free bus has no reaction to measure)".into()));
    }
    if spec
        .frequencies_hz
        .iter()
        .any(|f| !(f.is_finite() && *f > 0.0))
    {
        return Err(TransmissibilityError::Invalid(
            "frequencies must be finite and positive".into(),
        ));
    }
    if spec.inputs.iter().any(|i| *i > 5) {
        return Err(TransmissibilityError::Invalid("input axes are 0–5".into()));
    }
    if spec.outputs.iter().any(|o| *o > 5) {
        return Err(TransmissibilityError::Invalid("output axes are 0–5".into()));
    }
    Ok(())
}

/// Refuses sensor outputs for a method that does not compute them.
fn no_sensor_outputs(spec: &Spec, method: Method) -> Result<(), TransmissibilityError> {
    if spec.sensor_outputs.is_empty() {
        Ok(())
    } else {
        Err(TransmissibilityError::Invalid(format!(
            "sensor outputs are computed by the linear and time_domain methods, not {}",
            method.as_str()
        )))
    }
}

/// Keeps the six-axis points whose output is among `outputs` (and every sensor output).
fn keep_outputs(points: &mut Vec<Point>, outputs: &[usize]) {
    if outputs.len() < 6 {
        points.retain(|p| p.output >= 6 || outputs.contains(&p.output));
    }
}

/// A sensor output's value from the payload's motion phasors at its point (sine
/// convention): `translation` and `rotation` per unit input, at ω \[rad/s\]. An
/// acceleration is (jω)²·x, an angular rate jω·θ, a jitter θ.
pub fn sensor_value(
    s: &SensorOutput,
    omega_rad_s: f64,
    translation: &[Complex64; 3],
    rotation: &[Complex64; 3],
) -> Complex64 {
    let jw = Complex64::new(0.0, omega_rad_s);
    match s.quantity {
        mvis_hexapod::SensorQuantity::Acceleration => jw * jw * translation[s.axis],
        mvis_hexapod::SensorQuantity::AngularRate => jw * rotation[s.axis],
        mvis_hexapod::SensorQuantity::Jitter => rotation[s.axis],
    }
}

/// The payload-motion FRFs at each distinct sensor point (translation at the point and
/// rotation, per unit input of the spec's kind): one per entry of the returned points.
pub(crate) fn sensor_frfs(
    lin: &LinearModel,
    spec: &Spec,
    poles: Option<&[Complex64]>,
) -> Vec<([f64; 3], mvis_hexapod::Frf)> {
    let mut out: Vec<([f64; 3], mvis_hexapod::Frf)> = Vec::new();
    for s in &spec.sensor_outputs {
        if out.iter().any(|(p, _)| *p == s.point_m) {
            continue;
        }
        let at = Vector3::from(s.point_m);
        let frf = match spec.kind {
            Kind::Force => lin.compliance_frf(&spec.reference_point_m, &at, poles),
            Kind::Motion => lin.motion_frf(&at, poles),
        };
        out.push((s.point_m, frf));
    }
    out
}

/// Orders points as the linear methods give them: by frequency, then input, then output.
fn sort_points(points: &mut [Point]) {
    points.sort_by(|a, b| {
        a.frequency_hz
            .total_cmp(&b.frequency_hz)
            .then(a.input.cmp(&b.input))
            .then(a.output.cmp(&b.output))
    });
}

/// Log- or linearly spaced frequencies.
pub fn frequency_grid(start_hz: f64, stop_hz: f64, points: usize, log: bool) -> Vec<f64> {
    if points <= 1 {
        return vec![start_hz];
    }
    (0..points)
        .map(|k| {
            let u = k as f64 / (points - 1) as f64;
            if log {
                start_hz * (stop_hz / start_hz).powf(u)
            } else {
                start_hz + (stop_hz - start_hz) * u
            }
        })
        .collect()
}

/// Runs every method of a scenario's request. `on_point` is called once per stepped-sine run
/// and harmonic-balance point, and stops the sweep by returning `false` (as in
/// [`stepped_sine`]).
pub fn run_request(
    isolator: &Isolator,
    req: &mvis_model::transmissibility::TransmissibilityRequest,
    on_point: impl Fn() -> bool + Sync,
) -> Result<Vec<Point>, TransmissibilityError> {
    let mut out = Vec::new();
    for &a in &req.excitation_amplitudes {
        let spec = Spec {
            excitation_amplitude: a,
            ..spec_from_request(isolator, req)
        };
        for m in &req.methods {
            match m {
                Method::Linear => out.extend(linear(isolator, &spec)?),
                Method::EquivalentLinear => out.extend(equivalent_linear(isolator, &spec)?),
                Method::TimeDomain => out.extend(stepped_sine(isolator, &spec, &on_point)?),
                Method::HarmonicBalance => {
                    out.extend(harmonic_balance_with(isolator, &spec, &on_point)?)
                }
            }
        }
    }
    keep_outputs(&mut out, &req.outputs);
    // A point without a finite value never counts as settled, whatever the method.
    for p in &mut out {
        if !p.value.is_finite() {
            p.settled = false;
            p.stable = None;
        }
    }
    Ok(out)
}

/// The analysis spec of a scenario request.
pub fn spec_from_request(
    isolator: &Isolator,
    req: &mvis_model::transmissibility::TransmissibilityRequest,
) -> Spec {
    Spec {
        kind: req.kind,
        frequencies_hz: req.frequencies_hz.clone(),
        inputs: req.inputs.clone(),
        outputs: req.outputs.clone(),
        sensor_outputs: req.sensor_outputs.clone(),
        excitation_amplitude: req.excitation_amplitude,
        excitation: req.excitation,
        reference_point_m: req
            .reference_point_m
            .map(Vector3::from)
            .unwrap_or(isolator.payload.com_m),
        settle_tolerance: req.settle_tolerance,
        min_steps_per_cycle: req.min_steps_per_cycle,
        window_cycles: req.window_cycles,
        max_windows: req.max_windows,
        harmonics: req.harmonics,
    }
}
