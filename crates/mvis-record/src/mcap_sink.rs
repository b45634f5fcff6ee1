//! The MCAP sink, with Foxglove's conventions (DESIGN.md §7): schema encoding `jsonschema`,
//! message encoding `json`, `foxglove.FrameTransform` on `/tf` and `foxglove.SceneUpdate` on
//! `/scene`, plain JSON channels (with JSON schemas) for the strut states, payload twist,
//! disturbance, base wrench and transmissibility; `log_time` = simulation time in ns; metadata
//! records for the scenario, the resolved model, the URDF files, the mvis version and the run
//! status. zstd chunks of 1 MiB stream to disk as they fill, so memory stays flat.
//!
//! Determinism: the library string is fixed and zstd runs single-threaded, so the same run
//! gives the same bytes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use mvis_analysis::transmissibility::{Kind, Point};
use nalgebra::{Isometry3, Point3, Vector3};
use serde_json::{Value, json};

use crate::{
    Channels, Frame, RecordError, Recorder, RunMeta, RunStatus, exaggerated, tension_color,
};

const FRAME_TRANSFORM_SCHEMA: &str = include_str!("../schemas/foxglove.FrameTransform.json");
const SCENE_UPDATE_SCHEMA: &str = include_str!("../schemas/foxglove.SceneUpdate.json");

/// Topics.
pub const TOPICS: [&str; 7] = [
    "/tf",
    "/scene",
    "/struts",
    "/payload/twist",
    "/disturbance",
    "/base/wrench",
    "/transmissibility",
];

fn vec_schema(desc: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "description": desc})
}

fn object_schema(title: &str, desc: &str, props: Vec<(&str, Value)>) -> String {
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let mut p = serde_json::Map::new();
    for (k, v) in props {
        p.insert(k.into(), v);
    }
    json!({"title": title, "description": desc, "type": "object", "properties": p, "required": required}).to_string()
}

fn num(desc: &str) -> Value {
    json!({"type": "number", "description": desc})
}

/// A named per-strut quantity.
type StrutField = fn(&mvis_sim::StrutOutput) -> f64;

/// The MCAP recorder.
pub struct McapRecorder {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<Writer<BufWriter<File>>>,
    channels: BTreeMap<&'static str, u16>,
    seq: u32,
    meta: Option<std::sync::Arc<RunMeta>>,
    last_ns: u64,
    last_scene_t: f64,
    finished: Option<PathBuf>,
}

/// The 3D scene is written at most this often \[Hz\]: it is for viewing, and a full
/// SceneUpdate per 1 kHz frame would dominate the file and the run time. Poses (`/tf`) and
/// every data channel keep the full record rate.
pub const SCENE_RATE_HZ: f64 = 100.0;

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

fn v3(v: &Vector3<f64>) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

fn pose(p: &Isometry3<f64>) -> Value {
    let q = p.rotation;
    json!({"position": v3(&p.translation.vector), "orientation": {"x": q.i, "y": q.j, "z": q.k, "w": q.w}})
}

fn color(c: [f64; 4]) -> Value {
    json!({"r": c[0], "g": c[1], "b": c[2], "a": c[3]})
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
            seq: 0,
            meta: None,
            last_ns: 0,
            last_scene_t: f64::NEG_INFINITY,
            finished: None,
        })
    }

    fn w(&mut self) -> Result<&mut Writer<BufWriter<File>>, RecordError> {
        let tmp = self.tmp.clone();
        self.writer
            .as_mut()
            .ok_or_else(|| io(&tmp, "already finished"))
    }

    fn write(&mut self, topic: &'static str, t_ns: u64, v: &Value) -> Result<(), RecordError> {
        let Some(&channel_id) = self.channels.get(topic) else {
            return Ok(());
        };
        self.seq += 1;
        let header = MessageHeader {
            channel_id,
            sequence: self.seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        let bytes = serde_json::to_vec(v).map_err(|e| RecordError::Encode(e.to_string()))?;
        let tmp = self.tmp.clone();
        self.w()?
            .write_to_known_channel(&header, &bytes)
            .map_err(|e| io(&tmp, e))
    }

    /// Writes pre-serialised JSON text (the high-rate channels are formatted directly, without
    /// building a JSON tree: a 1 kHz recording then costs a small fraction of the run).
    fn write_raw(&mut self, topic: &'static str, t_ns: u64, text: &str) -> Result<(), RecordError> {
        let Some(&channel_id) = self.channels.get(topic) else {
            return Ok(());
        };
        self.seq += 1;
        let header = MessageHeader {
            channel_id,
            sequence: self.seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        let tmp = self.tmp.clone();
        self.w()?
            .write_to_known_channel(&header, text.as_bytes())
            .map_err(|e| io(&tmp, e))
    }

    fn metadata(&mut self, name: &str, pairs: Vec<(&str, String)>) -> Result<(), RecordError> {
        let m = Metadata {
            name: name.into(),
            metadata: pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
        };
        let tmp = self.tmp.clone();
        self.w()?.write_metadata(&m).map_err(|e| io(&tmp, e))
    }

    fn scene(&self, meta: &RunMeta, f: &Frame) -> Value {
        let t = stamp(f.out.t_s);
        let e = meta.options.exaggeration;
        let shown = exaggerated(&f.out.payload_pose, e);
        let entity = |id: &str,
                      frame_id: &str,
                      cubes: Vec<Value>,
                      lines: Vec<Value>,
                      arrows: Vec<Value>,
                      texts: Vec<Value>| {
            json!({
                "timestamp": t, "frame_id": frame_id, "id": id,
                "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false,
                "metadata": [{"key": "exaggeration", "value": format!("{e}")}],
                "arrows": arrows, "cubes": cubes, "spheres": [], "cylinders": [], "lines": lines,
                "triangles": [], "texts": texts, "models": []
            })
        };
        let base_cubes = meta.base_boxes.iter().map(|b| json!({"pose": pose(&b.pose), "size": v3(&b.size_m), "color": color([0.45, 0.47, 0.5, 1.0])})).collect();
        let payload_cubes = meta.payload_boxes.iter().map(|b| json!({"pose": pose(&(shown * b.pose)), "size": v3(&b.size_m), "color": color([0.85, 0.65, 0.2, 0.85])})).collect();
        let mut points = Vec::with_capacity(12);
        let mut colors = Vec::with_capacity(12);
        for i in 0..6 {
            let b = f
                .out
                .base_pose
                .transform_point(&Point3::from(meta.base_anchors_m[i]))
                .coords;
            let p = shown
                .transform_point(&Point3::from(meta.payload_anchors_m[i]))
                .coords;
            let c = color(tension_color(
                f.out.struts[i].tension_n,
                meta.tension_scale_n,
            ));
            points.push(v3(&b));
            points.push(v3(&p));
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
                // Arrow along the spin axis (+x of the arrow pose).
                let q = nalgebra::UnitQuaternion::rotation_between(&Vector3::x(), &a)
                    .unwrap_or_else(nalgebra::UnitQuaternion::identity);
                let at = shown
                    * Isometry3::from_parts(
                        nalgebra::Translation3::from(c),
                        shown.rotation.inverse() * q,
                    );
                arrows.push(json!({"pose": pose(&at), "shaft_length": 0.15, "shaft_diameter": 0.008, "head_length": 0.04, "head_diameter": 0.02, "color": color([0.2, 0.7, 0.3, 1.0])}));
            }
        }
        let text = json!({"pose": pose(&Isometry3::translation(0.0, 0.0, -0.08)), "billboard": true, "font_size": 14.0, "scale_invariant": true, "color": color([1.0, 1.0, 1.0, 1.0]), "text": format!("payload motion ×{e} (visual exaggeration)")});
        json!({
            "deletions": [],
            "entities": [
                entity("base", "world", base_cubes, Vec::new(), Vec::new(), vec![text]),
                entity("payload", "world", payload_cubes, Vec::new(), arrows, Vec::new()),
                entity("struts", "world", Vec::new(), lines, Vec::new(), Vec::new()),
            ]
        })
    }
}

impl Recorder for McapRecorder {
    fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
        let tmp = self.tmp.clone();
        self.metadata(
            "mvis",
            vec![
                ("version", meta.mvis_version.clone()),
                ("title", meta.title.clone()),
                ("exaggeration", meta.options.exaggeration.to_string()),
                ("record_rate_hz", meta.options.rate_hz.to_string()),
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
        let ch = meta.options.channels;
        let w = self.w()?;
        let e = |x| io(&tmp, x);
        let mut add = |topic: &'static str,
                       name: &str,
                       schema: &str,
                       want: bool,
                       channels: &mut BTreeMap<&'static str, u16>|
         -> Result<(), RecordError> {
            if want {
                let sid = w
                    .add_schema(name, "jsonschema", schema.as_bytes())
                    .map_err(e)?;
                let cid = w
                    .add_channel(sid, topic, "json", &BTreeMap::new())
                    .map_err(e)?;
                channels.insert(topic, cid);
            }
            Ok(())
        };
        let mut channels = BTreeMap::new();
        add(
            "/tf",
            "foxglove.FrameTransform",
            FRAME_TRANSFORM_SCHEMA,
            ch.contains(Channels::POSES),
            &mut channels,
        )?;
        add(
            "/scene",
            "foxglove.SceneUpdate",
            SCENE_UPDATE_SCHEMA,
            ch.contains(Channels::SCENE),
            &mut channels,
        )?;
        let six = |d: &str| vec_schema(&format!("{d}, struts 0–5"));
        let struts = object_schema(
            "mvis.StrutStates",
            "The six struts at one instant.",
            vec![
                ("t_s", num("simulation time [s]")),
                ("length_m", six("strut length L [m]")),
                ("elongation_m", six("elongation δ = L − L0 [m]")),
                ("rate_m_s", six("elongation rate [m/s]")),
                (
                    "tension_n",
                    six("tension f, positive pulling the anchors together [N]"),
                ),
                (
                    "pressure_difference_pa",
                    six("fluid damper ΔP = P1 − P2 [Pa] (0 for non-fluid laws)"),
                ),
                (
                    "flow_m3_s",
                    six("orifice flow Q [m³/s] (0 for non-fluid laws)"),
                ),
            ],
        );
        add(
            "/struts",
            "mvis.StrutStates",
            &struts,
            ch.contains(Channels::STRUTS),
            &mut channels,
        )?;
        let twist = object_schema(
            "mvis.PayloadTwist",
            "Payload COM velocity, angular velocity and COM acceleration, world axes.",
            vec![
                ("t_s", num("simulation time [s]")),
                ("velocity_m_s", vec_schema("COM velocity [m/s], x y z")),
                (
                    "angular_velocity_rad_s",
                    vec_schema("angular velocity [rad/s], x y z"),
                ),
                (
                    "acceleration_m_s2",
                    vec_schema("COM acceleration [m/s²], x y z"),
                ),
            ],
        );
        add(
            "/payload/twist",
            "mvis.PayloadTwist",
            &twist,
            ch.contains(Channels::TWIST),
            &mut channels,
        )?;
        let dist = object_schema(
            "mvis.Disturbance",
            "The disturbance on the payload, payload axes, at the rotor centre.",
            vec![
                ("t_s", num("simulation time [s]")),
                ("force_n", vec_schema("force [N], x y z")),
                (
                    "torque_n_m",
                    vec_schema("torque about the rotor centre [N·m], x y z"),
                ),
                (
                    "momentum_n_m_s",
                    vec_schema("rotor angular momentum [N·m·s], x y z"),
                ),
                ("spin_rate_rpm", num("rotor speed [rpm]")),
                ("gimbal_angle_deg", num("gimbal angle [deg]")),
            ],
        );
        add(
            "/disturbance",
            "mvis.Disturbance",
            &dist,
            ch.contains(Channels::DISTURBANCE),
            &mut channels,
        )?;
        let wrench = object_schema(
            "mvis.BaseWrench",
            "The wrench the struts exert on the base, about the base origin, base axes.",
            vec![
                ("t_s", num("simulation time [s]")),
                ("force_n", vec_schema("force [N], x y z")),
                (
                    "torque_n_m",
                    vec_schema("moment about the base origin [N·m], x y z"),
                ),
            ],
        );
        add(
            "/base/wrench",
            "mvis.BaseWrench",
            &wrench,
            ch.contains(Channels::BASE_WRENCH),
            &mut channels,
        )?;
        let tr = object_schema(
            "mvis.TransmissibilityPoint",
            "All input/output pairs of one method at one frequency.",
            vec![
                (
                    "kind",
                    json!({"type": "string", "description": "force | motion"}),
                ),
                (
                    "method",
                    json!({"type": "string", "description": "linear | equivalent_linear | time_domain"}),
                ),
                ("frequency_hz", num("frequency [Hz]")),
                (
                    "excitation_amplitude",
                    num("excitation amplitude [N, N·m, m or rad]"),
                ),
                (
                    "pairs",
                    json!({"type": "array", "description": "input, output, magnitude, magnitude_db, phase_deg, thd", "items": {"type": "object"}}),
                ),
            ],
        );
        add(
            "/transmissibility",
            "mvis.TransmissibilityPoint",
            &tr,
            ch.contains(Channels::TRANSMISSIBILITY),
            &mut channels,
        )?;
        self.channels = channels;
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
        use std::fmt::Write as _;
        let mut buf = String::with_capacity(512);
        if self.channels.contains_key("/tf") {
            let (sec, nsec) = (tn / 1_000_000_000, tn % 1_000_000_000);
            let shown = exaggerated(&f.out.payload_pose, meta.options.exaggeration);
            for (child, p) in [
                ("base", &f.out.base_pose),
                ("payload", &f.out.payload_pose),
                ("payload_exaggerated", &shown),
            ] {
                let (v, q) = (p.translation.vector, p.rotation);
                buf.clear();
                let _ = write!(
                    buf,
                    r#"{{"timestamp":{{"sec":{sec},"nsec":{nsec}}},"parent_frame_id":"world","child_frame_id":"{child}","translation":{{"x":{},"y":{},"z":{}}},"rotation":{{"x":{},"y":{},"z":{},"w":{}}}}}"#,
                    v.x, v.y, v.z, q.i, q.j, q.k, q.w
                );
                self.write_raw("/tf", tn, &buf)?;
            }
        }
        if self.channels.contains_key("/scene")
            && t - self.last_scene_t >= 1.0 / SCENE_RATE_HZ - 1e-12
        {
            self.last_scene_t = t;
            let s = self.scene(&meta, f);
            self.write("/scene", tn, &s)?;
        }
        let arr = |buf: &mut String, xs: &mut dyn Iterator<Item = f64>| {
            buf.push('[');
            for (i, x) in xs.enumerate() {
                if i > 0 {
                    buf.push(',');
                }
                let _ = write!(buf, "{}", if x.is_finite() { x } else { 0.0 });
            }
            buf.push(']');
        };
        if self.channels.contains_key("/struts") {
            let s = &f.out.struts;
            buf.clear();
            let _ = write!(buf, r#"{{"t_s":{t}"#);
            let fields: [(&str, StrutField); 6] = [
                ("length_m", |s| s.length_m),
                ("elongation_m", |s| s.elongation_m),
                ("rate_m_s", |s| s.rate_m_s),
                ("tension_n", |s| s.tension_n),
                ("pressure_difference_pa", |s| s.pressure_difference_pa),
                ("flow_m3_s", |s| s.flow_m3_s),
            ];
            for (name, g) in fields {
                let _ = write!(buf, r#","{name}":"#);
                arr(&mut buf, &mut s.iter().map(g));
            }
            buf.push('}');
            self.write_raw("/struts", tn, &buf)?;
        }
        let v3s = |v: &Vector3<f64>| [v.x, v.y, v.z];
        if self.channels.contains_key("/payload/twist") {
            buf.clear();
            let _ = write!(buf, r#"{{"t_s":{t},"velocity_m_s":"#);
            arr(&mut buf, &mut v3s(&f.out.payload_velocity_m_s).into_iter());
            buf.push_str(r#","angular_velocity_rad_s":"#);
            arr(
                &mut buf,
                &mut v3s(&f.out.payload_angular_velocity_rad_s).into_iter(),
            );
            buf.push_str(r#","acceleration_m_s2":"#);
            arr(&mut buf, &mut v3s(&f.acceleration_m_s2).into_iter());
            buf.push('}');
            self.write_raw("/payload/twist", tn, &buf)?;
        }
        if self.channels.contains_key("/disturbance") {
            let d = f.disturbance;
            buf.clear();
            let _ = write!(buf, r#"{{"t_s":{t},"force_n":"#);
            arr(&mut buf, &mut v3s(&d.force_n).into_iter());
            buf.push_str(r#","torque_n_m":"#);
            arr(&mut buf, &mut v3s(&d.torque_n_m).into_iter());
            buf.push_str(r#","momentum_n_m_s":"#);
            arr(&mut buf, &mut v3s(&d.momentum_n_m_s).into_iter());
            let _ = write!(
                buf,
                r#","spin_rate_rpm":{},"gimbal_angle_deg":{}}}"#,
                d.spin_rate_rad_s * 60.0 / std::f64::consts::TAU,
                d.gimbal_angle_rad.to_degrees()
            );
            self.write_raw("/disturbance", tn, &buf)?;
        }
        if self.channels.contains_key("/base/wrench") {
            buf.clear();
            let _ = write!(buf, r#"{{"t_s":{t},"force_n":"#);
            arr(&mut buf, &mut v3s(&f.out.base_reaction_force_n).into_iter());
            buf.push_str(r#","torque_n_m":"#);
            arr(
                &mut buf,
                &mut v3s(&f.out.base_reaction_torque_n_m).into_iter(),
            );
            buf.push('}');
            self.write_raw("/base/wrench", tn, &buf)?;
        }
        Ok(())
    }

    fn transmissibility(
        &mut self,
        kind: Kind,
        points: &[Point],
        _png: Option<&[u8]>,
    ) -> Result<(), RecordError> {
        if !self.channels.contains_key("/transmissibility") {
            return Ok(());
        }
        let axes = kind.axes();
        let mut groups: BTreeMap<(u8, u64), Vec<&Point>> = BTreeMap::new();
        for p in points {
            groups
                .entry((p.method as u8, p.frequency_hz.to_bits()))
                .or_default()
                .push(p);
        }
        // Frequency points carry no simulation time: they follow the run, 1 ns apart.
        let mut t = self.last_ns;
        let mut sorted: Vec<_> = groups.into_iter().collect();
        sorted.sort_by(|a, b| {
            a.0.0
                .cmp(&b.0.0)
                .then(f64::from_bits(a.0.1).total_cmp(&f64::from_bits(b.0.1)))
        });
        for ((_, _), pts) in sorted {
            t += 1;
            let pairs: Vec<Value> = pts.iter().map(|p| json!({"input": axes[p.input], "output": axes[p.output], "magnitude": p.value.norm(), "magnitude_db": 20.0 * p.value.norm().max(1e-300).log10(), "phase_deg": p.value.arg().to_degrees(), "thd": p.thd})).collect();
            let v = json!({"kind": kind.as_str(), "method": pts[0].method.as_str(), "frequency_hz": pts[0].frequency_hz, "excitation_amplitude": pts[0].excitation_amplitude, "pairs": pairs});
            self.write("/transmissibility", t, &v)?;
        }
        Ok(())
    }

    fn finish(&mut self, status: &RunStatus) -> Result<PathBuf, RecordError> {
        if let Some(p) = &self.finished {
            return Ok(p.clone());
        }
        let (complete, reason) = match status {
            RunStatus::Complete => ("true", String::new()),
            RunStatus::Incomplete { reason } => ("false", reason.clone()),
        };
        let simulated = format!("{}", self.last_ns as f64 * 1e-9);
        self.metadata(
            "run_status",
            vec![
                ("complete", complete.into()),
                ("reason", reason),
                ("simulated_s", simulated),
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
        Ok(self.path.clone())
    }
}
