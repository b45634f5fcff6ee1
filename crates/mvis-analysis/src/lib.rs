//! # mvis-analysis
//!
//! The analyses behind the `mvis` commands: [`damper_cases`], the three-way evaluation
//! (linear closed form, equivalent-linear closed form, time domain) of the harmonic cases of
//! an `mvis damper` scenario; [`modes`], the linearised isolator's modes.
//!
//! ```
//! use mvis_analysis::damper_cases::evaluate_case;
//! use mvis_damper::DamperParams;
//! use mvis_model::{DamperCase, TimeDomainSettings};
//! let case = DamperCase { name: "t4".into(), amplitude_m: 1e-3, frequency_hz: 5.0,
//!                         params: DamperParams::PAPER_TABLE4, oil: None };
//! let r = evaluate_case(&case, &TimeDomainSettings::default()).unwrap();
//! assert!((r.equivalent_linear.steady.force_amplitude_n - 42.0).abs() < 0.42); // paper: 42 N
//! ```

pub mod campbell;
pub mod cmg_run;
pub mod damper_cases;
pub mod disturbance;
pub mod lines;
pub mod modes;
pub mod run_plan;
pub mod spectrum;
pub mod transmissibility;
pub mod waterfall;
pub mod welch;

pub use modes::{AnalysisError, ModesAnalysis, analyse_modes};
