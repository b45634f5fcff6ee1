//! The time-domain step against the closed form (linear law), against an independent RK4
//! integration (entrance law), its stability at stiff parameters, and the energy balance.

#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::PI;

use mvis_damper::harmonic::{run_sine, steady_cycle};
use mvis_damper::{
    DamperParams, FluidDamperModel, FluidDamperState, LinearDamper, equivalent_linear,
};

fn max_error_vs_closed_form(
    p: &DamperParams,
    hz: f64,
    steps_per_cycle: usize,
    cycles: usize,
) -> f64 {
    let w = 2.0 * PI * hz;
    let x0 = 1e-3;
    let exact = LinearDamper::laminar(p).sine_response(x0, w);
    let scale = exact.steady.force_amplitude_n;
    let mut worst: f64 = 0.0;
    run_sine(
        &FluidDamperModel::laminar(p),
        x0,
        w,
        steps_per_cycle,
        cycles,
        |s| {
            worst = worst.max((s.force_n - exact.at(s.t_s).total_n()).abs() / scale);
        },
    );
    worst
}

#[test]
fn exact_step_matches_closed_form_in_all_root_cases() {
    let base = DamperParams::PAPER_TABLE4;
    let d = base.derived();
    let nu_crit = base.kinematic_viscosity_cst * 2.0 * d.a3_per_s2.sqrt() / d.a1_per_s;
    for nu in [200.0, 500.0, nu_crit, 5000.0] {
        let p = DamperParams {
            kinematic_viscosity_cst: nu,
            ..base
        };
        let e = max_error_vs_closed_form(&p, 50.0, 2000, 4);
        assert!(e < 2e-6, "{nu} cSt: {e:e}");
    }
}

#[test]
fn exact_step_is_second_order_in_dt() {
    let p = DamperParams::PAPER_TABLE4;
    let e1 = max_error_vs_closed_form(&p, 50.0, 200, 3);
    let e2 = max_error_vs_closed_form(&p, 50.0, 400, 3);
    let order = (e1 / e2).log2();
    assert!(
        (1.8..2.3).contains(&order),
        "order {order}: {e1:e} → {e2:e}"
    );
}

#[test]
fn stiff_damper_is_stable_and_accurate_at_rigid_body_steps() {
    // ν chosen so that A1 = 1e5 1/s (strongly overdamped, fast pole at ≈ −1e5 1/s).
    let base = DamperParams::PAPER_TABLE4;
    let nu = base.kinematic_viscosity_cst * 1e5 / base.derived().a1_per_s;
    let p = DamperParams {
        kinematic_viscosity_cst: nu,
        ..base
    };
    assert!((p.derived().a1_per_s / 1e5 - 1.0).abs() < 1e-12);
    let model = FluidDamperModel::laminar(&p);
    let hz = 1.0;
    let w = 2.0 * PI * hz;
    let exact = LinearDamper::laminar(&p).steady(1e-3, w);
    for dt in [1e-6_f64, 1e-5, 1e-4, 1e-3, 1e-2] {
        // Steady amplitude after 3 s, whatever dt (A1·dt from 0.1 to 1000).
        let steps = (3.0 / dt).round() as usize;
        let mut state = FluidDamperState::default();
        let mut peak: f64 = 0.0;
        for k in 0..steps {
            let t0 = k as f64 * dt;
            let (v0, v1) = (1e-3 * w * (w * t0).cos(), 1e-3 * w * (w * (t0 + dt)).cos());
            model.step(&mut state, dt, v0, v1);
            assert!(state.pressure_difference_pa.is_finite());
            if t0 >= 2.0 {
                peak = peak.max(model.force_n(&state).abs());
            }
        }
        // Sampling a sine at dt misses its peak by at most 1 − cos(ω·dt/2).
        let sampling = 1.0 - (0.5 * w * dt).cos();
        let err = (peak / exact.force_amplitude_n - 1.0).abs();
        assert!(
            err < 1e-6 + sampling + 2.0 * (w * dt).powi(2),
            "dt = {dt}: {err:e}"
        );
    }
}

/// RK4 of the entrance-law ODE at a tiny step: an independent integration of the same
/// equations (instantaneous R, no freezing, no exact exponentials).
fn rk4_entrance_force(p: &DamperParams, x0: f64, w: f64, t_end: f64, h: f64) -> Vec<(f64, f64)> {
    let law = mvis_damper::EntranceLaw::new(p);
    let k1 = p.compliance_gain_pa_per_m3();
    let k2 = p.inertance_gain_m4_per_kg();
    let ap = p.piston_area_m2();
    let f = |t: f64, z: [f64; 2]| {
        let v = x0 * w * (w * t).cos();
        [
            k1 * (ap * v - z[1]),
            k2 * (z[0] - law.resistance_for_flow(z[1]) * z[1]),
        ]
    };
    let n = (t_end / h).round() as usize;
    let mut z = [0.0; 2];
    let mut out = Vec::with_capacity(n + 1);
    out.push((0.0, 0.0));
    for k in 0..n {
        let t = k as f64 * h;
        let a = f(t, z);
        let b = f(t + 0.5 * h, [z[0] + 0.5 * h * a[0], z[1] + 0.5 * h * a[1]]);
        let c = f(t + 0.5 * h, [z[0] + 0.5 * h * b[0], z[1] + 0.5 * h * b[1]]);
        let d = f(t + h, [z[0] + h * c[0], z[1] + h * c[1]]);
        z[0] += h / 6.0 * (a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0]);
        z[1] += h / 6.0 * (a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1]);
        out.push(((k + 1) as f64 * h, ap * z[0]));
    }
    out
}

#[test]
fn entrance_law_step_matches_independent_rk4() {
    // Paper Table 4 at 50 Hz: c reaches ≈ 2.3, a strongly nonlinear case.
    let p = DamperParams::PAPER_TABLE4;
    let (x0, hz) = (1e-3, 50.0);
    let w = 2.0 * PI * hz;
    let reference = rk4_entrance_force(&p, x0, w, 0.06, 1e-7);
    let spc = 4000;
    let stride = 1e-7_f64;
    let mut worst: f64 = 0.0;
    let mut peak: f64 = 0.0;
    run_sine(&FluidDamperModel::entrance(&p), x0, w, spc, 3, |s| {
        let k = (s.t_s / stride).round() as usize;
        if let Some(&(t, f)) = reference.get(k)
            && (t - s.t_s).abs() < 1e-12
        {
            worst = worst.max((s.force_n - f).abs());
            peak = peak.max(f.abs());
        }
    });
    // 4000 steps per cycle: within 1e-4 of the peak force everywhere, transient included.
    assert!(worst / peak < 1e-4, "worst {worst} N of peak {peak} N");
}

#[test]
fn entrance_law_converges_in_dt_at_second_order() {
    let p = DamperParams::PAPER_TABLE4;
    let w = 2.0 * PI * 50.0;
    let run = |spc| {
        steady_cycle(
            &FluidDamperModel::entrance(&p),
            1e-3,
            w,
            spc,
            10,
            400,
            1e-12,
        )
        .metrics
    };
    let (a, b, c) = (run(500), run(1000), run(2000));
    let e1 = (a.energy_per_cycle_j - c.energy_per_cycle_j).abs();
    let e2 = (b.energy_per_cycle_j - c.energy_per_cycle_j).abs();
    // Richardson: with second order, (a − c)/(b − c) = (4 − 1/4·…) ≈ 5.
    let ratio = e1 / e2;
    assert!(ratio > 3.5, "ratio {ratio}: {a:?} {b:?} {c:?}");
}

#[test]
fn loop_area_equals_pi_c_omega_x0_squared_for_linear_law() {
    for (nu, hz) in [(200.0, 5.0), (200.0, 50.0), (500.0, 50.0), (1000.0, 20.0)] {
        let p = DamperParams {
            kinematic_viscosity_cst: nu,
            ..DamperParams::PAPER_TABLE4
        };
        let w = 2.0 * PI * hz;
        let cyc = steady_cycle(&FluidDamperModel::laminar(&p), 1e-3, w, 2000, 5, 500, 1e-10);
        let expected = LinearDamper::laminar(&p).steady(1e-3, w).energy_per_cycle_j;
        let err = (cyc.metrics.energy_per_cycle_j / expected - 1.0).abs();
        assert!(err < 1e-3, "{nu} cSt {hz} Hz: {err:e}");
    }
}

#[test]
fn entrance_time_domain_converges_to_equivalent_linear_at_small_amplitude() {
    let p = DamperParams::PAPER_TABLE4;
    let w = 2.0 * PI * 50.0;
    let mut gaps = Vec::new();
    for x0 in [1e-3, 1e-5, 1e-7] {
        let eq = equivalent_linear(&p, x0, w).expect("solves");
        let cyc = steady_cycle(&FluidDamperModel::entrance(&p), x0, w, 2000, 5, 500, 1e-10);
        let gap = (cyc.metrics.peak_force_n / eq.steady.force_amplitude_n - 1.0).abs();
        gaps.push(gap);
    }
    // Large at 1 mm (the non-sinusoidal force of Fig. 26), tiny at 0.1 µm.
    assert!(gaps[0] > 0.02, "{gaps:?}");
    assert!(gaps[1] < gaps[0] && gaps[2] < gaps[1], "{gaps:?}");
    assert!(gaps[2] < 1e-4, "{gaps:?}");
}

#[test]
fn design_md_table4_time_domain_peaks() {
    // DESIGN.md §2: time-domain peak of the steady cycle 41.7 N (5 Hz) and 715.6 N (50 Hz).
    let p = DamperParams::PAPER_TABLE4;
    for (hz, expected) in [(5.0, 41.7), (50.0, 715.6)] {
        let w = 2.0 * PI * hz;
        let cyc = steady_cycle(
            &FluidDamperModel::entrance(&p),
            1e-3,
            w,
            4000,
            5,
            500,
            1e-10,
        );
        let f = cyc.metrics.peak_force_n;
        assert!(
            (f / expected - 1.0).abs() < 2e-3,
            "{hz} Hz: {f} N vs {expected} N"
        );
    }
}
