//! The `mvis damper` scenario: one damper and a list of harmonic cases.
//!
//! ```toml
//! title = "Paper Table 4"                # optional
//!
//! [damper]                               # all seven fields required
//! piston_diameter_m = 0.025              # D [m]
//! chamber_length_m = 0.050               # L [m]; each chamber holds A_P·L
//! orifice_diameter_m = 0.002             # d [m]
//! orifice_length_m = 0.010               # L_g [m]
//! density_kg_m3 = 903.0                  # ρ [kg/m³]
//! kinematic_viscosity_cst = 200.0        # ν [cSt] = 1e-6 m²/s
//! bulk_modulus_pa = 100e6                # β [Pa]
//!
//! [[case]]                               # one or more
//! name = "5hz"                           # used for file names: [A-Za-z0-9_.-]
//! amplitude_m = 1e-3                     # x0 [m]
//! frequency_hz = 5.0                     # f [Hz]
//! # any [damper] field may be overridden here, e.g. orifice_diameter_m = 0.0012
//!
//! [time_domain]                          # optional, defaults shown
//! steps_per_cycle = 2000                 # time-domain steps per excitation period
//! history_cycles = 5                     # length of the CSV/plot history from rest
//! history_samples_per_cycle = 200        # CSV rows per period
//! min_cycles = 5                         # settle at least this many periods …
//! max_cycles = 2000                      # … and at most this many
//! settle_tolerance = 1e-9                # until peak and loop area repeat to this
//! ```

use std::path::{Path, PathBuf};

use mvis_damper::{DamperError, DamperParams, entrance::LAMINAR_REYNOLDS_LIMIT};
use serde::Deserialize;

use crate::ModelError;

/// One `[[case]]`: a harmonic excitation, optionally overriding damper fields.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseTable {
    /// Case name, used in file names.
    pub name: String,
    /// x0 \[m\].
    pub amplitude_m: f64,
    /// f \[Hz\].
    pub frequency_hz: f64,
    /// Override of D \[m\].
    pub piston_diameter_m: Option<f64>,
    /// Override of L \[m\].
    pub chamber_length_m: Option<f64>,
    /// Override of d \[m\].
    pub orifice_diameter_m: Option<f64>,
    /// Override of L_g \[m\].
    pub orifice_length_m: Option<f64>,
    /// Override of ρ [kg/m³].
    pub density_kg_m3: Option<f64>,
    /// Override of ν \[cSt\].
    pub kinematic_viscosity_cst: Option<f64>,
    /// Override of β \[Pa\].
    pub bulk_modulus_pa: Option<f64>,
    /// Override of the oil's temperature \[°C\] (the `[damper]` table's reference and VTC).
    pub temperature_c: Option<f64>,
}

/// The optional `[time_domain]` table.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeDomainTable {
    /// Steps per excitation period (default 2000).
    pub steps_per_cycle: Option<usize>,
    /// Periods of history from rest written to CSV and plots (default 5).
    pub history_cycles: Option<usize>,
    /// CSV rows per period (default 200; must divide `steps_per_cycle`).
    pub history_samples_per_cycle: Option<usize>,
    /// Minimum periods before the steady cycle is taken (default 5).
    pub min_cycles: Option<usize>,
    /// Maximum periods (default 2000).
    pub max_cycles: Option<usize>,
    /// Relative cycle-to-cycle change of peak and loop area that counts as steady (1e-9).
    pub settle_tolerance: Option<f64>,
}

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamperScenarioFile {
    /// Optional title for reports.
    pub title: Option<String>,
    /// Optional free text.
    pub description: Option<String>,
    /// The damper, with its oil temperature.
    pub damper: crate::damper_table::DamperTable,
    /// The cases (TOML `[[case]]`).
    #[serde(rename = "case")]
    pub cases: Vec<CaseTable>,
    /// Time-domain settings.
    #[serde(default)]
    pub time_domain: TimeDomainTable,
}

/// Validated time-domain settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeDomainSettings {
    /// Steps per period.
    pub steps_per_cycle: usize,
    /// Periods of history from rest.
    pub history_cycles: usize,
    /// History rows per period.
    pub history_samples_per_cycle: usize,
    /// Minimum settling periods.
    pub min_cycles: usize,
    /// Maximum settling periods.
    pub max_cycles: usize,
    /// Steady-cycle tolerance.
    pub settle_tolerance: f64,
}

impl Default for TimeDomainSettings {
    fn default() -> Self {
        Self {
            steps_per_cycle: 2000,
            history_cycles: 5,
            history_samples_per_cycle: 200,
            min_cycles: 5,
            max_cycles: 2000,
            settle_tolerance: 1e-9,
        }
    }
}

/// One validated case.
#[derive(Clone, Debug, PartialEq)]
pub struct DamperCase {
    /// Name.
    pub name: String,
    /// x0 \[m\].
    pub amplitude_m: f64,
    /// f \[Hz\].
    pub frequency_hz: f64,
    /// The damper with the case's overrides applied, its viscosity at the oil's temperature.
    pub params: DamperParams,
    /// The oil's temperature and law (`None`: the viscosity as given).
    pub oil: Option<mvis_damper::OilTemperature>,
}

/// A validated `mvis damper` scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct DamperScenario {
    /// The file it came from.
    pub path: PathBuf,
    /// The file's text (recorded in outputs).
    pub source_text: String,
    /// Title (the file stem if none).
    pub title: String,
    /// Cases, in file order.
    pub cases: Vec<DamperCase>,
    /// Time-domain settings.
    pub time_domain: TimeDomainSettings,
    /// Physically doubtful but accepted inputs.
    pub warnings: Vec<String>,
}

impl DamperScenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = crate::error::read_text(path)?;
        Self::from_toml(path, &text)
    }

    /// Validates scenario text; `path` is used in messages only.
    /// Validation errors carry the line and column of the field.
    pub fn from_toml(path: &Path, text: &str) -> Result<Self, ModelError> {
        crate::kind::kind_of(path, text)?;
        Self::from_toml_unlocated(path, text).map_err(|e| e.located(path, text))
    }

    fn from_toml_unlocated(path: &Path, text: &str) -> Result<Self, ModelError> {
        let file: DamperScenarioFile = toml::from_str(text).map_err(|e| {
            crate::error::parse_error(path, text, &e, crate::error::ScenarioKind::Damper)
        })?;
        let table = file.damper;
        table
            .resolve()
            .map_err(|e| damper_error(path, "damper", e))?;
        // The cases override the damper at the reference temperature; the oil's temperature
        // (the table's, or the case's own) then sets the viscosity.
        let base = table.at_reference();
        if file.cases.is_empty() {
            return Err(ModelError::invalid(
                path,
                "case",
                "at least one [[case]] is required",
            ));
        }
        let mut cases = Vec::with_capacity(file.cases.len());
        let mut warnings = Vec::new();
        for (i, c) in file.cases.iter().enumerate() {
            let label = format!("case[{i}] ({:?})", c.name);
            if c.name.is_empty()
                || !c
                    .name
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || "_-.".contains(ch))
            {
                return Err(ModelError::invalid(
                    path,
                    format!("{label}.name"),
                    "must be non-empty and use only letters, digits, '_', '-' and '.'",
                ));
            }
            if c.name.chars().count() > MAX_CASE_NAME_CHARS {
                return Err(ModelError::invalid(
                    path,
                    format!("{label}.name"),
                    format!(
                        "is {} characters long; it names output files, so at most {MAX_CASE_NAME_CHARS}",
                        c.name.chars().count()
                    ),
                ));
            }
            if cases.iter().any(|k: &DamperCase| k.name == c.name) {
                return Err(ModelError::invalid(
                    path,
                    format!("{label}.name"),
                    "duplicate case name",
                ));
            }
            for (field, value) in [
                ("amplitude_m", c.amplitude_m),
                ("frequency_hz", c.frequency_hz),
            ] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(ModelError::invalid(
                        path,
                        format!("{label}.{field}"),
                        format!("{value} must be finite and strictly positive"),
                    ));
                }
            }
            let oil = match (c.temperature_c, table.oil()) {
                (Some(t), oil) => {
                    let o = mvis_damper::OilTemperature {
                        temperature_c: t,
                        ..oil.unwrap_or_default()
                    };
                    o.validate().map_err(|e| damper_error(path, &label, e))?;
                    Some(o)
                }
                (None, oil) => oil,
            };
            let params = DamperParams {
                piston_diameter_m: c.piston_diameter_m.unwrap_or(base.piston_diameter_m),
                chamber_length_m: c.chamber_length_m.unwrap_or(base.chamber_length_m),
                orifice_diameter_m: c.orifice_diameter_m.unwrap_or(base.orifice_diameter_m),
                orifice_length_m: c.orifice_length_m.unwrap_or(base.orifice_length_m),
                density_kg_m3: c.density_kg_m3.unwrap_or(base.density_kg_m3),
                kinematic_viscosity_cst: c
                    .kinematic_viscosity_cst
                    .unwrap_or(base.kinematic_viscosity_cst),
                bulk_modulus_pa: c.bulk_modulus_pa.unwrap_or(base.bulk_modulus_pa),
            };
            // The typed values are checked (and warned about) as written, then the
            // viscosity at the oil's temperature.
            params
                .validate()
                .map_err(|e| damper_error(path, &label, e))?;
            warnings.extend(damper_plausibility(&label, &params));
            if let Some(o) = &oil {
                warnings.extend(o.plausibility(&label));
            }
            let params = DamperParams {
                kinematic_viscosity_cst: oil.map_or(params.kinematic_viscosity_cst, |o| {
                    o.viscosity_cst(params.kinematic_viscosity_cst)
                }),
                ..params
            };
            params
                .validate()
                .map_err(|e| damper_error(path, &label, e))?;
            if c.amplitude_m > 0.2 * params.chamber_length_m {
                warnings.push(format!(
                    "{label}: amplitude_m = {} m is {:.0} % of chamber_length_m; the model assumes a small stroke (V1 = V2 = V0)",
                    c.amplitude_m,
                    100.0 * c.amplitude_m / params.chamber_length_m
                ));
            }
            // Peak orifice Reynolds number if all piston flow went through the orifice.
            let u = params.piston_area_m2()
                * c.amplitude_m
                * 2.0
                * std::f64::consts::PI
                * c.frequency_hz
                / params.orifice_area_m2();
            let re = params.density_kg_m3 * u * params.orifice_diameter_m
                / params.dynamic_viscosity_pa_s();
            if re > LAMINAR_REYNOLDS_LIMIT {
                warnings.push(format!(
                    "{label}: orifice Reynolds number may reach {re:.0}, above the laminar limit {LAMINAR_REYNOLDS_LIMIT}; R_h and the Langhaar law assume laminar flow"
                ));
            }
            cases.push(DamperCase {
                name: c.name.clone(),
                amplitude_m: c.amplitude_m,
                frequency_hz: c.frequency_hz,
                params,
                oil,
            });
        }
        let time_domain = time_domain_settings(path, &file.time_domain)?;
        let title = file.title.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
        Ok(Self {
            path: path.to_path_buf(),
            source_text: text.to_string(),
            title,
            cases,
            time_domain,
            warnings,
        })
    }
}

fn damper_error(path: &Path, table: &str, e: DamperError) -> ModelError {
    match e {
        DamperError::InvalidParameter {
            field,
            value,
            reason,
        } => ModelError::invalid(
            path,
            format!("{table}.{field}"),
            format!("{value}: {reason}"),
        ),
    }
}

/// Memory of one history step of `mvis damper` \[bytes\] (measured: 1.12e12 bytes for 1e10
/// steps).
pub const HISTORY_BYTES_PER_STEP: f64 = 112.0;
/// The memory a case's history may take \[bytes\].
pub const MAX_HISTORY_BYTES: f64 = 2e9;
/// The most steps one case may take (a case that never settles runs `max_cycles`).
pub const MAX_CASE_STEPS: f64 = 1e10;
/// The longest case name: it names output files, and file systems allow 255 bytes.
pub const MAX_CASE_NAME_CHARS: usize = 100;

fn time_domain_settings(
    path: &Path,
    t: &TimeDomainTable,
) -> Result<TimeDomainSettings, ModelError> {
    let d = TimeDomainSettings::default();
    let s = TimeDomainSettings {
        steps_per_cycle: t.steps_per_cycle.unwrap_or(d.steps_per_cycle),
        history_cycles: t.history_cycles.unwrap_or(d.history_cycles),
        history_samples_per_cycle: t
            .history_samples_per_cycle
            .unwrap_or(d.history_samples_per_cycle),
        min_cycles: t.min_cycles.unwrap_or(d.min_cycles),
        max_cycles: t.max_cycles.unwrap_or(d.max_cycles),
        settle_tolerance: t.settle_tolerance.unwrap_or(d.settle_tolerance),
    };
    if !(20..=1_000_000).contains(&s.steps_per_cycle) {
        return Err(ModelError::invalid(
            path,
            "time_domain.steps_per_cycle",
            format!("{} is outside 20..=1000000", s.steps_per_cycle),
        ));
    }
    if s.history_samples_per_cycle == 0
        || !s
            .steps_per_cycle
            .is_multiple_of(s.history_samples_per_cycle)
    {
        return Err(ModelError::invalid(
            path,
            "time_domain.history_samples_per_cycle",
            format!(
                "{} must be positive and divide steps_per_cycle = {}",
                s.history_samples_per_cycle, s.steps_per_cycle
            ),
        ));
    }
    if s.history_cycles == 0 || s.history_cycles > 10_000 {
        return Err(ModelError::invalid(
            path,
            "time_domain.history_cycles",
            "must be in 1..=10000",
        ));
    }
    if s.min_cycles < 2 || s.max_cycles < s.min_cycles {
        return Err(ModelError::invalid(
            path,
            "time_domain.min_cycles",
            format!(
                "need 2 <= min_cycles ({}) <= max_cycles ({})",
                s.min_cycles, s.max_cycles
            ),
        ));
    }
    // Memory: the history keeps every step from rest (about 112 bytes each: a 1e10-step
    // history asked for 1.1 TB and aborted); the CSV keeps its rows.
    let history_steps = s.history_cycles as f64 * s.steps_per_cycle as f64;
    let history_bytes = history_steps * HISTORY_BYTES_PER_STEP;
    if history_bytes > MAX_HISTORY_BYTES {
        return Err(ModelError::invalid(
            path,
            "time_domain.history_cycles",
            format!(
                "history_cycles × steps_per_cycle = {} × {} = {history_steps:.3e} steps of history need about {:.1} GB per case, more than the {:.0} GB budget; lower time_domain.history_cycles or time_domain.steps_per_cycle",
                s.history_cycles,
                s.steps_per_cycle,
                history_bytes / 1e9,
                MAX_HISTORY_BYTES / 1e9
            ),
        ));
    }
    // Work: a case that never settles runs max_cycles.
    let worst_steps = s.max_cycles as f64 * s.steps_per_cycle as f64;
    if worst_steps > MAX_CASE_STEPS {
        return Err(ModelError::invalid(
            path,
            "time_domain.max_cycles",
            format!(
                "max_cycles × steps_per_cycle = {} × {} = {worst_steps:.3e} steps per case, more than the {MAX_CASE_STEPS:.0e} a case may take; lower time_domain.max_cycles (or min_cycles) or steps_per_cycle",
                s.max_cycles, s.steps_per_cycle
            ),
        ));
    }
    if !(s.settle_tolerance.is_finite() && s.settle_tolerance > 0.0) {
        return Err(ModelError::invalid(
            path,
            "time_domain.settle_tolerance",
            "must be finite and positive",
        ));
    }
    Ok(s)
}

/// Warnings for damper parameters far outside the physical range, with the likely unit
/// slip: a viscosity typed in m²/s instead of cSt, a bulk modulus in MPa instead of Pa, a
/// density in g/cm³. `field` names the table (`damper`, `strut.damper`, `case[2] …`).
pub fn damper_plausibility(field: &str, p: &DamperParams) -> Vec<String> {
    let mut w = Vec::new();
    let nu = p.kinematic_viscosity_cst;
    if !(0.1..=1e6).contains(&nu) {
        let hint = if (0.1..=1e6).contains(&(nu * 1e6)) {
            format!(
                " (if it was meant in m²/s: {nu:e} m²/s = {:e} cSt)",
                nu * 1e6
            )
        } else {
            String::new()
        };
        w.push(format!(
            "{field}.kinematic_viscosity_cst = {nu:e} cSt is outside the range of damper oils (silicone oils span about 0.65 to 1e6 cSt){hint}"
        ));
    }
    let beta = p.bulk_modulus_pa;
    if !(1e6..=1e11).contains(&beta) {
        let hint = if (1e6..=1e11).contains(&(beta * 1e6)) {
            format!(
                " (if it was meant in MPa: {beta:e} MPa = {:e} Pa)",
                beta * 1e6
            )
        } else {
            String::new()
        };
        w.push(format!(
            "{field}.bulk_modulus_pa = {beta:e} Pa is outside the plausible effective range 1e6–1e11 Pa (oils: about 1e9 Pa; bellows compliance lowers it){hint}"
        ));
    }
    let rho = p.density_kg_m3;
    if !(300.0..=3000.0).contains(&rho) {
        let hint = if (300.0..=3000.0).contains(&(rho * 1e3)) {
            format!(
                " (if it was meant in g/cm³: {rho} g/cm³ = {} kg/m³)",
                rho * 1e3
            )
        } else {
            String::new()
        };
        w.push(format!(
            "{field}.density_kg_m3 = {rho} kg/m³ is outside the range of liquids (about 300–3000 kg/m³){hint}"
        ));
    }
    if p.orifice_diameter_m >= p.piston_diameter_m {
        w.push(format!(
            "{field}.orifice_diameter_m = {} m is not smaller than piston_diameter_m = {} m: the orifice model assumes a small orifice",
            p.orifice_diameter_m, p.piston_diameter_m
        ));
    }
    w
}
