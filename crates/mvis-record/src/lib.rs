//! # mvis-record
//!
//! Recordings of mvis runs behind one interface, [`Recorder`], so the simulation knows
//! nothing about file formats. This crate has the interface and the MCAP sink
//! ([`mcap_sink::McapRecorder`], Foxglove conventions); the Rerun sink lives in `mvis-rerun`
//! (its dependency tree is large, so the physics crates build without it).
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

pub use background::BackgroundRecorders;

use std::path::PathBuf;

use mvis_analysis::transmissibility::{Kind, Point};
use mvis_cmg::DisturbanceSample;
use mvis_sim::StepOutput;
use nalgebra::{Isometry3, Vector3};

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
}

/// Which channel groups to record (bit set).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channels(pub u32);

impl Channels {
    /// Base and payload poses (`/tf`).
    pub const POSES: Self = Self(1);
    /// The 3D scene (`/scene`).
    pub const SCENE: Self = Self(2);
    /// Strut states (`/struts`).
    pub const STRUTS: Self = Self(4);
    /// Payload twist and acceleration (`/payload/twist`).
    pub const TWIST: Self = Self(8);
    /// The disturbance (`/disturbance`).
    pub const DISTURBANCE: Self = Self(16);
    /// The base reaction wrench (`/base/wrench`).
    pub const BASE_WRENCH: Self = Self(32);
    /// Transmissibility results (`/transmissibility`).
    pub const TRANSMISSIBILITY: Self = Self(64);
    /// Everything.
    pub const ALL: Self = Self(127);

    /// Whether `other` is included.
    pub fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// From the `[recording] channels` names.
    pub fn from_names(names: &[String]) -> Self {
        let mut c = 0;
        for n in names {
            c |= match n.as_str() {
                "poses" => 1,
                "scene" => 2,
                "struts" => 4,
                "twist" => 8,
                "disturbance" => 16,
                "base_wrench" => 32,
                "transmissibility" => 64,
                _ => 0,
            };
        }
        Self(c)
    }
}

/// How to record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordingOptions {
    /// Record rate \[Hz\].
    pub rate_hz: f64,
    /// Channel groups.
    pub channels: Channels,
    /// Magnification of the payload's motion in the 3D scenes (the true poses are recorded
    /// unscaled in `/tf` and in the plots).
    pub exaggeration: f64,
}

impl Default for RecordingOptions {
    fn default() -> Self {
        Self {
            rate_hz: 1000.0,
            channels: Channels::ALL,
            exaggeration: 1000.0,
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

/// What a recording is about (written once at the start).
#[derive(Clone, Debug)]
pub struct RunMeta {
    /// Title.
    pub title: String,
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
    /// Base anchors (base frame) \[m\].
    pub base_anchors_m: [Vector3<f64>; 6],
    /// Payload anchors (payload frame) \[m\].
    pub payload_anchors_m: [Vector3<f64>; 6],
    /// Payload display boxes.
    pub payload_boxes: Vec<SceneBox>,
    /// Base display boxes.
    pub base_boxes: Vec<SceneBox>,
    /// Rotor centre (payload frame) \[m\], if there is a rotor.
    pub rotor_center_m: Option<Vector3<f64>>,
    /// Tension that maps to full colour in the scene \[N\].
    pub tension_scale_n: f64,
    /// Options.
    pub options: RecordingOptions,
}

impl Default for RunMeta {
    /// An untitled run with no geometry, no visuals and the default options (for examples
    /// and tests; a real run fills every field from its scenario).
    fn default() -> Self {
        Self {
            title: String::new(),
            scenario_path: String::new(),
            scenario_text: String::new(),
            urdf_files: Vec::new(),
            model_json: "{}".into(),
            mvis_version: env!("CARGO_PKG_VERSION").into(),
            base_anchors_m: [Vector3::zeros(); 6],
            payload_anchors_m: [Vector3::zeros(); 6],
            payload_boxes: Vec::new(),
            base_boxes: Vec::new(),
            rotor_center_m: None,
            tension_scale_n: 1.0,
            options: RecordingOptions::default(),
        }
    }
}

/// One recorded instant.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    /// The simulation outputs.
    pub out: &'a StepOutput,
    /// The disturbance applied over the step.
    pub disturbance: &'a DisturbanceSample,
    /// Payload COM acceleration, world [m/s²].
    pub acceleration_m_s2: Vector3<f64>,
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
    /// Transmissibility results, with an optional Bode plot image (PNG).
    fn transmissibility(
        &mut self,
        kind: Kind,
        points: &[Point],
        bode_png: Option<&[u8]>,
    ) -> Result<(), RecordError>;
    /// Finalises the file (always call it, also after an error).
    fn finish(&mut self, status: &RunStatus) -> Result<PathBuf, RecordError>;
}

/// The payload pose shown in the 3D scenes: translation and rotation magnified by `e` about
/// the rest pose, so that µm motion becomes visible.
pub fn exaggerated(pose: &Isometry3<f64>, e: f64) -> Isometry3<f64> {
    let r = nalgebra::UnitQuaternion::from_scaled_axis(pose.rotation.scaled_axis() * e);
    Isometry3::from_parts(nalgebra::Translation3::from(pose.translation.vector * e), r)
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

/// Fans one stream of calls out to several recorders.
pub struct Recorders(pub Vec<Box<dyn Recorder>>);

impl Recorders {
    /// `begin` on all.
    pub fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
        self.0.iter_mut().try_for_each(|r| r.begin(meta))
    }
    /// `record` on all.
    pub fn record(&mut self, frame: &Frame) -> Result<(), RecordError> {
        self.0.iter_mut().try_for_each(|r| r.record(frame))
    }
    /// `transmissibility` on all.
    pub fn transmissibility(
        &mut self,
        kind: Kind,
        points: &[Point],
        png: Option<&[u8]>,
    ) -> Result<(), RecordError> {
        self.0
            .iter_mut()
            .try_for_each(|r| r.transmissibility(kind, points, png))
    }
    /// `finish` on all (each is attempted even if another fails); returns the files.
    pub fn finish(&mut self, status: &RunStatus) -> Result<Vec<PathBuf>, RecordError> {
        let mut files = Vec::new();
        let mut first_err = None;
        for r in &mut self.0 {
            match r.finish(status) {
                Ok(p) => files.push(p),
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
