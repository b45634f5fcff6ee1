//! `mvis damper`: each harmonic case evaluated three ways.
//!
//! - **linear**: the closed form with R = R_h (no entrance effect);
//! - **equivalent_linear**: the closed form with R = c(U)·R_h at the fixed point of the steady
//!   orifice speed amplitude U (the paper's "nonlinear analytical" model);
//! - **time_domain**: the entrance-effect law integrated in time with the instantaneous R,
//!   run from rest until the cycle repeats; peak |F| of that cycle and its loop area.
//!
//! Also a history from rest for the plots and CSV: the closed-form decomposition of both
//! closed forms next to the time-domain force.

use std::f64::consts::PI;

use mvis_damper::harmonic::{SteadyCycle, run_sine, steady_cycle};
use mvis_damper::{
    DamperError, Derived, EntranceLaw, EquivalentLinear, FluidDamperModel, LinearDamper, RootCase,
    SteadyHarmonic, equivalent_linear,
};
use mvis_model::{DamperCase, TimeDomainSettings};
use rayon::prelude::*;

/// One row of a case's history from rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HistoryRow {
    /// t \[s\].
    pub t_s: f64,
    /// x \[m\].
    pub displacement_m: f64,
    /// ẋ [m/s].
    pub velocity_m_s: f64,
    /// Linear law: total force \[N\].
    pub linear_force_n: f64,
    /// Linear law: elastic force k_eq·x \[N\].
    pub linear_elastic_n: f64,
    /// Linear law: damping force c_eq·ẋ \[N\].
    pub linear_damping_n: f64,
    /// Linear law: transient force \[N\].
    pub linear_transient_n: f64,
    /// Entrance law, integrated in time: total force \[N\].
    pub entrance_force_n: f64,
    /// Entrance law, equivalent-linear: elastic force \[N\].
    pub equivalent_linear_elastic_n: f64,
    /// Entrance law, equivalent-linear: damping force \[N\].
    pub equivalent_linear_damping_n: f64,
    /// Entrance law, equivalent-linear: transient force \[N\].
    pub equivalent_linear_transient_n: f64,
    /// Entrance law, equivalent-linear: total force \[N\].
    pub entrance_equivalent_linear_force_n: f64,
    /// Entrance law, time domain: ΔP \[Pa\].
    pub entrance_pressure_difference_pa: f64,
    /// Entrance law, time domain: Q [m³/s].
    pub entrance_flow_m3_s: f64,
}

/// Time-domain summary of the steady cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeDomainResult {
    /// The steady cycle (samples, metrics, cycles run).
    pub cycle: SteadyCycle,
    /// Steps per period used.
    pub steps_per_cycle: usize,
    /// Peak orifice Reynolds number in the steady cycle.
    pub peak_reynolds: f64,
    /// Peak c − 1 in the steady cycle: how far the entrance effect moves R.
    pub peak_resistance_factor_minus_one: f64,
}

/// Everything computed for one case.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseResult {
    /// The case.
    pub case: DamperCase,
    /// Derived quantities of the linear model.
    pub derived: Derived,
    /// Root case of the linear model.
    pub root_case: RootCase,
    /// Linear steady response.
    pub linear: SteadyHarmonic,
    /// Equivalent-linear steady response.
    pub equivalent_linear: EquivalentLinear,
    /// Time-domain steady cycle.
    pub time_domain: TimeDomainResult,
    /// History from rest.
    pub history: Vec<HistoryRow>,
}

impl CaseResult {
    /// ω [rad/s].
    pub fn omega_rad_s(&self) -> f64 {
        2.0 * PI * self.case.frequency_hz
    }

    /// Elastic/damping split of the steady time-domain cycle: for x = x0·sin ωt the sample at
    /// phase π − θ has the same x and the opposite ẋ, so the part even in ẋ is
    /// (F(θ) + F(π − θ))/2 and the odd part is (F(θ) − F(π − θ))/2.
    /// Returns (phase/2π, elastic, damping) over one cycle.
    pub fn time_domain_restoring_split(&self) -> Vec<(f64, f64, f64)> {
        let s = &self.time_domain.cycle.samples;
        let n = s.len().saturating_sub(1);
        if n == 0 || !n.is_multiple_of(2) {
            return Vec::new();
        }
        (0..=n)
            .map(|k| {
                let mirror = (n / 2 + n - k) % n;
                let (a, b) = (s[k].force_n, s[mirror].force_n);
                (k as f64 / n as f64, 0.5 * (a + b), 0.5 * (a - b))
            })
            .collect()
    }
}

/// Evaluates one case.
pub fn evaluate_case(
    case: &DamperCase,
    settings: &TimeDomainSettings,
) -> Result<CaseResult, DamperError> {
    let p = &case.params;
    p.validate()?;
    let w = 2.0 * PI * case.frequency_hz;
    let x0 = case.amplitude_m;
    let linear_damper = LinearDamper::laminar(p);
    let linear = linear_damper.steady(x0, w);
    let eq = equivalent_linear(p, x0, w)?;

    let entrance_model = FluidDamperModel::entrance(p);
    let cycle = steady_cycle(
        &entrance_model,
        x0,
        w,
        settings.steps_per_cycle,
        settings.min_cycles,
        settings.max_cycles,
        settings.settle_tolerance,
    );
    let law = EntranceLaw::new(p);
    let peak_speed = cycle.peak_orifice_flow_m3_s / p.orifice_area_m2();
    let time_domain = TimeDomainResult {
        peak_reynolds: law.reynolds(peak_speed),
        peak_resistance_factor_minus_one: law.factor(peak_speed) - 1.0,
        steps_per_cycle: settings.steps_per_cycle,
        cycle,
    };

    let lin_resp = linear_damper.sine_response(x0, w);
    let eq_resp = eq.damper.sine_response(x0, w);
    let stride = settings.steps_per_cycle / settings.history_samples_per_cycle;
    let mut history =
        Vec::with_capacity(settings.history_cycles * settings.history_samples_per_cycle + 1);
    let mut k = 0usize;
    run_sine(
        &entrance_model,
        x0,
        w,
        settings.steps_per_cycle,
        settings.history_cycles,
        |s| {
            if k.is_multiple_of(stride) {
                let l = lin_resp.at(s.t_s);
                let e = eq_resp.at(s.t_s);
                history.push(HistoryRow {
                    t_s: s.t_s,
                    displacement_m: s.displacement_m,
                    velocity_m_s: s.velocity_m_s,
                    linear_force_n: l.total_n(),
                    linear_elastic_n: l.elastic_n,
                    linear_damping_n: l.damping_n,
                    linear_transient_n: l.transient_n,
                    entrance_force_n: s.force_n,
                    equivalent_linear_elastic_n: e.elastic_n,
                    equivalent_linear_damping_n: e.damping_n,
                    equivalent_linear_transient_n: e.transient_n,
                    entrance_equivalent_linear_force_n: e.total_n(),
                    entrance_pressure_difference_pa: s.pressure_difference_pa,
                    entrance_flow_m3_s: s.flow_m3_s,
                });
            }
            k += 1;
        },
    );

    Ok(CaseResult {
        case: case.clone(),
        derived: p.derived(),
        root_case: linear_damper.root_case(),
        linear,
        equivalent_linear: eq,
        time_domain,
        history,
    })
}

/// Evaluates all cases in parallel; the results are in case order and identical to a serial
/// run (each case is independent and deterministic).
pub fn evaluate_cases(
    cases: &[DamperCase],
    settings: &TimeDomainSettings,
    on_done: impl Fn(&str) + Sync,
) -> Result<Vec<CaseResult>, DamperError> {
    cases
        .par_iter()
        .map(|c| {
            let r = evaluate_case(c, settings);
            on_done(&c.name);
            r
        })
        .collect()
}
