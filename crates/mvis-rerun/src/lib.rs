//! # mvis-rerun
//!
//! The Rerun sink of [`mvis_record::Recorder`]: a `.rrd` written with
//! `RecordingStream::save`, holding
//! - `world/…`: the base, the payload (its motion magnified by the stated exaggeration), the
//!   six struts as line strips coloured by tension and the CMG spin axis as an arrow;
//! - `plots/…`: strut tensions and ΔP, payload acceleration, base reaction wrench and the
//!   disturbance, as named series with units, sent in blocks with `send_columns` on a
//!   `sim_time` duration timeline;
//! - `transmissibility/…`: |T| in dB and phase per pair against a `frequency_mhz` sequence
//!   timeline, and the Bode plot as an image when one is given;
//! - a blueprint laying out the 3D view and the plots.
//!
//! No wall-clock timeline is logged (`log_time` is disabled and the recording id is fixed).
//! Rerun still stamps its internal row and chunk ids with the wall clock, so two identical
//! runs give files with identical content but not identical bytes (`rerun rrd compare`).
//!
//! The crate is separate because `rerun` brings about 400 dependencies.
//!
//! ```
//! use mvis_record::{Frame, Recorder, RunMeta, RunStatus};
//! use mvis_rerun::RerunRecorder;
//! use nalgebra::{Isometry3, Vector3};
//!
//! let dir = std::env::temp_dir().join(format!("mvis-rerun-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("run.rrd");
//! let mut rec = RerunRecorder::create(&path)?;
//! rec.begin(&RunMeta { title: "doc example".into(), ..Default::default() })?;
//! // One frame at rest, as a simulation would hand it over at each record instant.
//! let out = mvis_sim::StepOutput {
//!     t_s: 1e-3,
//!     payload_pose: Isometry3::identity(),
//!     payload_velocity_m_s: Vector3::zeros(),
//!     payload_angular_velocity_rad_s: Vector3::zeros(),
//!     payload_acceleration_m_s2: Vector3::zeros(),
//!     base_pose: Isometry3::identity(),
//!     struts: Default::default(),
//!     base_reaction_force_n: Vector3::zeros(),
//!     base_reaction_torque_n_m: Vector3::zeros(),
//! };
//! let disturbance = mvis_cmg::DisturbanceSample::default();
//! rec.record(&Frame { out: &out, disturbance: &disturbance, acceleration_m_s2: Vector3::zeros() })?;
//! // Until `finish` the file is `run.rrd.partial`; then it is complete and renamed.
//! assert_eq!(rec.finish(&RunStatus::Complete)?, path);
//! assert!(std::fs::metadata(&path)?.len() > 0);
//! std::fs::remove_dir_all(&dir).ok();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};

use mvis_analysis::transmissibility::{Kind, Point};
use mvis_record::{
    Channels, Frame, RecordError, Recorder, RunMeta, RunStatus, exaggerated, tension_color,
};
use rerun::blueprint::{
    Blueprint, Horizontal, Spatial3DView, Tabs, TimePanel, TimeSeriesView, Vertical,
};
use rerun::{
    Arrows3D, Boxes3D, EncodedImage, FillMode, LineStrips3D, Quaternion, RecordingStream,
    RecordingStreamBuilder, Scalars, SeriesLines, TextDocument, TimeColumn, Transform3D,
};

/// Frames buffered before a `send_columns` block.
const BLOCK: usize = 2048;
/// The 3D scene is logged at most this often [Hz] (plots get every recorded frame).
const SCENE_RATE_HZ: f64 = 100.0;

fn err(path: &Path, e: impl std::fmt::Display) -> RecordError {
    RecordError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Buffered plot columns.
#[derive(Default)]
struct Columns {
    t: Vec<f64>,
    series: Vec<(String, Vec<f64>)>,
}

/// The Rerun recorder.
pub struct RerunRecorder {
    path: PathBuf,
    tmp: PathBuf,
    rec: Option<RecordingStream>,
    meta: Option<std::sync::Arc<RunMeta>>,
    cols: Columns,
    last_scene_t: f64,
    frames: u64,
    finished: Option<PathBuf>,
}

fn q(r: &nalgebra::UnitQuaternion<f64>) -> Quaternion {
    Quaternion::from_xyzw([r.i as f32, r.j as f32, r.k as f32, r.w as f32])
}

fn p3(v: &nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn rgba(c: [f64; 4]) -> [u8; 4] {
    c.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
}

const PLOTS: [(&str, &str); 14] = [
    ("plots/struts/tension_n/s0", "strut 0 tension [N]"),
    ("plots/struts/tension_n/s1", "strut 1 tension [N]"),
    ("plots/struts/tension_n/s2", "strut 2 tension [N]"),
    ("plots/struts/tension_n/s3", "strut 3 tension [N]"),
    ("plots/struts/tension_n/s4", "strut 4 tension [N]"),
    ("plots/struts/tension_n/s5", "strut 5 tension [N]"),
    ("plots/struts/pressure_difference_pa/s0", "strut 0 ΔP [Pa]"),
    ("plots/payload/acceleration_m_s2/x", "payload a_x [m/s²]"),
    ("plots/payload/acceleration_m_s2/y", "payload a_y [m/s²]"),
    ("plots/payload/acceleration_m_s2/z", "payload a_z [m/s²]"),
    ("plots/base_wrench/force_n/x", "base F_x [N]"),
    ("plots/base_wrench/force_n/y", "base F_y [N]"),
    ("plots/base_wrench/force_n/z", "base F_z [N]"),
    ("plots/disturbance/force_n/x", "disturbance F_x [N]"),
];

const MORE_PLOTS: [(&str, &str); 10] = [
    ("plots/struts/pressure_difference_pa/s1", "strut 1 ΔP [Pa]"),
    ("plots/struts/pressure_difference_pa/s2", "strut 2 ΔP [Pa]"),
    ("plots/struts/pressure_difference_pa/s3", "strut 3 ΔP [Pa]"),
    ("plots/struts/pressure_difference_pa/s4", "strut 4 ΔP [Pa]"),
    ("plots/struts/pressure_difference_pa/s5", "strut 5 ΔP [Pa]"),
    ("plots/base_wrench/torque_n_m/x", "base M_x [N·m]"),
    ("plots/base_wrench/torque_n_m/y", "base M_y [N·m]"),
    ("plots/base_wrench/torque_n_m/z", "base M_z [N·m]"),
    ("plots/disturbance/force_n/y", "disturbance F_y [N]"),
    ("plots/disturbance/force_n/z", "disturbance F_z [N]"),
];

/// Every plot entity and its series name (with unit).
pub fn plot_entities() -> Vec<(&'static str, &'static str)> {
    PLOTS.iter().chain(MORE_PLOTS.iter()).copied().collect()
}

fn plot_values(f: &Frame) -> Vec<f64> {
    let o = f.out;
    let s = &o.struts;
    let d = f.disturbance;
    let a = f.acceleration_m_s2;
    vec![
        s[0].tension_n,
        s[1].tension_n,
        s[2].tension_n,
        s[3].tension_n,
        s[4].tension_n,
        s[5].tension_n,
        s[0].pressure_difference_pa,
        a.x,
        a.y,
        a.z,
        o.base_reaction_force_n.x,
        o.base_reaction_force_n.y,
        o.base_reaction_force_n.z,
        d.force_n.x,
        s[1].pressure_difference_pa,
        s[2].pressure_difference_pa,
        s[3].pressure_difference_pa,
        s[4].pressure_difference_pa,
        s[5].pressure_difference_pa,
        o.base_reaction_torque_n_m.x,
        o.base_reaction_torque_n_m.y,
        o.base_reaction_torque_n_m.z,
        d.force_n.y,
        d.force_n.z,
    ]
}

impl RerunRecorder {
    /// Creates `path` (written as a temporary sibling until [`Recorder::finish`]).
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let tmp = path.with_extension("rrd.partial");
        let blueprint = Blueprint::new(Horizontal::new([
            Spatial3DView::new("isolator (payload motion exaggerated)")
                .with_origin("/world")
                .into(),
            Tabs::new([
                Vertical::new([
                    TimeSeriesView::new("strut tensions [N]")
                        .with_origin("/plots/struts/tension_n")
                        .into(),
                    TimeSeriesView::new("base reaction force [N]")
                        .with_origin("/plots/base_wrench/force_n")
                        .into(),
                    TimeSeriesView::new("payload acceleration [m/s²]")
                        .with_origin("/plots/payload")
                        .into(),
                ])
                .into(),
                Vertical::new([
                    TimeSeriesView::new("strut ΔP [Pa]")
                        .with_origin("/plots/struts/pressure_difference_pa")
                        .into(),
                    TimeSeriesView::new("base reaction moment [N·m]")
                        .with_origin("/plots/base_wrench/torque_n_m")
                        .into(),
                    TimeSeriesView::new("disturbance force [N]")
                        .with_origin("/plots/disturbance")
                        .into(),
                ])
                .into(),
                Vertical::new([
                    TimeSeriesView::new("transmissibility |T| [dB] vs frequency [mHz]")
                        .with_origin("/transmissibility")
                        .into(),
                    rerun::blueprint::Spatial2DView::new("Bode plot")
                        .with_origin("/transmissibility_image")
                        .into(),
                ])
                .into(),
            ])
            .into(),
        ]))
        .with_time_panel(TimePanel::new().with_timeline("sim_time"));
        let rec = RecordingStreamBuilder::new("mvis")
            .recording_id(format!(
                "mvis-{}",
                path.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            ))
            .enabled(true)
            // Chunk by row count only, never by wall-clock ticks, so that the same run gives
            // the same chunks (and `rerun rrd compare` sees identical content).
            .batcher_config(rerun::log::ChunkBatcherConfig {
                flush_tick: std::time::Duration::MAX,
                flush_num_bytes: u64::MAX,
                flush_num_rows: 512,
                ..rerun::log::ChunkBatcherConfig::DEFAULT
            })
            .with_blueprint(blueprint)
            .save(&tmp)
            .map_err(|e| err(&tmp, e))?;
        rec.set_log_time_enabled(false);
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            rec: Some(rec),
            meta: None,
            cols: Columns::default(),
            last_scene_t: f64::NEG_INFINITY,
            frames: 0,
            finished: None,
        })
    }

    fn rec(&self) -> Result<&RecordingStream, RecordError> {
        self.rec
            .as_ref()
            .ok_or_else(|| err(&self.tmp, "already finished"))
    }

    fn flush_columns(&mut self) -> Result<(), RecordError> {
        if self.cols.t.is_empty() {
            return Ok(());
        }
        let rec = self
            .rec
            .as_ref()
            .ok_or_else(|| err(&self.tmp, "already finished"))?;
        for (entity, values) in &self.cols.series {
            let cols = Scalars::new(values.iter().copied())
                .columns_of_unit_batches()
                .map_err(|e| err(&self.tmp, e))?;
            rec.send_columns(
                entity.as_str(),
                [TimeColumn::new_duration_secs(
                    "sim_time",
                    self.cols.t.iter().copied(),
                )],
                cols,
            )
            .map_err(|e| err(&self.tmp, e))?;
        }
        self.cols.t.clear();
        for (_, v) in &mut self.cols.series {
            v.clear();
        }
        Ok(())
    }
}

impl Recorder for RerunRecorder {
    fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
        let rec = self.rec()?;
        let ex = meta.options.exaggeration;
        rec.log_static("world/info", &TextDocument::from_markdown(format!(
            "# {}\n\nPayload motion in the 3D view is **magnified ×{ex}** (visual exaggeration); the plots and `run.mcap` `/tf` hold the true motion.\n\nScenario: `{}`  \nmvis {}",
            meta.title, meta.scenario_path, meta.mvis_version
        ))).map_err(|x| err(&self.tmp, x))?;
        rec.log_static("scenario", &TextDocument::new(meta.scenario_text.clone()))
            .map_err(|x| err(&self.tmp, x))?;
        if !meta.base_boxes.is_empty() {
            let b = Boxes3D::from_centers_and_half_sizes(
                meta.base_boxes
                    .iter()
                    .map(|b| p3(&b.pose.translation.vector)),
                meta.base_boxes.iter().map(|b| p3(&(b.size_m * 0.5))),
            )
            .with_quaternions(meta.base_boxes.iter().map(|b| q(&b.pose.rotation)))
            .with_colors([[115u8, 120, 128, 255]])
            .with_fill_mode(FillMode::Solid);
            rec.log_static("world/base", &b)
                .map_err(|x| err(&self.tmp, x))?;
        }
        if !meta.payload_boxes.is_empty() {
            let b = Boxes3D::from_centers_and_half_sizes(
                meta.payload_boxes
                    .iter()
                    .map(|b| p3(&b.pose.translation.vector)),
                meta.payload_boxes.iter().map(|b| p3(&(b.size_m * 0.5))),
            )
            .with_quaternions(meta.payload_boxes.iter().map(|b| q(&b.pose.rotation)))
            .with_colors([[217u8, 166, 51, 200]])
            .with_fill_mode(FillMode::Solid);
            rec.log_static("world/payload/body", &b)
                .map_err(|x| err(&self.tmp, x))?;
        }
        if meta.options.channels.contains(Channels::STRUTS)
            || meta.options.channels.contains(Channels::TWIST)
            || meta.options.channels.contains(Channels::BASE_WRENCH)
            || meta.options.channels.contains(Channels::DISTURBANCE)
        {
            for (entity, name) in plot_entities() {
                rec.log_static(entity, &SeriesLines::new().with_names([name]))
                    .map_err(|x| err(&self.tmp, x))?;
            }
        }
        self.cols.series = plot_entities()
            .into_iter()
            .map(|(en, _)| (en.to_string(), Vec::new()))
            .collect();
        self.meta = Some(std::sync::Arc::new(meta.clone()));
        Ok(())
    }

    fn record(&mut self, f: &Frame) -> Result<(), RecordError> {
        let Some(meta) = self.meta.clone() else {
            return Ok(());
        };
        let t = f.out.t_s;
        self.frames += 1;
        self.cols.t.push(t);
        for ((_, col), v) in self.cols.series.iter_mut().zip(plot_values(f)) {
            col.push(v);
        }
        if self.cols.t.len() >= BLOCK {
            self.flush_columns()?;
        }
        if meta.options.channels.contains(Channels::SCENE)
            && t - self.last_scene_t >= 1.0 / SCENE_RATE_HZ - 1e-12
        {
            self.last_scene_t = t;
            let rec = self.rec()?;
            rec.set_duration_secs("sim_time", t);
            let shown = exaggerated(&f.out.payload_pose, meta.options.exaggeration);
            rec.log(
                "world/payload",
                &Transform3D::from_translation_rotation(
                    p3(&shown.translation.vector),
                    q(&shown.rotation),
                ),
            )
            .map_err(|x| err(&self.tmp, x))?;
            let strips: Vec<Vec<[f32; 3]>> = (0..6)
                .map(|i| {
                    let b = f
                        .out
                        .base_pose
                        .transform_point(&nalgebra::Point3::from(meta.base_anchors_m[i]))
                        .coords;
                    let p = shown
                        .transform_point(&nalgebra::Point3::from(meta.payload_anchors_m[i]))
                        .coords;
                    vec![p3(&b), p3(&p)]
                })
                .collect();
            let colors: Vec<[u8; 4]> = f
                .out
                .struts
                .iter()
                .map(|s| rgba(tension_color(s.tension_n, meta.tension_scale_n)))
                .collect();
            rec.log(
                "world/struts",
                &LineStrips3D::new(strips)
                    .with_colors(colors)
                    .with_radii([0.004f32]),
            )
            .map_err(|x| err(&self.tmp, x))?;
            if let Some(c) = meta.rotor_center_m
                && f.disturbance.spin_axis.norm() > 0.0
            {
                // In the payload's frame (world/payload carries the transform).
                let a = shown.rotation.inverse() * f.disturbance.spin_axis * 0.15;
                rec.log(
                    "world/payload/spin_axis",
                    &Arrows3D::from_vectors([p3(&a)])
                        .with_origins([p3(&c)])
                        .with_colors([[51u8, 179, 77, 255]]),
                )
                .map_err(|x| err(&self.tmp, x))?;
            }
        }
        Ok(())
    }

    fn transmissibility(
        &mut self,
        kind: Kind,
        points: &[Point],
        png: Option<&[u8]>,
    ) -> Result<(), RecordError> {
        let Some(meta) = self.meta.clone() else {
            return Ok(());
        };
        if !meta.options.channels.contains(Channels::TRANSMISSIBILITY) {
            return Ok(());
        }
        self.flush_columns()?;
        let rec = self.rec()?;
        let axes = kind.axes();
        let mut keys: Vec<(u8, usize, usize)> = points
            .iter()
            .map(|p| (p.method as u8, p.input, p.output))
            .collect();
        keys.sort();
        keys.dedup();
        for (m, i, o) in keys {
            let mut c: Vec<&Point> = points
                .iter()
                .filter(|p| p.method as u8 == m && p.input == i && p.output == o)
                .collect();
            c.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
            let method = c[0].method.as_str();
            let base = format!(
                "transmissibility/{}/{method}/{}_to_{}",
                kind.as_str(),
                axes[i],
                axes[o]
            );
            let t = TimeColumn::new_sequence(
                "frequency_mhz",
                c.iter().map(|p| (p.frequency_hz * 1e3).round() as i64),
            );
            rec.log_static(
                format!("{base}/magnitude_db"),
                &SeriesLines::new()
                    .with_names([format!("{method} {}→{} |T| [dB]", axes[i], axes[o])]),
            )
            .map_err(|x| err(&self.tmp, x))?;
            let db = Scalars::new(c.iter().map(|p| 20.0 * p.value.norm().max(1e-300).log10()))
                .columns_of_unit_batches()
                .map_err(|x| err(&self.tmp, x))?;
            rec.send_columns(format!("{base}/magnitude_db"), [t.clone()], db)
                .map_err(|x| err(&self.tmp, x))?;
            let ph = Scalars::new(c.iter().map(|p| p.value.arg().to_degrees()))
                .columns_of_unit_batches()
                .map_err(|x| err(&self.tmp, x))?;
            rec.send_columns(format!("{base}/phase_deg"), [t], ph)
                .map_err(|x| err(&self.tmp, x))?;
        }
        if let Some(png) = png {
            rec.log_static(
                "transmissibility_image/bode",
                &EncodedImage::new(png.to_vec()).with_media_type(rerun::MediaType::PNG),
            )
            .map_err(|x| err(&self.tmp, x))?;
        }
        Ok(())
    }

    fn finish(&mut self, status: &RunStatus) -> Result<PathBuf, RecordError> {
        if let Some(p) = &self.finished {
            return Ok(p.clone());
        }
        self.flush_columns()?;
        {
            let rec = self.rec()?;
            let text = match status {
                RunStatus::Complete => format!("complete: {} frames", self.frames),
                RunStatus::Incomplete { reason } => {
                    format!("INCOMPLETE ({reason}): {} frames recorded", self.frames)
                }
            };
            rec.log_static("run_status", &TextDocument::new(text))
                .map_err(|x| err(&self.tmp, x))?;
            rec.flush_blocking().map_err(|x| err(&self.tmp, x))?;
        }
        if let Some(rec) = self.rec.take() {
            rec.disconnect();
            drop(rec);
        }
        std::fs::rename(&self.tmp, &self.path).map_err(|x| err(&self.path, x))?;
        self.finished = Some(self.path.clone());
        Ok(self.path.clone())
    }
}
