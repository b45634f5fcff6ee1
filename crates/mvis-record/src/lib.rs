//! # mvis-record
//!
//! Recordings of mvis runs behind one interface, [`Recorder`], so the simulation knows
//! nothing about file formats. This crate has the interface, the plain data it records
//! (frames, transmissibility curves, spectra), the description of every recorded message
//! ([`messages`], shared by the MCAP and Rerun sinks, so that a schema and its writer cannot
//! drift), the 3D scene's pose ([`scene`]) and the MCAP sink ([`mcap_sink::McapRecorder`]:
//! the Foxglove SDK's typed protobuf messages and MCAP writer, with [`proto`] describing
//! mvis's own channels); the Rerun sink lives in `mvis-rerun` (its dependency tree is large,
//! so the physics crates build without it). It depends on no solver: what it records is
//! the plain data of `mvis_hexapod::output` and `mvis_cmg`.
//!
//! Both sinks write to a temporary sibling and rename on [`Recorder::finish`]; a failed or
//! interrupted run still finishes its recorders, with the status recorded in the file.
//! [`BackgroundRecorders`] runs the sinks on a worker thread, so that a recorded run costs
//! little more wall time than an unrecorded one (`tools/bench-recording`).
//!
//! ```
//! use mvis_record::{RecordingOptions, Channels};
//! let o = RecordingOptions::default();
//! assert_eq!(o.rate_hz, 1000.0);
//! assert!(o.channels.contains(Channels::STRUTS));
//! ```

pub mod background;
pub mod mcap_sink;
pub mod messages;
pub mod proto;
pub mod scene;

pub use background::BackgroundRecorders;
pub use mvis_hexapod::output::{StepOutput, StrutOutput};

use std::path::PathBuf;

use mvis_cmg::DisturbanceSample;
use nalgebra::{Isometry3, Vector3};

/// Creates `path` as a new, empty file (a sink's temporary `.partial`): whatever was left at
/// that name is removed first, and the file is opened with `create_new`, so that a symlink
/// left there is never followed to a file outside the output folder.
pub fn create_fresh(path: &std::path::Path) -> std::io::Result<std::fs::File> {
    // Nothing there, a folder there or no permission: create_new below reports what matters.
    let _ = std::fs::remove_file(path);
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
}

/// Errors of the recorders.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A file operation failed.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// The encoder failed.
    #[error("{0}")]
    Encode(String),
    /// The live server could not start at the address asked for.
    #[error("the live server cannot start on {addr}: {reason}")]
    Live {
        /// The address asked for.
        addr: String,
        /// Why not.
        reason: String,
    },
    /// A recorded value is not a finite number (the run diverged).
    #[error("non-finite value in {topic} {field} at t = {t_s} s: the run diverged")]
    NonFinite {
        /// The message.
        topic: &'static str,
        /// The field.
        field: &'static str,
        /// Simulation time \[s\].
        t_s: f64,
    },
}

/// Which channel groups to record (bit set); the names are `[recording] channels`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channels(pub u32);

impl Channels {
    /// Base and payload poses (the MCAP's `/tf`); nothing in Rerun, whose 3D transforms are
    /// the scene's (`SCENE`).
    pub const POSES: Self = Self(1);
    /// The 3D scene (`/scene`).
    pub const SCENE: Self = Self(2);
    /// Strut states (`/struts`).
    pub const STRUTS: Self = Self(4);
    /// The payload's motion relative to the base (`/payload/motion`), its twist and
    /// acceleration (`/payload/twist`), and their plots.
    pub const TWIST: Self = Self(8);
    /// The disturbance (`/disturbance`).
    pub const DISTURBANCE: Self = Self(16);
    /// The base reaction wrench (`/base/wrench`).
    pub const BASE_WRENCH: Self = Self(32);
    /// Transmissibility results (`/transmissibility`, `/transmissibility/bode`).
    pub const TRANSMISSIBILITY: Self = Self(64);
    /// The CMG run's spectra (Rerun).
    pub const SPECTRA: Self = Self(128);
    /// The sensor points' readings (`/sensor/<name>`, and their plots).
    pub const SENSORS: Self = Self(256);
    /// Everything.
    pub const ALL: Self = Self(511);

    /// The names `[recording] channels` may give, with their bits.
    pub const NAMES: [(&'static str, Self); 9] = [
        ("poses", Self::POSES),
        ("scene", Self::SCENE),
        ("struts", Self::STRUTS),
        ("twist", Self::TWIST),
        ("disturbance", Self::DISTURBANCE),
        ("base_wrench", Self::BASE_WRENCH),
        ("transmissibility", Self::TRANSMISSIBILITY),
        ("spectra", Self::SPECTRA),
        ("sensors", Self::SENSORS),
    ];

    /// Whether `other` is included.
    pub fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// The union of channel groups.
    pub fn union(parts: impl IntoIterator<Item = Self>) -> Self {
        Self(parts.into_iter().fold(0, |c, p| c | p.0))
    }
}

/// How to record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordingOptions {
    /// Record rate of the time series \[Hz\] (≥ 2.5× the top line they carry).
    pub rate_hz: f64,
    /// Channel groups.
    pub channels: Channels,
    /// Magnification of the payload's motion relative to its base in the 3D scenes (the
    /// true poses are recorded unscaled in `/tf` and in the plots).
    pub magnification: f64,
    /// The 3D scene's rate \[Hz\].
    pub scene_rate_hz: f64,
}

impl Default for RecordingOptions {
    fn default() -> Self {
        Self {
            rate_hz: 1000.0,
            channels: Channels::ALL,
            magnification: 1.0,
            scene_rate_hz: scene::SCENE_RATE_HZ,
        }
    }
}

/// A display box posed in the base frame at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneBox {
    /// Edge lengths \[m\].
    pub size_m: Vector3<f64>,
    /// Pose of the centre at rest (base frame).
    pub pose: Isometry3<f64>,
}

/// The mvis command that writes a recording, and so what it holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordingCommand {
    /// `mvis run`: the time series at the record rate (with a disturbance), the 3D scene,
    /// then the transmissibility results.
    Run,
    /// `mvis transmissibility`: the transmissibility results and the isolator at rest.
    Transmissibility,
}

impl RecordingCommand {
    /// The command's name, as typed (`run`, `transmissibility`): the metadata's `command`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Run => "run",
            Self::Transmissibility => "transmissibility",
        }
    }
}

/// What a recording is about (written once at the start).
#[derive(Clone, Debug)]
pub struct RunMeta {
    /// Title (the Rerun recording's name).
    pub title: String,
    /// A recording id unique to this run (two runs opened together stay two recordings).
    pub recording_id: String,
    /// Scenario file.
    pub scenario_path: String,
    /// Scenario text.
    pub scenario_text: String,
    /// URDF files (path, text).
    pub urdf_files: Vec<(String, String)>,
    /// The resolved model as JSON text.
    pub model_json: String,
    /// mvis version.
    pub mvis_version: String,
    /// The mvis command that writes the recording (`run`, `transmissibility`).
    pub command: RecordingCommand,
    /// Whether the recording holds time series: `mvis run` of a scenario with a
    /// disturbance. Without (`mvis transmissibility`, or a run with no disturbance) the
    /// rates, the magnification, the settle time, the tension scale and the seed describe
    /// nothing recorded: the recordings say `none` for them, and show no empty plots.
    pub time_series: bool,
    /// Whether transmissibility results are to come (the scenario has `[transmissibility]`
    /// and the channels hold it).
    pub transmissibility: bool,
    /// Base anchors (base frame) \[m\].
    pub base_anchors_m: [Vector3<f64>; 6],
    /// Payload anchors (payload frame) \[m\].
    pub payload_anchors_m: [Vector3<f64>; 6],
    /// Payload COM (payload frame) \[m\]: the 3D scene magnifies about it.
    pub payload_com_m: Vector3<f64>,
    /// Payload display boxes.
    pub payload_boxes: Vec<SceneBox>,
    /// Base display boxes.
    pub base_boxes: Vec<SceneBox>,
    /// Whether the base moves (a free bus or a prescribed base): its transform is then
    /// recorded every frame, else once.
    pub base_moves: bool,
    /// Rotor centre (payload frame) \[m\], if there is a rotor.
    pub rotor_center_m: Option<Vector3<f64>>,
    /// Tension that maps to full colour in the scene \[N\].
    pub tension_scale_n: f64,
    /// Start of the analysed record \[s\] (marked in the recordings).
    pub settle_s: f64,
    /// Run length \[s\].
    pub duration_s: f64,
    /// Options.
    pub options: RecordingOptions,
    /// The disturbance seed in use (harmonic and noise phases), if the disturbance has one:
    /// a `--seed` replaces the one in `scenario_text`.
    pub seed: Option<u64>,
    /// The sensor points (`[[sensor]]`): each is recorded as `/sensor/<name>`.
    pub sensors: Vec<mvis_hexapod::Sensor>,
}

impl Default for RunMeta {
    /// An untitled run with no geometry, no visuals and the default options (for examples
    /// and tests; a real run fills every field from its scenario).
    fn default() -> Self {
        Self {
            title: String::new(),
            recording_id: "mvis-example".into(),
            scenario_path: String::new(),
            scenario_text: String::new(),
            urdf_files: Vec::new(),
            model_json: "{}".into(),
            mvis_version: env!("CARGO_PKG_VERSION").into(),
            command: RecordingCommand::Run,
            time_series: true,
            transmissibility: true,
            base_anchors_m: [Vector3::zeros(); 6],
            payload_anchors_m: [Vector3::zeros(); 6],
            payload_com_m: Vector3::zeros(),
            payload_boxes: Vec::new(),
            base_boxes: Vec::new(),
            base_moves: false,
            rotor_center_m: None,
            tension_scale_n: 1.0,
            settle_s: 0.0,
            duration_s: 0.0,
            options: RecordingOptions::default(),
            seed: None,
            sensors: Vec::new(),
        }
    }
}

/// One recorded instant (owned: frames cross to the recording thread).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// The simulation outputs.
    pub out: StepOutput,
    /// The disturbance applied over the step.
    pub disturbance: DisturbanceSample,
}

/// One transmissibility curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// linear | equivalent_linear | time_domain | harmonic_balance.
    pub method: String,
    /// Excitation amplitude.
    pub excitation_amplitude: f64,
    /// Input axis name.
    pub input: String,
    /// Output axis name.
    pub output: String,
    /// Frequencies \[Hz\], ascending.
    pub frequency_hz: Vec<f64>,
    /// |T|.
    pub magnitude: Vec<f64>,
    /// Phase \[deg\].
    pub phase_deg: Vec<f64>,
    /// THD (0 for the linear methods).
    pub thd: Vec<f64>,
    /// Harmonic balance: whether each point's periodic solution is stable (its Floquet
    /// multipliers); `None` for the methods that do not tell. An unstable point is a steady
    /// response that a run does not settle on: the viewers mark it.
    pub stable: Vec<Option<bool>>,
    /// Whether each point settled (`false`: a stepped sine that did not settle within its
    /// windows, its last estimate kept, as transmissibility.csv's `settled`). The viewers
    /// mark it. Empty: all settled.
    pub settled: Vec<bool>,
}

/// The unit of an excitation amplitude: `excitation` (force | displacement | acceleration,
/// as summary.json's) on a linear input axis, or an `angular` one (a moment or a rotation).
pub fn amplitude_unit(excitation: &str, angular: bool) -> &'static str {
    match (excitation, angular) {
        ("force", false) => "N",
        ("force", true) => "N·m",
        ("displacement", false) => "m",
        ("displacement", true) => "rad",
        ("acceleration", false) => "m/s²",
        ("acceleration", true) => "rad/s²",
        _ => "",
    }
}

/// |T| in dB: 20·log10|T|, −∞ for a structural zero (exactly 0, as transmissibility.csv
/// writes it).
pub fn magnitude_db(magnitude: f64) -> f64 {
    if magnitude > 0.0 {
        20.0 * magnitude.log10()
    } else {
        f64::NEG_INFINITY
    }
}

/// The transmissibility results of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TransmissibilityRecord {
    /// force | motion.
    pub kind: String,
    /// What the excitation amplitudes are: `force` (N, N·m), `displacement` (m, rad) or
    /// `acceleration` (m/s², rad/s²), as summary.json's `excitation`.
    pub excitation: String,
    /// The curves.
    pub curves: Vec<Curve>,
    /// The Bode overview as PNG.
    pub bode_png: Option<Vec<u8>>,
}

/// One spectrum group (force, moment, acceleration): rigid mount against isolated.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectrumGroup {
    /// `force`, `moment`, `acceleration`.
    pub name: String,
    /// The unit, e.g. `N`.
    pub unit: String,
    /// Vector amplitude spectrum on the rigid mount (empty if there is none).
    pub rigid: Vec<f64>,
    /// … and isolated.
    pub isolated: Vec<f64>,
}

/// An expected line marked on the spectra.
#[derive(Clone, Debug, PartialEq)]
pub struct LineMark {
    /// \[Hz\].
    pub frequency_hz: f64,
    /// What it is (kind and source).
    pub label: String,
    /// `[group]`: (rigid, isolated) amplitude from the line fit, if the group carries it.
    pub amplitudes: Vec<Option<(f64, f64)>>,
}

/// The CMG run's spectra.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpectraRecord {
    /// Bin frequencies \[Hz\].
    pub frequencies_hz: Vec<f64>,
    /// The groups.
    pub groups: Vec<SpectrumGroup>,
    /// The expected lines.
    pub lines: Vec<LineMark>,
    /// Waterfall images of a speed ramp (PNG, as `waterfall_<channel>.png`), by channel.
    pub waterfalls: Vec<WaterfallImage>,
}

/// One waterfall as an image.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WaterfallImage {
    /// The channel (`base_force`, `payload_acceleration`).
    pub channel: String,
    /// The PNG bytes.
    pub png: Vec<u8>,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum RunStatus {
    /// Ran to the end.
    Complete,
    /// Stopped early (error or interruption); the recording holds what was simulated.
    Incomplete {
        /// Why.
        reason: String,
    },
}

/// A recording sink. Sinks are `Send` so that they can run on a worker thread
/// ([`BackgroundRecorders`]).
pub trait Recorder: Send {
    /// Called once before the first frame.
    fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError>;
    /// Called for every recorded frame, in time order.
    fn record(&mut self, frame: &Frame) -> Result<(), RecordError>;
    /// Transmissibility results.
    fn transmissibility(&mut self, t: &TransmissibilityRecord) -> Result<(), RecordError>;
    /// The CMG run's spectra.
    fn spectra(&mut self, s: &SpectraRecord) -> Result<(), RecordError>;
    /// Finalises the file(s) (always call it, also after an error); returns them.
    fn finish(&mut self, status: &RunStatus) -> Result<Vec<PathBuf>, RecordError>;
}

/// A stable 128-bit hash of a text (FNV-1a): recording ids and blueprint ids derive from it,
/// so the same run gets the same ids.
pub fn stable_hash128(s: &str) -> u128 {
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for b in s.bytes() {
        h ^= u128::from(b);
        h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013b);
    }
    h
}

/// A recording id for a run identified by `source` (its output folder, scenario, seed and
/// version): `mvis-` and 32 hex digits.
pub fn recording_id(source: &str) -> String {
    format!("mvis-{:032x}", stable_hash128(source))
}

/// Colour of a strut by tension: blue (compression) through grey to red (tension), RGBA 0–1.
pub fn tension_color(tension_n: f64, scale_n: f64) -> [f64; 4] {
    let u = (tension_n / scale_n.max(f64::MIN_POSITIVE)).clamp(-1.0, 1.0);
    if u >= 0.0 {
        [0.6 + 0.4 * u, 0.6 - 0.5 * u, 0.6 - 0.5 * u, 1.0]
    } else {
        [0.6 + 0.5 * u, 0.6 + 0.5 * u, 0.6 - 0.4 * u, 1.0]
    }
}

/// Six distinct colours for the struts in plots and labels (sRGB): the same index has the
/// same colour in every view.
pub const STRUT_COLORS: [[u8; 3]; 6] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [23, 190, 207],
];

/// Fans one stream of calls out to several recorders.
pub struct Recorders(pub Vec<Box<dyn Recorder>>);

impl Recorder for Recorders {
    fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
        self.0.iter_mut().try_for_each(|r| r.begin(meta))
    }

    fn record(&mut self, frame: &Frame) -> Result<(), RecordError> {
        self.0.iter_mut().try_for_each(|r| r.record(frame))
    }

    fn transmissibility(&mut self, t: &TransmissibilityRecord) -> Result<(), RecordError> {
        self.0.iter_mut().try_for_each(|r| r.transmissibility(t))
    }

    fn spectra(&mut self, s: &SpectraRecord) -> Result<(), RecordError> {
        self.0.iter_mut().try_for_each(|r| r.spectra(s))
    }

    /// `finish` on all (each is attempted even if another fails); returns the files.
    fn finish(&mut self, status: &RunStatus) -> Result<Vec<PathBuf>, RecordError> {
        let mut files = Vec::new();
        let mut first_err = None;
        for r in &mut self.0 {
            match r.finish(status) {
                Ok(p) => files.extend(p),
                Err(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
        match first_err {
            Some(e) => Err(e),
            None => Ok(files),
        }
    }
}
