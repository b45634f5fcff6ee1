//! # mvis-hexapod
//!
//! The hexapod isolator as pure physics: geometry and Jacobians ([`geometry`]), strut force
//! laws with their time steps and state-space forms ([`strut`]), and the linearised isolator
//! with its modes ([`linear`]). No rapier, no I/O.
//!
//! ```
//! use mvis_hexapod::{CubicGeometry};
//! use nalgebra::Vector3;
//! let h = CubicGeometry { cube_edge_m: 0.2, cube_center_height_m: 0.1,
//!                         base_plane_z_m: 0.0, top_plane_z_m: 0.15 }.build().unwrap();
//! let k = h.stiffness_matrix(&[1e4; 6], &Vector3::new(0.0, 0.0, 0.1));
//! // About the cube centre the stiffness matrix of a cubic hexapod is diagonal.
//! let off: f64 = (0..6).flat_map(|r| (0..6).map(move |c| (r, c)))
//!     .filter(|(r, c)| r != c).map(|(r, c)| k[(r, c)].abs()).sum();
//! assert!(off < 1e-9 * k.max());
//! ```

pub mod eigen;
pub mod frf;
pub mod geometry;
pub mod isolator;
pub mod joints;
pub mod linear;
pub mod modes;
pub mod output;
pub mod sensor;
pub mod strut;
pub mod wheel;

pub use frf::{Frf, FrfMethod};
pub use geometry::{CubicGeometry, GeneralGeometry, Hexapod, StrutGeometry};
pub use isolator::{BaseKind, Isolator, MassProperties, MountedWheel};
pub use linear::{LinearModel, Mode, Modes};
pub use sensor::{Sensor, SensorBody, SensorQuantity, SensorReading};
pub use strut::{DamperLaw, Strut, StrutSpec, StrutState, StrutStateSpace};
pub use wheel::{Wheel, WheelMode, WheelModeKind, Whirl};

/// Errors of the hexapod model; the library never panics on user input.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum HexapodError {
    /// Bad geometry.
    #[error("{field}: {reason}")]
    InvalidGeometry {
        /// The field.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// Bad strut parameter.
    #[error("{field}: {reason}")]
    InvalidStrut {
        /// The field.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// Bad strut parameter in a given strut.
    #[error("strut {index}: {field}: {reason}")]
    InvalidStrutAt {
        /// Which strut.
        index: usize,
        /// The field.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// Bad wheel (rotor on bearings) parameter.
    #[error("wheel: {field}: {reason}")]
    InvalidWheel {
        /// The field, named as the scenario key.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// Bad mass properties.
    #[error("{what}: {reason}")]
    InvalidMass {
        /// `payload` or `base`.
        what: &'static str,
        /// The quantity that is wrong, named as the scenario keys are: `mass_kg`, `com_m` or
        /// `inertia_kg_m2`.
        field: &'static str,
        /// Why.
        reason: String,
    },
}

impl HexapodError {
    /// Tags a strut error with its index.
    pub fn in_strut(self, index: usize) -> Self {
        match self {
            Self::InvalidStrut { field, reason } => Self::InvalidStrutAt {
                index,
                field,
                reason,
            },
            other => other,
        }
    }
}
