//! One description per recorded time-series message: its topic, schema name, frame, channel
//! group and fields (name with unit, type, documentation, the function that reads it from a
//! frame, its stored precision, and how the Rerun plots show it). The MCAP sink derives both
//! its protobuf schema ([`proto_desc`], [`proto_schema`]) and its writer ([`encode`]) from it,
//! and the Rerun sink its plot entities and values, so a schema and the values written under
//! it cannot drift, and both sinks honour `[recording] channels` alike.
//!
//! Protobuf layout of every message: `timestamp` = 1 (`google.protobuf.Timestamp`, the
//! simulation time, equal to the MCAP log time), `frame_id` = 2, then the fields in the order
//! below from 3 up (a number is a `float` or `double`, a vector an `mvis.Vector3f` or
//! `mvis.Vector3`, per-strut values a packed `repeated`). New fields go at the end, so that
//! the numbers of the old ones stay.

use nalgebra::Vector3;

use crate::proto::{self, Encoder, FieldDesc, Kind, MessageDesc};

use crate::scene::ScenePose;
use crate::{Channels, Frame, RecordError};

/// A field's type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// A number.
    Number,
    /// A vector `{x, y, z}` in the message's frame.
    Vec3,
    /// Six numbers, one per strut (index 0–5).
    PerStrut,
}

/// A field's value in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FieldValue {
    /// A number.
    Number(f64),
    /// A vector.
    Vec3(Vector3<f64>),
    /// One number per strut.
    PerStrut([f64; 6]),
}

impl FieldValue {
    /// The components in order (x y z, or struts 0–5).
    pub fn components(&self) -> Vec<f64> {
        match self {
            Self::Number(v) => vec![*v],
            Self::Vec3(v) => vec![v.x, v.y, v.z],
            Self::PerStrut(a) => a.to_vec(),
        }
    }
}

/// How a field's numbers are stored in `run.mcap`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// `float` (7 significant digits of the value itself): only for a quantity that cannot
    /// hold a steady value for the vibration to ride on: the damper's own rate, pressure and
    /// flow (a damper carries no static load), and the velocities, accelerations and net
    /// forces of free-floating bodies (a steady net force would be a steady acceleration). It
    /// halves what the recording stores of the field.
    F32,
    /// `double`: everything that can sit on a steady value: lengths (µm motion on 0.26 m),
    /// a strut's elongation and tension and the base moment under a gimbal slew's steady
    /// gyroscopic torque (5.5 N with 420 Hz lines of 3e-6 N: `float` steps of 5e-7 N would
    /// make them a staircase), tilts, angular rates, the rotor's momentum, speed and gimbal
    /// angle.
    F64,
}

/// How the Rerun plots show a field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plot {
    /// The plot's title, with its (display) unit.
    pub title: &'static str,
    /// Display value = field value × scale (µm from m, kPa from Pa, …).
    pub scale: f64,
    /// The plot's entity name in run.rrd, with the unit of the values it holds (the display
    /// unit: `elongation_um` for `elongation_m` × 1e6), so that a reader of the file is not
    /// told metres for micrometres.
    pub entity: &'static str,
}

/// What a reader needs besides the frame.
#[derive(Clone, Copy, Debug)]
pub struct Context {
    /// Payload COM (payload frame) \[m\].
    pub payload_com_m: Vector3<f64>,
    /// The sensor [`SENSOR_MESSAGE`] is read for: its body and point (in that body's frame)
    /// \[m\]. `None` outside sensor messages.
    pub sensor: Option<(mvis_hexapod::SensorBody, Vector3<f64>)>,
}

impl Context {
    /// The reading of the context's sensor at a frame (zero without one).
    pub fn sensor_reading(&self, f: &Frame) -> mvis_hexapod::SensorReading {
        match self.sensor {
            Some((body, point_m)) => mvis_hexapod::Sensor {
                name: String::new(),
                body,
                point_m,
            }
            .read(&f.out, &self.payload_com_m),
            None => mvis_hexapod::SensorReading::default(),
        }
    }
}

/// One sensor point's reading (`/sensor/<name>`: the topic is this message's followed by
/// the sensor's name), world axes (the base's at rest), DESIGN.md §11.
pub const SENSOR_MESSAGE: Message = Message {
    topic: "/sensor",
    schema: "mvis.SensorReading",
    doc: "What a sensor point reads: its linear acceleration a = a_O + α × r + ω × (ω × r), its body's angular rate, and its body's angular displacement from rest (jitter), world axes (the base's at rest).",
    group: Channels::SENSORS,
    frame_id: "world",
    plot_prefix: "plots/sensor",
    fields: &[
        Field {
            name: "acceleration_m_s2",
            kind: FieldKind::Vec3,
            precision: Precision::F32,
            doc: "linear acceleration of the point [m/s²]",
            plot: Some(Plot {
                title: "sensor acceleration [mm/s²]",
                scale: 1e3,
                entity: "acceleration_mm_s2",
            }),
            get: |f, c| FieldValue::Vec3(c.sensor_reading(f).acceleration_m_s2),
        },
        Field {
            name: "angular_rate_rad_s",
            kind: FieldKind::Vec3,
            precision: Precision::F64,
            doc: "angular rate of its body [rad/s]",
            plot: Some(Plot {
                title: "sensor angular rate [µrad/s]",
                scale: 1e6,
                entity: "angular_rate_urad_s",
            }),
            get: |f, c| FieldValue::Vec3(c.sensor_reading(f).angular_rate_rad_s),
        },
        Field {
            name: "jitter_urad",
            kind: FieldKind::Vec3,
            precision: Precision::F64,
            doc: "angular displacement of its body from rest, a rotation vector [µrad]",
            plot: Some(Plot {
                title: "sensor jitter [µrad]",
                scale: 1.0,
                entity: "jitter_urad",
            }),
            get: |f, c| FieldValue::Vec3(c.sensor_reading(f).jitter_rad * 1e6),
        },
    ],
};

/// One field.
#[derive(Clone, Copy, Debug)]
pub struct Field {
    /// The name, with its unit suffix.
    pub name: &'static str,
    /// Type.
    pub kind: FieldKind,
    /// Its precision in `run.mcap` (the Rerun plots and the analyses use the full `f64`).
    pub precision: Precision,
    /// Meaning and unit.
    pub doc: &'static str,
    /// Its Rerun plot, if any.
    pub plot: Option<Plot>,
    /// Reads it from a frame.
    pub get: fn(&Frame, &Context) -> FieldValue,
}

/// One recorded time-series message.
#[derive(Clone, Copy, Debug)]
pub struct Message {
    /// MCAP topic.
    pub topic: &'static str,
    /// Schema name.
    pub schema: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// The channel group that records it.
    pub group: Channels,
    /// The frame its vectors are in.
    pub frame_id: &'static str,
    /// The Rerun entity prefix of its plots.
    pub plot_prefix: &'static str,
    /// Fields.
    pub fields: &'static [Field],
}

fn per_strut(f: &Frame, g: fn(&crate::StrutOutput) -> f64) -> FieldValue {
    FieldValue::PerStrut(std::array::from_fn(|i| g(&f.out.struts[i])))
}

/// The time-series messages.
pub const MESSAGES: [Message; 5] = [
    Message {
        topic: "/struts",
        schema: "mvis.StrutStates",
        doc: "The six struts at one instant (index 0–5, as in the scenario).",
        group: Channels::STRUTS,
        frame_id: "",
        plot_prefix: "plots/struts",
        fields: &[
            Field {
                name: "length_m",
                kind: FieldKind::PerStrut,
                precision: Precision::F64,
                doc: "strut length L [m]",
                plot: None,
                get: |f, _| per_strut(f, |s| s.length_m),
            },
            Field {
                name: "elongation_m",
                kind: FieldKind::PerStrut,
                precision: Precision::F64,
                doc: "elongation δ = L − L0 [m]",
                plot: Some(Plot {
                    title: "strut elongation [µm]",
                    scale: 1e6,
                    entity: "elongation_um",
                }),
                get: |f, _| per_strut(f, |s| s.elongation_m),
            },
            Field {
                name: "rate_m_s",
                kind: FieldKind::PerStrut,
                precision: Precision::F32,
                doc: "elongation rate dδ/dt [m/s]",
                plot: Some(Plot {
                    title: "strut rate [mm/s]",
                    scale: 1e3,
                    entity: "rate_mm_s",
                }),
                get: |f, _| per_strut(f, |s| s.rate_m_s),
            },
            Field {
                name: "tension_n",
                kind: FieldKind::PerStrut,
                precision: Precision::F64,
                doc: "tension f, positive pulling the anchors together [N]",
                plot: Some(Plot {
                    title: "strut tension [N]",
                    scale: 1.0,
                    entity: "tension_n",
                }),
                get: |f, _| per_strut(f, |s| s.tension_n),
            },
            Field {
                name: "pressure_difference_pa",
                kind: FieldKind::PerStrut,
                precision: Precision::F32,
                doc: "fluid damper ΔP = P1 − P2 [Pa] (0 for non-fluid laws)",
                plot: Some(Plot {
                    title: "strut ΔP [kPa]",
                    scale: 1e-3,
                    entity: "pressure_difference_kpa",
                }),
                get: |f, _| per_strut(f, |s| s.pressure_difference_pa),
            },
            Field {
                name: "flow_m3_s",
                kind: FieldKind::PerStrut,
                precision: Precision::F32,
                doc: "orifice flow Q [m³/s] (0 for non-fluid laws)",
                plot: Some(Plot {
                    title: "strut orifice flow [mm³/s]",
                    scale: 1e9,
                    entity: "flow_mm3_s",
                }),
                get: |f, _| per_strut(f, |s| s.flow_m3_s),
            },
        ],
    },
    Message {
        topic: "/payload/motion",
        schema: "mvis.PayloadMotion",
        doc: "The payload's true motion relative to its base: its COM's displacement and its rotation (a rotation vector), base axes.",
        group: Channels::TWIST,
        frame_id: "base",
        plot_prefix: "plots/payload",
        fields: &[
            Field {
                name: "displacement_m",
                kind: FieldKind::Vec3,
                precision: Precision::F64,
                doc: "COM displacement relative to the base [m]",
                plot: Some(Plot {
                    title: "payload COM displacement [µm]",
                    scale: 1e6,
                    entity: "displacement_um",
                }),
                get: |f, c| {
                    FieldValue::Vec3(ScenePose::relative_motion(&f.out, &c.payload_com_m).0)
                },
            },
            Field {
                name: "rotation_rad",
                kind: FieldKind::Vec3,
                precision: Precision::F64,
                doc: "rotation relative to the base, as a rotation vector [rad]",
                plot: Some(Plot {
                    title: "payload rotation [µrad]",
                    scale: 1e6,
                    entity: "rotation_urad",
                }),
                get: |f, c| {
                    FieldValue::Vec3(ScenePose::relative_motion(&f.out, &c.payload_com_m).1)
                },
            },
        ],
    },
    Message {
        topic: "/payload/twist",
        schema: "mvis.PayloadTwist",
        doc: "Payload COM velocity, angular velocity and COM acceleration, world axes.",
        group: Channels::TWIST,
        frame_id: "world",
        plot_prefix: "plots/payload",
        fields: &[
            Field {
                name: "velocity_m_s",
                kind: FieldKind::Vec3,
                precision: Precision::F32,
                doc: "COM velocity [m/s]",
                plot: None,
                get: |f, _| FieldValue::Vec3(f.out.payload_velocity_m_s),
            },
            Field {
                name: "angular_velocity_rad_s",
                kind: FieldKind::Vec3,
                precision: Precision::F64,
                doc: "angular velocity [rad/s]",
                plot: Some(Plot {
                    title: "payload angular velocity [mrad/s]",
                    scale: 1e3,
                    entity: "angular_velocity_mrad_s",
                }),
                get: |f, _| FieldValue::Vec3(f.out.payload_angular_velocity_rad_s),
            },
            Field {
                name: "acceleration_m_s2",
                kind: FieldKind::Vec3,
                precision: Precision::F32,
                doc: "COM acceleration [m/s²]",
                plot: Some(Plot {
                    title: "payload COM acceleration [m/s²]",
                    scale: 1.0,
                    entity: "acceleration_m_s2",
                }),
                get: |f, _| FieldValue::Vec3(f.out.payload_acceleration_m_s2),
            },
        ],
    },
    Message {
        topic: "/disturbance",
        schema: "mvis.Disturbance",
        doc: "The disturbance on the payload, payload axes, at the rotor centre (or the sine wrench's point).",
        group: Channels::DISTURBANCE,
        frame_id: "payload",
        plot_prefix: "plots/disturbance",
        fields: &[
            Field {
                name: "force_n",
                kind: FieldKind::Vec3,
                precision: Precision::F32,
                doc: "force [N]",
                plot: Some(Plot {
                    title: "disturbance force [N]",
                    scale: 1.0,
                    entity: "force_n",
                }),
                get: |f, _| FieldValue::Vec3(f.disturbance.force_n),
            },
            Field {
                name: "torque_n_m",
                kind: FieldKind::Vec3,
                precision: Precision::F64,
                doc: "torque about the rotor centre [N·m]",
                plot: Some(Plot {
                    title: "disturbance torque [N·m]",
                    scale: 1.0,
                    entity: "torque_n_m",
                }),
                get: |f, _| FieldValue::Vec3(f.disturbance.torque_n_m),
            },
            Field {
                name: "momentum_n_m_s",
                kind: FieldKind::Vec3,
                precision: Precision::F64,
                doc: "rotor angular momentum [N·m·s]",
                plot: None,
                get: |f, _| FieldValue::Vec3(f.disturbance.momentum_n_m_s),
            },
            Field {
                name: "spin_rate_rpm",
                kind: FieldKind::Number,
                precision: Precision::F64,
                doc: "rotor speed [rpm]",
                plot: Some(Plot {
                    title: "rotor speed [rpm]",
                    scale: 1.0,
                    entity: "spin_rate_rpm",
                }),
                get: |f, _| {
                    FieldValue::Number(f.disturbance.spin_rate_rad_s * 60.0 / std::f64::consts::TAU)
                },
            },
            Field {
                name: "gimbal_angle_deg",
                kind: FieldKind::Number,
                precision: Precision::F64,
                doc: "gimbal angle [deg]",
                plot: Some(Plot {
                    title: "gimbal angle [deg]",
                    scale: 1.0,
                    entity: "gimbal_angle_deg",
                }),
                get: |f, _| FieldValue::Number(f.disturbance.gimbal_angle_rad.to_degrees()),
            },
        ],
    },
    Message {
        topic: "/base/wrench",
        schema: "mvis.BaseWrench",
        doc: "The wrench the struts exert on the base, about the base origin, base axes.",
        group: Channels::BASE_WRENCH,
        frame_id: "base",
        plot_prefix: "plots/base_wrench",
        fields: &[
            Field {
                name: "force_n",
                kind: FieldKind::Vec3,
                precision: Precision::F32,
                doc: "force [N]",
                plot: Some(Plot {
                    title: "base reaction force [N]",
                    scale: 1.0,
                    entity: "force_n",
                }),
                get: |f, _| FieldValue::Vec3(f.out.base_reaction_force_n),
            },
            Field {
                name: "torque_n_m",
                kind: FieldKind::Vec3,
                precision: Precision::F64,
                doc: "moment about the base origin [N·m]",
                plot: Some(Plot {
                    title: "base reaction moment [N·m]",
                    scale: 1.0,
                    entity: "torque_n_m",
                }),
                get: |f, _| FieldValue::Vec3(f.out.base_reaction_torque_n_m),
            },
        ],
    },
];

/// A message's protobuf description (`mvis.<schema name>`) and the messages it nests.
pub fn proto_desc(m: &Message) -> (MessageDesc, Vec<MessageDesc>) {
    let name = m.schema.strip_prefix("mvis.").unwrap_or(m.schema);
    let mut fields = vec![
        FieldDesc::one("timestamp", 1, Kind::Timestamp),
        FieldDesc::one("frame_id", 2, Kind::String),
    ];
    let (mut f32s, mut f64s) = (false, false);
    for (k, f) in m.fields.iter().enumerate() {
        let number = 3 + k as u32;
        let (scalar, vector) = match f.precision {
            Precision::F32 => (Kind::Float, "Vector3f"),
            Precision::F64 => (Kind::Double, "Vector3"),
        };
        fields.push(match f.kind {
            FieldKind::Number => FieldDesc::one(f.name, number, scalar),
            FieldKind::PerStrut => FieldDesc::many(f.name, number, scalar),
            FieldKind::Vec3 => {
                f32s |= f.precision == Precision::F32;
                f64s |= f.precision == Precision::F64;
                FieldDesc::one(f.name, number, Kind::Message(vector))
            }
        });
    }
    let mut nested = Vec::new();
    if f32s {
        nested.push(proto::vector3f());
    }
    if f64s {
        nested.push(proto::vector3());
    }
    (MessageDesc { name, fields }, nested)
}

/// A message's schema: the serialized `FileDescriptorSet` of [`proto_desc`].
pub fn proto_schema(m: &Message) -> Result<Vec<u8>, RecordError> {
    let (desc, nested) = proto_desc(m);
    proto::file_descriptor_set(&desc, &nested)
}

/// Encodes one message by its description `desc` (from [`proto_desc`]); a non-finite value
/// is an error (the run has diverged), never a 0.
pub fn encode(
    m: &Message,
    desc: &MessageDesc,
    frame: &Frame,
    ctx: &Context,
    enc: &mut Encoder,
) -> Result<(), RecordError> {
    let t = frame.out.t_s;
    enc.clear();
    enc.timestamp(&desc.fields[0], (t * 1e9).round().max(0.0) as u64)?;
    enc.string(&desc.fields[1], m.frame_id)?;
    for (f, d) in m.fields.iter().zip(&desc.fields[2..]) {
        let v = (f.get)(frame, ctx);
        let comps = v.components();
        if comps.iter().any(|x| !x.is_finite()) {
            return Err(RecordError::NonFinite {
                topic: m.topic,
                field: f.name,
                t_s: t,
            });
        }
        match v {
            FieldValue::Number(x) => enc.number(d, x)?,
            FieldValue::Vec3(v) => enc.vector(d, [v.x, v.y, v.z])?,
            FieldValue::PerStrut(a) => enc.numbers(d, &a)?,
        }
    }
    Ok(())
}

/// The names of a field's plot series: `x y z`, `s0`…`s5`, or the field's name.
pub fn series_names(f: &Field) -> Vec<String> {
    match f.kind {
        FieldKind::Number => vec![f.name.to_string()],
        FieldKind::Vec3 => ["x", "y", "z"].iter().map(|s| s.to_string()).collect(),
        FieldKind::PerStrut => (0..6).map(|i| format!("s{i}")).collect(),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// Every message decodes (prost-reflect, independent of the encoder) with exactly the
    /// fields its schema names, at the precision the table gives.
    #[test]
    fn writer_and_schema_agree() {
        let frame = Frame {
            out: crate::StepOutput {
                t_s: 1.25,
                payload_velocity_m_s: Vector3::new(1.0, 2.0, 0.1),
                payload_angular_velocity_rad_s: Vector3::new(1e-3, -2e-3, 0.5),
                struts: std::array::from_fn(|i| crate::StrutOutput {
                    length_m: 0.2 + 1e-9 * i as f64,
                    ..Default::default()
                }),
                ..Default::default()
            },
            disturbance: Default::default(),
        };
        let ctx = Context {
            payload_com_m: Vector3::zeros(),
            sensor: Some((
                mvis_hexapod::SensorBody::Payload,
                Vector3::new(0.1, 0.0, 0.0),
            )),
        };
        let mut enc = Encoder::new();
        for m in MESSAGES.iter().chain([&SENSOR_MESSAGE]) {
            let pool =
                prost_reflect::DescriptorPool::decode(proto_schema(m).unwrap().as_slice()).unwrap();
            let md = pool.get_message_by_name(m.schema).unwrap();
            let (desc, _) = proto_desc(m);
            encode(m, &desc, &frame, &ctx, &mut enc).unwrap();
            let v = prost_reflect::DynamicMessage::decode(md.clone(), enc.bytes()).unwrap();
            let want: Vec<String> = std::iter::once("timestamp")
                .chain(["frame_id"])
                .chain(m.fields.iter().map(|f| f.name))
                .map(String::from)
                .collect();
            let got: Vec<String> = md.fields().map(|f| f.name().to_string()).collect();
            assert_eq!(want, got, "{}", m.topic);
            assert_eq!(v.unknown_fields().count(), 0, "{}", m.topic);
            // Every value reads back, at its precision.
            let num = |x: &prost_reflect::Value| x.as_f64().or(x.as_f32().map(f64::from)).unwrap();
            for f in m.fields {
                let want: Vec<f64> = (f.get)(&frame, &ctx)
                    .components()
                    .into_iter()
                    .map(|x| match f.precision {
                        Precision::F32 => f64::from(x as f32),
                        Precision::F64 => x,
                    })
                    .collect();
                let d = v.get_field_by_name(f.name).unwrap();
                let got: Vec<f64> = match f.kind {
                    FieldKind::Number => vec![num(&d)],
                    FieldKind::PerStrut => d.as_list().unwrap().iter().map(num).collect(),
                    FieldKind::Vec3 => {
                        let xyz = d.as_message().unwrap();
                        ["x", "y", "z"]
                            .iter()
                            .map(|c| num(&xyz.get_field_by_name(c).unwrap()))
                            .collect()
                    }
                };
                assert_eq!(got, want, "{}.{}", m.topic, f.name);
            }
            let ts = v.get_field_by_name("timestamp").unwrap();
            let ts = ts.as_message().unwrap();
            assert_eq!(ts.get_field_by_name("seconds").unwrap().as_i64(), Some(1));
            assert_eq!(
                ts.get_field_by_name("nanos").unwrap().as_i32(),
                Some(250_000_000)
            );
            if m.topic == "/payload/twist" {
                let vel = v.get_field_by_name("velocity_m_s").unwrap();
                let z = vel.as_message().unwrap().get_field_by_name("z").unwrap();
                assert_eq!(z.as_f32(), Some(0.1_f32), "a float");
            }
            if m.topic == "/struts" {
                let l = v.get_field_by_name("length_m").unwrap();
                let l: Vec<f64> = l
                    .as_list()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                assert_eq!(l[5], 0.2 + 5e-9, "a double keeps nm on a 0.2 m length");
            }
        }
        let mut bad = frame;
        bad.out.struts[3].tension_n = f64::NAN;
        let (desc, _) = proto_desc(&MESSAGES[0]);
        let e = encode(&MESSAGES[0], &desc, &bad, &ctx, &mut enc).unwrap_err();
        assert!(e.to_string().contains("tension_n"), "{e}");
    }

    /// Pins a review finding: run.rrd's plots were named by the message fields' SI units
    /// (`plots/struts/elongation_m`) but hold the display values (µm), so a script reading
    /// the file took micrometres for metres. Each plot's entity names the unit of its values:
    /// the field's unit over the scale, and the title's unit.
    #[test]
    fn rrd_plot_entities_name_the_unit_of_the_values_they_hold() {
        // [SI factor] of each unit suffix, and its spelling in titles.
        let units: [(&str, f64, &str); 19] = [
            ("m", 1.0, "m"),
            ("um", 1e-6, "µm"),
            ("m_s", 1.0, "m/s"),
            ("mm_s", 1e-3, "mm/s"),
            ("pa", 1.0, "Pa"),
            ("kpa", 1e3, "kPa"),
            ("m3_s", 1.0, "m³/s"),
            ("mm3_s", 1e-9, "mm³/s"),
            ("rad", 1.0, "rad"),
            ("urad", 1e-6, "µrad"),
            ("rad_s", 1.0, "rad/s"),
            ("mrad_s", 1e-3, "mrad/s"),
            ("urad_s", 1e-6, "µrad/s"),
            ("m_s2", 1.0, "m/s²"),
            ("mm_s2", 1e-3, "mm/s²"),
            ("n", 1.0, "N"),
            ("n_m", 1.0, "N·m"),
            ("rpm", 1.0, "rpm"),
            ("deg", 1.0, "deg"),
        ];
        // The longest unit suffix of a name.
        let unit_of = |name: &str| {
            units
                .iter()
                .filter(|(u, _, _)| name.ends_with(&format!("_{u}")))
                .max_by_key(|(u, _, _)| u.len())
                .copied()
                .unwrap_or_else(|| panic!("{name}: no unit suffix"))
        };
        let mut n = 0;
        for m in MESSAGES.iter().chain([&SENSOR_MESSAGE]) {
            for f in m.fields {
                let Some(p) = f.plot else { continue };
                let (_, field_si, _) = unit_of(f.name);
                let (_, entity_si, title_unit) = unit_of(p.entity);
                assert!(
                    (field_si / (p.scale * entity_si) - 1.0).abs() < 1e-12,
                    "{}: × {} is not {}",
                    f.name,
                    p.scale,
                    p.entity
                );
                assert!(
                    p.title.ends_with(&format!("[{title_unit}]")),
                    "{}: {}",
                    p.entity,
                    p.title
                );
                n += 1;
            }
        }
        assert_eq!(n, 18);
    }
}
