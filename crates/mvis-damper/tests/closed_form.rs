//! The closed-form sine response against an independent numerical integration of the state
//! equations (classical RK4 at a step far below every time scale), in all three root cases.
//! Tolerance: 1e-6 of the force amplitude at every sample, transient included.

#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::PI;

use mvis_damper::{DamperParams, LinearDamper, RootCase};

/// RK4 on ż = f(t, z) for the linear (ΔP, Q) model under x = x0·sin ωt; returns F(t).
fn rk4_force_history(
    p: &DamperParams,
    x0: f64,
    w: f64,
    t_end: f64,
    samples: usize,
) -> Vec<(f64, f64)> {
    let k1 = 2.0 * p.bulk_modulus_pa / p.chamber_volume_m3();
    let k2 = p.orifice_area_m2() / (p.density_kg_m3 * p.orifice_length_m);
    let r = p.laminar_resistance_pa_s_m3();
    let ap = p.piston_area_m2();
    let f = |t: f64, z: [f64; 2]| {
        let v = x0 * w * (w * t).cos();
        [k1 * (ap * v - z[1]), k2 * (z[0] - r * z[1])]
    };
    // Step well below the fastest time scale: |λ|·h ≤ 2e-3.
    let fastest = (k2 * r).max((k1 * k2).sqrt()).max(w);
    let sample_dt = t_end / samples as f64;
    let sub = ((sample_dt * fastest / 2e-3).ceil() as usize).max(1);
    let h = sample_dt / sub as f64;
    let mut z = [0.0, 0.0];
    let mut t = 0.0;
    let mut out = vec![(0.0, 0.0)];
    for _ in 0..samples {
        for _ in 0..sub {
            let a = f(t, z);
            let b = f(t + 0.5 * h, [z[0] + 0.5 * h * a[0], z[1] + 0.5 * h * a[1]]);
            let c = f(t + 0.5 * h, [z[0] + 0.5 * h * b[0], z[1] + 0.5 * h * b[1]]);
            let d = f(t + h, [z[0] + h * c[0], z[1] + h * c[1]]);
            z[0] += h / 6.0 * (a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0]);
            z[1] += h / 6.0 * (a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1]);
            t += h;
        }
        out.push((t, ap * z[0]));
    }
    out
}

fn check_case(p: DamperParams, frequency_hz: f64, expected: RootCase) {
    let x0 = 1e-3;
    let w = 2.0 * PI * frequency_hz;
    let damper = LinearDamper::laminar(&p);
    assert_eq!(damper.root_case(), expected, "root case");
    let response = damper.sine_response(x0, w);
    let scale = response.steady.force_amplitude_n;
    let t_end = 3.0 / frequency_hz;
    let mut worst: f64 = 0.0;
    let mut transient_seen: f64 = 0.0;
    for (t, f_ref) in rk4_force_history(&p, x0, w, t_end, 600) {
        let parts = response.at(t);
        worst = worst.max((parts.total_n() - f_ref).abs() / scale);
        transient_seen = transient_seen.max(parts.transient_n.abs() / scale);
    }
    assert!(worst < 1e-6, "{expected:?}: worst relative error {worst:e}");
    // The comparison covers a transient that is not negligible.
    assert!(
        transient_seen > 1e-2,
        "{expected:?}: transient only {transient_seen:e}"
    );
    // From rest: the force starts at zero.
    assert!(response.at(0.0).total_n().abs() < 1e-9 * scale);
}

#[test]
fn complex_roots_closed_form_matches_integration() {
    // Paper Table 4: d = 2 mm, L_g = 10 mm, 200 cSt → Δ < 0.
    check_case(DamperParams::PAPER_TABLE4, 50.0, RootCase::Complex);
    check_case(DamperParams::PAPER_TABLE4, 5.0, RootCase::Complex);
}

#[test]
fn distinct_real_roots_closed_form_matches_integration() {
    // Paper Table 3 case 2: d = 2 mm, L_g = 10 mm, 500 cSt → Δ > 0 (the paper's Fig. 22).
    let p = DamperParams {
        kinematic_viscosity_cst: 500.0,
        ..DamperParams::PAPER_TABLE4
    };
    check_case(p, 50.0, RootCase::DistinctReal);
    // Strongly overdamped, with a slow and a fast pole.
    let p = DamperParams {
        kinematic_viscosity_cst: 5000.0,
        ..DamperParams::PAPER_TABLE4
    };
    check_case(p, 20.0, RootCase::DistinctReal);
}

#[test]
fn repeated_root_closed_form_matches_integration() {
    // Choose ν so that A1² = 4·A3 exactly (up to rounding).
    let base = DamperParams::PAPER_TABLE4;
    let d = base.derived();
    let nu = base.kinematic_viscosity_cst * 2.0 * d.a3_per_s2.sqrt() / d.a1_per_s;
    let p = DamperParams {
        kinematic_viscosity_cst: nu,
        ..base
    };
    check_case(p, 50.0, RootCase::Repeated);
}

#[test]
fn near_repeated_roots_are_continuous() {
    // Just either side of critical damping the transient must agree with the repeated form.
    let base = DamperParams::PAPER_TABLE4;
    let d = base.derived();
    let nu_crit = base.kinematic_viscosity_cst * 2.0 * d.a3_per_s2.sqrt() / d.a1_per_s;
    let w = 2.0 * PI * 50.0;
    let at = |nu: f64, t: f64| {
        let p = DamperParams {
            kinematic_viscosity_cst: nu,
            ..base
        };
        LinearDamper::laminar(&p)
            .sine_response(1e-3, w)
            .at(t)
            .total_n()
    };
    for t in [1e-4, 1e-3, 5e-3] {
        let c = at(nu_crit, t);
        for eps in [1e-5, -1e-5] {
            let n = at(nu_crit * (1.0 + eps), t);
            assert!(
                (n - c).abs() < 1e-3 * c.abs().max(1.0),
                "t={t} eps={eps}: {n} vs {c}"
            );
        }
    }
}

#[test]
fn limits_low_frequency_dashpot_high_frequency_oil_spring() {
    let p = DamperParams::PAPER_TABLE4;
    let damper = LinearDamper::laminar(&p);
    let c0 = p.low_frequency_damping_n_s_per_m();
    let k0 = p.oil_stiffness_n_per_m();
    // c_eq(ω) = c0·(1 + O(ω²/A3)); at ω = 1e-3 rad/s the relative gap is < 1e-12.
    let c = damper.damping_n_s_per_m(1e-3);
    assert!((c / c0 - 1.0).abs() < 1e-9, "c_eq(0) = {c}, A_P²R_h = {c0}");
    // k_eq(ω) → K0 as ω → ∞: at ω = 1e8 rad/s the gap is O(A3/ω²) < 1e-9.
    let k = damper.stiffness_n_per_m(1e8);
    assert!((k / k0 - 1.0).abs() < 1e-9, "k_eq(∞) = {k}, K0 = {k0}");
    // And H(s) → A_P²R_h·s at low frequency, → K0 at high.
    let h = damper.frequency_response(1e-3);
    assert!((h.im / 1e-3 / c0 - 1.0).abs() < 1e-9);
}
