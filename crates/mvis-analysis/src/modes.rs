//! `mvis modes`: the linearised isolator's modes, its stiffness matrix and a dt check.

use mvis_hexapod::eigen::EigenError;
use mvis_hexapod::linear::{DtCheck, MIN_STEPS_PER_PERIOD};
use mvis_hexapod::{HexapodError, Isolator, LinearModel, Modes};
use nalgebra::Matrix6;

/// Everything `mvis modes` reports.
#[derive(Clone, Debug)]
pub struct ModesAnalysis {
    /// The linear model.
    pub linear: LinearModel,
    /// Its modes.
    pub modes: Modes,
    /// Every eigenvalue of the state matrix (conjugate pairs both listed), for a modal FRF
    /// of the same model ([`mvis_hexapod::Frf::with_poles`]).
    pub eigenvalues: Vec<num_complex::Complex64>,
    /// Static stiffness about the payload COM, Jᵀ·diag(k_a)·J.
    pub stiffness_about_com: Matrix6<f64>,
    /// The dt check at the requested dt (or the recommended one if none was given).
    pub dt: DtCheck,
    /// The dt checked \[s\].
    pub dt_s: f64,
    /// Whether a dt was requested.
    pub dt_requested: bool,
}

/// Errors of the analyses.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// The model is invalid.
    #[error(transparent)]
    Model(#[from] HexapodError),
    /// The scenario asks for something the run cannot do (bad input, located in the file).
    #[error(transparent)]
    Scenario(#[from] mvis_model::ModelError),
    /// No eigenvalue method converged (an analysis failure, not bad input).
    #[error("modes: {0}")]
    Modes(#[from] EigenError),
    /// The eigenvalues are numerically meaningless: a passive isolator has no growing mode,
    /// yet one came out (the model's time scales span more than double precision resolves).
    #[error("modes: {0}")]
    IllConditioned(String),
    /// The requested time step cannot resolve the model.
    #[error("simulation.dt_s = {}", dt_too_large_reason(*dt_s, *frequency_hz, *steps, *min, *suggested))]
    DtTooLarge {
        /// The requested step \[s\].
        dt_s: f64,
        /// The mode \[Hz\].
        frequency_hz: f64,
        /// Steps per period.
        steps: f64,
        /// The minimum.
        min: f64,
        /// The suggestion \[s\].
        suggested: f64,
    },
}

/// Why a dt cannot resolve the model, after the key: "0.02 s cannot resolve …".
pub fn dt_too_large_reason(
    dt_s: f64,
    frequency_hz: f64,
    steps: f64,
    min: f64,
    suggested: f64,
) -> String {
    format!(
        "{dt_s} s cannot resolve the highest mode ({frequency_hz:.1} Hz, {steps:.1} steps per period; at least {min} needed): use dt_s ≤ {suggested:.3e} s"
    )
}

/// The invariant of a passive isolator (springs, dampers, a gyroscopic term that does no work):
/// no eigenvalue grows. One that does (ζ < −1e-6) is round-off in a model whose time scales
/// span more than double precision resolves (an orifice 1000× too small, a 1e-9 Pa bulk
/// modulus), and every number derived from it would be wrong: an error, not a table.
pub(crate) fn passive_modes_do_not_grow(modes: &mvis_hexapod::Modes) -> Result<(), AnalysisError> {
    let all = || modes.rigid.iter().chain(&modes.strut);
    if let Some(m) = all().find(|m| {
        !(m.damping_ratio.is_finite() && m.eigenvalue.re.is_finite()) || m.damping_ratio < -1e-6
    }) {
        let time_scale = |m: &mvis_hexapod::Mode| 1.0 / m.eigenvalue.norm();
        let (fast, slow) = all()
            .filter(|m| m.eigenvalue.norm() > 0.0)
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), m| {
                (lo.min(time_scale(m)), hi.max(time_scale(m)))
            });
        return Err(AnalysisError::IllConditioned(format!(
            "an eigenvalue {:.4e}{:+.4e}i (ζ = {:.3}) grows, which no passive isolator can: the model's time scales span {fast:.3e} s to {slow:.3e} s, more than double precision resolves; check the damper parameters (orifice, bulk modulus, damping) for extreme values",
            m.eigenvalue.re, m.eigenvalue.im, m.damping_ratio
        )));
    }
    Ok(())
}

/// Linearises, finds the modes and checks dt.
pub fn analyse_modes(
    isolator: &Isolator,
    dt_s: Option<f64>,
) -> Result<ModesAnalysis, AnalysisError> {
    let linear = isolator.linearise()?;
    let eig = mvis_hexapod::eigen::eigenvalues(&linear.a)?;
    let modes = linear.modes_with(&eig)?;
    passive_modes_do_not_grow(&modes)?;
    let probe = linear.dt_check_with(&modes, 1.0);
    let dt = dt_s.unwrap_or(probe.recommended_dt_s);
    let check = linear.dt_check_with(&modes, dt);
    if check.steps_per_period < MIN_STEPS_PER_PERIOD {
        return Err(AnalysisError::DtTooLarge {
            dt_s: dt,
            frequency_hz: check.highest_frequency_hz,
            steps: check.steps_per_period,
            min: MIN_STEPS_PER_PERIOD,
            suggested: check.recommended_dt_s,
        });
    }
    Ok(ModesAnalysis {
        stiffness_about_com: isolator.static_stiffness_about_com(),
        linear,
        modes,
        eigenvalues: eig.values,
        dt: check,
        dt_s: dt,
        dt_requested: dt_s.is_some(),
    })
}
