//! The MCAP sink, with Foxglove's conventions (DESIGN.md §7): schema encoding `jsonschema`,
//! message encoding `json`; `foxglove.FrameTransform` on `/tf`, `foxglove.SceneUpdate` on
//! `/scene/static` (once: the fixed base, legend and strut labels) and `/scene` (at the
//! scene rate), `foxglove.CompressedImage` on `/transmissibility/bode`; the time-series
//! channels of [`crate::messages`] (their schemas and writers from one description);
//! `/transmissibility` per method, amplitude and frequency. `log_time` = simulation time in
//! ns. Metadata records: `mvis` (version, title, magnification, rates, settle
//! time), `scenario`, `model`, `urdf`, `run_status`. zstd chunks of 1 MiB stream to disk as
//! they fill, so memory stays flat.
//!
//! `/tf` holds `base` (written once when the base does not move), `payload` (the true pose,
//! every frame) and `payload_magnified` (the pose the scene draws, [`crate::scene`], at the
//! scene rate); the scene's entities are in `world`.
//!
//! Determinism: the library string is fixed and zstd runs single-threaded, so the same run
//! gives the same bytes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use nalgebra::{Isometry3, Point3, Vector3};
use serde_json::{Value, json};

use crate::messages::{Context, MESSAGES, SENSOR_MESSAGE};
use crate::scene::ScenePose;
use crate::{
    Channels, Frame, RecordError, Recorder, RunMeta, RunStatus, STRUT_COLORS, SpectraRecord,
    TransmissibilityRecord, tension_color,
};

const FRAME_TRANSFORM_SCHEMA: &str = include_str!("../schemas/foxglove.FrameTransform.json");
const SCENE_UPDATE_SCHEMA: &str = include_str!("../schemas/foxglove.SceneUpdate.json");
const COMPRESSED_IMAGE_SCHEMA: &str = include_str!("../schemas/foxglove.CompressedImage.json");

/// Every topic the sink may write.
pub const TOPICS: [&str; 10] = [
    "/tf",
    "/scene/static",
    "/scene",
    "/struts",
    "/payload/motion",
    "/payload/twist",
    "/disturbance",
    "/base/wrench",
    "/transmissibility",
    "/transmissibility/bode",
];

/// The JSON schema of `/transmissibility`: every nested object names its properties (the
/// Foxglove app's schema parser rejects an object without them).
pub fn transmissibility_schema() -> String {
    json!({
        "title": "mvis.TransmissibilityPoint",
        "description": "Every input/output pair of one method at one excitation amplitude and frequency. log_time orders the points after the run (1 ns apart); frequency_hz is the abscissa.",
        "type": "object",
        "properties": {
            "kind": {"type": "string", "description": "force | motion"},
            "method": {"type": "string", "description": "linear | equivalent_linear | time_domain | harmonic_balance"},
            "frequency_hz": {"type": "number", "description": "frequency [Hz]"},
            "excitation_amplitude": {"type": "number", "description": "excitation amplitude [N, N·m, m or rad]"},
            "pairs": {
                "type": "array",
                "description": "the pairs at this point",
                "items": {
                    "type": "object",
                    "properties": {
                        "input": {"type": "string", "description": "input axis"},
                        "output": {"type": "string", "description": "output axis"},
                        "magnitude": {"type": "number", "description": "|T|"},
                        "magnitude_db": {"type": "number", "description": "20·log10|T| [dB]"},
                        "phase_deg": {"type": "number", "description": "phase [deg]"},
                        "thd": {"type": "number", "description": "total harmonic distortion"}
                    },
                    "required": ["input", "output", "magnitude", "magnitude_db", "phase_deg", "thd"]
                }
            }
        },
        "required": ["kind", "method", "frequency_hz", "excitation_amplitude", "pairs"]
    })
    .to_string()
}

/// The MCAP recorder.
pub struct McapRecorder {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<Writer<BufWriter<File>>>,
    channels: BTreeMap<String, u16>,
    /// The channel of each recorded sensor's `/sensor/<name>`, in `RunMeta::sensors`' order.
    sensor_channels: Vec<u16>,
    seq: u32,
    meta: Option<std::sync::Arc<RunMeta>>,
    scene: Option<ScenePose>,
    last_ns: u64,
    last_scene_t: f64,
    base_written: bool,
    finished: Option<PathBuf>,
}

fn io(path: &Path, e: impl std::fmt::Display) -> RecordError {
    RecordError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

fn ns(t_s: f64) -> u64 {
    (t_s * 1e9).round().max(0.0) as u64
}

fn stamp(t_s: f64) -> Value {
    let n = ns(t_s);
    json!({"sec": n / 1_000_000_000, "nsec": n % 1_000_000_000})
}

// The scene is for display: its numbers are written with f32 precision (7 digits), which
// halves its size; the true values are in /tf and the time-series topics at full precision.
fn v3(v: &Vector3<f64>) -> Value {
    json!({"x": v.x as f32, "y": v.y as f32, "z": v.z as f32})
}

fn pose(p: &Isometry3<f64>) -> Value {
    let q = p.rotation;
    json!({"position": v3(&p.translation.vector), "orientation": {"x": q.i as f32, "y": q.j as f32, "z": q.k as f32, "w": q.w as f32}})
}

fn color(c: [f64; 4]) -> Value {
    json!({"r": c[0] as f32, "g": c[1] as f32, "b": c[2] as f32, "a": c[3] as f32})
}

/// Standard base64 (RFC 4648) of `data`.
pub fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

impl McapRecorder {
    /// Creates `path` (written as a temporary sibling until [`Recorder::finish`]).
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let tmp = path.with_extension("mcap.partial");
        let file = File::create(&tmp).map_err(|e| io(&tmp, e))?;
        let writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .library("mvis")
            .profile("")
            .create(BufWriter::new(file))
            .map_err(|e| io(&tmp, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            writer: Some(writer),
            channels: BTreeMap::new(),
            sensor_channels: Vec::new(),
            seq: 0,
            meta: None,
            scene: None,
            last_ns: 0,
            last_scene_t: f64::NEG_INFINITY,
            base_written: false,
            finished: None,
        })
    }

    fn w(&mut self) -> Result<&mut Writer<BufWriter<File>>, RecordError> {
        let tmp = self.tmp.clone();
        self.writer
            .as_mut()
            .ok_or_else(|| io(&tmp, "already finished"))
    }

    fn write_raw(&mut self, topic: &str, t_ns: u64, bytes: &[u8]) -> Result<(), RecordError> {
        match self.channels.get(topic) {
            Some(&channel_id) => self.write_to(channel_id, t_ns, bytes),
            None => Ok(()),
        }
    }

    fn write_to(&mut self, channel_id: u16, t_ns: u64, bytes: &[u8]) -> Result<(), RecordError> {
        self.seq += 1;
        let header = MessageHeader {
            channel_id,
            sequence: self.seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        let tmp = self.tmp.clone();
        self.w()?
            .write_to_known_channel(&header, bytes)
            .map_err(|e| io(&tmp, e))
    }

    fn write(&mut self, topic: &'static str, t_ns: u64, v: &Value) -> Result<(), RecordError> {
        let bytes = serde_json::to_vec(v).map_err(|e| RecordError::Encode(e.to_string()))?;
        self.write_raw(topic, t_ns, &bytes)
    }

    fn metadata(&mut self, name: &str, pairs: Vec<(&str, String)>) -> Result<(), RecordError> {
        let m = Metadata {
            name: name.into(),
            metadata: pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
        };
        let tmp = self.tmp.clone();
        self.w()?.write_metadata(&m).map_err(|e| io(&tmp, e))
    }

    /// Adds a JSON channel with its schema; returns its id.
    fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<u16, RecordError> {
        let tmp = self.tmp.clone();
        let e = |x| io(&tmp, x);
        let w = self.w()?;
        let sid = w
            .add_schema(schema_name, "jsonschema", schema.as_bytes())
            .map_err(e)?;
        let cid = w
            .add_channel(sid, topic, "json", &BTreeMap::new())
            .map_err(e)?;
        self.channels.insert(topic.to_string(), cid);
        Ok(cid)
    }

    /// A scene entity in `world`.
    #[allow(clippy::too_many_arguments)]
    fn entity(
        meta: &RunMeta,
        t_s: f64,
        id: &str,
        cubes: Vec<Value>,
        lines: Vec<Value>,
        arrows: Vec<Value>,
        texts: Vec<Value>,
    ) -> Value {
        json!({
            "timestamp": stamp(t_s), "frame_id": "world", "id": id,
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false,
            "metadata": [{"key": "magnification", "value": format!("{}", meta.options.magnification)}],
            "arrows": arrows, "cubes": cubes, "spheres": [], "cylinders": [], "lines": lines,
            "triangles": [], "texts": texts, "models": []
        })
    }

    fn text(at: Vector3<f64>, s: String, c: [f64; 4], size: f64) -> Value {
        json!({"pose": pose(&Isometry3::translation(at.x, at.y, at.z)), "billboard": true, "font_size": size, "scale_invariant": true, "color": color(c), "text": s})
    }

    /// `/scene/static`, written once: the base (unless it moves), the legend and the strut
    /// labels (0–5, in the plots' strut colours, a third of the way up each strut at rest).
    fn scene_static(meta: &RunMeta) -> Value {
        let mut entities = Vec::new();
        let (centre, radius) = crate::scene::extent(meta);
        let e = meta.options.magnification;
        let s = meta.tension_scale_n;
        let below = centre - Vector3::new(0.0, 0.0, 1.1 * radius);
        let white = [1.0, 1.0, 1.0, 1.0];
        let mut texts = vec![
            Self::text(
                below,
                format!(
                    "payload motion relative to the base, below {:.0} Hz, magnified ×{e}",
                    meta.options.scene_rate_hz / 5.0
                ),
                white,
                14.0,
            ),
            Self::text(
                below - Vector3::new(0.0, 0.0, 0.12 * radius),
                format!(
                    "strut colour: blue −{s:.3} N (compression) · grey 0 · red +{s:.3} N (tension)"
                ),
                white,
                12.0,
            ),
        ];
        for (i, sc) in STRUT_COLORS.iter().enumerate() {
            texts.push(Self::text(
                crate::scene::strut_label_position(meta, i),
                format!("{i}"),
                [
                    f64::from(sc[0]) / 255.0,
                    f64::from(sc[1]) / 255.0,
                    f64::from(sc[2]) / 255.0,
                    1.0,
                ],
                16.0,
            ));
        }
        let cubes = if meta.base_moves {
            Vec::new()
        } else {
            meta.base_boxes.iter().map(|b| json!({"pose": pose(&b.pose), "size": v3(&b.size_m), "color": color([0.45, 0.47, 0.5, 1.0])})).collect()
        };
        entities.push(Self::entity(
            meta,
            0.0,
            "static",
            cubes,
            Vec::new(),
            Vec::new(),
            texts,
        ));
        json!({"deletions": [], "entities": entities})
    }

    /// `/scene` at the scene rate: the payload (magnified), the struts, the spin axis (and
    /// the base if it moves).
    fn scene_update(meta: &RunMeta, f: &Frame, shown: &Isometry3<f64>) -> Value {
        let t = f.out.t_s;
        let base_pose = f.out.base_pose;
        let payload_cubes = meta.payload_boxes.iter().map(|b| json!({"pose": pose(&(shown * b.pose)), "size": v3(&b.size_m), "color": color([0.85, 0.65, 0.2, 0.85])})).collect();
        let mut points = Vec::with_capacity(12);
        let mut colors = Vec::with_capacity(12);
        for (i, (b, p)) in crate::scene::strut_ends(meta, &base_pose, shown)
            .iter()
            .enumerate()
        {
            let c = color(tension_color(
                f.out.struts[i].tension_n,
                meta.tension_scale_n,
            ));
            points.push(v3(b));
            points.push(v3(p));
            colors.push(c.clone());
            colors.push(c);
        }
        let lines = vec![json!({
            "type": 2, "pose": pose(&Isometry3::identity()), "thickness": 0.006, "scale_invariant": false,
            "points": points, "color": color([0.6, 0.6, 0.6, 1.0]), "colors": colors, "indices": []
        })];
        let mut arrows = Vec::new();
        if let Some(c) = meta.rotor_center_m {
            let a = f.disturbance.spin_axis;
            if a.norm() > 0.0 {
                // The spin axis is in payload axes: it turns with the (shown) payload.
                let dir = shown.rotation * a;
                let q = nalgebra::UnitQuaternion::rotation_between(&Vector3::x(), &dir)
                    .unwrap_or_else(nalgebra::UnitQuaternion::identity);
                let at = Isometry3::from_parts(
                    nalgebra::Translation3::from(shown.transform_point(&Point3::from(c)).coords),
                    q,
                );
                arrows.push(json!({"pose": pose(&at), "shaft_length": 0.15, "shaft_diameter": 0.008, "head_length": 0.04, "head_diameter": 0.02, "color": color([0.2, 0.7, 0.3, 1.0])}));
            }
        }
        let mut entities = vec![
            Self::entity(
                meta,
                t,
                "payload",
                payload_cubes,
                Vec::new(),
                arrows,
                Vec::new(),
            ),
            Self::entity(meta, t, "struts", Vec::new(), lines, Vec::new(), Vec::new()),
        ];
        if meta.base_moves {
            let cubes = meta.base_boxes.iter().map(|b| json!({"pose": pose(&(base_pose * b.pose)), "size": v3(&b.size_m), "color": color([0.45, 0.47, 0.5, 1.0])})).collect();
            entities.push(Self::entity(
                meta,
                t,
                "base",
                cubes,
                Vec::new(),
                Vec::new(),
                Vec::new(),
            ));
        }
        json!({"deletions": [], "entities": entities})
    }

    fn transform(&mut self, tn: u64, child: &str, p: &Isometry3<f64>) -> Result<(), RecordError> {
        let (v, q) = (p.translation.vector, p.rotation);
        let text = format!(
            r#"{{"timestamp":{{"sec":{},"nsec":{}}},"parent_frame_id":"world","child_frame_id":"{child}","translation":{{"x":{},"y":{},"z":{}}},"rotation":{{"x":{},"y":{},"z":{},"w":{}}}}}"#,
            tn / 1_000_000_000,
            tn % 1_000_000_000,
            v.x,
            v.y,
            v.z,
            q.i,
            q.j,
            q.k,
            q.w
        );
        self.write_raw("/tf", tn, text.as_bytes())
    }
}

impl Recorder for McapRecorder {
    fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
        let o = meta.options;
        self.metadata(
            "mvis",
            vec![
                ("version", meta.mvis_version.clone()),
                ("title", meta.title.clone()),
                ("magnification", o.magnification.to_string()),
                ("record_rate_hz", o.rate_hz.to_string()),
                ("scene_rate_hz", o.scene_rate_hz.to_string()),
                ("scene_lowpass_hz", (o.scene_rate_hz / 5.0).to_string()),
                ("settle_s", meta.settle_s.to_string()),
                ("tension_scale_n", meta.tension_scale_n.to_string()),
                (
                    "seed",
                    meta.seed
                        .map_or_else(|| "none".to_string(), |s| s.to_string()),
                ),
            ],
        )?;
        self.metadata(
            "scenario",
            vec![
                ("path", meta.scenario_path.clone()),
                ("text", meta.scenario_text.clone()),
            ],
        )?;
        self.metadata("model", vec![("json", meta.model_json.clone())])?;
        for (p, t) in &meta.urdf_files {
            self.metadata("urdf", vec![("path", p.clone()), ("text", t.clone())])?;
        }
        let ch = o.channels;
        if ch.contains(Channels::POSES) {
            self.add_channel("/tf", "foxglove.FrameTransform", FRAME_TRANSFORM_SCHEMA)?;
        }
        if ch.contains(Channels::SCENE) {
            self.add_channel("/scene/static", "foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA)?;
            self.add_channel("/scene", "foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA)?;
            let v = Self::scene_static(meta);
            self.write("/scene/static", 0, &v)?;
        }
        for m in &MESSAGES {
            if ch.contains(m.group) {
                self.add_channel(m.topic, m.schema, &crate::messages::json_schema(m))?;
            }
        }
        if ch.contains(SENSOR_MESSAGE.group) {
            let schema = crate::messages::json_schema(&SENSOR_MESSAGE);
            for s in &meta.sensors {
                let topic = format!("{}/{}", SENSOR_MESSAGE.topic, s.name);
                let id = self.add_channel(&topic, SENSOR_MESSAGE.schema, &schema)?;
                self.sensor_channels.push(id);
            }
        }
        if ch.contains(Channels::TRANSMISSIBILITY) {
            self.add_channel(
                "/transmissibility",
                "mvis.TransmissibilityPoint",
                &transmissibility_schema(),
            )?;
            self.add_channel(
                "/transmissibility/bode",
                "foxglove.CompressedImage",
                COMPRESSED_IMAGE_SCHEMA,
            )?;
        }
        self.scene = Some(ScenePose::new(
            o.magnification,
            meta.payload_com_m,
            o.rate_hz,
            o.scene_rate_hz,
        ));
        self.meta = Some(std::sync::Arc::new(meta.clone()));
        Ok(())
    }

    fn record(&mut self, f: &Frame) -> Result<(), RecordError> {
        let Some(meta) = self.meta.clone() else {
            return Ok(());
        };
        let t = f.out.t_s;
        let tn = ns(t);
        self.last_ns = tn;
        // The scene pose is updated on every frame (its filter runs at the record rate).
        let shown = match self.scene.as_mut() {
            Some(s) => s.shown(&f.out),
            None => f.out.payload_pose,
        };
        if self.channels.contains_key("/tf") {
            if meta.base_moves || !self.base_written {
                self.transform(tn, "base", &f.out.base_pose)?;
                self.base_written = true;
            }
            self.transform(tn, "payload", &f.out.payload_pose)?;
        }
        // The shown (magnified) pose, at the scene rate.
        if t - self.last_scene_t >= 1.0 / meta.options.scene_rate_hz - 1e-12 {
            self.last_scene_t = t;
            if self.channels.contains_key("/tf") {
                self.transform(tn, "payload_magnified", &shown)?;
            }
            if self.channels.contains_key("/scene") {
                let s = Self::scene_update(&meta, f, &shown);
                self.write("/scene", tn, &s)?;
            }
        }
        let ctx = Context {
            payload_com_m: meta.payload_com_m,
            sensor: None,
        };
        let mut buf = String::with_capacity(512);
        for m in &MESSAGES {
            if self.channels.contains_key(m.topic) {
                crate::messages::write_json(m, f, &ctx, &mut buf)?;
                self.write_raw(m.topic, tn, buf.as_bytes())?;
            }
        }
        for k in 0..self.sensor_channels.len() {
            let s = &meta.sensors[k];
            let ctx = Context {
                sensor: Some((s.body, s.point_m)),
                ..ctx
            };
            crate::messages::write_json(&SENSOR_MESSAGE, f, &ctx, &mut buf)?;
            self.write_to(self.sensor_channels[k], tn, buf.as_bytes())?;
        }
        Ok(())
    }

    fn transmissibility(&mut self, tr: &TransmissibilityRecord) -> Result<(), RecordError> {
        if !self.channels.contains_key("/transmissibility") {
            return Ok(());
        }
        // One message per (method, amplitude, frequency) with every pair; after the run,
        // 1 ns apart.
        let mut groups: BTreeMap<(String, u64, u64), Vec<Value>> = BTreeMap::new();
        for c in &tr.curves {
            for k in 0..c.frequency_hz.len() {
                let m = c.magnitude[k];
                groups
                    .entry((c.method.clone(), c.excitation_amplitude.to_bits(), c.frequency_hz[k].to_bits()))
                    .or_default()
                    .push(json!({"input": c.input, "output": c.output, "magnitude": m, "magnitude_db": 20.0 * m.max(1e-300).log10(), "phase_deg": c.phase_deg[k], "thd": c.thd[k]}));
            }
        }
        let order = |m: &str| {
            [
                "linear",
                "equivalent_linear",
                "time_domain",
                "harmonic_balance",
            ]
            .iter()
            .position(|x| *x == m)
            .unwrap_or(9)
        };
        let mut sorted: Vec<_> = groups.into_iter().collect();
        sorted.sort_by(|a, b| {
            order(&a.0.0)
                .cmp(&order(&b.0.0))
                .then(f64::from_bits(a.0.1).total_cmp(&f64::from_bits(b.0.1)))
                .then(f64::from_bits(a.0.2).total_cmp(&f64::from_bits(b.0.2)))
        });
        let mut t = self.last_ns;
        for ((method, amp, f), pairs) in sorted {
            t += 1;
            let v = json!({"kind": tr.kind, "method": method, "frequency_hz": f64::from_bits(f), "excitation_amplitude": f64::from_bits(amp), "pairs": pairs});
            self.write("/transmissibility", t, &v)?;
        }
        if let Some(png) = &tr.bode_png {
            t += 1;
            let v = json!({"timestamp": {"sec": t / 1_000_000_000, "nsec": t % 1_000_000_000}, "frame_id": "bode", "data": base64(png), "format": "png"});
            self.write("/transmissibility/bode", t, &v)?;
        }
        self.last_ns = t;
        Ok(())
    }

    fn spectra(&mut self, _s: &SpectraRecord) -> Result<(), RecordError> {
        // The spectra are in cmg_spectra.csv and run.rrd.
        Ok(())
    }

    fn finish(&mut self, status: &RunStatus) -> Result<Vec<PathBuf>, RecordError> {
        if let Some(p) = &self.finished {
            return Ok(vec![p.clone()]);
        }
        let (complete, reason) = match status {
            RunStatus::Complete => ("true", String::new()),
            RunStatus::Incomplete { reason } => ("false", reason.clone()),
        };
        let simulated = format!("{}", self.last_ns as f64 * 1e-9);
        let (capped, max_rot) = self
            .scene
            .as_ref()
            .map_or((0, 0.0), |s| (s.capped, s.max_shown_rotation_rad));
        self.metadata(
            "run_status",
            vec![
                ("complete", complete.into()),
                ("reason", reason),
                ("simulated_s", simulated),
                ("max_shown_rotation_rad", max_rot.to_string()),
                ("capped_scene_frames", capped.to_string()),
            ],
        )?;
        let tmp = self.tmp.clone();
        let mut w = self
            .writer
            .take()
            .ok_or_else(|| io(&tmp, "already finished"))?;
        w.finish().map_err(|e| io(&tmp, e))?;
        let mut buf = w.into_inner();
        std::io::Write::flush(&mut buf).map_err(|e| io(&tmp, e))?;
        drop(buf);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| io(&self.path, e))?;
        self.finished = Some(self.path.clone());
        Ok(vec![self.path.clone()])
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_matches_rfc_4648() {
        assert_eq!(super::base64(b""), "");
        assert_eq!(super::base64(b"f"), "Zg==");
        assert_eq!(super::base64(b"fo"), "Zm8=");
        assert_eq!(super::base64(b"foo"), "Zm9v");
        assert_eq!(super::base64(b"foobar"), "Zm9vYmFy");
    }
}
