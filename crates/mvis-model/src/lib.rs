//! # mvis-model
//!
//! The scenario schema: TOML files with `deny_unknown_fields` and units in every key, parsed
//! and validated into immutable models. Every error names the file, the field (as a TOML
//! path) and the reason; the library never panics on user input.
//!
//! ```
//! use mvis_model::DamperScenario;
//! let text = r#"
//! [damper]
//! piston_diameter_m = 0.025
//! chamber_length_m = 0.05
//! orifice_diameter_m = 0.002
//! orifice_length_m = 0.01
//! density_kg_m3 = 903.0
//! kinematic_viscosity_cst = 200.0
//! bulk_modulus_pa = 1e8
//! [[case]]
//! name = "50hz"
//! amplitude_m = 1e-3
//! frequency_hz = 50.0
//! "#;
//! let s = DamperScenario::from_toml("inline.toml".as_ref(), text).unwrap();
//! assert_eq!(s.cases[0].params.kinematic_viscosity_cst, 200.0);
//! let bad = text.replace("200.0", "-1.0");
//! let err = DamperScenario::from_toml("inline.toml".as_ref(), &bad).unwrap_err();
//! assert!(err.to_string().contains("damper.kinematic_viscosity_cst"));
//! ```

pub mod damper_scenario;
pub mod damper_table;
pub mod disturbance;
pub mod disturbance_scenario;
pub mod edit;
mod error;
pub mod isolator_scenario;
pub mod kind;
pub mod locate;
pub mod sensor;
pub mod simulation;
pub mod transmissibility;
pub mod urdf;

pub use damper_scenario::{DamperCase, DamperScenario, TimeDomainSettings};
pub use disturbance::Disturbance;
pub use disturbance_scenario::DisturbanceScenario;
pub use error::ModelError;
pub use isolator_scenario::IsolatorScenario;
pub use kind::{ScenarioKind, kind_of};
pub use urdf::{UrdfModel, VisualBox};

/// Options applied while a scenario is loaded, before anything is built from it (the command
/// line's `--seed`): the validated model is never mutated afterwards.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Replaces `[disturbance] seed` (the harmonic and noise phases).
    pub seed: Option<u64>,
}
