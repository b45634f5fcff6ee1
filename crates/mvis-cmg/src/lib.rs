//! # mvis-cmg
//!
//! The source of the micro-vibration: a control moment gyroscope (or a reaction wheel, its
//! gimbal fixed) on the payload. Static and dynamic imbalance, Masterson-style empirical
//! harmonics with seeded phases, band-limited broadband noise, and the rotor momentum that
//! makes the payload a gyrostat. Pure: no rapier, no I/O (the harmonic CSV is parsed from
//! text).
//!
//! ```
//! use mvis_cmg::CmgSpec;
//! use nalgebra::Vector3;
//! let wheel = CmgSpec::hr16_100(Vector3::new(0.0, 0.0, 0.1)).build().unwrap();
//! let s = wheel.evaluate(0.0123);
//! assert!((s.force_n.norm() - 1.895).abs() < 0.01);   // U_s·Ω² at 6000 rpm
//! assert!((s.torque_n_m.norm() - 0.608).abs() < 0.01); // U_d·Ω²
//! ```

pub mod fastmath;
pub mod model;
pub mod rng;
pub mod stepper;

pub use model::{
    Broadband, CmgModel, CmgSpec, DisturbanceSample, GimbalRate, Harmonic, HarmonicKind, Line,
    SpinProfile, parse_harmonics_csv,
};
pub use stepper::CmgStepper;

/// Errors of the disturbance model.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CmgError {
    /// A parameter is invalid.
    #[error("{field}: {reason}")]
    Invalid {
        /// The field (scenario path under `[disturbance]`).
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// A harmonic table is malformed.
    #[error("line {line}: {reason}")]
    Csv {
        /// 1-based line.
        line: usize,
        /// Why.
        reason: String,
    },
}
