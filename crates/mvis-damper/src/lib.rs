//! # mvis-damper
//!
//! The single-tube fluid viscous damper of Ma et al. ("Nonlinear dynamic characteristics of a
//! micro-vibration fluid viscous damper"), the force law of every mvis strut.
//!
//! | module | what |
//! |---|---|
//! | [`params`] | geometry and oil in SI, derived R_h, A_P, A_g, V0, K0, A1, A3, Ω_F, Δ, root case |
//! | [`linear`] | H(s) = F/X, k_eq(ω), c_eq(ω), the closed-form sine response from rest in all three root cases |
//! | [`entrance`] | Langhaar's entrance-effect factor c(u) and the equivalent-linear fixed point |
//! | [`time_domain`] | the (ΔP, Q) state model with an exact stiff-stable step |
//!
//! Assumptions and limitations (paper §2): small stroke (V1 = V2 = V0), laminar orifice flow,
//! constant bulk modulus and viscosity, no cavitation, lumped oil column. The entrance
//! factor follows Langhaar's law with the exponent corrected to 3/4 (see [`entrance`]).
//!
//! ```
//! use mvis_damper::{DamperParams, LinearDamper, equivalent_linear};
//! let p = DamperParams::PAPER_TABLE4;
//! let w = 2.0 * std::f64::consts::PI * 50.0;
//! let linear = LinearDamper::laminar(&p).steady(1e-3, w);
//! let nonlinear = equivalent_linear(&p, 1e-3, w).unwrap();
//! assert!((linear.force_amplitude_n - 361.5).abs() < 0.5);          // paper Table 4: 361 N
//! assert!((nonlinear.steady.force_amplitude_n - 751.0).abs() < 7.5); // paper Table 4: 751 N
//! ```

pub mod entrance;
mod error;
pub mod linear;
pub mod params;
pub mod thermal;
pub mod time_domain;

pub use entrance::{EntranceLaw, EquivalentLinear, FlowAnchor, equivalent_linear};
pub use error::DamperError;
pub use linear::{ForceDecomposition, LinearDamper, SineResponse, SteadyHarmonic, TransientTerms};
pub use params::{DamperParams, Derived, RootCase};
pub use thermal::OilTemperature;
pub use time_domain::{FluidDamperModel, FluidDamperState, ResistanceLaw};
pub mod harmonic;
