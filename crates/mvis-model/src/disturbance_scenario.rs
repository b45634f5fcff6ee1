//! `mvis disturbance`'s input: the disturbance of a disturbance scenario or of an isolator
//! scenario, with its time grid. It sits above both scenario kinds (the resolvers of
//! `[disturbance]` and `[simulation]` know nothing of it).

use std::path::Path;

use nalgebra::Vector3;
use serde::Deserialize;

use crate::ModelError;
use crate::disturbance::{Disturbance, DisturbanceTable, resolve};

/// The disturbance of a scenario and its time grid, for `mvis disturbance`: either a
/// disturbance scenario (`[disturbance]`, `[simulation]`, `title`, `description`) or an
/// isolator scenario, which is then validated whole (every section, not only these two).
#[derive(Clone, Debug)]
pub struct DisturbanceScenario {
    /// The file.
    pub path: std::path::PathBuf,
    /// Its text.
    pub source_text: String,
    /// Title.
    pub title: String,
    /// The disturbance.
    pub disturbance: Disturbance,
    /// Duration \[s\] (default 1).
    pub duration_s: f64,
    /// Sample step \[s\] (default 1e-4).
    pub dt_s: f64,
    /// A flexible wheel (`[disturbance.wheel]`): the housing feels the rotor's disturbance
    /// through its bearings.
    pub wheel: Option<mvis_hexapod::MountedWheel>,
}

/// A disturbance scenario file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DisturbanceFile {
    title: Option<String>,
    #[allow(dead_code)]
    description: Option<String>,
    disturbance: Option<DisturbanceTable>,
    #[serde(default)]
    simulation: crate::simulation::SimulationTable,
}

/// The default sample step of `mvis disturbance` \[s\].
pub const DEFAULT_DISTURBANCE_DT_S: f64 = 1e-4;
/// The most samples `mvis disturbance` evaluates (it keeps the whole history).
pub const MAX_DISTURBANCE_SAMPLES: f64 = 5e7;

impl DisturbanceScenario {
    /// Reads a scenario's disturbance.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        Self::load_with(path, &crate::LoadOptions::default())
    }

    /// Reads a scenario's disturbance with load options (`--seed`).
    pub fn load_with(path: &Path, options: &crate::LoadOptions) -> Result<Self, ModelError> {
        let text = crate::error::read_text(path)?;
        Self::from_toml_with(path, &text, options)
    }

    /// Reads a scenario's disturbance from its text; `path` is used in messages and to
    /// resolve a harmonic table file. Validation errors carry the line and column of the
    /// field.
    pub fn from_toml(path: &Path, text: &str) -> Result<Self, ModelError> {
        Self::from_toml_with(path, text, &crate::LoadOptions::default())
    }

    /// [`Self::from_toml`] with load options.
    pub fn from_toml_with(
        path: &Path,
        text: &str,
        options: &crate::LoadOptions,
    ) -> Result<Self, ModelError> {
        match crate::kind::kind_of(path, text)? {
            crate::ScenarioKind::Isolator => {
                let sc = crate::IsolatorScenario::from_toml_with(path, text, options)?;
                if let Some(e) = wheel_on_moving_gimbal(
                    path,
                    &sc.disturbance,
                    &sc.isolator.wheel,
                    "mvis disturbance",
                ) {
                    return Err(e.located(path, text));
                }
                if matches!(sc.disturbance, Disturbance::None) {
                    return Err(ModelError::invalid(
                        path,
                        "disturbance",
                        "the scenario has no disturbance (no [disturbance] section, or kind = \"none\"): give it a CMG or a sine",
                    )
                    .located(path, text));
                }
                Self::with_grid(path, text, sc.title, sc.disturbance, sc.duration_s, sc.dt_s)
                    .map(|d| Self {
                        wheel: sc.isolator.wheel,
                        ..d
                    })
                    .map_err(|e| e.located(path, text))
            }
            crate::ScenarioKind::Damper => Err(ModelError::invalid(
                path,
                "disturbance",
                "this is a damper scenario ([damper] and [[case]]): it has no [disturbance]; use `mvis damper`",
            )),
            crate::ScenarioKind::Disturbance => {
                Self::from_toml_unlocated(path, text, options).map_err(|e| e.located(path, text))
            }
        }
    }

    fn with_grid(
        path: &Path,
        text: &str,
        title: String,
        disturbance: Disturbance,
        duration_s: f64,
        dt_s: Option<f64>,
    ) -> Result<Self, ModelError> {
        let dt_s = dt_s.unwrap_or(DEFAULT_DISTURBANCE_DT_S);
        let samples = duration_s / dt_s;
        if samples > MAX_DISTURBANCE_SAMPLES {
            return Err(ModelError::invalid(
                path,
                "simulation.duration_s",
                format!(
                    "{duration_s} s at dt_s = {dt_s} s is {samples:.3e} samples, more than the {MAX_DISTURBANCE_SAMPLES:e} `mvis disturbance` keeps"
                ),
            ));
        }
        if samples < 16.0 {
            return Err(ModelError::invalid(
                path,
                "simulation.duration_s",
                format!(
                    "{duration_s} s at dt_s = {dt_s} s is {samples:.0} samples: a spectrum needs at least 16"
                ),
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            source_text: text.to_string(),
            title,
            disturbance,
            duration_s,
            dt_s,
            wheel: None,
        })
    }

    fn from_toml_unlocated(
        path: &Path,
        text: &str,
        options: &crate::LoadOptions,
    ) -> Result<Self, ModelError> {
        let file: DisturbanceFile = toml::from_str(text).map_err(|e| {
            let mut message = e.to_string().trim_end().to_string();
            crate::error::name_the_field(&mut message, text, &e);
            ModelError::Parse {
                path: path.to_path_buf(),
                message,
            }
        })?;
        let sim = crate::simulation::resolve_simulation(path, &file.simulation)?;
        let Some(table) = &file.disturbance else {
            return Err(ModelError::invalid(
                path,
                "disturbance",
                "the file has no [disturbance] section",
            ));
        };
        let disturbance = resolve(path, table, Vector3::zeros(), options.seed)?;
        let wheel = match &disturbance {
            Disturbance::Cmg(m) => crate::disturbance::resolve_wheel(path, table, m)?,
            _ => None,
        };
        if let Some(e) = wheel_on_moving_gimbal(path, &disturbance, &wheel, "mvis disturbance") {
            return Err(e);
        }
        let title = file.title.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
        Self::with_grid(path, text, title, disturbance, sim.duration_s, sim.dt_s)
            .map(|d| Self { wheel, ..d })
    }
}

/// A flexible wheel's bearing axes are fixed in the housing, so where the time domain runs
/// (`what`: "mvis disturbance", "mvis run's time-domain CMG run") its gimbal must not turn:
/// the error at the gimbal's rate key, unlocated (`None` when the wheel or the gimbal allow).
pub fn wheel_on_moving_gimbal(
    path: &Path,
    d: &Disturbance,
    wheel: &Option<mvis_hexapod::MountedWheel>,
    what: &str,
) -> Option<ModelError> {
    let Disturbance::Cmg(m) = d else {
        return None;
    };
    if wheel.is_none() || m.spec.gimbal_rate.is_fixed() {
        return None;
    }
    let field = match m.spec.gimbal_rate {
        mvis_cmg::GimbalRate::Constant(_) => "disturbance.gimbal.rate_deg_s",
        mvis_cmg::GimbalRate::Profile(_) => "disturbance.gimbal.rate_profile",
    };
    Some(ModelError::invalid(
        path,
        field,
        format!(
            "{what} holds a flexible wheel's bearing axes fixed in the housing, so its gimbal must not turn (set the rate to 0, or remove [disturbance.wheel] for the rigid rotor, which may gimbal)"
        ),
    ))
}
