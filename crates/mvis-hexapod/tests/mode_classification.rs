//! Rigid-body modes and strut internal modes are told apart by where the energy lives, not
//! by a count: an overdamped rigid-body mode (two real poles) is a rigid mode with its time
//! constant, a three-parameter strut's relaxation pole is a strut mode, and the dt check
//! says when the pole it resolves has no period.

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_hexapod::*;
use nalgebra::{Matrix3, Vector3};

fn iso(law: DamperLaw) -> Isolator {
    let hexapod = CubicGeometry {
        cube_edge_m: 0.2,
        cube_center_height_m: 0.1,
        base_plane_z_m: 0.0,
        top_plane_z_m: 0.15,
    }
    .build()
    .unwrap();
    Isolator {
        payload: MassProperties {
            mass_kg: 20.0,
            com_m: Vector3::new(0.0, 0.0, 0.1),
            inertia_kg_m2: Matrix3::from_diagonal(&Vector3::new(0.3, 0.35, 0.4)),
        },
        hexapod,
        struts: [StrutSpec {
            joint_bending_stiffness_n_m_per_rad: 0.0,
            joint_torsion_stiffness_n_m_per_rad: 0.0,
            parallel_stiffness_n_per_m: 2e4,
            law,
        }; 6],
        base: BaseKind::Fixed,
        internal_momentum_n_m_s: Vector3::zeros(),
        wheel: None,
    }
}

/// Pins a bug: real poles carrying 99 % of the rigid-body energy were listed as strut modes
/// (ζ = 1, no frequency) while setting the dt as "the highest rigid-body-coupled mode".
#[test]
fn overdamped_rigid_modes_are_rigid_real_poles_with_time_constants() {
    // c = 1e5 N·s/m against k = 2e4 N/m and 20 kg: every DOF is overdamped (ζ ≫ 1).
    let lin = iso(DamperLaw::Dashpot {
        damping_n_s_per_m: 1e5,
    })
    .linearise()
    .unwrap();
    let modes = lin.modes().unwrap();
    assert!(modes.strut.is_empty(), "dashpots have no internal states");
    assert_eq!(
        modes.rigid.len(),
        12,
        "six overdamped DOFs: twelve real poles"
    );
    for m in &modes.rigid {
        assert!(m.is_real(), "{m:?}");
        assert!((m.damping_ratio - 1.0).abs() < 1e-12);
        assert!(m.time_constant_s().unwrap() > 0.0);
        assert!(m.rigid_energy_fraction > 0.99);
    }
    // The dt check resolves the fastest real pole and says so.
    let dt = lin.dt_check_with(&modes, 1e-5);
    let fastest = modes
        .rigid
        .iter()
        .map(|m| m.eigenvalue.norm())
        .fold(0.0, f64::max);
    assert_eq!(dt.real_pole_time_constant_s, Some(1.0 / fastest));
    assert!(dt.limiting_pole().contains("real pole"));
}

#[test]
fn relaxation_poles_of_three_parameter_struts_are_strut_modes() {
    let lin = iso(DamperLaw::ThreeParameter {
        series_stiffness_n_per_m: 1e5,
        damping_n_s_per_m: 400.0,
    })
    .linearise()
    .unwrap();
    let modes = lin.modes().unwrap();
    assert_eq!(modes.rigid.len(), 6, "{:?}", modes.rigid);
    assert!(modes.rigid.iter().all(|m| !m.is_real()));
    assert_eq!(modes.strut.len(), 6);
    assert!(modes.strut.iter().all(|m| m.is_real()));
    // Without the payload (a strut relaxing on its own) the pole would be −k_b/c: each
    // relaxation pole lies between the parallel-and-series creep rate and that.
    for m in &modes.strut {
        let s = -m.eigenvalue.re;
        assert!(s > 0.0 && s < 1e5 / 400.0 * 1.01, "{m:?}");
    }
}

/// A strut maps its linear states to its time-domain state by name: each state of the
/// state-space form lands in the `StrutState` field of the same name (the stepped sine's warm
/// start asked the state count instead, which silently fits any law with as many states).
#[test]
fn a_strut_maps_each_linear_state_to_the_time_domain_field_of_its_name() {
    let laws = [
        DamperLaw::Dashpot {
            damping_n_s_per_m: 10.0,
        },
        DamperLaw::ThreeParameter {
            series_stiffness_n_per_m: 5e4,
            damping_n_s_per_m: 40.0,
        },
        DamperLaw::FluidLinear(mvis_damper::DamperParams::PAPER_TABLE4),
        DamperLaw::FluidEntrance(mvis_damper::DamperParams::PAPER_TABLE4),
    ];
    for law in laws {
        let spec = StrutSpec {
            joint_bending_stiffness_n_m_per_rad: 0.0,
            joint_torsion_stiffness_n_m_per_rad: 0.0,
            parallel_stiffness_n_per_m: 2e4,
            law,
        };
        let ss = spec.state_space();
        let n = ss.state_names.len();
        let x: Vec<f64> = (0..n).map(|k| 1.5 + k as f64).collect();
        let x_dot: Vec<f64> = (0..n).map(|k| -7.0 - k as f64).collect();
        let s = spec.state_from_linear(&x, &x_dot);
        let field = |name: &str| match name {
            "dashpot_elongation_m" => s.dashpot_elongation_m,
            "pressure_difference_pa" => s.fluid.pressure_difference_pa,
            "flow_m3_s" => s.fluid.flow_m3_s,
            other => panic!("unmapped state {other}"),
        };
        for (k, name) in ss.state_names.iter().enumerate() {
            assert_eq!(field(name), x[k], "{law:?}: {name}");
        }
        // The flow's rate is the derivative of the flow state.
        if let Some(k) = ss.state_names.iter().position(|n| *n == "flow_m3_s") {
            assert_eq!(s.fluid.flow_rate_m3_s2, x_dot[k]);
        }
        if n == 0 {
            assert_eq!(s, StrutState::default());
        }
    }
}
