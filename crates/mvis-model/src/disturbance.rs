//! The `[disturbance]` section: a CMG (or wheel), a sine wrench, or nothing.
//!
//! ```toml
//! [disturbance]
//! kind = "cmg"                  # cmg | sine | none
//! preset = "hr16_100"           # optional: hr16_100 | cmg_example; fields below override it
//! seed = 1                      # phases of the harmonics and the noise
//! harmonics_csv = "../../models/wheel_harmonics_example.csv"   # optional, relative to the scenario
//!
//! [disturbance.rotor]
//! center_m = [0.0, 0.0, 0.1]    # payload frame (default: the payload COM)
//! spin_axis = [0.0, 0.0, 1.0]   # at gimbal angle 0
//! spin_inertia_kg_m2 = 0.159
//! speed_rpm = 6000.0            # or ramp_from_rpm, ramp_to_rpm, ramp_start_s, ramp_duration_s
//!
//! [disturbance.gimbal]
//! axis = [1.0, 0.0, 0.0]        # ⟂ spin_axis
//! initial_angle_deg = 0.0
//! rate_deg_s = 0.0              # or rate_profile = [[t_s, rate_deg_s], …] (piecewise linear)
//!
//! [disturbance.imbalance]
//! static_kg_m = 4.8e-6
//! static_phase_deg = 0.0
//! dynamic_kg_m2 = 1.54e-6
//! dynamic_phase_deg = 0.0
//!
//! [[disturbance.harmonic]]      # any number; added to harmonics_csv
//! harmonic = 2.0                # h_i
//! coefficient = 2.8e-6          # C_i [N/Hz² or N·m/Hz²]
//! kind = "radial_force"         # radial_force | axial_force | radial_torque
//!
//! [disturbance.wheel]           # optional: the rotor on its bearings (absent: rigid)
//! rotor_mass_kg = 3.0
//! transverse_inertia_kg_m2 = 0.012   # J_t about the rotor centre
//! radial_stiffness_n_per_m = 1.07e7
//! rocking_stiffness_n_m_per_rad = 4.7e3
//! axial_stiffness_n_per_m = 1.9e7    # optional: rigid axially if absent
//! damping_ratio = 0.02               # of each bearing mode at zero speed
//!
//! [disturbance.broadband]       # optional
//! force_psd_n2_per_hz = 1e-8
//! torque_psd_n2m2_per_hz = 0.0
//! band_hz = [10.0, 500.0]
//! lines = 64
//! ```
//!
//! `kind = "sine"`: `force_n` \[N\], `torque_n_m` [N·m] (amplitudes, base axes), `frequency_hz`,
//! `point_m` (payload frame, default the payload COM).

use std::path::Path;

use mvis_cmg::{
    Broadband, CmgModel, CmgSpec, GimbalRate, Harmonic, HarmonicKind, SpinProfile,
    parse_harmonics_csv,
};
use nalgebra::Vector3;
use serde::Deserialize;

use crate::ModelError;

/// `[disturbance.rotor]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorTable {
    /// \[m\], payload frame.
    pub center_m: Option<[f64; 3]>,
    /// Unit vector (normalised).
    pub spin_axis: Option<[f64; 3]>,
    /// J_s [kg·m²].
    pub spin_inertia_kg_m2: Option<f64>,
    /// Constant speed \[rpm\].
    pub speed_rpm: Option<f64>,
    /// Run-up start speed \[rpm\].
    pub ramp_from_rpm: Option<f64>,
    /// Run-up end speed \[rpm\].
    pub ramp_to_rpm: Option<f64>,
    /// Run-up start \[s\] (default 0).
    pub ramp_start_s: Option<f64>,
    /// Run-up length \[s\].
    pub ramp_duration_s: Option<f64>,
}

/// `[disturbance.wheel]`: the rotor on its bearings (DESIGN.md §12).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelTable {
    /// m_r \[kg\].
    pub rotor_mass_kg: f64,
    /// J_t about the rotor centre [kg·m²].
    pub transverse_inertia_kg_m2: f64,
    /// k_r \[N/m\].
    pub radial_stiffness_n_per_m: f64,
    /// k_θ [N·m/rad].
    pub rocking_stiffness_n_m_per_rad: f64,
    /// k_z \[N/m\] (absent: rigid axially).
    pub axial_stiffness_n_per_m: Option<f64>,
    /// ζ of each bearing mode at zero speed.
    pub damping_ratio: f64,
}

/// `[disturbance.gimbal]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GimbalTable {
    /// Axis, payload frame.
    pub axis: Option<[f64; 3]>,
    /// θ0 \[deg\].
    pub initial_angle_deg: Option<f64>,
    /// Constant rate [deg/s].
    pub rate_deg_s: Option<f64>,
    /// Piecewise-linear rate: [[t_s, rate_deg_s], …].
    pub rate_profile: Option<Vec<[f64; 2]>>,
}

/// `[disturbance.imbalance]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImbalanceTable {
    /// U_s [kg·m].
    pub static_kg_m: Option<f64>,
    /// φ_s \[deg\].
    pub static_phase_deg: Option<f64>,
    /// U_d [kg·m²].
    pub dynamic_kg_m2: Option<f64>,
    /// φ_d \[deg\].
    pub dynamic_phase_deg: Option<f64>,
}

/// `[[disturbance.harmonic]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HarmonicTable {
    /// h_i.
    pub harmonic: f64,
    /// C_i [N/Hz² or N·m/Hz²].
    pub coefficient: f64,
    /// radial_force | axial_force | radial_torque.
    pub kind: String,
}

/// `[disturbance.broadband]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BroadbandTable {
    /// [N²/Hz] per axis.
    pub force_psd_n2_per_hz: Option<f64>,
    /// [N²·m²/Hz] per axis.
    pub torque_psd_n2m2_per_hz: Option<f64>,
    /// [low, high] \[Hz\].
    pub band_hz: [f64; 2],
    /// Lines (default 64).
    pub lines: Option<usize>,
}

/// A disturbance kind (`[disturbance] kind`), parsed at the TOML boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DisturbanceKind {
    /// A CMG or wheel.
    Cmg,
    /// A sine wrench.
    Sine,
    /// Nothing applied.
    None,
}

/// A wheel preset (`[disturbance] preset`), parsed at the TOML boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WheelPreset {
    /// The HR16-100 reaction wheel (Masterson's harmonics).
    #[serde(rename = "hr16_100")]
    Hr16100,
    /// The example CMG: a 20 N·m·s rotor at 6000 rpm.
    CmgExample,
}

/// `[disturbance]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceTable {
    /// cmg | sine | none.
    pub kind: Option<DisturbanceKind>,
    /// hr16_100 | cmg_example.
    pub preset: Option<WheelPreset>,
    /// Seed (default 1).
    pub seed: Option<u64>,
    /// Harmonic table file.
    pub harmonics_csv: Option<String>,
    /// Rotor.
    pub rotor: Option<RotorTable>,
    /// The rotor's bearings (a flexible wheel).
    pub wheel: Option<WheelTable>,
    /// Gimbal.
    pub gimbal: Option<GimbalTable>,
    /// Imbalance.
    pub imbalance: Option<ImbalanceTable>,
    /// Inline harmonics.
    #[serde(rename = "harmonic", default)]
    pub harmonics: Vec<HarmonicTable>,
    /// Noise.
    pub broadband: Option<BroadbandTable>,
    /// sine: force amplitude \[N\].
    pub force_n: Option<[f64; 3]>,
    /// sine: torque amplitude [N·m].
    pub torque_n_m: Option<[f64; 3]>,
    /// sine: frequency \[Hz\].
    pub frequency_hz: Option<f64>,
    /// sine: application point, payload frame \[m\].
    pub point_m: Option<[f64; 3]>,
}

/// A resolved disturbance.
#[derive(Clone, Debug, PartialEq)]
pub enum Disturbance {
    /// Nothing applied.
    None,
    /// A wrench F·sin(2πft), T·sin(2πft) at a point.
    Sine {
        /// Force amplitude, base axes \[N\].
        force_n: Vector3<f64>,
        /// Torque amplitude, base axes [N·m].
        torque_n_m: Vector3<f64>,
        /// f \[Hz\].
        frequency_hz: f64,
        /// Application point, payload frame \[m\].
        point_m: Vector3<f64>,
    },
    /// A CMG or wheel, built (its phases drawn from the seed, its harmonics grouped): every
    /// analysis evaluates this one model; its description is `model.spec`.
    Cmg(Box<CmgModel>),
}

/// Resolves `[disturbance]`; `default_point_m` (the payload COM) is used where no rotor centre
/// or sine point is given; `seed` (the load option, `--seed`) replaces the file's seed.
pub fn resolve(
    path: &Path,
    t: &DisturbanceTable,
    default_point_m: Vector3<f64>,
    seed: Option<u64>,
) -> Result<Disturbance, ModelError> {
    let kind = t.kind.unwrap_or(if t.preset.is_some() {
        DisturbanceKind::Cmg
    } else {
        DisturbanceKind::None
    });
    let cmg_only = t.preset.is_some()
        || t.rotor.is_some()
        || t.wheel.is_some()
        || t.gimbal.is_some()
        || t.imbalance.is_some()
        || !t.harmonics.is_empty()
        || t.harmonics_csv.is_some()
        || t.broadband.is_some();
    let sine_only = t.force_n.is_some()
        || t.torque_n_m.is_some()
        || t.frequency_hz.is_some()
        || t.point_m.is_some();
    match kind {
        DisturbanceKind::None => {
            if cmg_only || sine_only {
                return Err(ModelError::invalid(
                    path,
                    "disturbance.kind",
                    "is \"none\" but other disturbance fields are set",
                ));
            }
            Ok(Disturbance::None)
        }
        DisturbanceKind::Sine => {
            if cmg_only {
                return Err(ModelError::invalid(
                    path,
                    "disturbance.kind",
                    "is \"sine\" but CMG fields (preset, rotor, wheel, gimbal, imbalance, harmonic, broadband) are set",
                ));
            }
            let f = t.frequency_hz.ok_or_else(|| {
                ModelError::invalid(
                    path,
                    "disturbance.frequency_hz",
                    "is required for kind = \"sine\"",
                )
            })?;
            if !(f.is_finite() && f > 0.0) {
                return Err(ModelError::invalid(
                    path,
                    "disturbance.frequency_hz",
                    format!("{f} must be finite and strictly positive"),
                ));
            }
            let force = Vector3::from(t.force_n.unwrap_or([0.0; 3]));
            let torque = Vector3::from(t.torque_n_m.unwrap_or([0.0; 3]));
            if !(force.iter().chain(torque.iter()).all(|v| v.is_finite())) {
                return Err(ModelError::invalid(
                    path,
                    "disturbance.force_n",
                    "force and torque must be finite",
                ));
            }
            // The bound a CMG's lines have (`CmgSpec::build`): a 1e150 N sine passed check and
            // overflowed `mvis disturbance`'s fit after its CSVs were written.
            for (key, v) in [
                ("disturbance.force_n", force),
                ("disturbance.torque_n_m", torque),
            ] {
                if !(v.norm() <= mvis_cmg::model::MAX_LINE_AMPLITUDE) {
                    return Err(ModelError::invalid(
                        path,
                        key,
                        format!(
                            "|{:.3e}| N or N·m is beyond the {:e} of any disturbance mvis models (a unit slip?)",
                            v.norm(),
                            mvis_cmg::model::MAX_LINE_AMPLITUDE
                        ),
                    ));
                }
            }
            Ok(Disturbance::Sine {
                force_n: force,
                torque_n_m: torque,
                frequency_hz: f,
                point_m: t.point_m.map(Vector3::from).unwrap_or(default_point_m),
            })
        }
        DisturbanceKind::Cmg => {
            if sine_only {
                return Err(ModelError::invalid(
                    path,
                    "disturbance.kind",
                    "is \"cmg\" but sine fields (force_n, torque_n_m, frequency_hz, point_m) are set",
                ));
            }
            cmg(path, t, default_point_m, seed).map(|c| Disturbance::Cmg(Box::new(c)))
        }
    }
}

/// Whether a disturbance draws anything from a seed: only a CMG's harmonic and noise phases
/// come from it, so a sine or no disturbance runs exactly as without one.
pub fn uses_seed(d: &Disturbance) -> bool {
    matches!(d, Disturbance::Cmg(_))
}

/// The warning for a seed given to a disturbance that draws nothing from it; `given` says
/// how it was given (`--seed 5`, `disturbance.seed = 4`).
pub fn unused_seed(d: &Disturbance, given: Option<String>) -> Option<String> {
    let kind = match d {
        Disturbance::Cmg(_) => return None,
        Disturbance::Sine { .. } => "the disturbance is a sine (disturbance.kind = \"sine\")",
        Disturbance::None => "there is no disturbance (no [disturbance], or kind = \"none\")",
    };
    given.map(|g| {
        format!(
            "{g} has no effect: {kind}, and only a CMG's harmonic and noise phases are drawn from the seed"
        )
    })
}

/// The flexible wheel of `[disturbance.wheel]` on the built CMG `model`: its rotor centre,
/// its spin axis, speed and J_s at t = 0 (`None` without the table).
pub fn resolve_wheel(
    path: &Path,
    t: &DisturbanceTable,
    model: &CmgModel,
) -> Result<Option<mvis_hexapod::MountedWheel>, ModelError> {
    let Some(w) = &t.wheel else {
        return Ok(None);
    };
    let at_start = model.evaluate(0.0);
    if !(model.spec.spin_inertia_kg_m2 > 0.0) {
        return Err(ModelError::invalid(
            path,
            "disturbance.rotor.spin_inertia_kg_m2",
            "a flexible wheel needs the rotor's spin inertia (> 0)",
        ));
    }
    let mounted = mvis_hexapod::MountedWheel {
        wheel: mvis_hexapod::Wheel {
            rotor_mass_kg: w.rotor_mass_kg,
            transverse_inertia_kg_m2: w.transverse_inertia_kg_m2,
            spin_inertia_kg_m2: model.spec.spin_inertia_kg_m2,
            radial_stiffness_n_per_m: w.radial_stiffness_n_per_m,
            rocking_stiffness_n_m_per_rad: w.rocking_stiffness_n_m_per_rad,
            axial_stiffness_n_per_m: w.axial_stiffness_n_per_m,
            damping_ratio: w.damping_ratio,
        },
        center_m: model.spec.rotor_center_m,
        spin_axis: at_start.spin_axis,
        spin_rate_rad_s: at_start.spin_rate_rad_s,
    };
    mounted.validate().map_err(|e| match e {
        mvis_hexapod::HexapodError::InvalidWheel { field, reason } => {
            ModelError::invalid(path, format!("disturbance.wheel.{field}"), reason)
        }
        other => ModelError::invalid(path, "disturbance.wheel", other.to_string()),
    })?;
    Ok(Some(mounted))
}

fn cmg(
    path: &Path,
    t: &DisturbanceTable,
    default_center: Vector3<f64>,
    seed: Option<u64>,
) -> Result<CmgModel, ModelError> {
    let center = t
        .rotor
        .as_ref()
        .and_then(|r| r.center_m)
        .map(Vector3::from)
        .unwrap_or(default_center);
    let mut spec = match t.preset {
        None => CmgSpec {
            static_imbalance_kg_m: 0.0,
            dynamic_imbalance_kg_m2: 0.0,
            spin_inertia_kg_m2: 0.0,
            ..CmgSpec::hr16_100(center)
        },
        Some(WheelPreset::Hr16100) => CmgSpec::hr16_100(center),
        Some(WheelPreset::CmgExample) => CmgSpec::cmg_example(center),
    };
    if t.preset.is_none() {
        let r = t.rotor.as_ref();
        if r.and_then(|r| r.speed_rpm.or(r.ramp_to_rpm)).is_none() {
            return Err(ModelError::invalid(
                path,
                "disturbance.rotor.speed_rpm",
                "is required without a preset (or give ramp_from_rpm/ramp_to_rpm/ramp_duration_s)",
            ));
        }
    }
    spec.seed = seed.or(t.seed).unwrap_or(spec.seed);
    if let Some(r) = &t.rotor {
        if let Some(a) = r.spin_axis {
            spec.spin_axis = Vector3::from(a);
        }
        if let Some(j) = r.spin_inertia_kg_m2 {
            spec.spin_inertia_kg_m2 = j;
        }
        let ramp =
            r.ramp_from_rpm.is_some() || r.ramp_to_rpm.is_some() || r.ramp_duration_s.is_some();
        if ramp {
            if r.speed_rpm.is_some() {
                return Err(ModelError::invalid(
                    path,
                    "disturbance.rotor.speed_rpm",
                    "give either speed_rpm or the ramp_* fields, not both",
                ));
            }
            let need = |v: Option<f64>, f: &str| {
                v.ok_or_else(|| {
                    ModelError::invalid(
                        path,
                        format!("disturbance.rotor.{f}"),
                        "is required for a run-up",
                    )
                })
            };
            spec.spin = SpinProfile::Ramp {
                from_rpm: need(r.ramp_from_rpm, "ramp_from_rpm")?,
                to_rpm: need(r.ramp_to_rpm, "ramp_to_rpm")?,
                start_s: r.ramp_start_s.unwrap_or(0.0),
                duration_s: need(r.ramp_duration_s, "ramp_duration_s")?,
            };
        } else if let Some(s) = r.speed_rpm {
            spec.spin = SpinProfile::Constant { speed_rpm: s };
        }
    }
    if let Some(g) = &t.gimbal {
        if let Some(a) = g.axis {
            spec.gimbal_axis = Vector3::from(a);
        }
        if let Some(a) = g.initial_angle_deg {
            spec.gimbal_initial_angle_rad = a.to_radians();
        }
        match (g.rate_deg_s, &g.rate_profile) {
            (Some(_), Some(_)) => {
                return Err(ModelError::invalid(
                    path,
                    "disturbance.gimbal.rate_profile",
                    "give either rate_deg_s or rate_profile, not both",
                ));
            }
            (Some(r), None) => spec.gimbal_rate = GimbalRate::Constant(r.to_radians()),
            (None, Some(p)) => {
                spec.gimbal_rate =
                    GimbalRate::Profile(p.iter().map(|[t, r]| (*t, r.to_radians())).collect())
            }
            (None, None) => {}
        }
    }
    if let Some(i) = &t.imbalance {
        spec.static_imbalance_kg_m = i.static_kg_m.unwrap_or(spec.static_imbalance_kg_m);
        spec.dynamic_imbalance_kg_m2 = i.dynamic_kg_m2.unwrap_or(spec.dynamic_imbalance_kg_m2);
        spec.static_phase_rad = i
            .static_phase_deg
            .map(f64::to_radians)
            .unwrap_or(spec.static_phase_rad);
        spec.dynamic_phase_rad = i
            .dynamic_phase_deg
            .map(f64::to_radians)
            .unwrap_or(spec.dynamic_phase_rad);
    }
    if let Some(rel) = &t.harmonics_csv {
        let p = path.parent().unwrap_or(Path::new(".")).join(rel);
        let text = std::fs::read_to_string(&p).map_err(|e| {
            ModelError::invalid(
                path,
                "disturbance.harmonics_csv",
                format!("{}: {e}", p.display()),
            )
        })?;
        spec.harmonics = parse_harmonics_csv(&text).map_err(|e| ModelError::Invalid {
            path: p.clone(),
            field: "harmonic table".into(),
            reason: e.to_string(),
            location: None,
        })?;
    }
    for (i, h) in t.harmonics.iter().enumerate() {
        let kind = HarmonicKind::parse(&h.kind).ok_or_else(|| {
            ModelError::invalid(
                path,
                format!("disturbance.harmonic[{i}].kind"),
                format!(
                    "{:?} is not radial_force, axial_force or radial_torque",
                    h.kind
                ),
            )
        })?;
        spec.harmonics.push(Harmonic {
            harmonic: h.harmonic,
            coefficient: h.coefficient,
            kind,
        });
    }
    if let Some(b) = &t.broadband {
        spec.broadband = Some(Broadband {
            force_psd_n2_per_hz: b.force_psd_n2_per_hz.unwrap_or(0.0),
            torque_psd_n2m2_per_hz: b.torque_psd_n2m2_per_hz.unwrap_or(0.0),
            band_hz: (b.band_hz[0], b.band_hz[1]),
            lines: b.lines.unwrap_or(64),
        });
    }
    spec.build().map_err(|e| match e {
        mvis_cmg::CmgError::Invalid { field, reason } => {
            ModelError::invalid(path, format!("disturbance.{field}"), reason)
        }
        other => ModelError::invalid(path, "disturbance", other.to_string()),
    })
}
