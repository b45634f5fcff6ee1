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

pub use mvis_model::transmissibility::{Kind, Method};

/// What to compute.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// Force or motion.
    pub kind: Kind,
    /// Frequencies \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// Input axes (0–5).
    pub inputs: Vec<usize>,
    /// Excitation amplitude per input axis [N, N·m, m or rad].
    pub excitation_amplitude: f64,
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
    /// Whether the stepped sine settled within `max_windows`.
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
}

/// The stepped sine refines its step until the integrator's predicted error at the
/// excitation frequency is at most this \[dB\] (a fifth of the project's 0.1 dB rule).
pub const STEPPED_SINE_ERROR_TARGET_DB: f64 = 0.02;
/// At most this many doublings of the steps per cycle for accuracy.
const MAX_ACCURACY_DOUBLINGS: usize = 3;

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
    iso.base = match kind {
        Kind::Force => BaseKind::Fixed,
        Kind::Motion => BaseKind::Prescribed,
    };
    iso
}

fn frf(lin: &LinearModel, kind: Kind, w: f64, p: &Vector3<f64>) -> Option<DMatrix<Complex64>> {
    match kind {
        Kind::Force => lin.force_transmissibility(w, p),
        Kind::Motion => lin.motion_transmissibility(w, p),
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
    Ok(())
}

/// The linear FRF at every frequency, for the requested inputs and all six outputs.
pub fn linear(isolator: &Isolator, spec: &Spec) -> Result<Vec<Point>, TransmissibilityError> {
    check(isolator, spec)?;
    let lin = model_for(isolator, spec.kind).linearise()?;
    let mut out = Vec::with_capacity(spec.frequencies_hz.len() * spec.inputs.len() * 6);
    for &f in &spec.frequencies_hz {
        let t = frf(&lin, spec.kind, TAU * f, &spec.reference_point_m)
            .ok_or(TransmissibilityError::Singular(f))?;
        push_matrix(&mut out, spec, Method::Linear, f, &t);
    }
    Ok(out)
}

fn push_matrix(out: &mut Vec<Point>, spec: &Spec, method: Method, f: f64, t: &DMatrix<Complex64>) {
    for &j in &spec.inputs {
        for o in 0..6 {
            out.push(Point {
                kind: spec.kind,
                method,
                input: j,
                output: o,
                frequency_hz: f,
                excitation_amplitude: spec.excitation_amplitude,
                value: t[(o, j)],
                thd: 0.0,
                settled: true,
                integrator_error_db: None,
                regime: None,
            });
        }
    }
}

/// Per-strut orifice data for the equivalent-linear fixed point.
fn entrance_laws(isolator: &Isolator) -> [Option<(EntranceLaw, usize)>; 6] {
    std::array::from_fn(|i| match isolator.struts[i].law {
        DamperLaw::FluidEntrance(p) => Some((EntranceLaw::new(&p), i)),
        _ => None,
    })
}

/// The equivalent-linear FRF at the excitation amplitude: for each input axis and frequency,
/// every `fluid_entrance` strut's resistance is evaluated at the amplitude of its own steady
/// orifice speed, iterated to a fixed point. Returns the points and the converged factors.
pub fn equivalent_linear(
    isolator: &Isolator,
    spec: &Spec,
) -> Result<Vec<Point>, TransmissibilityError> {
    check(isolator, spec)?;
    let iso = model_for(isolator, spec.kind);
    let laws = entrance_laws(&iso);
    let base = iso.linearise()?;
    let mut out = Vec::new();
    for &f in &spec.frequencies_hz {
        let w = TAU * f;
        for &j in &spec.inputs {
            let mut factors = [1.0; 6];
            let mut regime: Option<(f64, f64)> = None;
            let mut t = frf(&base, spec.kind, w, &spec.reference_point_m)
                .ok_or(TransmissibilityError::Singular(f))?;
            if laws.iter().any(Option::is_some) {
                for _ in 0..200 {
                    let lin = iso.linearise_with_resistance_factors(&factors)?;
                    let x = match spec.kind {
                        Kind::Force => lin.wrench_state_response(w, &spec.reference_point_m),
                        Kind::Motion => lin.base_state_response(w),
                    }
                    .ok_or(TransmissibilityError::Singular(f))?;
                    t = frf(&lin, spec.kind, w, &spec.reference_point_m)
                        .ok_or(TransmissibilityError::Singular(f))?;
                    let mut change: f64 = 0.0;
                    let mut next = factors;
                    let mut here = (0.0f64, 0.0f64);
                    for (i, law) in laws.iter().enumerate() {
                        if let Some((law, _)) = law {
                            let (o, _) = lin.layout.strut_offsets[i];
                            let q_amp = x[(o + 1, j)].norm() * spec.excitation_amplitude;
                            let u = q_amp * law.inverse_orifice_area_per_m2;
                            let c = law.factor(u);
                            here = (here.0.max(law.reynolds(u)), here.1.max(c - 1.0));
                            // Relaxed update: the map is decreasing in c, so plain iteration
                            // can oscillate.
                            next[i] = 0.5 * (factors[i] + c);
                            change = change.max((c / factors[i] - 1.0).abs());
                        }
                    }
                    factors = next;
                    regime = Some(here);
                    if change < 1e-10 {
                        break;
                    }
                }
            }
            for o in 0..6 {
                out.push(Point {
                    kind: spec.kind,
                    method: Method::EquivalentLinear,
                    input: j,
                    output: o,
                    frequency_hz: f,
                    excitation_amplitude: spec.excitation_amplitude,
                    value: t[(o, j)],
                    thd: 0.0,
                    settled: true,
                    integrator_error_db: None,
                    regime,
                });
            }
        }
    }
    Ok(out)
}

/// The nonlinear stepped sine: every (input, frequency) pair is an independent time-domain
/// run, warm-started from the linear steady state, settled until two consecutive windows'
/// fundamentals agree, then analysed by single-bin DFTs over whole cycles (fundamental and
/// harmonics 2–5). Runs in parallel; results are identical to a serial run. `on_done` is
/// called after each run; when it returns `false` the remaining runs are skipped and the
/// sweep ends with [`TransmissibilityError::Interrupted`].
pub fn stepped_sine(
    isolator: &Isolator,
    spec: &Spec,
    on_done: impl Fn() -> bool + Sync,
) -> Result<Vec<Point>, TransmissibilityError> {
    check(isolator, spec)?;
    let stop = std::sync::atomic::AtomicBool::new(false);
    let (iso, lin, dt_modes) = stepped_sine_model(isolator, spec)?;
    let jobs: Vec<(usize, f64)> = spec
        .inputs
        .iter()
        .flat_map(|&j| spec.frequencies_hz.iter().map(move |&f| (j, f)))
        .collect();
    let results: Result<Vec<Vec<Point>>, TransmissibilityError> = jobs
        .par_iter()
        .map(|&(j, f)| {
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                return Err(TransmissibilityError::Interrupted);
            }
            let r = one_sine(&iso, &lin, spec, j, f, dt_modes);
            if !on_done() {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
            }
            r
        })
        .collect();
    // Order as the linear methods: by frequency, then input, then output.
    let mut points: Vec<Point> = results?.into_iter().flatten().collect();
    points.sort_by(|a, b| {
        a.frequency_hz
            .total_cmp(&b.frequency_hz)
            .then(a.input.cmp(&b.input))
            .then(a.output.cmp(&b.output))
    });
    Ok(points)
}

fn one_sine(
    iso: &Isolator,
    lin: &LinearModel,
    spec: &Spec,
    j: usize,
    f: f64,
    dt_modes: f64,
) -> Result<Vec<Point>, TransmissibilityError> {
    let w = TAU * f;
    let period = 1.0 / f;
    let base_steps = ((period / dt_modes).ceil() as usize).max(spec.min_steps_per_cycle);
    let (steps_per_cycle, accuracy_db) = steps_for_accuracy(lin, spec, j, f, base_steps);
    let dt = period / steps_per_cycle as f64;
    let model = SimModel::new(iso.clone(), dt)?;
    let mut state = SimState::new(&model);
    let a = spec.excitation_amplitude;
    let p = spec.reference_point_m;
    // Warm start from the linear steady state x(t) = Im(X·a·e^{jωt}) at t = 0.
    let x = match spec.kind {
        Kind::Force => lin.wrench_state_response(w, &p),
        Kind::Motion => lin.base_state_response(w),
    }
    .ok_or(TransmissibilityError::Singular(f))?;
    let col = |k: usize| x[(k, j)] * a;
    let n_q = lin.layout.n_q;
    let strut_states: [StrutState; 6] = std::array::from_fn(|i| {
        let (o, k) = lin.layout.strut_offsets[i];
        let x: Vec<f64> = (o..o + k).map(|m| col(m).im).collect();
        let x_dot: Vec<f64> = (o..o + k)
            .map(|m| (col(m) * Complex64::new(0.0, w)).im)
            .collect();
        iso.struts[i].state_from_linear(&x, &x_dot)
    });
    state.set_strut_states(&model, strut_states);
    let c = iso.payload.com_m;
    let dc = Vector3::new(col(0).im, col(1).im, col(2).im);
    let theta = Vector3::new(col(3).im, col(4).im, col(5).im);
    let rot = UnitQuaternion::from_scaled_axis(theta);
    let pose = Isometry3::from_parts(Translation3::from(c + dc - rot * c), rot);
    state.set_payload_pose(&model, &pose);
    let v = Vector3::new(col(n_q).im, col(n_q + 1).im, col(n_q + 2).im);
    let om = Vector3::new(col(n_q + 3).im, col(n_q + 4).im, col(n_q + 5).im);
    let base_at = |t: f64| -> (Isometry3<f64>, Vector3<f64>, Vector3<f64>) {
        let (s, cs) = (w * t).sin_cos();
        let mut q = [0.0; 6];
        let mut qd = [0.0; 6];
        q[j] = a * s;
        qd[j] = a * w * cs;
        let rot = UnitQuaternion::from_scaled_axis(Vector3::new(q[3], q[4], q[5]));
        (
            Isometry3::from_parts(Translation3::new(q[0], q[1], q[2]), rot),
            Vector3::new(qd[0], qd[1], qd[2]),
            Vector3::new(qd[3], qd[4], qd[5]),
        )
    };
    if spec.kind == Kind::Motion {
        let (bp, bv, bw) = base_at(0.0);
        state.set_prescribed_base(&model, &bp, &bv, &bw);
    }
    state.set_payload_velocity(&model, &v, &om);

    // Settle and measure.
    let window = spec.window_cycles.max(1) * steps_per_cycle;
    let mut last: Option<[Complex64; 6]> = None;
    let mut settled = false;
    let mut harmonics = [[Complex64::new(0.0, 0.0); 5]; 6];
    let mut n = 0u64;
    // The fluid struts' (strut, law) for the regime of the measured window.
    let fluid: Vec<(usize, EntranceLaw)> = iso
        .struts
        .iter()
        .enumerate()
        .filter_map(|(i, s)| match s.law {
            DamperLaw::FluidEntrance(p) | DamperLaw::FluidLinear(p) => {
                Some((i, EntranceLaw::new(&p)))
            }
            _ => None,
        })
        .collect();
    let mut window_peak_speed = [0.0f64; 6];
    for _ in 0..spec.max_windows.max(2) {
        let mut acc = [[Complex64::new(0.0, 0.0); 5]; 6];
        window_peak_speed = [0.0; 6];
        for _ in 0..window {
            let t0 = n as f64 * dt;
            // A spinning rotor (constant momentum) is part of the isolator in both domains.
            let mut inputs = Inputs {
                internal_momentum_n_m_s: iso.internal_momentum_n_m_s,
                ..Inputs::default()
            };
            match spec.kind {
                Kind::Force => {
                    // The kick of the step from t_n uses the force at t_n (leapfrog).
                    let s = a * (w * t0).sin();
                    let mut e = [0.0; 6];
                    e[j] = s;
                    inputs.force_n = Vector3::new(e[0], e[1], e[2]);
                    inputs.torque_n_m = Vector3::new(e[3], e[4], e[5]);
                    inputs.application_point_m = Some(p);
                }
                Kind::Motion => {
                    let (bp, bv, bw) = base_at(t0 + dt);
                    inputs.base_pose = bp;
                    inputs.base_velocity_m_s = bv;
                    inputs.base_angular_velocity_rad_s = bw;
                }
            }
            let out = step(&model, &mut state, &inputs)?;
            n += 1;
            for (i, law) in &fluid {
                window_peak_speed[*i] = window_peak_speed[*i]
                    .max(out.struts[*i].flow_m3_s.abs() * law.inverse_orifice_area_per_m2);
            }
            let y: [f64; 6] = match spec.kind {
                Kind::Force => {
                    let (fo, to) = (out.base_reaction_force_n, out.base_reaction_torque_n_m);
                    [fo.x, fo.y, fo.z, to.x, to.y, to.z]
                }
                Kind::Motion => {
                    let pp = out
                        .payload_pose
                        .transform_point(&nalgebra::Point3::from(p))
                        .coords
                        - p;
                    let r = out.payload_pose.rotation.scaled_axis();
                    [pp.x, pp.y, pp.z, r.x, r.y, r.z]
                }
            };
            let phase = w * n as f64 * dt;
            for k in 0..5 {
                let e = Complex64::from_polar(1.0, -((k + 1) as f64) * phase);
                for o in 0..6 {
                    acc[o][k] += y[o] * e;
                }
            }
        }
        let scale = 2.0 / window as f64;
        for o in 0..6 {
            for k in 0..5 {
                acc[o][k] *= scale;
            }
        }
        let fund: [Complex64; 6] = std::array::from_fn(|o| acc[o][0]);
        harmonics = acc;
        if let Some(prev) = last {
            let big = fund
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max)
                .max(f64::MIN_POSITIVE);
            let change = fund
                .iter()
                .zip(&prev)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max)
                / big;
            if change <= spec.settle_tolerance {
                settled = true;
                break;
            }
        }
        last = Some(fund);
    }
    let regime = (!fluid.is_empty()).then(|| {
        fluid.iter().fold((0.0f64, 0.0f64), |(re, c), (i, law)| {
            let u = window_peak_speed[*i];
            (re.max(law.reynolds(u)), c.max(law.factor(u) - 1.0))
        })
    });
    Ok((0..6)
        .map(|o| {
            let h = &harmonics[o];
            let fund = h[0].norm();
            let thd = if fund > 0.0 {
                (h[1..].iter().map(|z| z.norm_sqr()).sum::<f64>()).sqrt() / fund
            } else {
                0.0
            };
            Point {
                kind: spec.kind,
                method: Method::TimeDomain,
                input: j,
                output: o,
                frequency_hz: f,
                excitation_amplitude: a,
                // Sine convention: y = Im(Y·e^{jωt}) has single-bin DFT −j·Y.
                value: h[0] * Complex64::new(0.0, 1.0) / a,
                thd,
                settled,
                integrator_error_db: accuracy_db,
                regime,
            }
        })
        .collect())
}

/// The work of a stepped-sine sweep, known before it starts: a point at f takes whole cycles
/// of max(1/(f·dt_modes), `min_steps_per_cycle`) steps (doubled for accuracy where needed), so
/// its cost grows as 1/f.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteppedSineWork {
    /// Steps if every point settles in three windows (the usual case with the linear warm
    /// start).
    pub expected_steps: f64,
    /// Steps if no point settles before `max_windows`: the bound.
    pub worst_steps: f64,
    /// The costliest frequency \[Hz\] and its worst-case steps.
    pub costliest_hz: f64,
    /// Worst-case steps of one run at `costliest_hz`.
    pub costliest_steps: f64,
}

/// The model a stepped sine steps, its linearisation, and the dt its modes need.
fn stepped_sine_model(
    isolator: &Isolator,
    spec: &Spec,
) -> Result<(Isolator, LinearModel, f64), TransmissibilityError> {
    let iso = model_for(isolator, spec.kind);
    let lin = iso.linearise()?;
    let dt_modes = lin
        .dt_check(1.0)
        .map_err(|e| TransmissibilityError::Sim(SimError::Modes(e)))?
        .recommended_dt_s;
    Ok((iso, lin, dt_modes))
}

/// The work bound of [`stepped_sine`] for `spec`, without running it.
pub fn stepped_sine_work(
    isolator: &Isolator,
    spec: &Spec,
) -> Result<SteppedSineWork, TransmissibilityError> {
    let (_, lin, dt_modes) = stepped_sine_model(isolator, spec)?;
    let windows = spec.max_windows.max(2) as f64;
    let mut work = SteppedSineWork {
        expected_steps: 0.0,
        worst_steps: 0.0,
        costliest_hz: 0.0,
        costliest_steps: 0.0,
    };
    for &j in &spec.inputs {
        for &f in &spec.frequencies_hz {
            let base = (1.0 / (f * dt_modes))
                .ceil()
                .max(spec.min_steps_per_cycle as f64);
            // The accuracy doublings are predicted, not run, so they are exact here (a base
            // too large for usize is far beyond any bound anyway).
            let per_cycle = if base < 1e12 {
                steps_for_accuracy(&lin, spec, j, f, base as usize).0 as f64
            } else {
                base
            };
            let window = spec.window_cycles.max(1) as f64 * per_cycle;
            work.expected_steps += 3.0f64.min(windows) * window;
            let worst = windows * window;
            work.worst_steps += worst;
            if worst > work.costliest_steps {
                work.costliest_steps = worst;
                work.costliest_hz = f;
            }
        }
    }
    Ok(work)
}

/// The steps per cycle of a force stepped-sine point: `base_steps`, doubled (at most
/// [`MAX_ACCURACY_DOUBLINGS`] times) until the integrator's predicted magnitude error is at
/// most [`STEPPED_SINE_ERROR_TARGET_DB`] on every output of input `j` within 60 dB of the
/// column's largest. Returns the steps and the predicted error.
fn steps_for_accuracy(
    lin: &LinearModel,
    spec: &Spec,
    j: usize,
    f: f64,
    base_steps: usize,
) -> (usize, Option<f64>) {
    if spec.kind != Kind::Force {
        return (base_steps, None);
    }
    let w = TAU * f;
    let p = &spec.reference_point_m;
    let Some(tc) = lin.force_transmissibility(w, p) else {
        return (base_steps, None);
    };
    let big = (0..6).map(|o| tc[(o, j)].norm()).fold(0.0, f64::max);
    let mut steps = base_steps;
    let mut last = None;
    for k in 0..=MAX_ACCURACY_DOUBLINGS {
        let dt = 1.0 / (f * steps as f64);
        let err = mvis_sim::accuracy::DiscreteScheme::for_wrench(lin, dt, p)
            .and_then(|s| s.force_transmissibility(lin, w))
            .map(|td| {
                (0..6)
                    .filter(|&o| tc[(o, j)].norm() >= 1e-3 * big)
                    .map(|o| (20.0 * (td[(o, j)].norm() / tc[(o, j)].norm()).log10()).abs())
                    .fold(0.0, f64::max)
            });
        last = err;
        match err {
            Some(e) if e > STEPPED_SINE_ERROR_TARGET_DB && k < MAX_ACCURACY_DOUBLINGS => steps *= 2,
            _ => break,
        }
    }
    (steps, last)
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
/// and stops the sweep by returning `false` (as in [`stepped_sine`]).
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
            }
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
        excitation_amplitude: req.excitation_amplitude,
        reference_point_m: req
            .reference_point_m
            .map(Vector3::from)
            .unwrap_or(isolator.payload.com_m),
        settle_tolerance: req.settle_tolerance,
        min_steps_per_cycle: req.min_steps_per_cycle,
        window_cycles: req.window_cycles,
        max_windows: req.max_windows,
    }
}

/// Curve metrics of one input/output pair.
#[derive(Clone, Debug, PartialEq)]
pub struct PairMetrics {
    /// Method.
    pub method: Method,
    /// Excitation amplitude of the curve.
    pub excitation_amplitude: f64,
    /// Input axis.
    pub input: usize,
    /// Output axis.
    pub output: usize,
    /// Peak |T| and its frequency \[Hz\].
    pub peak_magnitude: f64,
    /// Frequency of the peak \[Hz\].
    pub peak_frequency_hz: f64,
    /// First frequency above the peak where |T| falls below 1 (0 dB), log-interpolated
    /// (diagonal pairs only).
    pub corner_frequency_hz: Option<f64>,
    /// |T| in dB at the attenuation frequencies (log-interpolated; None outside the grid).
    pub attenuation_db: Vec<(f64, Option<f64>)>,
    /// Slope of |T| in dB per decade over the last decade of the grid.
    pub high_frequency_slope_db_per_decade: Option<f64>,
    /// Whether the peak, corner and attenuation values were refined on the exact FRF
    /// ([`refine_linear_metrics`]); otherwise they are read off the sweep grid.
    pub refined: bool,
}

fn interp_db(f: &[f64], db: &[f64], at: f64) -> Option<f64> {
    if f.is_empty() || at < f[0] || at > f[f.len() - 1] {
        return None;
    }
    for w in 0..f.len().saturating_sub(1) {
        if at >= f[w] && at <= f[w + 1] {
            let u = (at.ln() - f[w].ln()) / (f[w + 1].ln() - f[w].ln());
            return Some(db[w] + u * (db[w + 1] - db[w]));
        }
    }
    (f.len() == 1).then(|| db[0])
}

/// Metrics of every (method, input, output) curve in `points`.
pub fn metrics(points: &[Point], attenuation_frequencies_hz: &[f64]) -> Vec<PairMetrics> {
    let mut keys: Vec<(Method, u64, usize, usize)> = points
        .iter()
        .map(|p| {
            (
                p.method,
                p.excitation_amplitude.to_bits(),
                p.input,
                p.output,
            )
        })
        .collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|(method, amp_bits, input, output)| {
            let mut curve: Vec<&Point> = points
                .iter()
                .filter(|p| {
                    p.method == method
                        && p.excitation_amplitude.to_bits() == amp_bits
                        && p.input == input
                        && p.output == output
                })
                .collect();
            curve.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
            let f: Vec<f64> = curve.iter().map(|p| p.frequency_hz).collect();
            let mag: Vec<f64> = curve.iter().map(|p| p.value.norm()).collect();
            let db: Vec<f64> = mag.iter().map(|m| 20.0 * m.max(1e-300).log10()).collect();
            let (ipk, pk) = mag
                .iter()
                .enumerate()
                .fold((0, 0.0), |a, (i, m)| if *m > a.1 { (i, *m) } else { a });
            let corner = if input == output {
                (ipk..f.len().saturating_sub(1))
                    .find(|&i| mag[i] >= 1.0 && mag[i + 1] < 1.0)
                    .map(|i| {
                        let u = (0.0 - db[i]) / (db[i + 1] - db[i]);
                        (f[i].ln() + u * (f[i + 1].ln() - f[i].ln())).exp()
                    })
            } else {
                None
            };
            let slope = f.last().and_then(|&fmax| {
                let sel: Vec<usize> = (0..f.len()).filter(|&i| f[i] >= fmax / 10.0).collect();
                if sel.len() < 2 || f[sel[0]] >= fmax {
                    return None;
                }
                let n = sel.len() as f64;
                let xs: Vec<f64> = sel.iter().map(|&i| f[i].log10()).collect();
                let ys: Vec<f64> = sel.iter().map(|&i| db[i]).collect();
                let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
                let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
                let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
                (sxx > 0.0).then(|| sxy / sxx)
            });
            PairMetrics {
                method,
                excitation_amplitude: f64::from_bits(amp_bits),
                input,
                output,
                peak_magnitude: pk,
                peak_frequency_hz: f.get(ipk).copied().unwrap_or(0.0),
                corner_frequency_hz: corner,
                attenuation_db: attenuation_frequencies_hz
                    .iter()
                    .map(|&a| (a, interp_db(&f, &db, a)))
                    .collect(),
                high_frequency_slope_db_per_decade: slope,
                refined: false,
            }
        })
        .collect()
}

/// Golden-section maximisation of g over [a, b] (in whatever variable g takes).
fn golden_max(g: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64, iterations: usize) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut gc, mut gd) = (g(c), g(d));
    for _ in 0..iterations {
        if gc > gd {
            b = d;
            d = c;
            gd = gc;
            c = b - r * (b - a);
            gc = g(c);
        } else {
            a = c;
            c = d;
            gc = gd;
            d = a + r * (b - a);
            gd = g(d);
        }
    }
    if gc > gd { (c, gc) } else { (d, gd) }
}

/// Refines the linear method's metrics on the exact frequency response, which is cheap:
/// the peak by golden-section search (on log f) around the grid's maximum and around every
/// rigid-body mode inside the sweep, the corner (the first 0 dB crossing above the peak) by
/// a 200-per-decade scan and bisection, and |T| at the attenuation frequencies exactly. The
/// results stay inside the sweep's frequency range. Other methods keep their grid-read
/// values (`refined = false`).
pub fn refine_linear_metrics(
    isolator: &Isolator,
    spec: &Spec,
    metrics: &mut [PairMetrics],
) -> Result<(), TransmissibilityError> {
    if !metrics.iter().any(|m| m.method == Method::Linear) {
        return Ok(());
    }
    let lin = model_for(isolator, spec.kind).linearise()?;
    let (lo, hi) = spec
        .frequencies_hz
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &f| (a.min(f), b.max(f)));
    if !(lo < hi) {
        return Ok(());
    }
    let modes = lin
        .modes()
        .map_err(|e| TransmissibilityError::Sim(SimError::Modes(e)))?;
    let mode_freqs: Vec<f64> = modes
        .rigid
        .iter()
        .map(|m| m.frequency_hz)
        .filter(|f| *f > lo && *f < hi)
        .collect();
    let p = spec.reference_point_m;
    let mag = |f: f64, o: usize, j: usize| -> f64 {
        frf(&lin, spec.kind, TAU * f, &p).map_or(0.0, |t| t[(o, j)].norm())
    };
    let mut grid = spec.frequencies_hz.clone();
    grid.sort_by(f64::total_cmp);
    for m in metrics.iter_mut().filter(|m| m.method == Method::Linear) {
        let (o, j) = (m.output, m.input);
        let g = |x: f64| mag(x.exp(), o, j);
        let mut best = (m.peak_frequency_hz, m.peak_magnitude);
        // Brackets: the grid neighbours of the grid peak, and ±20 % around each mode.
        let ipk = grid
            .iter()
            .position(|f| *f == m.peak_frequency_hz)
            .unwrap_or(0);
        let mut brackets = vec![(
            grid[ipk.saturating_sub(1)],
            grid[(ipk + 1).min(grid.len() - 1)],
        )];
        brackets.extend(
            mode_freqs
                .iter()
                .map(|f| ((f / 1.2).max(lo), (f * 1.2).min(hi))),
        );
        for (a, b) in brackets {
            if b > a {
                let (x, v) = golden_max(&g, a.ln(), b.ln(), 60);
                if v > best.1 {
                    best = (x.exp(), v);
                }
            }
        }
        m.peak_frequency_hz = best.0;
        m.peak_magnitude = best.1;
        if o == j {
            m.corner_frequency_hz = None;
            if best.1 >= 1.0 {
                let n = ((hi / best.0).log10() * 200.0).ceil().max(1.0) as usize;
                let mut prev = (best.0, best.1);
                for k in 1..=n {
                    let f = best.0 * (hi / best.0).powf(k as f64 / n as f64);
                    let v = mag(f, o, j);
                    if prev.1 >= 1.0 && v < 1.0 {
                        let (mut a, mut b) = (prev.0.ln(), f.ln());
                        for _ in 0..60 {
                            let c = 0.5 * (a + b);
                            if mag(c.exp(), o, j) >= 1.0 {
                                a = c;
                            } else {
                                b = c;
                            }
                        }
                        m.corner_frequency_hz = Some((0.5 * (a + b)).exp());
                        break;
                    }
                    prev = (f, v);
                }
            }
        }
        for (f, db) in &mut m.attenuation_db {
            if *f >= lo && *f <= hi {
                *db = Some(20.0 * mag(*f, o, j).max(1e-300).log10());
            }
        }
        m.refined = true;
    }
    Ok(())
}
