//! Driving a time-domain damper with a prescribed sine, and measuring its steady cycle.

use std::f64::consts::PI;

use crate::{FluidDamperModel, FluidDamperState};

/// One sample of a prescribed-motion run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineSample {
    /// Time since the start \[s\].
    pub t_s: f64,
    /// Piston displacement x \[m\].
    pub displacement_m: f64,
    /// Piston velocity ẋ [m/s].
    pub velocity_m_s: f64,
    /// Resisting force F = A_P·ΔP \[N\].
    pub force_n: f64,
    /// ΔP \[Pa\].
    pub pressure_difference_pa: f64,
    /// Q [m³/s].
    pub flow_m3_s: f64,
}

/// Runs `model` from rest under x = x0·sin ωt for `cycles` periods at `steps_per_cycle`
/// steps per period, calling `sink` with every sample (the first at t = 0).
pub fn run_sine(
    model: &FluidDamperModel,
    amplitude_m: f64,
    omega_rad_s: f64,
    steps_per_cycle: usize,
    cycles: usize,
    mut sink: impl FnMut(&SineSample),
) {
    let period = 2.0 * PI / omega_rad_s;
    let dt = period / steps_per_cycle as f64;
    let mut state = FluidDamperState::default();
    let sample = |k: usize, state: &FluidDamperState| {
        // Phase from the step index within the cycle, so that long runs stay exact.
        let phase = 2.0 * PI * (k % steps_per_cycle) as f64 / steps_per_cycle as f64;
        SineSample {
            t_s: k as f64 * dt,
            displacement_m: amplitude_m * phase.sin(),
            velocity_m_s: amplitude_m * omega_rad_s * phase.cos(),
            force_n: model.force_n(state),
            pressure_difference_pa: state.pressure_difference_pa,
            flow_m3_s: state.flow_m3_s,
        }
    };
    let mut prev = sample(0, &state);
    sink(&prev);
    for k in 1..=steps_per_cycle * cycles {
        let v_end = amplitude_m
            * omega_rad_s
            * (2.0 * PI * (k % steps_per_cycle) as f64 / steps_per_cycle as f64).cos();
        model.step(&mut state, dt, prev.velocity_m_s, v_end);
        prev = sample(k, &state);
        sink(&prev);
    }
}

/// Peak force and dissipated energy of one closed cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleMetrics {
    /// max |F| over the cycle \[N\].
    pub peak_force_n: f64,
    /// Loop area ∮F dx \[J\] (trapezoidal), the energy dissipated in the cycle.
    pub energy_per_cycle_j: f64,
}

/// Metrics of one cycle given as consecutive samples, first and last at the same phase.
pub fn cycle_metrics(samples: &[SineSample]) -> CycleMetrics {
    let mut peak: f64 = 0.0;
    let mut area = 0.0;
    for pair in samples.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        peak = peak.max(b.force_n.abs());
        area += 0.5 * (a.force_n + b.force_n) * (b.displacement_m - a.displacement_m);
    }
    if let Some(first) = samples.first() {
        peak = peak.max(first.force_n.abs());
    }
    CycleMetrics {
        peak_force_n: peak,
        energy_per_cycle_j: area,
    }
}

/// The result of [`steady_cycle`].
#[derive(Clone, Debug, PartialEq)]
pub struct SteadyCycle {
    /// Samples of the last (steady) cycle, `steps_per_cycle + 1` of them.
    pub samples: Vec<SineSample>,
    /// Its metrics.
    pub metrics: CycleMetrics,
    /// Cycles run in all.
    pub cycles_run: usize,
    /// Relative change of peak and area between the last two cycles.
    pub cycle_to_cycle_change: f64,
    /// Largest mean orifice speed seen in the steady cycle [m/s].
    pub peak_orifice_flow_m3_s: f64,
}

/// Runs until the cycle repeats: at least `min_cycles`, then until two consecutive cycles
/// agree in peak force and loop area within `tolerance` (relative), or `max_cycles`.
pub fn steady_cycle(
    model: &FluidDamperModel,
    amplitude_m: f64,
    omega_rad_s: f64,
    steps_per_cycle: usize,
    min_cycles: usize,
    max_cycles: usize,
    tolerance: f64,
) -> SteadyCycle {
    let period = 2.0 * PI / omega_rad_s;
    let dt = period / steps_per_cycle as f64;
    let mut state = FluidDamperState::default();
    let mut cycle: Vec<SineSample> = Vec::with_capacity(steps_per_cycle + 1);
    let mut last: Option<CycleMetrics> = None;
    let mut change = f64::INFINITY;
    let mut cycles_run = 0;
    let sample = |k: usize, state: &FluidDamperState| {
        let phase = 2.0 * PI * k as f64 / steps_per_cycle as f64;
        SineSample {
            t_s: 0.0,
            displacement_m: amplitude_m * phase.sin(),
            velocity_m_s: amplitude_m * omega_rad_s * phase.cos(),
            force_n: model.force_n(state),
            pressure_difference_pa: state.pressure_difference_pa,
            flow_m3_s: state.flow_m3_s,
        }
    };
    while cycles_run < max_cycles.max(1) {
        cycle.clear();
        let mut prev = sample(0, &state);
        prev.t_s = cycles_run as f64 * period;
        cycle.push(prev);
        for k in 1..=steps_per_cycle {
            let v_end =
                amplitude_m * omega_rad_s * (2.0 * PI * k as f64 / steps_per_cycle as f64).cos();
            model.step(&mut state, dt, prev.velocity_m_s, v_end);
            prev = sample(k, &state);
            prev.t_s = cycles_run as f64 * period + k as f64 * dt;
            cycle.push(prev);
        }
        cycles_run += 1;
        let m = cycle_metrics(&cycle);
        if let Some(l) = last {
            let dp = (m.peak_force_n - l.peak_force_n).abs()
                / m.peak_force_n.abs().max(f64::MIN_POSITIVE);
            let de = (m.energy_per_cycle_j - l.energy_per_cycle_j).abs()
                / m.energy_per_cycle_j.abs().max(f64::MIN_POSITIVE);
            change = dp.max(de);
        }
        last = Some(m);
        if cycles_run >= min_cycles && change <= tolerance {
            break;
        }
    }
    let peak_flow = cycle.iter().map(|s| s.flow_m3_s.abs()).fold(0.0, f64::max);
    SteadyCycle {
        metrics: cycle_metrics(&cycle),
        samples: cycle,
        cycles_run,
        cycle_to_cycle_change: change,
        peak_orifice_flow_m3_s: peak_flow,
    }
}
