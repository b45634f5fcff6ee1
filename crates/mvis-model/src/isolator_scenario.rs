//! The isolator scenario (`mvis modes`, `mvis run`, …): payload, hexapod, struts, base and
//! simulation settings. Field by field, with units and defaults, in `docs/scenario.md`.

use std::path::{Path, PathBuf};

use mvis_hexapod::{
    BaseKind, CubicGeometry, DamperLaw, GeneralGeometry, Hexapod, Isolator, MassProperties,
    StrutSpec,
};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

use crate::ModelError;

/// The lowest natural frequency of the payload on the struts' static stiffness may be no
/// less than this fraction of the highest (a stiffness ratio of 1e-12): below it the payload
/// is held in no useful sense (modes print as 0.000 Hz) and the numbers are round-off (a COM
/// 30 m above a 0.2 m hexapod, 1.4e-5, is a unit slip that is warned about, not refused).
pub const MIN_STATIC_FREQUENCY_RATIO: f64 = 1e-6;
use crate::urdf::{UrdfModel, VisualBox};

/// `[payload]` (and the mass part of `[base]`): a URDF link or inline mass properties.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyTable {
    /// URDF file, relative to the scenario file.
    pub urdf: Option<String>,
    /// Link name in the URDF.
    pub link: Option<String>,
    /// Inline mass \[kg\].
    pub mass_kg: Option<f64>,
    /// Inline COM, payload frame \[m\].
    pub com_m: Option<[f64; 3]>,
    /// Inline inertia about the COM, payload axes [kg·m²].
    pub inertia_kg_m2: Option<[[f64; 3]; 3]>,
    /// Box size for displays when there is no URDF visual \[m\].
    pub box_size_m: Option<[f64; 3]>,
}

/// `[hexapod]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HexapodTable {
    /// `explicit` (default when anchors are given), `general`, `cubic` or `urdf`.
    pub geometry: Option<GeometryName>,
    /// Explicit base anchors \[m\].
    pub base_anchors_m: Option<Vec<[f64; 3]>>,
    /// Explicit payload anchors \[m\].
    pub payload_anchors_m: Option<Vec<[f64; 3]>>,
    /// general: \[m\].
    pub base_radius_m: Option<f64>,
    /// general: \[m\].
    pub top_radius_m: Option<f64>,
    /// general: \[deg\].
    pub base_half_spacing_deg: Option<f64>,
    /// general: \[deg\].
    pub top_half_spacing_deg: Option<f64>,
    /// general: \[m\].
    pub height_m: Option<f64>,
    /// general: z of the base anchor plane \[m\] (default 0).
    pub base_z_m: Option<f64>,
    /// cubic: \[m\].
    pub cube_edge_m: Option<f64>,
    /// cubic: \[m\].
    pub cube_center_height_m: Option<f64>,
    /// cubic: \[m\] (default 0).
    pub base_plane_z_m: Option<f64>,
    /// cubic: \[m\].
    pub top_plane_z_m: Option<f64>,
    /// urdf: the file with the anchor links (default: the payload's URDF).
    pub urdf: Option<String>,
    /// urdf: base anchor link prefix (default `base_anchor_`).
    pub base_anchor_prefix: Option<String>,
    /// urdf: payload anchor link prefix (default `payload_anchor_`).
    pub payload_anchor_prefix: Option<String>,
}

/// A strut law by name (`[strut] law`), parsed at the TOML boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StrutLawName {
    /// A spring k_a parallel to a linear dashpot c.
    Dashpot,
    /// k_a parallel to (k_b in series with c).
    ThreeParameter,
    /// The fluid damper with its linear orifice resistance.
    FluidLinear,
    /// The fluid damper with the entrance effect of Ma et al. (the default).
    FluidEntrance,
}

impl StrutLawName {
    /// The name in scenario files.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Dashpot => "dashpot",
            Self::ThreeParameter => "three_parameter",
            Self::FluidLinear => "fluid_linear",
            Self::FluidEntrance => "fluid_entrance",
        }
    }

    /// Whether the law is a fluid damper (it needs a `damper` table).
    pub fn is_fluid(self) -> bool {
        matches!(self, Self::FluidLinear | Self::FluidEntrance)
    }
}

/// A hexapod geometry by name (`[hexapod] geometry`), parsed at the TOML boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GeometryName {
    /// Anchors given as coordinates.
    Explicit,
    /// Two circles of anchor pairs.
    General,
    /// Struts along the edges of a cube.
    Cubic,
    /// Anchors from URDF links.
    Urdf,
}

impl GeometryName {
    /// The name in scenario files.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Explicit => "explicit",
            Self::General => "general",
            Self::Cubic => "cubic",
            Self::Urdf => "urdf",
        }
    }
}

/// How the base moves (`[base] kind`), parsed at the TOML boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BaseKindName {
    /// Held still (force transmissibility, the CMG run).
    Fixed,
    /// Moved (motion transmissibility).
    Prescribed,
    /// A free-floating bus with mass properties.
    Free,
}

impl BaseKindName {
    /// The name in scenario files.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Fixed => "fixed",
            Self::Prescribed => "prescribed",
            Self::Free => "free",
        }
    }
}

/// Declares a strut table: the fields every strut table has (law, k_a, c, k_b, damper) and
/// the table's own ones, once (serde's `flatten` does not work with `deny_unknown_fields`).
macro_rules! strut_table {
    ($(#[$meta:meta])* $name:ident { $($(#[$fmeta:meta])* $field:ident : $ty:ty),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Debug, Default, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $($(#[$fmeta])* pub $field: $ty,)*
            /// `dashpot` | `three_parameter` | `fluid_linear` | `fluid_entrance`.
            pub law: Option<StrutLawName>,
            /// Parallel stiffness k_a [N/m].
            pub stiffness_n_per_m: Option<f64>,
            /// Damping c [N·s/m] (dashpot, three_parameter).
            pub damping_n_s_per_m: Option<f64>,
            /// Series stiffness k_b [N/m] (three_parameter).
            pub series_stiffness_n_per_m: Option<f64>,
            /// Each end's flexure-joint bending stiffness [N·m/rad] (default 0).
            pub joint_bending_stiffness_n_m_per_rad: Option<f64>,
            /// Each end's flexure-joint torsion stiffness [N·m/rad] (default 0).
            pub joint_torsion_stiffness_n_m_per_rad: Option<f64>,
            /// The fluid damper (fluid laws; in an override it replaces the whole table),
            /// with its oil temperature.
            pub damper: Option<crate::damper_table::DamperTable>,
        }

        impl $name {
            /// The strut fields alone.
            pub fn fields(&self) -> StrutFields {
                StrutFields {
                    law: self.law,
                    stiffness_n_per_m: self.stiffness_n_per_m,
                    damping_n_s_per_m: self.damping_n_s_per_m,
                    series_stiffness_n_per_m: self.series_stiffness_n_per_m,
                    joint_bending_stiffness_n_m_per_rad: self.joint_bending_stiffness_n_m_per_rad,
                    joint_torsion_stiffness_n_m_per_rad: self.joint_torsion_stiffness_n_m_per_rad,
                    damper: self.damper,
                }
            }
        }
    };
}

strut_table! {
    /// Strut fields shared by `[strut]` and `[[strut.override]]`.
    StrutFields {}
}

strut_table! {
    /// `[strut]`: the law of every strut, and per-strut overrides.
    StrutTable {
        /// Per-strut overrides.
        #[serde(rename = "override", default)]
        overrides: Vec<StrutOverride>,
    }
}

strut_table! {
    /// `[[strut.override]]`: any strut field, for one strut.
    StrutOverride {
        /// Strut index 0–5.
        index: usize,
    }
}

/// `[base]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseTable {
    /// `fixed` (default) | `prescribed` | `free`.
    pub kind: Option<BaseKindName>,
    /// free: URDF with the bus link.
    pub urdf: Option<String>,
    /// free: bus link name.
    pub link: Option<String>,
    /// free: inline mass \[kg\].
    pub mass_kg: Option<f64>,
    /// free: inline COM \[m\].
    pub com_m: Option<[f64; 3]>,
    /// free: inline inertia [kg·m²].
    pub inertia_kg_m2: Option<[[f64; 3]; 3]>,
    /// Box size for displays \[m\].
    pub box_size_m: Option<[f64; 3]>,
}

pub use crate::simulation::{
    MAX_DURATION_S, MAX_STEPS, SimulationSettings, SimulationTable, resolve_simulation,
};

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IsolatorScenarioFile {
    /// Title.
    pub title: Option<String>,
    /// Free text.
    pub description: Option<String>,
    /// Payload.
    pub payload: BodyTable,
    /// Geometry.
    pub hexapod: HexapodTable,
    /// Struts.
    pub strut: StrutTable,
    /// Base.
    #[serde(default)]
    pub base: BaseTable,
    /// Simulation settings.
    #[serde(default)]
    pub simulation: SimulationTable,
    /// The disturbance (default: none).
    #[serde(default)]
    pub disturbance: crate::disturbance::DisturbanceTable,
    /// Transmissibility analyses (optional).
    pub transmissibility: Option<crate::transmissibility::TransmissibilityTable>,
    /// Recording options (optional).
    pub recording: Option<RecordingTable>,
    /// Sensor points (`[[sensor]]`, optional).
    #[serde(default)]
    pub sensor: Vec<crate::sensor::SensorTable>,
}

/// `[recording]`: what `mvis run` records and how often.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingTable {
    /// Record rate \[Hz\] (every n-th simulation step; default 1000, and never below 2.5×
    /// the disturbance's top line: a slower rate is raised, with a warning).
    pub rate_hz: Option<f64>,
    /// Channels to record (default all): poses, scene, struts, twist, disturbance,
    /// base_wrench, transmissibility, spectra, sensors.
    pub channels: Option<Vec<RecordingChannel>>,
    /// Magnification of the payload's motion relative to its base in the 3D scenes
    /// (default: auto, so that the largest predicted rotation shows as at most 0.1 rad and the
    /// largest displacement as at most a tenth of the strut length).
    pub exaggeration: Option<f64>,
}

/// A channel group that `[recording] channels` may name (parsed at the TOML boundary: an
/// unknown name is an error with its line and column).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordingChannel {
    /// Base and payload poses (`/tf`) and the payload's motion relative to the base.
    Poses,
    /// The 3D scene.
    Scene,
    /// Strut states (elongation, rate, tension, ΔP, flow).
    Struts,
    /// The payload's twist and acceleration.
    Twist,
    /// The disturbance wrench.
    Disturbance,
    /// The base reaction wrench.
    BaseWrench,
    /// Transmissibility curves.
    Transmissibility,
    /// The CMG-run spectra.
    Spectra,
    /// The sensor points' readings (`/sensor/<name>`).
    Sensors,
}

impl RecordingChannel {
    /// Every channel, in the documented order.
    pub const ALL: [Self; 9] = [
        Self::Poses,
        Self::Scene,
        Self::Struts,
        Self::Twist,
        Self::Disturbance,
        Self::BaseWrench,
        Self::Transmissibility,
        Self::Spectra,
        Self::Sensors,
    ];

    /// Whether the channel holds time series (sampled at the record rate), as opposed to the
    /// one-off transmissibility and spectra.
    pub fn is_time_series(self) -> bool {
        !matches!(self, Self::Transmissibility | Self::Spectra)
    }

    /// The name in scenario files.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Poses => "poses",
            Self::Scene => "scene",
            Self::Struts => "struts",
            Self::Twist => "twist",
            Self::Disturbance => "disturbance",
            Self::BaseWrench => "base_wrench",
            Self::Transmissibility => "transmissibility",
            Self::Spectra => "spectra",
            Self::Sensors => "sensors",
        }
    }
}

/// A validated isolator scenario.
#[derive(Clone, Debug)]
pub struct IsolatorScenario {
    /// The file.
    pub path: PathBuf,
    /// Its text.
    pub source_text: String,
    /// Title.
    pub title: String,
    /// The physical model.
    pub isolator: Isolator,
    /// Requested step \[s\], if given.
    pub dt_s: Option<f64>,
    /// Duration \[s\].
    pub duration_s: f64,
    /// Payload display boxes (root frame).
    pub payload_visuals: Vec<VisualBox>,
    /// Base display boxes.
    pub base_visuals: Vec<VisualBox>,
    /// URDF files used, with their text (recorded in outputs).
    pub urdf_files: Vec<(PathBuf, String)>,
    /// Doubtful but accepted inputs.
    pub warnings: Vec<String>,
    /// The disturbance.
    pub disturbance: crate::Disturbance,
    /// The transmissibility request, if any.
    pub transmissibility: Option<crate::transmissibility::TransmissibilityRequest>,
    /// Sensor points (`[[sensor]]`), in the order written.
    pub sensors: Vec<mvis_hexapod::Sensor>,
    /// Recording options.
    pub recording: RecordingTable,
    /// CMG run settle time \[s\].
    pub settle_s: f64,
    /// CMG run RMS bands [[low, high), …] \[Hz\] as given (`None`: the run chooses decade
    /// bands clear of the lines).
    pub rms_bands_hz: Option<Vec<[f64; 2]>>,
    /// Each fluid strut's damper table as written (its oil temperature and the viscosity at
    /// the reference); the isolator's struts carry the viscosity at the temperature.
    pub damper_tables: [Option<crate::damper_table::DamperTable>; 6],
}

struct Ctx<'a> {
    path: &'a Path,
    urdfs: Vec<UrdfModel>,
}

impl Ctx<'_> {
    fn invalid(&self, field: impl Into<String>, reason: impl Into<String>) -> ModelError {
        ModelError::invalid(self.path, field, reason)
    }

    fn urdf(&mut self, field: &str, rel: &str) -> Result<usize, ModelError> {
        let p = self.path.parent().unwrap_or(Path::new(".")).join(rel);
        if let Some(i) = self.urdfs.iter().position(|u| u.path == p) {
            return Ok(i);
        }
        if !p.exists() {
            return Err(self.invalid(
                field,
                format!(
                    "{} does not exist (paths are relative to the scenario file)",
                    p.display()
                ),
            ));
        }
        self.urdfs.push(UrdfModel::load(&p)?);
        Ok(self.urdfs.len() - 1)
    }
}

fn positive(ctx: &Ctx, field: &str, v: f64) -> Result<f64, ModelError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ctx.invalid(field, format!("{v} must be finite and strictly positive")))
    }
}

fn require<T: Copy>(ctx: &Ctx, field: &str, v: Option<T>, why: &str) -> Result<T, ModelError> {
    v.ok_or_else(|| ctx.invalid(field, format!("is required {why}")))
}

fn body(
    ctx: &mut Ctx,
    table: &str,
    urdf: &Option<String>,
    link: &Option<String>,
    mass: Option<f64>,
    com: Option<[f64; 3]>,
    inertia: Option<[[f64; 3]; 3]>,
    box_size: Option<[f64; 3]>,
) -> Result<(MassProperties, Vec<VisualBox>), ModelError> {
    let (mp, mut visuals) = if let Some(u) = urdf {
        if mass.is_some() || com.is_some() || inertia.is_some() {
            return Err(ctx.invalid(
                format!("{table}.urdf"),
                "give either urdf/link or mass_kg/com_m/inertia_kg_m2, not both",
            ));
        }
        let link = link
            .clone()
            .ok_or_else(|| ctx.invalid(format!("{table}.link"), "is required with urdf"))?;
        let i = ctx.urdf(&format!("{table}.urdf"), u)?;
        let m = &ctx.urdfs[i];
        (m.mass_properties(&link)?, m.visual_boxes(&link)?)
    } else {
        let m = require(ctx, &format!("{table}.mass_kg"), mass, "(or urdf and link)")?;
        let c = require(ctx, &format!("{table}.com_m"), com, "with mass_kg")?;
        let i = require(
            ctx,
            &format!("{table}.inertia_kg_m2"),
            inertia,
            "with mass_kg",
        )?;
        let mp = MassProperties {
            mass_kg: m,
            com_m: Vector3::from(c),
            inertia_kg_m2: Matrix3::from_fn(|r, k| i[r][k]),
        };
        mp.validate("inertia").map_err(|e| {
            // Name the key that is wrong: the mass, the COM or the inertia.
            let key = match &e {
                mvis_hexapod::HexapodError::InvalidMass { field, .. } => *field,
                _ => "inertia_kg_m2",
            };
            ctx.invalid(format!("{table}.{key}"), crate::urdf::mass_reason(e))
        })?;
        (mp, Vec::new())
    };
    if visuals.is_empty() {
        let size = box_size.unwrap_or([0.2, 0.2, 0.1]);
        visuals.push(VisualBox {
            size_m: Vector3::from(size),
            root_from_box: nalgebra::Isometry3::translation(mp.com_m.x, mp.com_m.y, mp.com_m.z),
        });
    }
    Ok((mp, visuals))
}

fn anchors6(
    ctx: &Ctx,
    field: &str,
    v: &Option<Vec<[f64; 3]>>,
) -> Result<[Vector3<f64>; 6], ModelError> {
    let v = v
        .as_ref()
        .ok_or_else(|| ctx.invalid(field, "is required for geometry = \"explicit\""))?;
    if v.len() != 6 {
        return Err(ctx.invalid(field, format!("needs exactly 6 points, found {}", v.len())));
    }
    Ok(std::array::from_fn(|i| Vector3::from(v[i])))
}

fn law(
    ctx: &Ctx,
    field: &str,
    name: StrutLawName,
    f: &StrutFields,
) -> Result<StrutSpec, ModelError> {
    let k = require(
        ctx,
        &format!("{field}.stiffness_n_per_m"),
        f.stiffness_n_per_m,
        "(the parallel stiffness k_a)",
    )?;
    let law = match name {
        StrutLawName::Dashpot => DamperLaw::Dashpot {
            damping_n_s_per_m: require(
                ctx,
                &format!("{field}.damping_n_s_per_m"),
                f.damping_n_s_per_m,
                "for law = \"dashpot\"",
            )?,
        },
        StrutLawName::ThreeParameter => DamperLaw::ThreeParameter {
            series_stiffness_n_per_m: require(
                ctx,
                &format!("{field}.series_stiffness_n_per_m"),
                f.series_stiffness_n_per_m,
                "for law = \"three_parameter\"",
            )?,
            damping_n_s_per_m: require(
                ctx,
                &format!("{field}.damping_n_s_per_m"),
                f.damping_n_s_per_m,
                "for law = \"three_parameter\"",
            )?,
        },
        StrutLawName::FluidLinear | StrutLawName::FluidEntrance => {
            let d = f.damper.ok_or_else(|| {
                ctx.invalid(
                    format!("{field}.damper"),
                    format!(
                        "a [strut.damper] table is required for law = {:?}",
                        name.as_str()
                    ),
                )
            })?;
            // Validated here, with the structured error, so that the field path names the key
            // (and the error points at its value in the file); the viscosity at the oil's
            // temperature.
            let d = d.resolve().map_err(
                |mvis_damper::DamperError::InvalidParameter {
                     field: f3,
                     value,
                     reason,
                 }| {
                    ctx.invalid(format!("{field}.damper.{f3}"), format!("{value}: {reason}"))
                },
            )?;
            if name == StrutLawName::FluidLinear {
                DamperLaw::FluidLinear(d)
            } else {
                DamperLaw::FluidEntrance(d)
            }
        }
    };
    let spec = StrutSpec {
        parallel_stiffness_n_per_m: k,
        law,
        joint_bending_stiffness_n_m_per_rad: f.joint_bending_stiffness_n_m_per_rad.unwrap_or(0.0),
        joint_torsion_stiffness_n_m_per_rad: f.joint_torsion_stiffness_n_m_per_rad.unwrap_or(0.0),
    };
    spec.validate().map_err(|e| match e {
        mvis_hexapod::HexapodError::InvalidStrut { field: f2, reason } => {
            ctx.invalid(format!("{field}.{f2}"), reason)
        }
        other => ctx.invalid(field, other.to_string()),
    })?;
    Ok(spec)
}

impl IsolatorScenario {
    /// Whether `mvis run` simulates (and records) a time series: only with a disturbance.
    pub fn has_time_series(&self) -> bool {
        !matches!(self.disturbance, crate::Disturbance::None)
    }

    /// Whether transmissibility results reach the recordings: the scenario has
    /// `[transmissibility]` and `[recording] channels` (all, if not given) holds it.
    pub fn records_transmissibility(&self) -> bool {
        self.transmissibility.is_some()
            && self
                .recording
                .channels
                .as_ref()
                .is_none_or(|c| c.contains(&RecordingChannel::Transmissibility))
    }

    /// Reads and validates a scenario file (and the URDF files it names).
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        Self::load_with(path, &crate::LoadOptions::default())
    }

    /// Reads and validates a scenario file with load options (`--seed`).
    pub fn load_with(path: &Path, options: &crate::LoadOptions) -> Result<Self, ModelError> {
        let text = crate::error::read_text(path)?;
        Self::from_toml_with(path, &text, options)
    }

    /// Validates scenario text; URDF paths resolve relative to `path`'s folder.
    /// Validation errors carry the line and column of the field.
    pub fn from_toml(path: &Path, text: &str) -> Result<Self, ModelError> {
        Self::from_toml_with(path, text, &crate::LoadOptions::default())
    }

    /// [`Self::from_toml`] with load options.
    pub fn from_toml_with(
        path: &Path,
        text: &str,
        options: &crate::LoadOptions,
    ) -> Result<Self, ModelError> {
        crate::kind::kind_of(path, text)?;
        Self::from_toml_unlocated(path, text, options).map_err(|e| e.located(path, text))
    }

    fn from_toml_unlocated(
        path: &Path,
        text: &str,
        options: &crate::LoadOptions,
    ) -> Result<Self, ModelError> {
        let file: IsolatorScenarioFile = toml::from_str(text).map_err(|e| {
            crate::error::parse_error(path, text, &e, crate::error::ScenarioKind::Isolator)
        })?;
        let mut ctx = Ctx {
            path,
            urdfs: Vec::new(),
        };
        let mut warnings = Vec::new();
        let p = &file.payload;
        let (payload, payload_visuals) = body(
            &mut ctx,
            "payload",
            &p.urdf,
            &p.link,
            p.mass_kg,
            p.com_m,
            p.inertia_kg_m2,
            p.box_size_m,
        )?;

        // Base.
        let b = &file.base;
        let kind = b.kind.unwrap_or(BaseKindName::Fixed);
        let (base, mut base_visuals) = match kind {
            BaseKindName::Fixed | BaseKindName::Prescribed => {
                if b.mass_kg.is_some() || b.urdf.is_some() {
                    warnings.push(format!(
                        "base.kind = {:?}: the bus mass properties are ignored",
                        kind.as_str()
                    ));
                }
                let size = b.box_size_m.unwrap_or([0.5, 0.5, 0.05]);
                let vis = VisualBox {
                    size_m: Vector3::from(size),
                    root_from_box: nalgebra::Isometry3::translation(0.0, 0.0, -0.5 * size[2]),
                };
                (
                    if kind == BaseKindName::Fixed {
                        BaseKind::Fixed
                    } else {
                        BaseKind::Prescribed
                    },
                    vec![vis],
                )
            }
            BaseKindName::Free => {
                let (mp, vis) = body(
                    &mut ctx,
                    "base",
                    &b.urdf,
                    &b.link,
                    b.mass_kg,
                    b.com_m,
                    b.inertia_kg_m2,
                    b.box_size_m,
                )?;
                (BaseKind::Free(mp), vis)
            }
        };

        // Geometry.
        let h = &file.hexapod;
        let geometry = h
            .geometry
            .or(h.base_anchors_m.as_ref().map(|_| GeometryName::Explicit));
        let hexapod_err = |e: mvis_hexapod::HexapodError| match e {
            mvis_hexapod::HexapodError::InvalidGeometry { field, reason } => {
                ModelError::invalid(path, format!("hexapod.{field}"), reason)
            }
            other => ModelError::invalid(path, "hexapod", other.to_string()),
        };
        // Keys of another geometry are errors, not silently ignored.
        let keys_of: [(GeometryName, &[(&str, bool)]); 4] = [
            (
                GeometryName::Explicit,
                &[
                    ("base_anchors_m", h.base_anchors_m.is_some()),
                    ("payload_anchors_m", h.payload_anchors_m.is_some()),
                ],
            ),
            (
                GeometryName::General,
                &[
                    ("base_radius_m", h.base_radius_m.is_some()),
                    ("top_radius_m", h.top_radius_m.is_some()),
                    ("base_half_spacing_deg", h.base_half_spacing_deg.is_some()),
                    ("top_half_spacing_deg", h.top_half_spacing_deg.is_some()),
                    ("height_m", h.height_m.is_some()),
                    ("base_z_m", h.base_z_m.is_some()),
                ],
            ),
            (
                GeometryName::Cubic,
                &[
                    ("cube_edge_m", h.cube_edge_m.is_some()),
                    ("cube_center_height_m", h.cube_center_height_m.is_some()),
                    ("base_plane_z_m", h.base_plane_z_m.is_some()),
                    ("top_plane_z_m", h.top_plane_z_m.is_some()),
                ],
            ),
            (
                GeometryName::Urdf,
                &[
                    ("urdf", h.urdf.is_some()),
                    ("base_anchor_prefix", h.base_anchor_prefix.is_some()),
                    ("payload_anchor_prefix", h.payload_anchor_prefix.is_some()),
                ],
            ),
        ];
        for (g, keys) in keys_of {
            let Some(geometry) = geometry.filter(|&own| own != g) else {
                continue;
            };
            if let Some((k, _)) = keys.iter().find(|(_, set)| *set) {
                return Err(ctx.invalid(
                    format!("hexapod.{k}"),
                    format!("belongs to geometry = \"{}\", not \"{}\"; remove it or change the geometry", g.as_str(), geometry.as_str()),
                ));
            }
        }
        let hexapod = match geometry {
            Some(GeometryName::Explicit) => Hexapod::new(
                anchors6(&ctx, "hexapod.base_anchors_m", &h.base_anchors_m)?,
                anchors6(&ctx, "hexapod.payload_anchors_m", &h.payload_anchors_m)?,
            )
            .map_err(hexapod_err)?,
            Some(GeometryName::General) => GeneralGeometry {
                base_radius_m: require(&ctx, "hexapod.base_radius_m", h.base_radius_m, "for geometry = \"general\"")?,
                top_radius_m: require(&ctx, "hexapod.top_radius_m", h.top_radius_m, "for geometry = \"general\"")?,
                base_half_spacing_deg: require(&ctx, "hexapod.base_half_spacing_deg", h.base_half_spacing_deg, "for geometry = \"general\"")?,
                top_half_spacing_deg: require(&ctx, "hexapod.top_half_spacing_deg", h.top_half_spacing_deg, "for geometry = \"general\"")?,
                height_m: require(&ctx, "hexapod.height_m", h.height_m, "for geometry = \"general\"")?,
                base_z_m: h.base_z_m.unwrap_or(0.0),
            }
            .build()
            .map_err(hexapod_err)?,
            Some(GeometryName::Cubic) => CubicGeometry {
                cube_edge_m: require(&ctx, "hexapod.cube_edge_m", h.cube_edge_m, "for geometry = \"cubic\"")?,
                cube_center_height_m: require(&ctx, "hexapod.cube_center_height_m", h.cube_center_height_m, "for geometry = \"cubic\"")?,
                base_plane_z_m: h.base_plane_z_m.unwrap_or(0.0),
                top_plane_z_m: require(&ctx, "hexapod.top_plane_z_m", h.top_plane_z_m, "for geometry = \"cubic\"")?,
            }
            .build()
            .map_err(hexapod_err)?,
            Some(GeometryName::Urdf) => {
                let rel = h.urdf.clone().or_else(|| p.urdf.clone()).ok_or_else(|| {
                    ctx.invalid("hexapod.urdf", "is required for geometry = \"urdf\" when the payload is not a URDF")
                })?;
                let i = ctx.urdf("hexapod.urdf", &rel)?;
                let m = &ctx.urdfs[i];
                let base_anchors = m.anchors(h.base_anchor_prefix.as_deref().unwrap_or("base_anchor_"))?;
                let payload_anchors = m.anchors(h.payload_anchor_prefix.as_deref().unwrap_or("payload_anchor_"))?;
                Hexapod::new(base_anchors, payload_anchors).map_err(hexapod_err)?
            }
            None => {
                return Err(ctx.invalid("hexapod.geometry", "is required: \"cubic\", \"general\", \"urdf\" or \"explicit\" (with base_anchors_m and payload_anchors_m)"))
            }
        };
        // A held or moved base is drawn as a plate whose top carries the base anchors (a
        // plate under z = 0 left the struts' lower ends floating above it).
        if matches!(base, BaseKind::Fixed | BaseKind::Prescribed) {
            let z_top = hexapod
                .base_anchors_m
                .iter()
                .map(|a| a.z)
                .fold(f64::INFINITY, f64::min);
            for v in &mut base_visuals {
                v.root_from_box =
                    nalgebra::Isometry3::translation(0.0, 0.0, z_top - 0.5 * v.size_m.z);
            }
        }

        // Struts.
        let s = &file.strut;
        let base_fields = s.fields();
        let base_law = s.law.unwrap_or(StrutLawName::FluidEntrance);
        let default_spec = law(&ctx, "strut", base_law, &base_fields)?;
        if let Some(d) = &base_fields.damper {
            if base_law.is_fluid() {
                warnings.extend(d.plausibility("strut.damper"));
            } else if s
                .overrides
                .iter()
                .all(|o| o.law.is_none_or(|l| !l.is_fluid()))
            {
                warnings.push(format!(
                    "strut.damper: law = {:?} does not use the [strut.damper] table (only fluid_linear and fluid_entrance do): its values, the oil temperature included, have no effect",
                    base_law.as_str()
                ));
            }
        }
        let mut damper_tables = [None; 6];
        if base_law.is_fluid() {
            damper_tables = [base_fields.damper; 6];
        }
        let mut struts = [default_spec; 6];
        let mut seen = [false; 6];
        for (n, o) in s.overrides.iter().enumerate() {
            let field = format!("strut.override[{n}]");
            if o.index > 5 {
                return Err(ctx.invalid(
                    format!("{field}.index"),
                    format!("{} is not a strut index (0 to 5)", o.index),
                ));
            }
            if seen[o.index] {
                return Err(ctx.invalid(
                    format!("{field}.index"),
                    format!("strut {} is overridden twice", o.index),
                ));
            }
            seen[o.index] = true;
            let merged = StrutFields {
                law: o.law.or(base_fields.law),
                stiffness_n_per_m: o.stiffness_n_per_m.or(base_fields.stiffness_n_per_m),
                damping_n_s_per_m: o.damping_n_s_per_m.or(base_fields.damping_n_s_per_m),
                series_stiffness_n_per_m: o
                    .series_stiffness_n_per_m
                    .or(base_fields.series_stiffness_n_per_m),
                joint_bending_stiffness_n_m_per_rad: o
                    .joint_bending_stiffness_n_m_per_rad
                    .or(base_fields.joint_bending_stiffness_n_m_per_rad),
                joint_torsion_stiffness_n_m_per_rad: o
                    .joint_torsion_stiffness_n_m_per_rad
                    .or(base_fields.joint_torsion_stiffness_n_m_per_rad),
                damper: o.damper.or(base_fields.damper),
            };
            let name = merged.law.unwrap_or(base_law);
            struts[o.index] = law(&ctx, &field, name, &merged)?;
            damper_tables[o.index] = if name.is_fluid() { merged.damper } else { None };
            if let Some(d) = &o.damper {
                if name.is_fluid() {
                    warnings.extend(d.plausibility(&format!("{field}.damper")));
                } else {
                    warnings.push(format!(
                        "{field}.damper: law = {:?} does not use a damper table (only fluid_linear and fluid_entrance do): its values have no effect",
                        name.as_str()
                    ));
                }
            }
        }

        // Simulation.
        let sim = resolve_simulation(path, &file.simulation)?;
        let (duration_s, settle_s, rms_bands_hz) = (sim.duration_s, sim.settle_s, sim.rms_bands_hz);
        let sensors = crate::sensor::resolve_sensors(path, &file.sensor, &base)?;
        let transmissibility = match &file.transmissibility {
            Some(t) => Some(crate::transmissibility::resolve(path, t, &sensors)?),
            None => None,
        };
        // The pairing of base and transmissibility kinds is explicit.
        if let Some(t) = &transmissibility {
            let base_kind = match base {
                BaseKind::Fixed => "fixed",
                BaseKind::Prescribed => "prescribed",
                BaseKind::Free(_) => "free",
            };
            let need = match t.kind {
                crate::transmissibility::Kind::Force => "fixed",
                crate::transmissibility::Kind::Motion => "prescribed",
            };
            if base_kind == "free" {
                return Err(ctx.invalid(
                    "transmissibility",
                    "is not defined on a free-floating bus (base.kind = \"free\": it has no support to measure a reaction at, nor a base to move); remove [transmissibility] or use base.kind = \"fixed\" (force) or \"prescribed\" (motion)",
                ));
            }
            if base_kind != need {
                return Err(ctx.invalid(
                    "transmissibility.kind",
                    format!(
                        "{:?} transmissibility needs base.kind = {need:?} (force: the base is held and its reaction measured; motion: the base is moved), but base.kind = {base_kind:?}",
                        t.kind.as_str()
                    ),
                ));
            }
        }

        let recording = file.recording.clone().unwrap_or_default();
        if let Some(r) = recording.rate_hz {
            positive(&ctx, "recording.rate_hz", r)?;
        }
        if let Some(e) = recording.exaggeration {
            positive(&ctx, "recording.exaggeration", e)?;
            if e < 1.0 / MAX_EXAGGERATION {
                return Err(ctx.invalid(
                    "recording.exaggeration",
                    format!("{e:e} is below {:e}: the scene would show no motion at all; leave it out for the automatic factor", 1.0 / MAX_EXAGGERATION),
                ));
            }
            if e > MAX_EXAGGERATION {
                return Err(ctx.invalid(
                    "recording.exaggeration",
                    format!("{e:e} is above {MAX_EXAGGERATION:e}: the magnified scene would overflow (µm motions shown at kilometres); leave it out for the automatic factor"),
                ));
            }
        }

        if let Some(ch) = &recording.channels {
            if ch.is_empty() {
                return Err(ctx.invalid(
                    "recording.channels",
                    "is empty: the recordings would hold nothing; leave channels out to record everything, or run with --no-mcap --no-rerun",
                ));
            }
            if let Some((k, c)) = ch.iter().enumerate().find(|(k, c)| ch[..*k].contains(c)) {
                return Err(ctx.invalid(
                    format!("recording.channels[{k}]"),
                    format!("{:?} is listed twice", c.as_str()),
                ));
            }
        }
        if let Some(ch) = &recording.channels
            && !sensors.is_empty()
            && !ch.contains(&RecordingChannel::Sensors)
        {
            warnings.push(
                "recording.channels leaves out \"sensors\": the [[sensor]] readings are in summary.json and sensors.csv but not in run.mcap (/sensor/<name>) or run.rrd; add \"sensors\" to record them".to_string(),
            );
        }
        if let Some(ch) = &recording.channels
            && sensors.is_empty()
            && ch.contains(&RecordingChannel::Sensors)
        {
            warnings.push(
                "recording.channels names \"sensors\", but the scenario has no [[sensor]]: nothing is recorded under it".to_string(),
            );
        }
        if let Some(ch) = &recording.channels
            && transmissibility.is_none()
            && ch.contains(&RecordingChannel::Transmissibility)
        {
            warnings.push(
                "recording.channels names \"transmissibility\", but the scenario has no [transmissibility]: nothing is recorded under it".to_string(),
            );
        }
        if let Some(ch) = &recording.channels
            && ch.iter().all(|c| *c == RecordingChannel::Spectra)
        {
            warnings.push(
                "recording.channels holds only \"spectra\", which goes to run.rrd and cmg_spectra.csv: run.mcap holds no messages".to_string(),
            );
        }
        let disturbance =
            crate::disturbance::resolve(path, &file.disturbance, payload.com_m, options.seed)?;
        warnings.extend(crate::disturbance::unused_seed(
            &disturbance,
            options.seed.map(|s| format!("--seed {s}")).or_else(|| {
                file.disturbance
                    .seed
                    .map(|s| format!("disturbance.seed = {s}"))
            }),
        ));
        // Sensors that nothing reads: no disturbance run, and no transmissibility output.
        if !sensors.is_empty()
            && matches!(disturbance, crate::Disturbance::None)
            && transmissibility
                .as_ref()
                .is_none_or(|t| t.sensor_outputs.is_empty())
        {
            warnings.push(
                "[[sensor]]: there is no [disturbance], so mvis run has no time-domain run for the sensors to read (no sensors.csv, no cmg_run.sensors), and no [transmissibility] outputs name them (sensor:<name>:<quantity>): they report nothing".to_string(),
            );
        }
        if matches!(base, BaseKind::Prescribed) && !matches!(disturbance, crate::Disturbance::None)
        {
            warnings.push(
                "base.kind = \"prescribed\": mvis run's disturbance run holds the base still (no base motion is specified there); only motion transmissibility moves it".to_string(),
            );
        }
        // A COM far outside the hexapod (a unit slip, a wrong frame) is doubtful.
        {
            let pts: Vec<Vector3<f64>> = hexapod
                .base_anchors_m
                .iter()
                .chain(hexapod.payload_anchors_m.iter())
                .copied()
                .collect();
            let centre = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
            let size = pts.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max);
            let d = (payload.com_m - centre).norm();
            if d > 10.0 * size {
                warnings.push(format!(
                    "the payload COM [{:.3}, {:.3}, {:.3}] m is {d:.3} m from the hexapod's centre, more than ten times its size ({size:.3} m): check the COM's units and frame (the payload frame coincides with the base frame at rest)",
                    payload.com_m.x, payload.com_m.y, payload.com_m.z
                ));
            }
        }
        // A flexible wheel carries its momentum on its own rotor; a rigid one makes the
        // payload a gyrostat in the linear model too: h at t = 0.
        let wheel = match &disturbance {
            crate::Disturbance::Cmg(model) => {
                crate::disturbance::resolve_wheel(path, &file.disturbance, model)?
            }
            _ => None,
        };
        let internal_momentum_n_m_s = match &disturbance {
            crate::Disturbance::Cmg(_) if wheel.is_some() => Vector3::zeros(),
            crate::Disturbance::Cmg(model) => model.evaluate(0.0).momentum_n_m_s,
            _ => Vector3::zeros(),
        };
        let isolator = Isolator {
            payload,
            hexapod,
            struts,
            base,
            internal_momentum_n_m_s,
            wheel,
        };
        isolator.validate().map_err(|e| match e {
            mvis_hexapod::HexapodError::InvalidWheel { field, reason } => {
                ctx.invalid(format!("disturbance.wheel.{field}"), reason)
            }
            e => ctx.invalid("strut", e.to_string()),
        })?;
        // The struts must hold the payload: a design with no strut stiffness, or struts that
        // coincide in pairs (a cube edge of 1e-6 m), passed with modes at 0.000 Hz (a study
        // read 0 as a mode frequency; `mvis modes` failed on summary.json).
        let f = isolator.static_natural_frequencies_hz();
        let (f_min, f_max) = (f[0], f[5]);
        if !(f_max > 0.0 && f_min >= MIN_STATIC_FREQUENCY_RATIO * f_max) {
            // Which key to blame: the struts without a static stiffness (all six: the base
            // strut's, unless overrides set them), a payload far too light or too small in
            // inertia for its struts (1e-300 kg: modes beyond any isolator's and in
            // round-off), else the geometry.
            let unheld: Vec<usize> = (0..6)
                .filter(|&i| isolator.struts[i].parallel_stiffness_n_per_m == 0.0)
                .collect();
            let overrides = !file.strut.overrides.is_empty();
            let too_light = f_max > 1e6 || f_min.is_nan() || f_min < 0.0;
            let (field, why) = if unheld.len() == 6 && !overrides {
                (
                    "strut.stiffness_n_per_m",
                    "no strut has a static stiffness: every damper law relaxes at zero frequency, so k_a holds the payload".to_string(),
                )
            } else if !unheld.is_empty() {
                (
                    "strut",
                    format!(
                        "strut(s) {unheld:?} have no static stiffness (k_a = 0, here or in their [[strut.override]]): every damper law relaxes at zero frequency, so k_a holds the payload"
                    ),
                )
            } else if too_light {
                (
                    "payload",
                    "a payload mass or inertia far too small for the struts' stiffness, so that its modes are beyond any isolator's and in round-off: a unit slip?".to_string(),
                )
            } else {
                (
                    "hexapod",
                    "struts that coincide or nearly meet in a point, or a geometry that leaves a degree of freedom unheld".to_string(),
                )
            };
            return Err(ctx.invalid(
                field,
                format!(
                    "the struts leave the payload (nearly) free: its natural frequencies on their static stiffness run from {f_min:.3e} to {f_max:.3e} Hz, a ratio below {MIN_STATIC_FREQUENCY_RATIO:e} ({why}); mvis needs struts that hold all six degrees of freedom"
                ),
            ));
        }
        let title = file.title.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
        Ok(Self {
            path: path.to_path_buf(),
            source_text: text.to_string(),
            title,
            isolator,
            dt_s: sim.dt_s,
            duration_s,
            payload_visuals,
            base_visuals,
            urdf_files: ctx
                .urdfs
                .iter()
                .map(|u| (u.path.clone(), u.text.clone()))
                .collect(),
            warnings,
            disturbance,
            transmissibility,
            sensors,
            recording,
            settle_s,
            rms_bands_hz,
            damper_tables,
        })
    }
}

/// The largest `[recording] exaggeration` (the automatic factor keeps shown rotations below
/// 0.1 rad; beyond 1e6 a µm motion is drawn at metres).
pub const MAX_EXAGGERATION: f64 = 1e6;
