//! The nonlinear stepped sine in the time domain: one run per (frequency, input), warm
//! started from the linear steady state, settled window by window; its work known before it
//! starts.

use super::*;

/// The stepped sine refines its step until the integrator's predicted error at the
/// excitation frequency is at most this \[dB\] (a fifth of the project's 0.1 dB rule).
pub const STEPPED_SINE_ERROR_TARGET_DB: f64 = 0.02;
/// At most this many doublings of the steps per cycle for accuracy.
const MAX_ACCURACY_DOUBLINGS: usize = 3;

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
    sort_points(&mut points);
    Ok(points)
}

pub(super) fn one_sine(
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
    // The drive (an acceleration level becomes a/ω²); the points keep the specified
    // amplitude.
    let a = spec.drive_amplitude(f);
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
    // The six axes, then the sensor outputs (read as a sensor does: DESIGN.md §11).
    let n_out = 6 + spec.sensor_outputs.len();
    let sensors: Vec<mvis_hexapod::Sensor> = spec
        .sensor_outputs
        .iter()
        .map(|s| mvis_hexapod::Sensor {
            name: s.sensor.clone(),
            body: mvis_hexapod::SensorBody::Payload,
            point_m: Vector3::from(s.point_m),
        })
        .collect();
    // A sensor's sample time lags the step's end: the acceleration (v⁺ − v⁻)/dt is the
    // kick of the force at the step's start (a full step), the rates of symplectic Euler
    // are half a step behind the positions ([`mvis_hexapod::sensor`]).
    let lag_steps: Vec<f64> = spec
        .sensor_outputs
        .iter()
        .map(|s| match s.quantity {
            mvis_hexapod::SensorQuantity::Acceleration => 1.0,
            mvis_hexapod::SensorQuantity::AngularRate => 0.5,
            mvis_hexapod::SensorQuantity::Jitter => 0.0,
        })
        .collect();
    // The sensors' readings of a step (the six axes stay in a fixed array: the hot loop).
    let mut y_sensors = vec![0.0; spec.sensor_outputs.len()];
    let mut harmonics = vec![[Complex64::new(0.0, 0.0); 5]; n_out];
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
        let mut acc_sensors = vec![[Complex64::new(0.0, 0.0); 5]; spec.sensor_outputs.len()];
        window_peak_speed = [0.0; 6];
        for _ in 0..window {
            let t0 = n as f64 * dt;
            // A spinning rotor (constant momentum) is part of the isolator in both domains; a
            // flexible wheel's rides on its rotor.
            let mut inputs = Inputs {
                internal_momentum_n_m_s: iso
                    .wheel
                    .map_or(iso.internal_momentum_n_m_s, |w| w.momentum_n_m_s()),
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
            let axes: [f64; 6] = match spec.kind {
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
                    acc[o][k] += axes[o] * e;
                }
            }
            if !sensors.is_empty() {
                for (v, (s, so)) in y_sensors
                    .iter_mut()
                    .zip(sensors.iter().zip(&spec.sensor_outputs))
                {
                    *v = so.quantity.of(&s.read(&out, &iso.payload.com_m))[so.axis];
                }
                for (o, lag) in lag_steps.iter().enumerate() {
                    for k in 0..5 {
                        let e =
                            Complex64::from_polar(1.0, -((k + 1) as f64) * (phase - w * lag * dt));
                        acc_sensors[o][k] += y_sensors[o] * e;
                    }
                }
            }
        }
        let scale = 2.0 / window as f64;
        for h in acc.iter_mut().chain(acc_sensors.iter_mut()) {
            for z in h.iter_mut() {
                *z *= scale;
            }
        }
        // Settled on the six axes (the sensors' quantities are in other units, and the same
        // modes ring in both).
        let fund: [Complex64; 6] = std::array::from_fn(|o| acc[o][0]);
        harmonics.clear();
        harmonics.extend_from_slice(&acc);
        harmonics.extend_from_slice(&acc_sensors);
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
    Ok((0..n_out)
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
                excitation_amplitude: spec.excitation_amplitude,
                // Sine convention: y = Im(Y·e^{jωt}) has single-bin DFT −j·Y.
                value: h[0] * Complex64::new(0.0, 1.0) / a,
                thd,
                settled,
                integrator_error_db: accuracy_db,
                regime,
                stable: None,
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
pub(super) fn stepped_sine_model(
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
pub(super) fn steps_for_accuracy(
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
