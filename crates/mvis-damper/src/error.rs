use thiserror::Error;

/// Errors of the damper model. The library never panics on user input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DamperError {
    /// A parameter is out of its physical range.
    #[error("{field} = {value}: {reason}")]
    InvalidParameter {
        /// The field name as written in scenario files (with its unit suffix).
        field: &'static str,
        /// The offending value.
        value: f64,
        /// Why it is rejected.
        reason: String,
    },
}
