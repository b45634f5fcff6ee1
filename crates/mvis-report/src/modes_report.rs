//! `summary.json` of `mvis modes`.

use mvis_analysis::ModesAnalysis;
use mvis_hexapod::Mode;
use mvis_model::IsolatorScenario;
use serde::Serialize;

/// One mode.
#[derive(Clone, Debug, Serialize)]
pub struct ModeJson {
    /// Undamped natural frequency |λ|/2π \[Hz\].
    pub frequency_hz: f64,
    /// Damping ratio −Re λ/|λ|.
    pub damping_ratio: f64,
    /// Payload mode shape [x, y, z, rx, ry, rz] about the COM (m, rad; unit largest entry).
    pub shape: Vec<f64>,
    /// Bus mode shape (free base only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_shape: Option<Vec<f64>>,
    /// Damped frequency Im λ/2π \[Hz\].
    pub damped_frequency_hz: f64,
    /// Re λ [1/s].
    pub eigenvalue_re_per_s: f64,
    /// Im λ [rad/s].
    pub eigenvalue_im_rad_s: f64,
    /// Share of the kinetic energy in the rigid bodies.
    pub rigid_kinetic_fraction: f64,
}

fn mode_json(m: &Mode) -> ModeJson {
    let (shape, base) = if m.shape.len() > 6 {
        (m.shape[..6].to_vec(), Some(m.shape[6..].to_vec()))
    } else {
        (m.shape.clone(), None)
    };
    ModeJson {
        frequency_hz: m.frequency_hz,
        damping_ratio: m.damping_ratio,
        shape,
        base_shape: base,
        damped_frequency_hz: m.damped_frequency_hz,
        eigenvalue_re_per_s: m.eigenvalue.re,
        eigenvalue_im_rad_s: m.eigenvalue.im,
        rigid_kinetic_fraction: m.rigid_kinetic_fraction,
    }
}

/// The dt block.
#[derive(Clone, Debug, Serialize)]
pub struct DtJson {
    /// The dt checked \[s\].
    pub dt_s: f64,
    /// Whether the scenario gave it.
    pub requested: bool,
    /// Highest frequency to resolve \[Hz\].
    pub highest_frequency_hz: f64,
    /// Steps per period at dt.
    pub steps_per_period: f64,
    /// Recommended dt \[s\].
    pub recommended_dt_s: f64,
}

/// The whole summary.
#[derive(Clone, Debug, Serialize)]
pub struct ModesSummary {
    /// `"modes"`.
    pub command: &'static str,
    /// Scenario file.
    pub scenario: String,
    /// Title.
    pub title: String,
    /// mvis version.
    pub mvis_version: &'static str,
    /// Rigid-body modes by frequency.
    pub modes: Vec<ModeJson>,
    /// Strut internal modes by frequency.
    pub strut_modes: Vec<ModeJson>,
    /// Static stiffness about the payload COM [N/m, N/rad, N·m/m, N·m/rad].
    pub stiffness_matrix_about_com: Vec<Vec<f64>>,
    /// Payload mass \[kg\] and COM \[m\].
    pub payload_mass_kg: f64,
    /// Payload COM \[m\].
    pub payload_com_m: [f64; 3],
    /// Strut laws.
    pub strut_laws: Vec<&'static str>,
    /// dt check.
    pub dt: DtJson,
    /// Warnings.
    pub warnings: Vec<String>,
}

/// Builds the summary.
pub fn modes_summary(sc: &IsolatorScenario, a: &ModesAnalysis) -> ModesSummary {
    let k = &a.stiffness_about_com;
    ModesSummary {
        command: "modes",
        scenario: sc.path.display().to_string(),
        title: sc.title.clone(),
        mvis_version: env!("CARGO_PKG_VERSION"),
        modes: a.modes.rigid.iter().map(mode_json).collect(),
        strut_modes: a.modes.strut.iter().map(mode_json).collect(),
        stiffness_matrix_about_com: (0..6)
            .map(|r| (0..6).map(|c| k[(r, c)]).collect())
            .collect(),
        payload_mass_kg: sc.isolator.payload.mass_kg,
        payload_com_m: [
            sc.isolator.payload.com_m.x,
            sc.isolator.payload.com_m.y,
            sc.isolator.payload.com_m.z,
        ],
        strut_laws: sc.isolator.struts.iter().map(|s| s.law.name()).collect(),
        dt: DtJson {
            dt_s: a.dt_s,
            requested: a.dt_requested,
            highest_frequency_hz: a.dt.highest_frequency_hz,
            steps_per_period: a.dt.steps_per_period,
            recommended_dt_s: a.dt.recommended_dt_s,
        },
        warnings: sc.warnings.clone(),
    }
}
