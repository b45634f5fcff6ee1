//! # mvis-sim
//!
//! Time-domain simulation of the hexapod isolator on rapier3d-f64: the payload (and a free
//! bus) as rapier rigid bodies, the six struts as force elements computed from the exact
//! current geometry every step, each advancing its own damper state.
//!
//! MuJoCo-style split: an immutable [`SimModel`] and a mutable [`SimState`], stepped with
//! [`step`]. Measured rapier pitfalls handled here (DESIGN.md §4):
//! - one solver iteration per step (`num_solver_iterations = 1`): with the default 4 substeps
//!   a force held across substeps makes the scheme gain energy; with 1 it is symplectic Euler;
//! - bodies never sleep (`can_sleep(false)`), or micro-vibration would freeze;
//! - the velocity and angular-velocity clamps are disabled;
//! - rapier's API is glam; conversion to nalgebra happens in [`convert`] only.
//!
//! Step order (t_n → t_n+1): apply the strut tensions f_n (from the geometry and damper
//! states at t_n), the disturbance wrench and the gyroscopic torques (implicit midpoint, so
//! that the rotor's ω × h does no work: [`gyroscopic_torque`]); rapier steps (a kick and a
//! drift: symplectic Euler, which with forces at t_n is the leapfrog scheme); the new
//! geometry gives δ_n+1; each damper advances with its elongation linear over the step (its
//! rate the secant (δ_n+1 − δ_n)/dt, exactly what the drift did), and the tensions f_n+1 are
//! computed for the next step. For the fluid and three-parameter laws the scheme is second
//! order in dt; a dashpot's force uses the rate of the step that ends at t_n (first order).
//! [`accuracy`] predicts the scheme's error at any step and frequency.
//!
//! A flexible wheel ([`mvis_hexapod::Isolator::wheel`]) adds the rotor's bearing coordinates,
//! integrated with the payload in one coupled update ([`rotor`]).
//!
//! Assumptions and limitations: rigid payload and bus; massless struts; no gravity (orbit);
//! dt must give ≥ 100–200 steps per period of every mode and excitation of interest
//! ([`check_dt`], [`accuracy`]).
//!
//! ```
//! use mvis_hexapod::*;
//! use mvis_sim::{SimModel, SimState, Inputs, step};
//! use nalgebra::{Matrix3, Vector3};
//! let hexapod = CubicGeometry { cube_edge_m: 0.2, cube_center_height_m: 0.1,
//!     base_plane_z_m: 0.0, top_plane_z_m: 0.15 }.build().unwrap();
//! let strut = StrutSpec { joint_bending_stiffness_n_m_per_rad: 0.0, joint_torsion_stiffness_n_m_per_rad: 0.0, parallel_stiffness_n_per_m: 2e4,
//!     law: DamperLaw::Dashpot { damping_n_s_per_m: 20.0 } };
//! let isolator = Isolator { payload: MassProperties { mass_kg: 20.0,
//!     com_m: Vector3::new(0.0, 0.0, 0.2), inertia_kg_m2: Matrix3::from_diagonal_element(0.3) },
//!     hexapod, struts: [strut; 6], base: BaseKind::Fixed, internal_momentum_n_m_s: Vector3::zeros(),
//!     wheel: None };
//! let model = SimModel::new(isolator, 1e-4).unwrap();
//! let mut state = SimState::new(&model);
//! let mut inputs = Inputs::default();
//! inputs.force_n = Vector3::new(0.0, 0.0, 1.0);
//! for _ in 0..100 { step(&model, &mut state, &inputs).unwrap(); }
//! assert!(state.payload_pose().translation.vector.z > 0.0);
//! ```

pub mod accuracy;
pub mod convert;
pub use mvis_hexapod::linear::DtCheck;
pub mod rotor;
mod world;

pub use rotor::{BlockedRotor, RotorModel, RotorState};
pub use world::{
    BodyKinematics, Inputs, SimError, SimModel, SimState, StepOutput, StrutOutput, check_dt,
    gyroscopic_torque, step,
};
