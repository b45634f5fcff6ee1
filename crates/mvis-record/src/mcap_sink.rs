//! The MCAP sink, written with the Foxglove SDK (the `foxglove` crate's MCAP writer, on a
//! context of its own per recording) in Foxglove's conventions (DESIGN.md §7): protobuf
//! messages throughout. The SDK's typed messages carry Foxglove's schemas:
//! `foxglove.FrameTransform` on `/tf`, `foxglove.SceneUpdate` on `/scene/static` (once: the
//! fixed base, legend and strut labels) and `/scene` (at the scene rate),
//! `foxglove.CompressedImage` on `/transmissibility/bode`. mvis's own channels have protobuf
//! schemas generated from one description each ([`crate::proto`]): the time-series messages of
//! [`crate::messages`] and `/transmissibility` (`mvis.TransmissibilityPoint`, per method,
//! amplitude and frequency). `log_time` = simulation time in ns. Metadata records: `mvis`
//! (version, title, magnification, rates, settle time), `scenario`, `model`, `urdf`,
//! `run_status`. zstd chunks stream to disk as they fill, so memory stays flat.
//!
//! `/tf` holds `base` (written once when the base does not move), `payload` (the true pose,
//! every frame) and `payload_magnified` (the pose the scene draws, [`crate::scene`], at the
//! scene rate); the scene's entities are in `world`.
//!
//! Errors: the SDK logs a failed write as a warning and carries on, so the file is written
//! through [`Latched`], which keeps the first I/O error; every frame checks it, and a failed
//! write fails the recording.
//!
//! Determinism: the library string is the SDK's (fixed per build), channels enter the file in
//! the order they are first written, sequence numbers count per channel, and zstd runs
//! single-threaded, so the same run gives the same bytes.

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use foxglove::messages::{
    ArrowPrimitive, Color, CompressedImage, CubePrimitive, FrameTransform, KeyValuePair,
    LinePrimitive, Point3 as FgPoint3, Pose, Quaternion, SceneEntity, SceneUpdate, TextPrimitive,
    Timestamp, Vector3 as FgVector3, line_primitive,
};
use foxglove::{
    Channel, McapCompression, McapWriteOptions, McapWriterHandle, PartialMetadata, RawChannel,
    Schema,
};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::messages::{Context, MESSAGES, Message, SENSOR_MESSAGE};
use crate::proto::{Encoder, FieldDesc, Kind, MessageDesc};
use crate::scene::ScenePose;
use crate::{
    Channels, Frame, RecordError, Recorder, RunMeta, RunStatus, STRUT_COLORS, SpectraRecord,
    TransmissibilityRecord, tension_color,
};

/// Every topic the sink may write (besides `/sensor/<name>`).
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

/// `mvis.TransmissibilityPoint`: every input/output pair of one method at one excitation
/// amplitude and frequency (`log_time` orders the points after the run, 1 ns apart;
/// `frequency_hz` is the abscissa), and its `mvis.TransmissibilityPair`s.
pub fn transmissibility_desc() -> (MessageDesc, MessageDesc) {
    (
        MessageDesc {
            name: "TransmissibilityPoint",
            fields: vec![
                // force | motion
                FieldDesc::one("kind", 1, Kind::String),
                // linear | equivalent_linear | time_domain | harmonic_balance
                FieldDesc::one("method", 2, Kind::String),
                // [Hz]
                FieldDesc::one("frequency_hz", 3, Kind::Double),
                // [N, N·m, m, rad, m/s² or rad/s²: as `excitation`]
                FieldDesc::one("excitation_amplitude", 4, Kind::Double),
                FieldDesc::many("pairs", 5, Kind::Message("TransmissibilityPair")),
                // force | displacement | acceleration: what the amplitudes are
                FieldDesc::one("excitation", 6, Kind::String),
            ],
        },
        MessageDesc {
            name: "TransmissibilityPair",
            fields: vec![
                // an input axis
                FieldDesc::one("input", 1, Kind::String),
                // an output axis or sensor:<name>:<quantity>
                FieldDesc::one("output", 2, Kind::String),
                // |T|
                FieldDesc::one("magnitude", 3, Kind::Double),
                // 20·log10|T| [dB]
                FieldDesc::one("magnitude_db", 4, Kind::Double),
                // [deg]
                FieldDesc::one("phase_deg", 5, Kind::Double),
                // total harmonic distortion
                FieldDesc::one("thd", 6, Kind::Double),
                // harmonic balance: true | false (Floquet); absent for the other methods
                FieldDesc::one("stable", 7, Kind::String),
                // true | false: false for a stepped sine that did not settle (its last
                // estimate), as transmissibility.csv's `settled`
                FieldDesc::one("settled", 8, Kind::String),
            ],
        },
    )
}

/// The schema of `/transmissibility` (a serialized `FileDescriptorSet`).
pub fn transmissibility_schema() -> Result<Vec<u8>, RecordError> {
    let (point, pair) = transmissibility_desc();
    crate::proto::file_descriptor_set(&point, &[pair])
}

/// What the recorder writes to (a buffered file).
pub trait Sink: Write + Seek + Send {}

impl<T: Write + Seek + Send> Sink for T {}

/// A writer that keeps its first I/O error, which the SDK would only log.
pub struct Latched {
    inner: Box<dyn Sink>,
    error: Arc<Mutex<Option<String>>>,
}

impl Latched {
    fn keep<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r
            && let Ok(mut g) = self.error.lock()
            && g.is_none()
        {
            *g = Some(e.to_string());
        }
        r
    }
}

impl Write for Latched {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.inner.write(buf);
        self.keep(r)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.inner.flush();
        self.keep(r)
    }
}

impl Seek for Latched {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        let r = self.inner.seek(pos);
        self.keep(r)
    }
}

/// The messages written once that a live client subscribing later would miss: the static
/// scene (at the start) and a fixed base's transform (at the first frame). The server sends
/// them again to each client as it subscribes.
#[cfg(feature = "live")]
#[derive(Default)]
struct Replay {
    scene_static: Mutex<Option<(Arc<Channel<SceneUpdate>>, SceneUpdate)>>,
    base: Mutex<Option<BaseTransform>>,
    /// Whether a client has subscribed to any topic yet ([`LiveClients`]).
    subscribed: std::sync::atomic::AtomicBool,
    /// How many clients are connected ([`LiveClients`]).
    connected: std::sync::atomic::AtomicUsize,
    /// The transmissibility results as sent (a burst after the CMG run, which a client that
    /// subscribes later would miss), sent again to each client as it subscribes to their
    /// topic.
    results: Mutex<Vec<LiveResult>>,
}

/// A transmissibility message kept for late subscribers, with its log time \[ns\].
#[cfg(feature = "live")]
enum LiveResult {
    Point(Arc<RawChannel>, Vec<u8>, u64),
    Bode(Arc<Channel<CompressedImage>>, Box<CompressedImage>, u64),
}

/// Whether a live client is watching: a handle on the server's subscriptions that outlives
/// the recorder's move to its worker thread ([`McapRecorder::live_clients`]).
#[cfg(feature = "live")]
#[derive(Clone)]
pub struct LiveClients(Arc<Replay>);

#[cfg(feature = "live")]
impl LiveClients {
    /// Whether some client has subscribed to a topic (Foxglove subscribes to what its
    /// panels show as the topics are advertised).
    pub fn subscribed(&self) -> bool {
        self.0.subscribed.load(std::sync::atomic::Ordering::Acquire)
    }

    /// Whether some client is connected now.
    pub fn connected(&self) -> bool {
        self.0.connected.load(std::sync::atomic::Ordering::Acquire) > 0
    }
}

/// A fixed base's transform: its channel, the message and its log time \[ns\].
#[cfg(feature = "live")]
type BaseTransform = (Arc<Channel<FrameTransform>>, FrameTransform, u64);

#[cfg(feature = "live")]
impl foxglove::websocket::ServerListener for Replay {
    fn on_client_connect(&self) {
        self.connected
            .fetch_add(1, std::sync::atomic::Ordering::AcqRel);
    }

    fn on_client_disconnect(&self) {
        // Saturating: a disconnect is never counted before its connect, but stay safe.
        let _ = self.connected.fetch_update(
            std::sync::atomic::Ordering::AcqRel,
            std::sync::atomic::Ordering::Acquire,
            |n| Some(n.saturating_sub(1)),
        );
    }

    fn on_subscribe(
        &self,
        client: foxglove::websocket::Client,
        channel: foxglove::websocket::ChannelView,
    ) {
        self.subscribed
            .store(true, std::sync::atomic::Ordering::Release);
        // Called from the client's poll loop: a queued send, no blocking.
        match channel.topic() {
            "/scene/static" => {
                if let Ok(g) = self.scene_static.lock()
                    && let Some((c, m)) = g.as_ref()
                {
                    c.log_with_meta_to_sink(m, at(0), client.sink_id());
                }
            }
            "/tf" => {
                if let Ok(g) = self.base.lock()
                    && let Some((c, m, t)) = g.as_ref()
                {
                    c.log_with_meta_to_sink(m, at(*t), client.sink_id());
                }
            }
            // The subscription takes effect just before this call: a result sent in between
            // reaches the client twice (a window of microseconds; never none).
            topic @ ("/transmissibility" | "/transmissibility/bode") => {
                if let Ok(g) = self.results.lock() {
                    for r in g.iter() {
                        match r {
                            LiveResult::Point(c, bytes, t) if topic == "/transmissibility" => {
                                c.log_with_meta_to_sink(bytes, at(*t), client.sink_id());
                            }
                            LiveResult::Bode(c, m, t) if topic == "/transmissibility/bode" => {
                                c.log_with_meta_to_sink(m, at(*t), client.sink_id());
                            }
                            _ => {}
                        }
                    }
                }
            }
            _ => {}
        }
    }
}

/// One of mvis's own time-series channels.
struct Series {
    message: &'static Message,
    desc: MessageDesc,
    channel: Arc<RawChannel>,
}

/// The MCAP recorder.
pub struct McapRecorder {
    path: PathBuf,
    tmp: PathBuf,
    context: Arc<foxglove::Context>,
    writer: Option<McapWriterHandle<Latched>>,
    error: Arc<Mutex<Option<String>>>,
    tf: Option<Arc<Channel<FrameTransform>>>,
    scene_channel: Option<Channel<SceneUpdate>>,
    series: Vec<Series>,
    /// Each recorded sensor's `/sensor/<name>`, in `RunMeta::sensors`' order.
    sensors: Vec<Series>,
    transmissibility_channel: Option<Arc<RawChannel>>,
    bode: Option<Arc<Channel<CompressedImage>>>,
    encoder: Encoder,
    /// The live server ([`McapRecorder::serve_live`]), stopped by [`Recorder::finish`].
    #[cfg(feature = "live")]
    live: Option<foxglove::WebSocketServerHandle>,
    /// What a live client that subscribes late is sent again.
    #[cfg(feature = "live")]
    replay: Arc<Replay>,
    /// Whether the transmissibility channels are to be made (on their first points: a run
    /// without a sweep advertises none).
    transmissibility_wanted: bool,
    meta: Option<std::sync::Arc<RunMeta>>,
    scene: Option<ScenePose>,
    /// The last log time written (the transmissibility points follow it, 1 ns apart).
    last_ns: u64,
    /// The last recorded frame's time: `run_status` `simulated_s`.
    last_frame_ns: u64,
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

fn stamp(t_ns: u64) -> Timestamp {
    Timestamp::new(
        (t_ns / 1_000_000_000).min(u64::from(u32::MAX)) as u32,
        (t_ns % 1_000_000_000) as u32,
    )
}

fn at(t_ns: u64) -> PartialMetadata {
    PartialMetadata::with_log_time(t_ns)
}

// The scene is for display: its numbers are rounded to f32 precision (7 digits), which
// compresses them well; the true values are in /tf and the time-series topics.
fn r(x: f64) -> f64 {
    f64::from(x as f32)
}

fn v3(v: &Vector3<f64>) -> FgVector3 {
    FgVector3 {
        x: r(v.x),
        y: r(v.y),
        z: r(v.z),
    }
}

fn p3(v: &Vector3<f64>) -> FgPoint3 {
    FgPoint3 {
        x: r(v.x),
        y: r(v.y),
        z: r(v.z),
    }
}

fn pose(p: &Isometry3<f64>) -> Pose {
    let q = p.rotation;
    Pose {
        position: Some(v3(&p.translation.vector)),
        orientation: Some(Quaternion {
            x: r(q.i),
            y: r(q.j),
            z: r(q.k),
            w: r(q.w),
        }),
    }
}

fn color(c: [f64; 4]) -> Color {
    Color {
        r: r(c[0]),
        g: r(c[1]),
        b: r(c[2]),
        a: r(c[3]),
    }
}

impl McapRecorder {
    /// Creates `path` (written as a temporary sibling until [`Recorder::finish`]).
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let tmp = path.with_extension("mcap.partial");
        let file = crate::create_fresh(&tmp).map_err(|e| io(&tmp, e))?;
        Self::create_on(path, Box::new(BufWriter::new(file)))
    }

    /// A recorder writing to `out`, which stands for `path`'s temporary sibling.
    fn create_on(path: &Path, out: Box<dyn Sink>) -> Result<Self, RecordError> {
        let tmp = path.with_extension("mcap.partial");
        let error = Arc::new(Mutex::new(None));
        let options = McapWriteOptions::new()
            .compression(Some(McapCompression::Zstd))
            .compression_threads(0)
            .profile("");
        let context = foxglove::Context::new();
        let writer = context
            .mcap_writer_with_options(options)
            .create(Latched {
                inner: out,
                error: error.clone(),
            })
            .map_err(|e| io(&tmp, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            context,
            writer: Some(writer),
            error,
            tf: None,
            scene_channel: None,
            series: Vec::new(),
            sensors: Vec::new(),
            transmissibility_channel: None,
            bode: None,
            encoder: Encoder::new(),
            #[cfg(feature = "live")]
            live: None,
            #[cfg(feature = "live")]
            replay: Arc::new(Replay::default()),
            transmissibility_wanted: false,
            meta: None,
            scene: None,
            last_ns: 0,
            last_frame_ns: 0,
            last_scene_t: f64::NEG_INFINITY,
            base_written: false,
            finished: None,
        })
    }

    /// Serves the recording live, as it is written, on a Foxglove WebSocket at `addr` (the
    /// SDK's server, on this recording's context: every message that goes into `run.mcap`
    /// goes to the connected clients too, and the server broadcasts the simulation time).
    /// Returns the port (`addr`'s, or the one chosen for port 0). A client that falls behind
    /// loses messages (the server's backlog), never the file.
    #[cfg(feature = "live")]
    pub fn serve_live(&mut self, addr: std::net::SocketAddr) -> Result<u16, RecordError> {
        let server = foxglove::WebSocketServer::new()
            .name("mvis")
            .context(&self.context)
            .capabilities([foxglove::websocket::Capability::Time])
            .listener(self.replay.clone())
            .bind(addr.ip().to_string(), addr.port())
            .start_blocking()
            .map_err(|e| RecordError::Live {
                addr: addr.to_string(),
                reason: e.to_string(),
            })?;
        let port = server.port();
        self.live = Some(server);
        Ok(port)
    }

    /// `/transmissibility` and `/transmissibility/bode`, made once (when wanted).
    fn transmissibility_channels(&mut self) -> Result<(), RecordError> {
        if self.transmissibility_wanted && self.transmissibility_channel.is_none() {
            self.transmissibility_channel = Some(self.raw(
                "/transmissibility",
                "mvis.TransmissibilityPoint",
                transmissibility_schema()?,
            )?);
            self.bode = Some(Arc::new(self.typed("/transmissibility/bode")));
        }
        Ok(())
    }

    /// The live server's subscriptions, to wait for a client before the run starts.
    #[cfg(feature = "live")]
    pub fn live_clients(&self) -> LiveClients {
        LiveClients(self.replay.clone())
    }

    /// Closes the recording unfinished and removes its temporary file (a run that failed
    /// before it began).
    pub fn discard(mut self) {
        if let Some(w) = self.writer.take() {
            let _ = w.close();
        }
        let _ = std::fs::remove_file(&self.tmp);
    }

    /// The first write error, if any.
    fn check(&self) -> Result<(), RecordError> {
        match self.error.lock() {
            Ok(g) => match g.as_ref() {
                Some(e) => Err(io(&self.tmp, e)),
                None => Ok(()),
            },
            Err(_) => Err(io(&self.tmp, "the writer's error latch is poisoned")),
        }
    }

    fn w(&self) -> Result<&McapWriterHandle<Latched>, RecordError> {
        self.writer
            .as_ref()
            .ok_or_else(|| io(&self.tmp, "already finished"))
    }

    fn metadata(&mut self, name: &str, pairs: Vec<(&str, String)>) -> Result<(), RecordError> {
        let m: BTreeMap<String, String> =
            pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        self.w()?
            .write_metadata(name, m)
            .map_err(|e| io(&self.tmp, e))?;
        self.check()
    }

    fn typed<T: foxglove::Encode>(&self, topic: &str) -> Channel<T> {
        self.context.channel_builder(topic).build::<T>()
    }

    /// A protobuf channel with mvis's own schema.
    fn raw(
        &self,
        topic: &str,
        schema_name: &str,
        schema: Vec<u8>,
    ) -> Result<Arc<RawChannel>, RecordError> {
        self.context
            .channel_builder(topic)
            .message_encoding("protobuf")
            .schema(Schema::new(schema_name, "protobuf", schema))
            .build_raw()
            .map_err(|e| RecordError::Encode(format!("{topic}: {e}")))
    }

    fn series(&self, m: &'static Message, topic: &str) -> Result<Series, RecordError> {
        let (desc, nested) = crate::messages::proto_desc(m);
        let schema = crate::proto::file_descriptor_set(&desc, &nested)?;
        Ok(Series {
            message: m,
            desc,
            channel: self.raw(topic, m.schema, schema)?,
        })
    }

    /// A scene entity in `world`.
    fn entity(meta: &RunMeta, t_ns: u64, id: &str) -> SceneEntity {
        SceneEntity {
            timestamp: Some(stamp(t_ns)),
            frame_id: "world".into(),
            id: id.into(),
            lifetime: None,
            frame_locked: false,
            metadata: vec![KeyValuePair {
                key: "magnification".into(),
                value: format!("{}", meta.options.magnification),
            }],
            ..Default::default()
        }
    }

    fn text(at: Vector3<f64>, s: String, c: [f64; 4], size: f64) -> TextPrimitive {
        TextPrimitive {
            pose: Some(pose(&Isometry3::translation(at.x, at.y, at.z))),
            billboard: true,
            font_size: size,
            scale_invariant: true,
            color: Some(color(c)),
            text: s,
        }
    }

    fn cube(b: &crate::SceneBox, at: &Isometry3<f64>, c: [f64; 4]) -> CubePrimitive {
        CubePrimitive {
            pose: Some(pose(at)),
            size: Some(v3(&b.size_m)),
            color: Some(color(c)),
        }
    }

    /// The six struts as one line list in `world` (two points each, base end first), each
    /// in its colour of `colors` (two per strut), or grey without them (at rest).
    fn strut_lines(points: Vec<FgPoint3>, colors: Vec<Color>) -> LinePrimitive {
        LinePrimitive {
            r#type: line_primitive::Type::LineList as i32,
            pose: Some(pose(&Isometry3::identity())),
            thickness: 0.006,
            scale_invariant: false,
            points,
            color: Some(color([0.6, 0.6, 0.6, 1.0])),
            colors,
            indices: Vec::new(),
        }
    }

    /// `/scene/static`, written once: the base (unless it moves in `/scene`), the legend and the strut
    /// labels (0–5, in the plots' strut colours, a third of the way up each strut at rest).
    fn scene_static(meta: &RunMeta) -> SceneUpdate {
        let (centre, radius) = crate::scene::extent(meta);
        let e = meta.options.magnification;
        let s = meta.tension_scale_n;
        let below = centre - Vector3::new(0.0, 0.0, 1.1 * radius);
        let white = [1.0, 1.0, 1.0, 1.0];
        let mut texts = if !meta.time_series {
            vec![Self::text(
                below,
                if meta.transmissibility {
                    "the isolator at rest: transmissibility results only, no motion is recorded"
                } else {
                    "the isolator at rest: no motion and no transmissibility results are recorded"
                }
                .to_string(),
                white,
                14.0,
            )]
        } else {
            vec![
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
            ]
        };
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
        // A moving base is drawn by the `/scene` frames; without them, at rest here.
        let mut cubes: Vec<CubePrimitive> = if meta.base_moves && meta.time_series {
            Vec::new()
        } else {
            meta.base_boxes
                .iter()
                .map(|b| Self::cube(b, &b.pose, BASE_COLOR))
                .collect()
        };
        // Without time series no `/scene` frame draws the payload and the struts: they are
        // drawn here, at rest (the struts grey: no tension is recorded).
        let mut lines = Vec::new();
        if !meta.time_series {
            cubes.extend(
                meta.payload_boxes
                    .iter()
                    .map(|b| Self::cube(b, &b.pose, PAYLOAD_COLOR)),
            );
            let rest = Isometry3::identity();
            let mut points = Vec::with_capacity(12);
            for (b, p) in crate::scene::strut_ends(meta, &rest, &rest) {
                points.push(p3(&b));
                points.push(p3(&p));
            }
            lines.push(Self::strut_lines(points, Vec::new()));
        }
        SceneUpdate {
            deletions: Vec::new(),
            entities: vec![SceneEntity {
                cubes,
                lines,
                texts,
                ..Self::entity(meta, 0, "static")
            }],
        }
    }

    /// `/scene` at the scene rate: the payload (magnified), the struts, the spin axis (and
    /// the base if it moves).
    fn scene_update(meta: &RunMeta, f: &Frame, shown: &Isometry3<f64>, tn: u64) -> SceneUpdate {
        let base_pose = f.out.base_pose;
        let payload_cubes = meta
            .payload_boxes
            .iter()
            .map(|b| Self::cube(b, &(shown * b.pose), PAYLOAD_COLOR))
            .collect();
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
            points.push(p3(b));
            points.push(p3(p));
            colors.push(c);
            colors.push(c);
        }
        let lines = vec![Self::strut_lines(points, colors)];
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
                arrows.push(ArrowPrimitive {
                    pose: Some(pose(&at)),
                    shaft_length: 0.15,
                    shaft_diameter: 0.008,
                    head_length: 0.04,
                    head_diameter: 0.02,
                    color: Some(color([0.2, 0.7, 0.3, 1.0])),
                });
            }
        }
        let mut entities = vec![
            SceneEntity {
                cubes: payload_cubes,
                arrows,
                ..Self::entity(meta, tn, "payload")
            },
            SceneEntity {
                lines,
                ..Self::entity(meta, tn, "struts")
            },
        ];
        if meta.base_moves {
            entities.push(SceneEntity {
                cubes: meta
                    .base_boxes
                    .iter()
                    .map(|b| Self::cube(b, &(base_pose * b.pose), BASE_COLOR))
                    .collect(),
                ..Self::entity(meta, tn, "base")
            });
        }
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    fn transform(&self, tn: u64, child: &str, p: &Isometry3<f64>) {
        let Some(tf) = &self.tf else { return };
        let (v, q) = (p.translation.vector, p.rotation);
        let m = FrameTransform {
            timestamp: Some(stamp(tn)),
            parent_frame_id: "world".into(),
            child_frame_id: child.into(),
            translation: Some(FgVector3 {
                x: v.x,
                y: v.y,
                z: v.z,
            }),
            rotation: Some(Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            }),
        };
        tf.log_with_meta(&m, at(tn));
        #[cfg(feature = "live")]
        if child == "base"
            && !self.meta.as_ref().is_some_and(|m| m.base_moves)
            && let Ok(mut g) = self.replay.base.lock()
        {
            *g = Some((tf.clone(), m, tn));
        }
    }
}

const BASE_COLOR: [f64; 4] = [0.45, 0.47, 0.5, 1.0];
const PAYLOAD_COLOR: [f64; 4] = [0.85, 0.65, 0.2, 0.85];

impl Recorder for McapRecorder {
    fn begin(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
        let o = meta.options;
        // What describes the time series is `none` in a recording that has none
        // (`mvis transmissibility`): a reader never takes a default for a fact.
        let series = meta.time_series;
        let of_series = |v: f64| {
            if series {
                v.to_string()
            } else {
                "none".to_string()
            }
        };
        self.metadata(
            "mvis",
            vec![
                ("version", meta.mvis_version.clone()),
                ("title", meta.title.clone()),
                ("command", meta.command.name().to_string()),
                ("magnification", of_series(o.magnification)),
                ("record_rate_hz", of_series(o.rate_hz)),
                ("scene_rate_hz", of_series(o.scene_rate_hz)),
                ("scene_lowpass_hz", of_series(o.scene_rate_hz / 5.0)),
                ("settle_s", of_series(meta.settle_s)),
                ("tension_scale_n", of_series(meta.tension_scale_n)),
                (
                    "seed",
                    meta.seed
                        .filter(|_| series)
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
        // Without time series only the static scene and the transmissibility are written:
        // no channel is made for the rest (a live server advertised topics that never came).
        if ch.contains(Channels::POSES) && series {
            self.tf = Some(Arc::new(self.typed("/tf")));
        }
        if ch.contains(Channels::SCENE) {
            let fixed: Arc<Channel<SceneUpdate>> = Arc::new(self.typed("/scene/static"));
            let m = Self::scene_static(meta);
            fixed.log_with_meta(&m, at(0));
            #[cfg(feature = "live")]
            if let Ok(mut g) = self.replay.scene_static.lock() {
                *g = Some((fixed.clone(), m));
            }
            if series {
                self.scene_channel = Some(self.typed("/scene"));
            }
        }
        for m in MESSAGES.iter().filter(|_| series) {
            if ch.contains(m.group) {
                let s = self.series(m, m.topic)?;
                self.series.push(s);
            }
        }
        if ch.contains(SENSOR_MESSAGE.group) && series {
            for s in &meta.sensors {
                let topic = format!("{}/{}", SENSOR_MESSAGE.topic, s.name);
                let s = self.series(&SENSOR_MESSAGE, &topic)?;
                self.sensors.push(s);
            }
        }
        self.transmissibility_wanted = ch.contains(Channels::TRANSMISSIBILITY);
        // Made (and advertised to live clients) now when the results will come, so that a
        // client subscribes before their burst: made at the burst, a fast subscribe could
        // be refused as an unknown channel and the results were lost. The file gets a
        // channel record at its first message only, as before.
        if meta.transmissibility {
            self.transmissibility_channels()?;
        }
        self.scene = Some(ScenePose::new(
            o.magnification,
            meta.payload_com_m,
            o.rate_hz,
            o.scene_rate_hz,
        ));
        self.meta = Some(std::sync::Arc::new(meta.clone()));
        self.check()
    }

    fn record(&mut self, f: &Frame) -> Result<(), RecordError> {
        let Some(meta) = self.meta.clone() else {
            return Ok(());
        };
        let t = f.out.t_s;
        let tn = ns(t);
        self.last_ns = tn;
        self.last_frame_ns = tn;
        // The scene pose is updated on every frame (its filter runs at the record rate).
        let shown = match self.scene.as_mut() {
            Some(s) => s.shown(&f.out),
            None => f.out.payload_pose,
        };
        if self.tf.is_some() {
            if meta.base_moves || !self.base_written {
                self.transform(tn, "base", &f.out.base_pose);
                self.base_written = true;
            }
            self.transform(tn, "payload", &f.out.payload_pose);
        }
        // The shown (magnified) pose, at the scene rate.
        if t - self.last_scene_t >= 1.0 / meta.options.scene_rate_hz - 1e-12 {
            self.last_scene_t = t;
            self.transform(tn, "payload_magnified", &shown);
            if let Some(c) = &self.scene_channel {
                c.log_with_meta(&Self::scene_update(&meta, f, &shown, tn), at(tn));
            }
        }
        let ctx = Context {
            payload_com_m: meta.payload_com_m,
            sensor: None,
        };
        for s in &self.series {
            crate::messages::encode(s.message, &s.desc, f, &ctx, &mut self.encoder)?;
            s.channel.log_with_meta(self.encoder.bytes(), at(tn));
        }
        for (s, sensor) in self.sensors.iter().zip(&meta.sensors) {
            let ctx = Context {
                sensor: Some((sensor.body, sensor.point_m)),
                ..ctx
            };
            crate::messages::encode(s.message, &s.desc, f, &ctx, &mut self.encoder)?;
            s.channel.log_with_meta(self.encoder.bytes(), at(tn));
        }
        // The clock after the frame's messages: a panel never sees a time ahead of its data.
        #[cfg(feature = "live")]
        if let Some(server) = &self.live {
            server.broadcast_time(tn);
        }
        self.check()
    }

    fn transmissibility(&mut self, tr: &TransmissibilityRecord) -> Result<(), RecordError> {
        self.transmissibility_channels()?;
        let Some(channel) = self.transmissibility_channel.clone() else {
            return Ok(());
        };
        // One message per (method, amplitude, frequency) with every pair; after the run,
        // 1 ns apart.
        type Pair<'a> = (&'a str, &'a str, f64, f64, f64, Option<bool>, bool);
        let mut groups: BTreeMap<(String, u64, u64), Vec<Pair>> = BTreeMap::new();
        for c in &tr.curves {
            for k in 0..c.frequency_hz.len() {
                groups
                    .entry((
                        c.method.clone(),
                        c.excitation_amplitude.to_bits(),
                        c.frequency_hz[k].to_bits(),
                    ))
                    .or_default()
                    .push((
                        &c.input,
                        &c.output,
                        c.magnitude[k],
                        c.phase_deg[k],
                        c.thd[k],
                        c.stable.get(k).copied().flatten(),
                        c.settled.get(k).copied().unwrap_or(true),
                    ));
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
        let (point, pair) = transmissibility_desc();
        let pf = |name: &str| point.field(name);
        let qf = |name: &str| pair.field(name);
        let mut t = self.last_ns;
        let enc = &mut self.encoder;
        for ((method, amp, f), pairs) in sorted {
            t += 1;
            enc.clear();
            enc.string(pf("kind")?, &tr.kind)?;
            enc.string(pf("method")?, &method)?;
            enc.number(pf("frequency_hz")?, f64::from_bits(f))?;
            enc.number(pf("excitation_amplitude")?, f64::from_bits(amp))?;
            enc.string(pf("excitation")?, &tr.excitation)?;
            for (input, output, m, phase, thd, stable, settled) in pairs {
                enc.message(pf("pairs")?, |e| {
                    e.string(qf("input")?, input)?;
                    e.string(qf("output")?, output)?;
                    e.number(qf("magnitude")?, m)?;
                    e.number(qf("magnitude_db")?, crate::magnitude_db(m))?;
                    e.number(qf("phase_deg")?, phase)?;
                    e.number(qf("thd")?, thd)?;
                    // As transmissibility.csv's `stable` column: absent (empty) when the
                    // method does not tell.
                    if let Some(s) = stable {
                        e.string(qf("stable")?, if s { "true" } else { "false" })?;
                    }
                    e.string(qf("settled")?, if settled { "true" } else { "false" })
                })?;
            }
            // Logged and kept under one lock, message by message, so that a client
            // subscribing meanwhile is sent each either live or again, not neither.
            #[cfg(feature = "live")]
            let mut kept = self
                .live
                .as_ref()
                .and_then(|_| self.replay.results.lock().ok());
            channel.log_with_meta(enc.bytes(), at(t));
            #[cfg(feature = "live")]
            if let Some(k) = kept.as_mut() {
                k.push(LiveResult::Point(channel.clone(), enc.bytes().to_vec(), t));
            }
        }
        if let (Some(png), Some(bode)) = (&tr.bode_png, &self.bode) {
            t += 1;
            let image = CompressedImage {
                timestamp: Some(stamp(t)),
                frame_id: "bode".into(),
                data: foxglove::bytes::Bytes::copy_from_slice(png),
                format: "png".into(),
            };
            #[cfg(feature = "live")]
            let mut kept = self
                .live
                .as_ref()
                .and_then(|_| self.replay.results.lock().ok());
            bode.log_with_meta(&image, at(t));
            #[cfg(feature = "live")]
            if let Some(k) = kept.as_mut() {
                k.push(LiveResult::Bode(bode.clone(), Box::new(image), t));
            }
        }
        self.last_ns = t;
        self.check()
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
        // Seconds from the integer ns, with no float noise (1.2, not 1.2000000000000002).
        let (sec, nsec) = (
            self.last_frame_ns / 1_000_000_000,
            self.last_frame_ns % 1_000_000_000,
        );
        let series = self.meta.as_ref().is_none_or(|m| m.time_series);
        let simulated = if !series {
            "none".to_string()
        } else if nsec == 0 {
            sec.to_string()
        } else {
            format!("{sec}.{nsec:09}").trim_end_matches('0').to_string()
        };
        let (capped, max_rot) = match &self.scene {
            _ if !series => ("none".to_string(), "none".to_string()),
            Some(s) => (s.capped.to_string(), s.max_shown_rotation_rad.to_string()),
            None => ("0".to_string(), "0".to_string()),
        };
        self.metadata(
            "run_status",
            vec![
                ("complete", complete.into()),
                ("reason", reason),
                ("simulated_s", simulated),
                ("max_shown_rotation_rad", max_rot),
                ("capped_scene_frames", capped),
            ],
        )?;
        let tmp = self.tmp.clone();
        let w = self
            .writer
            .take()
            .ok_or_else(|| io(&tmp, "already finished"))?;
        let closed = w.close();
        // Stopped without waiting for the clients: one that stopped reading (a laptop
        // asleep) would hold the run, deaf to signals, until it went away. Dropping the
        // shutdown handle aborts their tasks.
        #[cfg(feature = "live")]
        if let Some(server) = self.live.take() {
            // What is queued for connected clients (the last frames, the transmissibility
            // burst) is lost when the server stops: it stays up a second for them first,
            // no longer (a client that stopped reading does not hold the run).
            if server.client_count() > 0 {
                std::thread::sleep(std::time::Duration::from_secs(1));
            }
            drop(server.stop());
        }
        // The first I/O error is the cause (a full disk); the writer's own error after it
        // only says that a write failed.
        self.check()?;
        let mut file = closed.map_err(|e| io(&tmp, e))?;
        let flushed = file.flush();
        file.keep(flushed).map_err(|e| io(&tmp, e))?;
        self.check()?;
        drop(file);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| io(&self.path, e))?;
        self.finished = Some(self.path.clone());
        Ok(vec![self.path.clone()])
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// Accepts `room` bytes, then fails every write like a full disk.
    struct FullAfter {
        room: usize,
        at: u64,
    }

    impl Write for FullAfter {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.room < buf.len() {
                return Err(std::io::Error::other("no space left on device"));
            }
            self.room -= buf.len();
            self.at += buf.len() as u64;
            Ok(buf.len())
        }

        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Seek for FullAfter {
        fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
            match pos {
                SeekFrom::Start(n) => self.at = n,
                SeekFrom::Current(d) => self.at = self.at.saturating_add_signed(d),
                SeekFrom::End(_) => {}
            }
            Ok(self.at)
        }
    }

    fn frame(k: usize) -> Frame {
        let mut out = crate::StepOutput {
            t_s: k as f64 * 1e-3,
            ..Default::default()
        };
        // Incompressible values, so that the chunks fill.
        for (i, s) in out.struts.iter_mut().enumerate() {
            s.tension_n = ((k * 7919 + i * 104_729) % 1_000_003) as f64 * 1.234_567e-3;
            s.rate_m_s = ((k * 6007 + i * 15_485_863) % 999_983) as f64 * 7.654_321e-9;
        }
        Frame {
            out,
            disturbance: Default::default(),
        }
    }

    /// Pins the SDK's silent failure: a write error inside the Foxglove SDK is only logged
    /// (`tracing::warn!`), so a full disk would have left a truncated `run.mcap` and exit 0.
    /// The latch turns it into the recording's error.
    #[test]
    fn a_full_disk_fails_the_recording_instead_of_being_logged_and_dropped() {
        let dir = std::env::temp_dir().join(format!("mvis-full-{}", std::process::id()));
        let path = dir.join("run.mcap");
        let mut r = McapRecorder::create_on(
            &path,
            Box::new(FullAfter {
                room: 200_000,
                at: 0,
            }),
        )
        .unwrap();
        let meta = RunMeta::default();
        r.begin(&meta).unwrap();
        let failed = (0..200_000).find_map(|k| r.record(&frame(k)).err());
        let e = failed.expect("the write error reaches the recorder");
        assert!(e.to_string().contains("no space left"), "{e}");
        assert!(r.finish(&RunStatus::Complete).is_err());
        assert!(!path.exists(), "nothing renamed into place");
    }

    /// Harmonic balance's stability verdict reaches `/transmissibility` (an unstable
    /// periodic solution showed in the replay like any other point): `stable` is `true` or
    /// `false` on its pairs and absent for a method that does not tell. So does whether a
    /// point settled (a stepped sine that did not settle showed as any other point, though
    /// transmissibility.csv says `settled = false`). Decoded with prost-reflect under the
    /// recorded schema.
    #[test]
    fn the_transmissibility_points_carry_the_stability_verdict() {
        use prost_reflect::{DescriptorPool, DynamicMessage, Value};
        let dir = std::env::temp_dir().join(format!("mvis-stable-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.mcap");
        let mut r = McapRecorder::create(&path).unwrap();
        r.begin(&RunMeta::default()).unwrap();
        r.record(&frame(1)).unwrap();
        let curve = |method: &str, stable: Vec<Option<bool>>| crate::Curve {
            method: method.into(),
            excitation_amplitude: 1.0,
            input: "fx".into(),
            output: "fx".into(),
            frequency_hz: vec![10.0, 20.0],
            magnitude: vec![2.0, 0.5],
            phase_deg: vec![-10.0, -170.0],
            thd: vec![0.0, 0.0],
            stable,
            settled: if method == "time_domain" {
                vec![true, false]
            } else {
                Vec::new()
            },
        };
        r.transmissibility(&TransmissibilityRecord {
            kind: "force".into(),
            excitation: "force".into(),
            curves: vec![
                curve("linear", vec![None, None]),
                curve("time_domain", vec![None, None]),
                curve("harmonic_balance", vec![Some(true), Some(false)]),
            ],
            bode_png: None,
        })
        .unwrap();
        r.finish(&RunStatus::Complete).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let pool = DescriptorPool::decode(transmissibility_schema().unwrap().as_slice()).unwrap();
        let desc = pool
            .get_message_by_name("mvis.TransmissibilityPoint")
            .unwrap();
        let mut seen = Vec::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic != "/transmissibility" {
                continue;
            }
            let point = DynamicMessage::decode(desc.clone(), m.data.as_ref()).unwrap();
            let method = point
                .get_field_by_name("method")
                .unwrap()
                .as_str()
                .unwrap()
                .to_string();
            let f = point
                .get_field_by_name("frequency_hz")
                .unwrap()
                .as_f64()
                .unwrap();
            let pairs = point.get_field_by_name("pairs").unwrap();
            let Value::List(pairs) = pairs.as_ref() else {
                panic!()
            };
            let pair = pairs[0].as_message().unwrap();
            let stable = pair.has_field_by_name("stable").then(|| {
                pair.get_field_by_name("stable")
                    .unwrap()
                    .as_str()
                    .unwrap()
                    .to_string()
            });
            let settled = pair
                .get_field_by_name("settled")
                .unwrap()
                .as_str()
                .unwrap()
                .to_string();
            seen.push((method, f, stable, settled));
        }
        std::fs::remove_dir_all(&dir).unwrap();
        let s = |x: &str| Some(x.to_string());
        assert_eq!(
            seen,
            [
                ("linear".to_string(), 10.0, None, "true".to_string()),
                ("linear".to_string(), 20.0, None, "true".to_string()),
                ("time_domain".to_string(), 10.0, None, "true".to_string()),
                ("time_domain".to_string(), 20.0, None, "false".to_string()),
                (
                    "harmonic_balance".to_string(),
                    10.0,
                    s("true"),
                    "true".to_string()
                ),
                (
                    "harmonic_balance".to_string(),
                    20.0,
                    s("false"),
                    "true".to_string()
                ),
            ]
        );
    }
}
