//! Reproduction of the damper paper's tables (Ma et al., Tables 2 and 4).
//!
//! D = 25 mm, L = 50 mm, ρ = 903 kg/m³, β = 100 MPa, x0 = 1 mm throughout.

#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::PI;

use mvis_damper::{
    DamperParams, EntranceLaw, LinearDamper, entrance::resistance_factor_from_reynolds,
    equivalent_linear,
};

fn table2(nu_cst: f64) -> DamperParams {
    DamperParams {
        orifice_length_m: 0.030,
        kinematic_viscosity_cst: nu_cst,
        ..DamperParams::PAPER_TABLE4
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[test]
fn table2_linear_force_amplitudes_within_0p7_percent() {
    let w = 2.0 * PI * 50.0;
    for (nu, paper) in [
        (700.0, 1772.0),
        (800.0, 1812.0),
        (900.0, 1841.0),
        (1000.0, 1873.0),
    ] {
        let f = LinearDamper::laminar(&table2(nu))
            .steady(1e-3, w)
            .force_amplitude_n;
        assert!(
            rel(f, paper) < 0.007,
            "{nu} cSt: {f:.1} N vs paper {paper} N"
        );
    }
    // The first three agree to 0.05 %; the paper's 1000 cSt entry is 0.6 % above the model.
    let f = LinearDamper::laminar(&table2(700.0))
        .steady(1e-3, w)
        .force_amplitude_n;
    assert!((f - 1772.2).abs() < 0.1, "{f}");
}

#[test]
fn table2_model_is_3_to_5_percent_above_cfd() {
    let w = 2.0 * PI * 50.0;
    for (nu, cfd) in [
        (700.0, 1721.0),
        (800.0, 1745.0),
        (900.0, 1764.0),
        (1000.0, 1783.0),
    ] {
        let f = LinearDamper::laminar(&table2(nu))
            .steady(1e-3, w)
            .force_amplitude_n;
        let err = f / cfd - 1.0;
        assert!((0.025..0.055).contains(&err), "{nu} cSt: {err:.4}");
    }
}

#[test]
fn table4_linear_within_1_percent() {
    let p = DamperParams::PAPER_TABLE4;
    for (hz, paper) in [(1.0, 7.0), (5.0, 35.0), (50.0, 361.0)] {
        let f = LinearDamper::laminar(&p)
            .steady(1e-3, 2.0 * PI * hz)
            .force_amplitude_n;
        assert!(rel(f, paper) < 0.01, "{hz} Hz: {f:.2} N vs paper {paper} N");
    }
}

#[test]
fn table4_equivalent_linear_within_1_percent() {
    let p = DamperParams::PAPER_TABLE4;
    for (hz, paper) in [(5.0, 42.0), (50.0, 751.0)] {
        let eq = equivalent_linear(&p, 1e-3, 2.0 * PI * hz).expect("solves");
        let f = eq.steady.force_amplitude_n;
        assert!(rel(f, paper) < 0.01, "{hz} Hz: {f:.2} N vs paper {paper} N");
        // It is a fixed point: c evaluated at the speed it produces.
        let law = EntranceLaw::new(&p);
        assert!(
            rel(
                law.factor(eq.orifice_speed_amplitude_m_s),
                eq.resistance_factor
            ) < 1e-14
        );
    }
}

/// Dampers whose switch between the branches of the entrance law lies within the orifice
/// speeds the tests sweep (1e-4 to 500 m/s).
fn entrance_law_dampers() -> [DamperParams; 3] {
    [
        DamperParams::PAPER_TABLE4,
        table2(1000.0),
        DamperParams {
            orifice_diameter_m: 5e-3,
            ..DamperParams::PAPER_TABLE4
        },
    ]
}

#[test]
fn closed_form_entrance_factor_equals_langhaar_definition() {
    // c = 1 + α1·u^(3/4) (or α2·u) against the literal Re/ξ' form, across both branches.
    for p in entrance_law_dampers() {
        let law = EntranceLaw::new(&p);
        for k in 0..200 {
            let u = 1e-4 * 1.08f64.powi(k);
            let a = law.factor(u);
            let b = resistance_factor_from_reynolds(&p, u);
            assert!(rel(a, b) < 1e-12, "u = {u}: {a} vs {b}");
        }
        // The branches almost meet at L_g/(Re·d) = 0.058.
        let u = law.switch_speed_m_s;
        let jump = law.factor(u * (1.0 + 1e-12)) - law.factor(u * (1.0 - 1e-12));
        assert!(jump.abs() < 0.0045 * (law.factor(u) - 1.0), "jump {jump}");
    }
}

#[test]
fn resistance_for_flow_equals_factor_of_orifice_speed() {
    // The time-domain step reaches R from Q through constants folded for the flow; it must
    // be c(|Q|/A_g)·R_h, on both branches and for either sign of Q (relative 1e-14: a few
    // roundings apart). Flows within 1e-9 of the switch are skipped, where rounding may pick
    // the other branch.
    for p in entrance_law_dampers() {
        let law = EntranceLaw::new(&p);
        let ag = p.orifice_area_m2();
        let rh = p.laminar_resistance_pa_s_m3();
        let mut branches = [0, 0];
        for k in 0..200 {
            let u = 1e-4 * 1.08f64.powi(k);
            if rel(u, law.switch_speed_m_s) < 1e-9 {
                continue;
            }
            branches[usize::from(u >= law.switch_speed_m_s)] += 1;
            for q in [u * ag, -u * ag] {
                let a = law.resistance_for_flow(q);
                let b = rh * law.factor(u);
                assert!(rel(a, b) < 1e-14, "Q = {q}: {a} vs {b}");
            }
        }
        assert!(branches[0] > 0 && branches[1] > 0, "{branches:?}");
        assert_eq!(law.resistance_for_flow(0.0), rh);
    }
}
