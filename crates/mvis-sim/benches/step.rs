//! Time-step benchmarks (issue target: one full step, rapier plus six `fluid_entrance` struts
//! plus force application, ≤ 4 µs median), next to a bare rapier step of the same body so the
//! struts' overhead is visible; and the same step with a flexible wheel's coupled update.
#![allow(missing_docs, clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use mvis_damper::DamperParams;
use mvis_hexapod::{DamperLaw, Isolator};
use mvis_sim::{Inputs, SimModel, SimState, step};
use nalgebra::Vector3;
use rapier3d_f64::glamx::{DMat3, DVec3};
use rapier3d_f64::prelude::{
    BroadPhaseBvh, CCDSolver, ColliderSet, ImpulseJointSet, IntegrationParameters, IslandManager,
    MultibodyJointSet, NarrowPhase, PhysicsPipeline, RigidBodyBuilder, RigidBodySet, SoftBodySet,
};

fn isolator(law: DamperLaw) -> Isolator {
    Isolator::cmg_example(law)
}

fn bench(c: &mut Criterion) {
    let damper = DamperParams {
        piston_diameter_m: 0.008,
        chamber_length_m: 0.05,
        orifice_diameter_m: 0.0012,
        orifice_length_m: 0.01,
        density_kg_m3: 960.0,
        kinematic_viscosity_cst: 100.0,
        bulk_modulus_pa: 1e9,
    };
    let mut g = c.benchmark_group("sim_step");
    for (name, law) in [
        ("fluid_entrance_x6", DamperLaw::FluidEntrance(damper)),
        ("fluid_linear_x6", DamperLaw::FluidLinear(damper)),
        (
            "dashpot_x6",
            DamperLaw::Dashpot {
                damping_n_s_per_m: 10.0,
            },
        ),
    ] {
        let model = SimModel::new(isolator(law), 1e-5).unwrap();
        let mut state = SimState::new(&model);
        let mut k = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                // A 100 Hz, 2 N disturbance so that every strut moves each step.
                k += 1;
                let s = (std::f64::consts::TAU * 100.0 * k as f64 * 1e-5).sin();
                let inputs = Inputs {
                    force_n: Vector3::new(2.0 * s, 1.0 * s, 0.5 * s),
                    ..Inputs::default()
                };
                black_box(step(&model, &mut state, black_box(&inputs)).unwrap().struts[0].tension_n)
            })
        });
    }
    // A flexible wheel (issue 15): the same fluid hexapod with the example rotor on its
    // bearings at 600 rad/s, its imbalance-like force on the rotor: the coupled update's cost.
    {
        let mut iso = isolator(DamperLaw::FluidEntrance(damper));
        iso.wheel = Some(mvis_hexapod::MountedWheel {
            wheel: mvis_hexapod::Wheel::example(0.02),
            center_m: Vector3::new(0.0, 0.0, 0.12),
            spin_axis: Vector3::z(),
            spin_rate_rad_s: 600.0,
        });
        let h = iso.wheel.unwrap().momentum_n_m_s();
        let model = SimModel::new(iso, 1e-5).unwrap();
        let mut state = SimState::new(&model);
        let mut k = 0u64;
        g.bench_function("flexible_wheel_fluid_entrance_x6", |b| {
            b.iter(|| {
                k += 1;
                let (s, c) = (600.0 * k as f64 * 1e-5).sin_cos();
                let inputs = Inputs {
                    force_n: Vector3::new(2.0 * c, 2.0 * s, 0.0),
                    wrench_on_rotor: true,
                    internal_momentum_n_m_s: h,
                    ..Inputs::default()
                };
                black_box(step(&model, &mut state, black_box(&inputs)).unwrap().struts[0].tension_n)
            })
        });
    }
    // The bare rapier step: the same body, one solver iteration, a force and a torque applied.
    g.bench_function("bare_rapier", |b| {
        let mut bodies = RigidBodySet::new();
        let inertia = DMat3::from_cols(
            DVec3::new(0.42, 0.008, -0.004),
            DVec3::new(0.008, 0.45, 0.006),
            DVec3::new(-0.004, 0.006, 0.36),
        );
        let h = bodies.insert(
            RigidBodyBuilder::dynamic()
                .additional_mass_properties(
                    rapier3d_f64::prelude::MassProperties::with_inertia_matrix(
                        DVec3::new(0.002, -0.001, 0.1),
                        24.0,
                        inertia,
                    ),
                )
                .can_sleep(false)
                .allow_fast_rotation(true)
                .build(),
        );
        let params = IntegrationParameters {
            dt: 1e-5,
            num_solver_iterations: 1,
            ..Default::default()
        };
        let (mut pipeline, mut islands, mut bp, mut np) = (
            PhysicsPipeline::new(),
            IslandManager::new(),
            BroadPhaseBvh::new(),
            NarrowPhase::new(),
        );
        let (mut colliders, mut ij, mut mj, mut sb, mut ccd) = (
            ColliderSet::new(),
            ImpulseJointSet::new(),
            MultibodyJointSet::new(),
            SoftBodySet::new(),
            CCDSolver::new(),
        );
        b.iter(|| {
            let rb = &mut bodies[h];
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_force(DVec3::new(0.0, 0.0, 1e-3), false);
            rb.add_torque(DVec3::new(1e-4, 0.0, 0.0), false);
            pipeline.step(
                DVec3::ZERO,
                &params,
                &mut islands,
                &mut bp,
                &mut np,
                &mut bodies,
                &mut colliders,
                &mut ij,
                &mut mj,
                &mut sb,
                &mut ccd,
                &(),
                &(),
            );
            black_box(bodies[h].translation().z)
        })
    });
    g.finish();

    let mut g = c.benchmark_group("linear");
    let iso = isolator(DamperLaw::FluidEntrance(damper));
    g.bench_function("linearise_and_modes_fluid", |b| {
        b.iter(|| black_box(iso.linearise().unwrap().modes().unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
