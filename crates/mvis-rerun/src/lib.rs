//! # mvis-rerun
//!
//! The Rerun sink of [`mvis_record::Recorder`]: a `.rrd` written with
//! `RecordingStream::save`, holding
//! - `world/…` (Z up): the base at its true pose, the payload with its motion *relative to
//!   the base* magnified about its COM and low-pass filtered ([`mvis_record::scene`]), the six
//!   struts coloured by tension with a colour bar and labels 0–5 in the plots' strut colours,
//!   and the CMG spin axis as an arrow in the payload's frame (it turns with the payload);
//! - `plots/…`: every plotted field of [`mvis_record::messages::MESSAGES`] (true values, in
//!   the display units of the view titles: µm, µrad, kPa, …, which the entity names say:
//!   `plots/struts/elongation_um`) as named series on a `sim_time` duration timeline, sent in blocks with `send_columns`, with a marker at the settle time;
//! - `transmissibility/…` and `spectra/…`: |T| in dB, phase and the CMG-run spectra as static
//!   2D curves on a log-frequency axis ([`plot2d`]), so that they show on any timeline; the
//!   Bode image;
//! - `events`: start, settle and end on the timeline; `info`: what is shown and how;
//! - a blueprint ([`blueprint`]) with named tabs, the eye framing the whole isolator, small
//!   legends and plot ranges set from the steady part of the run (after the settle time).
//!
//! Each run has its own recording id (two runs opened together stay two recordings), the
//! scenario title as its name and properties (scenario, magnification, rates, version).
//! No wall-clock timeline is logged. Rerun still stamps its internal row and chunk ids with
//! the wall clock, so two identical runs give files with identical content but not identical
//! bytes (`rerun rrd compare`).
//!
//! The crate is separate because `rerun` brings about 400 dependencies.
//!
//! ```
//! use mvis_record::{Frame, Recorder, RunMeta, RunStatus};
//! use mvis_rerun::RerunRecorder;
//!
//! let dir = std::env::temp_dir().join(format!("mvis-rerun-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("run.rrd");
//! let mut rec = RerunRecorder::create(&path)?;
//! rec.begin(&RunMeta { title: "doc example".into(), ..Default::default() })?;
//! // One frame at rest, as a simulation would hand it over at each record instant.
//! let out = mvis_record::StepOutput {
//!     t_s: 1e-3,
//!     ..Default::default()
//! };
//! rec.record(&Frame { out, disturbance: Default::default() })?;
//! // Until `finish` the file is `run.rrd.partial`; then it is complete and renamed.
//! assert_eq!(rec.finish(&RunStatus::Complete)?, vec![path.clone()]);
//! assert!(std::fs::metadata(&path)?.len() > 0);
//! std::fs::remove_dir_all(&dir).ok();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod blueprint;
pub mod plot2d;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use mvis_record::messages::{Context, FieldKind, MESSAGES, SENSOR_MESSAGE, series_names};
use mvis_record::scene::ScenePose;
use mvis_record::{
    Channels, Frame, RecordError, Recorder, RunMeta, RunStatus, STRUT_COLORS, SpectraRecord,
    TransmissibilityRecord, tension_color,
};
use rerun::{
    AnyValues, Arrows3D, Boxes3D, EncodedImage, FillMode, LineStrips3D, Points3D, Quaternion,
    RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines, TextDocument, TextLog,
    TimeColumn, Transform3D, ViewCoordinates,
};

use plot2d::Axes;

/// Frames buffered per `send_columns` block.
const BLOCK: usize = 2048;
/// Colours of x, y, z series.
const XYZ_COLORS: [[u8; 3]; 3] = [[230, 85, 80], [90, 190, 90], [80, 140, 240]];
/// The six axes of a transmissibility matrix, for the curve colours.
const AXIS_COLORS: [[u8; 3]; 6] = STRUT_COLORS;
/// The rings on harmonic balance's unstable periodic solutions (yellow: no curve's colour,
/// and not the settle marker's white).
const UNSTABLE_COLOR: [u8; 3] = [255, 215, 0];

/// The rings around a stepped sine's points that did not settle (their last estimate).
const UNSETTLED_COLOR: [u8; 3] = [200, 200, 200];

/// How long finishing run.rrd waits for Rerun's file writer.
const FLUSH_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(30);

fn err(path: &Path, e: impl std::fmt::Display) -> RecordError {
    RecordError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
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

/// One plotted field: its series entities and buffered values (display units).
struct PlotField {
    /// `plots/<message>/<field in its display unit>`.
    entity: String,
    /// The view title.
    title: String,
    /// Message index and field index in [`MESSAGES`] (or in [`SENSOR_MESSAGE`] for a
    /// sensor's plot).
    message: usize,
    field: usize,
    /// The sensor (index in [`RunMeta::sensors`]) of a sensor's plot.
    sensor: Option<usize>,
    scale: f64,
    /// Components per frame (series in the plot: x y z, struts 0–5, or one).
    n: usize,
    /// The buffered values, frame-major.
    values: Vec<f64>,
    /// Range of the values after the settle time (display units).
    steady: [f64; 2],
    /// … and over the whole run.
    all: [f64; 2],
}

/// The Rerun recorder.
pub struct RerunRecorder {
    path: PathBuf,
    tmp: PathBuf,
    rec: Option<RecordingStream>,
    meta: Option<Arc<RunMeta>>,
    plots: Vec<PlotField>,
    t: Vec<f64>,
    scene: Option<ScenePose>,
    last_scene_t: f64,
    last_t: f64,
    frames: u64,
    /// What the tabs can show (filled as data arrives).
    has_transmissibility: Vec<String>,
    /// The diagonal pairs (`x_to_x`, …) the transmissibility views show.
    diag_pairs: Vec<String>,
    has_bode: bool,
    spectra_groups: Vec<(String, bool)>,
    /// The channels of the waterfall images logged (`/waterfall/<channel>`).
    waterfalls: Vec<String>,
    finished: Option<PathBuf>,
}

impl RerunRecorder {
    /// Prepares `path` (written as a temporary sibling once [`Recorder::begin`] has named the
    /// recording, and renamed on [`Recorder::finish`]).
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let tmp = path.with_extension("rrd.partial");
        // Fail now, not after the run, if the folder cannot take the file.
        mvis_record::create_fresh(&tmp).map_err(|e| err(&tmp, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            rec: None,
            meta: None,
            plots: Vec::new(),
            t: Vec::new(),
            scene: None,
            last_scene_t: f64::NEG_INFINITY,
            last_t: 0.0,
            frames: 0,
            has_transmissibility: Vec::new(),
            diag_pairs: Vec::new(),
            has_bode: false,
            spectra_groups: Vec::new(),
            waterfalls: Vec::new(),
            finished: None,
        })
    }

    fn rec(&self) -> Result<&RecordingStream, RecordError> {
        self.rec
            .as_ref()
            .ok_or_else(|| err(&self.tmp, "the recording has not begun or has finished"))
    }

    fn flush_columns(&mut self) -> Result<(), RecordError> {
        if self.t.is_empty() {
            return Ok(());
        }
        let rec = self.rec()?;
        // One entity per field, its components as the instances of each row: one time
        // column and one row id per frame for all of a plot's series.
        for p in &self.plots {
            let cols = Scalars::new(p.values.iter().copied())
                .columns(std::iter::repeat_n(p.n, self.t.len()))
                .map_err(|e| err(&self.tmp, e))?;
            rec.send_columns(
                p.entity.as_str(),
                [TimeColumn::new_duration_secs(
                    "sim_time",
                    self.t.iter().copied(),
                )],
                cols,
            )
            .map_err(|e| err(&self.tmp, e))?;
        }
        self.t.clear();
        for p in &mut self.plots {
            p.values.clear();
        }
        Ok(())
    }

    fn log_static_scene(&self, meta: &RunMeta) -> Result<(), rerun::RecordingStreamError> {
        let rec = self.rec.as_ref().ok_or_else(not_begun)?;
        rec.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())?;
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
            rec.log_static("world/base/body", &b)?;
        }
        if !meta.payload_boxes.is_empty() {
            let b = Boxes3D::from_centers_and_half_sizes(
                meta.payload_boxes
                    .iter()
                    .map(|b| p3(&b.pose.translation.vector)),
                meta.payload_boxes.iter().map(|b| p3(&(b.size_m * 0.5))),
            )
            .with_quaternions(meta.payload_boxes.iter().map(|b| q(&b.pose.rotation)))
            .with_colors([[217u8, 166, 51, 230]])
            .with_fill_mode(FillMode::Solid);
            rec.log_static("world/payload/body", &b)?;
        }
        // The strut labels, a third of the way up each strut at rest, in the plots' colours.
        let (_, radius) = mvis_record::scene::extent(meta);
        rec.log_static(
            "world/strut_labels",
            &Points3D::new((0..6).map(|i| p3(&mvis_record::scene::strut_label_position(meta, i))))
                .with_labels((0..6).map(|i| format!("{i}")))
                .with_colors(STRUT_COLORS.map(|c| [c[0], c[1], c[2], 255]))
                .with_radii([(0.015 * radius) as f32])
                .with_show_labels(true),
        )?;
        if !meta.time_series {
            // No tensions are shown: no colour bar.
            return Ok(());
        }
        // The tension colour bar, beside the isolator.
        let centre = mvis_record::scene::extent(meta).0;
        let s = meta.tension_scale_n;
        let x = (centre.x + 1.1 * radius) as f32;
        let z = centre.z as f32;
        let n = 20;
        let strips: Vec<Vec<[f32; 3]>> = (0..n)
            .map(|k| {
                let y0 = (-1.0 + 2.0 * k as f64 / n as f64) * radius * 0.8;
                let y1 = (-1.0 + 2.0 * (k + 1) as f64 / n as f64) * radius * 0.8;
                vec![
                    [x, (centre.y + y0) as f32, z],
                    [x, (centre.y + y1) as f32, z],
                ]
            })
            .collect();
        let colors: Vec<[u8; 4]> = (0..n)
            .map(|k| {
                let u = -1.0 + 2.0 * (k as f64 + 0.5) / n as f64;
                rgba(tension_color(u * s, s))
            })
            .collect();
        rec.log_static(
            "world/legend/tension_colour",
            &LineStrips3D::new(strips)
                .with_colors(colors)
                .with_radii([(0.02 * radius) as f32]),
        )?;
        let r = (radius * 0.8) as f32;
        let (cy, lz) = (centre.y as f32, z + (0.08 * radius) as f32);
        rec.log_static(
            "world/legend/tension_labels",
            &Points3D::new([[x, cy - r, lz], [x, cy, lz], [x, cy + r, lz]])
                .with_labels([
                    format!("−{} N compression", rerun_number(s)),
                    "0 N".to_string(),
                    format!("+{} N tension", rerun_number(s)),
                ])
                .with_radii([0.001f32])
                .with_show_labels(true),
        )?;
        Ok(())
    }
}

fn not_begun() -> rerun::RecordingStreamError {
    rerun::RecordingStreamError::Chunk(rerun::log::ChunkError::Malformed {
        reason: "the recording has not begun".into(),
    })
}

/// A number with three significant digits.
fn rerun_number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let d = (2 - v.abs().log10().floor() as i32).clamp(0, 9) as usize;
    format!("{v:.d$}")
}

impl Recorder for RerunRecorder {
    fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
        let o = meta.options;
        let name = if meta.title.is_empty() {
            meta.scenario_path.clone()
        } else {
            meta.title.clone()
        };
        let rec = RecordingStreamBuilder::new("mvis")
            .recording_id(meta.recording_id.clone())
            .send_properties(true)
            .recording_name(name)
            // Chunk by row count only, never by wall-clock ticks, so that the same run gives
            // the same chunks (and `rerun rrd compare` sees identical content).
            .batcher_config(rerun::log::ChunkBatcherConfig {
                flush_tick: std::time::Duration::MAX,
                flush_num_bytes: u64::MAX,
                flush_num_rows: 512,
                ..rerun::log::ChunkBatcherConfig::DEFAULT
            })
            .save(&self.tmp)
            .map_err(|e| err(&self.tmp, e))?;
        rec.set_log_time_enabled(false);
        // A recording without time series (`mvis transmissibility`) has no rates, settle
        // time or magnification to state, and no empty plots or run timeline to show.
        let series = meta.time_series;
        let mut props = AnyValues::default()
            .with_component::<rerun::components::Text>("scenario", [meta.scenario_path.clone()])
            .with_component::<rerun::components::Text>("mvis_version", [meta.mvis_version.clone()])
            .with_component::<rerun::components::Text>("command", [meta.command.name()]);
        if series {
            props = props
                .with_component::<rerun::components::Scalar>("magnification", [o.magnification])
                .with_component::<rerun::components::Scalar>("record_rate_hz", [o.rate_hz])
                .with_component::<rerun::components::Scalar>("scene_rate_hz", [o.scene_rate_hz])
                .with_component::<rerun::components::Scalar>(
                    "scene_lowpass_hz",
                    [o.scene_rate_hz / 5.0],
                )
                .with_component::<rerun::components::Scalar>("settle_s", [meta.settle_s])
                .with_component::<rerun::components::Scalar>(
                    "tension_scale_n",
                    [meta.tension_scale_n],
                )
                .with_component::<rerun::components::Text>(
                    "seed",
                    [meta
                        .seed
                        .map_or_else(|| "none".to_string(), |s| s.to_string())],
                );
        }
        rec.send_property("mvis", &props)
            .map_err(|e| err(&self.tmp, e))?;
        self.rec = Some(rec);
        let e = o.magnification;
        let info = if !series {
            format!(
                "# {}\n\n\
                 **No time series** ({}).\n\n\
                 **3D view**: the base and the payload at rest; the labels 0–5 mark the struts.\n\n\
                 {}\n\n\
                 Scenario `{}`  \nmvis {}",
                meta.title,
                match meta.command {
                    mvis_record::RecordingCommand::Transmissibility =>
                        "`mvis transmissibility`; `mvis run` records the motion of a scenario with a `[disturbance]`",
                    mvis_record::RecordingCommand::Run =>
                        "the scenario has no disturbance, so `mvis run` simulates no motion",
                },
                if meta.transmissibility {
                    "**Tabs**: the transmissibility results: |T| and phase of the diagonal pairs per method against frequency (log), the Bode image."
                } else {
                    "**No transmissibility results**: the scenario has no `[transmissibility]`, or `[recording] channels` leaves it out."
                },
                meta.scenario_path,
                meta.mvis_version,
            )
        } else {
            format!(
                "# {}\n\n\
             **3D view**: the payload's motion *relative to its base*, below {:.0} Hz (the quasi-static tilt and the rigid-body modes), **magnified ×{e}** about its COM; the base at its true pose. \
             Struts are coloured by tension (blue −{s} N compression, grey 0, red +{s} N tension); labels 0–5 have the strut colours of the plots. The green arrow is the CMG spin axis, in the payload's frame.\n\n\
             **Plots**: the true values at {} Hz (µm, µrad, kPa, … as the titles say); their ranges are those after the settle time ({} s, the vertical marker), when the start-up transient has decayed.\n\n\
             Scenario `{}`  \nmvis {}",
                meta.title,
                o.scene_rate_hz / 5.0,
                o.rate_hz,
                meta.settle_s,
                meta.scenario_path,
                meta.mvis_version,
                s = rerun_number(meta.tension_scale_n),
            )
        };
        let rec = self.rec()?;
        rec.log_static("info", &TextDocument::from_markdown(info))
            .map_err(|x| err(&self.tmp, x))?;
        // The plots' colour key (shown in the time-series tabs only).
        if series {
            rec.log_static(
                "info/key",
                &TextDocument::from_markdown(
                    "Struts 0 blue · 1 orange · 2 green · 3 red · 4 purple · 5 cyan; x red · y green · z blue; white line: settle time (ranges: after it); yellow rings on a transmissibility curve: harmonic balance's unstable periodic solutions (Floquet), which a run does not settle on.",
                ),
            )
            .map_err(|x| err(&self.tmp, x))?;
        }
        rec.log_static(
            "info/scenario",
            &TextDocument::new(meta.scenario_text.clone()),
        )
        .map_err(|x| err(&self.tmp, x))?;
        if series {
            rec.set_duration_secs("sim_time", 0.0);
            rec.log("events", &TextLog::new("start of the run"))
                .map_err(|x| err(&self.tmp, x))?;
        }
        if series && meta.settle_s > 0.0 && meta.settle_s < meta.duration_s {
            rec.set_duration_secs("sim_time", meta.settle_s);
            rec.log(
                "events",
                &TextLog::new(format!(
                    "settle time {} s: the analysed record (lines, spectra, RMS) starts",
                    meta.settle_s
                )),
            )
            .map_err(|x| err(&self.tmp, x))?;
        }
        if o.channels.contains(Channels::SCENE) {
            self.log_static_scene(meta).map_err(|x| err(&self.tmp, x))?;
        }
        // The plotted fields of the recorded channel groups.
        self.plots.clear();
        // The messages, then each sensor's (`plots/sensor/<name>/<field>`).
        let sensor_plots = meta
            .sensors
            .iter()
            .enumerate()
            .map(|(k, s)| (usize::MAX, &SENSOR_MESSAGE, Some((k, s.name.as_str()))));
        for (mi, m, sensor) in MESSAGES
            .iter()
            .enumerate()
            .map(|(mi, m)| (mi, m, None))
            .chain(sensor_plots)
        {
            if !series || !o.channels.contains(m.group) {
                continue;
            }
            for (fi, f) in m.fields.iter().enumerate() {
                let Some(plot) = f.plot else { continue };
                let (entity, title) = match sensor {
                    None => (
                        format!("{}/{}", m.plot_prefix, plot.entity),
                        plot.title.to_string(),
                    ),
                    Some((_, name)) => (
                        format!("{}/{name}/{}", m.plot_prefix, plot.entity),
                        format!("{name}: {}", plot.title),
                    ),
                };
                let names = series_names(f);
                let (labels, colors): (Vec<String>, Vec<[u8; 3]>) = names
                    .iter()
                    .enumerate()
                    .map(|(k, n)| match f.kind {
                        FieldKind::PerStrut => (format!("strut {k}"), STRUT_COLORS[k]),
                        FieldKind::Vec3 => (n.clone(), XYZ_COLORS[k]),
                        FieldKind::Number => (n.clone(), [220, 220, 220]),
                    })
                    .unzip();
                self.rec()?
                    .log_static(
                        entity.as_str(),
                        &SeriesLines::new()
                            .with_names(labels)
                            .with_colors(colors)
                            .with_widths(vec![1.0f32; names.len()]),
                    )
                    .map_err(|x| err(&self.tmp, x))?;
                self.plots.push(PlotField {
                    entity,
                    title,
                    message: mi,
                    field: fi,
                    sensor: sensor.map(|(k, _)| k),
                    scale: plot.scale,
                    n: names.len(),
                    values: Vec::new(),
                    steady: [f64::INFINITY, f64::NEG_INFINITY],
                    all: [f64::INFINITY, f64::NEG_INFINITY],
                });
            }
        }
        self.scene = Some(ScenePose::new(
            o.magnification,
            meta.payload_com_m,
            o.rate_hz,
            o.scene_rate_hz,
        ));
        self.meta = Some(Arc::new(meta.clone()));
        Ok(())
    }

    fn record(&mut self, f: &Frame) -> Result<(), RecordError> {
        let Some(meta) = self.meta.clone() else {
            return Ok(());
        };
        let t = f.out.t_s;
        self.frames += 1;
        self.last_t = t;
        let ctx = Context {
            payload_com_m: meta.payload_com_m,
            sensor: None,
        };
        let steady = t >= meta.settle_s;
        for p in &mut self.plots {
            let (m, ctx) = match p.sensor.and_then(|k| meta.sensors.get(k)) {
                Some(s) => (
                    &SENSOR_MESSAGE,
                    Context {
                        sensor: Some((s.body, s.point_m)),
                        ..ctx
                    },
                ),
                None => (&MESSAGES[p.message], ctx),
            };
            let field = &m.fields[p.field];
            let v = (field.get)(f, &ctx).components();
            for x in v {
                if !x.is_finite() {
                    return Err(RecordError::NonFinite {
                        topic: m.topic,
                        field: field.name,
                        t_s: t,
                    });
                }
                let y = x * p.scale;
                p.values.push(y);
                p.all = [p.all[0].min(y), p.all[1].max(y)];
                if steady {
                    p.steady = [p.steady[0].min(y), p.steady[1].max(y)];
                }
            }
        }
        if !self.plots.is_empty() {
            self.t.push(t);
        }
        if self.t.len() >= BLOCK {
            self.flush_columns()?;
        }
        // The scene's filter sees every frame; the scene is drawn at its rate.
        let shown = match self.scene.as_mut() {
            Some(s) => s.shown(&f.out),
            None => f.out.payload_pose,
        };
        if meta.options.channels.contains(Channels::SCENE)
            && t - self.last_scene_t >= 1.0 / meta.options.scene_rate_hz - 1e-12
        {
            self.last_scene_t = t;
            self.log_scene(&meta, f, &shown)
                .map_err(|x| err(&self.tmp, x))?;
        }
        Ok(())
    }

    fn transmissibility(&mut self, tr: &TransmissibilityRecord) -> Result<(), RecordError> {
        let Some(meta) = self.meta.clone() else {
            return Ok(());
        };
        if !meta.options.channels.contains(Channels::TRANSMISSIBILITY) {
            return Ok(());
        }
        self.flush_columns()?;
        let mut methods: Vec<String> = Vec::new();
        for c in &tr.curves {
            if !methods.contains(&c.method) {
                methods.push(c.method.clone());
            }
        }
        let rec = self.rec()?;
        for method in &methods {
            let curves: Vec<_> = tr.curves.iter().filter(|c| &c.method == method).collect();
            let mut amps: Vec<f64> = curves.iter().map(|c| c.excitation_amplitude).collect();
            amps.sort_by(f64::total_cmp);
            amps.dedup();
            let db = |c: &mvis_record::Curve| -> Vec<f64> {
                c.magnitude
                    .iter()
                    .map(|m| mvis_record::magnitude_db(*m))
                    .collect()
            };
            let diag: Vec<_> = curves.iter().filter(|c| c.input == c.output).collect();
            let fs: Vec<f64> = curves.iter().flat_map(|c| c.frequency_hz.clone()).collect();
            let dbs: Vec<f64> = diag.iter().flat_map(|c| db(c)).collect();
            let mag_axes = Axes::fit(&fs, &dbs, 20.0, 160.0, "dB");
            let phase_axes = Axes {
                value: [-180.0, 180.0],
                value_step: 90.0,
                unit: "°",
                // 360° at the dB plots' scale was four times as tall as wide and drew as a
                // narrow strip: about as tall as the |T| plot instead.
                y_per_unit: 0.8,
                ..mag_axes
            };
            let base = format!("transmissibility/{method}");
            plot2d::log_grid(rec, &format!("{base}/magnitude_db/grid"), &mag_axes)
                .map_err(|x| err(&self.tmp, x))?;
            plot2d::log_grid(rec, &format!("{base}/phase_deg/grid"), &phase_axes)
                .map_err(|x| err(&self.tmp, x))?;
            for c in &curves {
                let k = amps
                    .iter()
                    .position(|a| *a == c.excitation_amplitude)
                    .unwrap_or(0);
                let pair = format!("{}_to_{}", c.input, c.output);
                let suffix = if amps.len() > 1 {
                    format!("/amplitude_{k}")
                } else {
                    String::new()
                };
                let axis = tr_axis_index(&c.output);
                let mut color = AXIS_COLORS[axis % 6];
                if k > 0 {
                    color = color.map(|x| (u16::from(x) * 2 / 3) as u8);
                }
                let label = if amps.len() > 1 {
                    format!(
                        "{}→{} at {} {}",
                        c.input,
                        c.output,
                        c.excitation_amplitude,
                        // A rotation (rx, ry, rz) or a moment (mx, my, mz) input.
                        mvis_record::amplitude_unit(
                            &tr.excitation,
                            c.input.starts_with('r') || c.input.starts_with('m')
                        )
                    )
                } else {
                    format!("{}→{}", c.input, c.output)
                };
                plot2d::log_curve(
                    rec,
                    &format!("{base}/magnitude_db/{pair}{suffix}"),
                    &mag_axes,
                    &c.frequency_hz,
                    &db(c),
                    color,
                    &label,
                )
                .map_err(|x| err(&self.tmp, x))?;
                // A structural zero (|T| exactly 0) has no phase to draw.
                let phase: Vec<f64> = c
                    .phase_deg
                    .iter()
                    .zip(&c.magnitude)
                    .map(|(p, m)| if *m > 0.0 { *p } else { f64::NAN })
                    .collect();
                plot2d::log_curve(
                    rec,
                    &format!("{base}/phase_deg/{pair}{suffix}"),
                    &phase_axes,
                    &c.frequency_hz,
                    &phase,
                    color,
                    &label,
                )
                .map_err(|x| err(&self.tmp, x))?;
                // Harmonic balance's unstable periodic solutions, ringed: a run does not
                // settle on them; and the stepped sine's points that did not settle (their
                // last estimate), ringed in grey.
                let n = c.frequency_hz.len();
                let unstable: Vec<usize> = (0..n)
                    .filter(|&k| c.stable.get(k).copied().flatten() == Some(false))
                    .collect();
                let unsettled: Vec<usize> = (0..n)
                    .filter(|&k| c.settled.get(k) == Some(&false))
                    .collect();
                for (marked, what, entity, ring) in [
                    (&unstable, "unstable (Floquet)", "unstable", UNSTABLE_COLOR),
                    (&unsettled, "did not settle", "unsettled", UNSETTLED_COLOR),
                ] {
                    if marked.is_empty() {
                        continue;
                    }
                    let label = format!("{label}: {what}");
                    let pick = |v: &[f64]| -> Vec<f64> { marked.iter().map(|&k| v[k]).collect() };
                    let f = pick(&c.frequency_hz);
                    for (plot, axes, v) in [
                        ("magnitude_db", &mag_axes, pick(&db(c))),
                        ("phase_deg", &phase_axes, pick(&c.phase_deg)),
                    ] {
                        plot2d::log_rings(
                            rec,
                            &format!("{base}/{plot}/{pair}{suffix}/{entity}"),
                            axes,
                            &f,
                            &v,
                            ring,
                            &label,
                        )
                        .map_err(|x| err(&self.tmp, x))?;
                    }
                }
            }
            // The legend of the diagonal pairs, at the top right.
            let mut at = Vec::new();
            let mut labels = Vec::new();
            let mut colors = Vec::new();
            let [x1, _] = mag_axes.xy(mag_axes.f_hz[1], mag_axes.value[1]);
            for (i, c) in diag
                .iter()
                .filter(|c| c.excitation_amplitude == amps[0])
                .enumerate()
            {
                let [_, y] = mag_axes.xy(mag_axes.f_hz[1], mag_axes.value[1]);
                at.push([x1 + 30.0, y + 14.0 * i as f32]);
                labels.push(format!("{}→{}", c.input, c.output));
                let col = AXIS_COLORS[tr_axis_index(&c.output) % 6];
                colors.push([col[0], col[1], col[2], 255]);
            }
            rec.log_static(
                format!("{base}/magnitude_db/legend"),
                &rerun::Points2D::new(at)
                    .with_labels(labels)
                    .with_colors(colors)
                    .with_radii([4.0f32])
                    .with_show_labels(true),
            )
            .map_err(|x| err(&self.tmp, x))?;
        }
        self.has_transmissibility.extend(methods);
        let rec = self.rec()?;
        if let Some(png) = &tr.bode_png {
            rec.log_static(
                "transmissibility/bode",
                &EncodedImage::new(png.clone()).with_media_type(rerun::MediaType::PNG),
            )
            .map_err(|x| err(&self.tmp, x))?;
            self.has_bode = true;
        }
        // Which pairs a view shows (the diagonal ones) is in the blueprint.
        let kinds = tr
            .curves
            .iter()
            .filter(|c| c.input == c.output)
            .map(|c| format!("{}_to_{}", c.input, c.output))
            .collect::<std::collections::BTreeSet<_>>();
        self.diag_pairs = kinds.into_iter().collect();
        Ok(())
    }

    fn spectra(&mut self, s: &SpectraRecord) -> Result<(), RecordError> {
        let Some(meta) = self.meta.clone() else {
            return Ok(());
        };
        if !meta.options.channels.contains(Channels::SPECTRA) {
            return Ok(());
        }
        self.flush_columns()?;
        self.waterfalls
            .extend(s.waterfalls.iter().map(|w| w.channel.clone()));
        let rec = self.rec()?;
        // A speed ramp's waterfalls, as the PNGs beside the recording.
        for w in &s.waterfalls {
            rec.log_static(
                format!("waterfall/{}", w.channel),
                &EncodedImage::new(w.png.clone()).with_media_type(rerun::MediaType::PNG),
            )
            .map_err(|x| err(&self.tmp, x))?;
        }
        // The band that matters: from 1 Hz to the decade above 1.3× the top expected line
        // (the whole 0.1 Hz – Nyquist span squeezed the lines into a sliver).
        let f_top = s.lines.iter().map(|l| l.frequency_hz).fold(0.0, f64::max);
        let f_hi = if f_top > 0.0 {
            10f64.powf((1.3 * f_top).log10().ceil())
        } else {
            f64::INFINITY
        };
        let shown: Vec<usize> = (0..s.frequencies_hz.len())
            .filter(|&k| (1.0..=f_hi).contains(&s.frequencies_hz[k]))
            .collect();
        let freqs: Vec<f64> = shown.iter().map(|&k| s.frequencies_hz[k]).collect();
        let pick = |v: &[f64]| -> Vec<f64> {
            if v.is_empty() {
                Vec::new()
            } else {
                shown.iter().map(|&k| v[k]).collect()
            }
        };
        for g in &s.groups {
            let to_db = |v: &[f64]| -> Vec<f64> {
                v.iter()
                    .map(|a| {
                        if *a > 0.0 {
                            20.0 * a.log10()
                        } else {
                            f64::NEG_INFINITY
                        }
                    })
                    .collect()
            };
            let rigid = to_db(&pick(&g.rigid));
            let iso = to_db(&pick(&g.isolated));
            let all: Vec<f64> = rigid.iter().chain(&iso).copied().collect();
            // Three stacked views share the tab: a flatter plot fills each.
            let axes = Axes {
                y_per_unit: 1.2,
                ..Axes::fit(&freqs, &all, 20.0, 120.0, "dB")
            };
            let base = format!("spectra/{}", g.name);
            plot2d::log_grid(rec, &format!("{base}/grid"), &axes).map_err(|x| err(&self.tmp, x))?;
            if !g.rigid.is_empty() {
                plot2d::log_curve(
                    rec,
                    &format!("{base}/rigid"),
                    &axes,
                    &freqs,
                    &rigid,
                    [150, 150, 150],
                    &format!("rigid mount [dB re 1 {}]", g.unit),
                )
                .map_err(|x| err(&self.tmp, x))?;
            }
            plot2d::log_curve(
                rec,
                &format!("{base}/isolated"),
                &axes,
                &freqs,
                &iso,
                [255, 150, 40],
                &format!("isolated [dB re 1 {}]", g.unit),
            )
            .map_err(|x| err(&self.tmp, x))?;
            let marks: Vec<(f64, String)> = s
                .lines
                .iter()
                .map(|l| (l.frequency_hz, format!("{:.1} Hz", l.frequency_hz)))
                .collect();
            plot2d::log_marks(rec, &format!("{base}/lines"), &axes, &marks)
                .map_err(|x| err(&self.tmp, x))?;
            // The legend at the plot's lower right, clear of the line labels above it.
            let [x1, y1] = axes.xy(axes.f_hz[1], axes.value[0]);
            // A group without a rigid-mount spectrum (the payload's acceleration: a rigid
            // mount holds it still) has no rigid entry.
            let mut entries = vec![([x1 + 30.0, y1 - 20.0], "isolated", [255u8, 150, 40, 255])];
            if !g.rigid.is_empty() {
                entries.insert(
                    0,
                    ([x1 + 30.0, y1 - 40.0], "rigid mount", [150, 150, 150, 255]),
                );
            }
            rec.log_static(
                format!("{base}/legend"),
                &rerun::Points2D::new(entries.iter().map(|e| e.0))
                    .with_labels(entries.iter().map(|e| e.1.to_string()))
                    .with_colors(entries.iter().map(|e| e.2))
                    .with_radii([4.0f32])
                    .with_show_labels(true),
            )
            .map_err(|x| err(&self.tmp, x))?;
        }
        self.spectra_groups.extend(s.groups.iter().map(|g| {
            (
                format!("{} [dB re 1 {}]", g.name, g.unit),
                !g.rigid.is_empty(),
            )
        }));
        Ok(())
    }

    fn finish(&mut self, status: &RunStatus) -> Result<Vec<PathBuf>, RecordError> {
        if let Some(p) = &self.finished {
            return Ok(vec![p.clone()]);
        }
        if self.rec.is_none() {
            // Never begun: nothing to keep.
            std::fs::remove_file(&self.tmp).ok();
            return Ok(Vec::new());
        }
        self.flush_columns()?;
        let meta = self.meta.clone().ok_or_else(|| {
            RecordError::Encode("the recording began without its metadata".into())
        })?;
        {
            let rec = self.rec()?;
            // The settle markers: a vertical line over each plot's steady range.
            if meta.settle_s > 0.0 && meta.settle_s <= self.last_t {
                for p in &self.plots {
                    let r = p.range();
                    let cols = Scalars::new([r[0], r[1]])
                        .columns_of_unit_batches()
                        .map_err(|x| err(&self.tmp, x))?;
                    let path = format!("{}/settle", p.entity);
                    rec.log_static(
                        path.as_str(),
                        &SeriesLines::new()
                            .with_names(["settle"])
                            .with_colors([[255u8, 255, 255]])
                            .with_widths([1.0f32]),
                    )
                    .map_err(|x| err(&self.tmp, x))?;
                    rec.send_columns(
                        path.as_str(),
                        [TimeColumn::new_duration_secs(
                            "sim_time",
                            [meta.settle_s, meta.settle_s],
                        )],
                        cols,
                    )
                    .map_err(|x| err(&self.tmp, x))?;
                }
            }
            let series = meta.time_series;
            let text = match (status, series) {
                (RunStatus::Complete, true) => format!("complete: {} frames", self.frames),
                (RunStatus::Incomplete { reason }, true) => {
                    format!("INCOMPLETE ({reason}): {} frames recorded", self.frames)
                }
                (RunStatus::Complete, false) => format!(
                    "complete: no time series; {}",
                    if self.has_transmissibility.is_empty() {
                        "no transmissibility results"
                    } else {
                        "the transmissibility results"
                    }
                ),
                (RunStatus::Incomplete { reason }, false) => {
                    format!("INCOMPLETE ({reason}): no time series")
                }
            };
            if series {
                rec.set_duration_secs("sim_time", self.last_t);
                rec.log("events", &TextLog::new(format!("end of the run: {text}")))
                    .map_err(|x| err(&self.tmp, x))?;
            }
            rec.log_static("run_status", &TextDocument::new(text))
                .map_err(|x| err(&self.tmp, x))?;
            let (capped, max_rot) = self
                .scene
                .as_ref()
                .map_or((0, 0.0), |s| (s.capped, s.max_shown_rotation_rad));
            // Without time series no scene was magnified: nothing to state.
            if series {
                rec.send_property(
                    "scene",
                    &AnyValues::default()
                        .with_component::<rerun::components::Scalar>(
                            "max_shown_rotation_rad",
                            [max_rot],
                        )
                        .with_component::<rerun::components::Scalar>(
                            "capped_scene_frames",
                            [capped as f64],
                        ),
                )
                .map_err(|x| err(&self.tmp, x))?;
            }
            let (msgs, activation) =
                blueprint::layout(&meta, self).map_err(|x| err(&self.tmp, x))?;
            rec.send_blueprint(msgs, activation);
            // Bounded: when Rerun's file writer has stopped on a failed write (a full disk),
            // an unbounded flush waits forever, deaf to SIGINT and SIGTERM.
            if let Err(x) = rec.flush_with_timeout(FLUSH_TIMEOUT) {
                // The stream's threads wait on the dead writer, and dropping the stream
                // joins them: leave them (the process ends soon) rather than hang in drop.
                if let Some(stuck) = self.rec.take() {
                    std::mem::forget(stuck);
                }
                return Err(err(
                    &self.tmp,
                    format!(
                        "{x} (Rerun's file writer did not finish within {} s: a failed write, a full disk?)",
                        FLUSH_TIMEOUT.as_secs()
                    ),
                ));
            }
        }
        if let Some(rec) = self.rec.take() {
            rec.disconnect();
            drop(rec);
        }
        std::fs::rename(&self.tmp, &self.path).map_err(|x| err(&self.path, x))?;
        self.finished = Some(self.path.clone());
        Ok(vec![self.path.clone()])
    }
}

/// The index of an axis name (`x`, `y`, `z`, `rx`, `ry`, `rz`, or any other) for colours.
fn tr_axis_index(name: &str) -> usize {
    let motion = ["x", "y", "z", "rx", "ry", "rz"]
        .iter()
        .position(|a| *a == name);
    let force = ["fx", "fy", "fz", "mx", "my", "mz"]
        .iter()
        .position(|a| *a == name);
    motion.or(force).unwrap_or(0)
}

impl PlotField {
    /// The plot's range: the steady one (after the settle time) if there is one, padded.
    fn range(&self) -> [f64; 2] {
        let r = if self.steady[0] <= self.steady[1] {
            self.steady
        } else {
            self.all
        };
        if !(r[0] <= r[1]) {
            return [-1.0, 1.0];
        }
        let pad = 0.08
            * (r[1] - r[0])
                .max(1e-9 * r[0].abs().max(r[1].abs()))
                .max(1e-30);
        [r[0] - pad, r[1] + pad]
    }
}

impl RerunRecorder {
    fn log_scene(
        &self,
        meta: &RunMeta,
        f: &Frame,
        shown: &nalgebra::Isometry3<f64>,
    ) -> Result<(), rerun::RecordingStreamError> {
        let rec = self.rec.as_ref().ok_or_else(not_begun)?;
        rec.set_duration_secs("sim_time", f.out.t_s);
        if meta.base_moves {
            let b = f.out.base_pose;
            rec.log(
                "world/base",
                &Transform3D::from_translation_rotation(p3(&b.translation.vector), q(&b.rotation)),
            )?;
        }
        rec.log(
            "world/payload",
            &Transform3D::from_translation_rotation(
                p3(&shown.translation.vector),
                q(&shown.rotation),
            ),
        )?;
        let strips: Vec<Vec<[f32; 3]>> =
            mvis_record::scene::strut_ends(meta, &f.out.base_pose, shown)
                .iter()
                .map(|(b, p)| vec![p3(b), p3(p)])
                .collect();
        let colors: Vec<[u8; 4]> = f
            .out
            .struts
            .iter()
            .map(|s| rgba(tension_color(s.tension_n, meta.tension_scale_n)))
            .collect();
        let (_, radius) = mvis_record::scene::extent(meta);
        rec.log(
            "world/struts",
            &LineStrips3D::new(strips)
                .with_colors(colors)
                .with_radii([(0.012 * radius) as f32]),
        )?;
        if let Some(c) = meta.rotor_center_m
            && f.disturbance.spin_axis.norm() > 0.0
        {
            // In the payload's frame: world/payload carries the (shown) payload transform, so
            // the arrow turns with the payload.
            let a = f.disturbance.spin_axis.normalize() * (0.6 * radius);
            rec.log(
                "world/payload/spin_axis",
                &Arrows3D::from_vectors([p3(&a)])
                    .with_origins([p3(&c)])
                    .with_colors([[51u8, 179, 77, 255]])
                    .with_labels(["spin axis"]),
            )?;
        }
        Ok(())
    }
}
