//! One description per recorded time-series message: its topic, schema name, frame, channel
//! group and fields (name with unit, type, documentation, the function that reads it from a
//! frame, and how the Rerun plots show it). The MCAP sink derives both its JSON schema and
//! its writer from it, and the Rerun sink its plot entities and values, so a schema and the
//! values written under it cannot drift, and both sinks honour `[recording] channels` alike.

use std::fmt::Write as _;

use nalgebra::Vector3;
use serde_json::{Value, json};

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

/// How the Rerun plots show a field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plot {
    /// The plot's title, with its (display) unit.
    pub title: &'static str,
    /// Display value = field value × scale (µm from m, kPa from Pa, …).
    pub scale: f64,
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
            doc: "linear acceleration of the point [m/s²]",
            plot: Some(Plot {
                title: "sensor acceleration [mm/s²]",
                scale: 1e3,
            }),
            get: |f, c| FieldValue::Vec3(c.sensor_reading(f).acceleration_m_s2),
        },
        Field {
            name: "angular_rate_rad_s",
            kind: FieldKind::Vec3,
            doc: "angular rate of its body [rad/s]",
            plot: Some(Plot {
                title: "sensor angular rate [µrad/s]",
                scale: 1e6,
            }),
            get: |f, c| FieldValue::Vec3(c.sensor_reading(f).angular_rate_rad_s),
        },
        Field {
            name: "jitter_urad",
            kind: FieldKind::Vec3,
            doc: "angular displacement of its body from rest, a rotation vector [µrad]",
            plot: Some(Plot {
                title: "sensor jitter [µrad]",
                scale: 1.0,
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
                doc: "strut length L [m]",
                plot: None,
                get: |f, _| per_strut(f, |s| s.length_m),
            },
            Field {
                name: "elongation_m",
                kind: FieldKind::PerStrut,
                doc: "elongation δ = L − L0 [m]",
                plot: Some(Plot {
                    title: "strut elongation [µm]",
                    scale: 1e6,
                }),
                get: |f, _| per_strut(f, |s| s.elongation_m),
            },
            Field {
                name: "rate_m_s",
                kind: FieldKind::PerStrut,
                doc: "elongation rate dδ/dt [m/s]",
                plot: Some(Plot {
                    title: "strut rate [mm/s]",
                    scale: 1e3,
                }),
                get: |f, _| per_strut(f, |s| s.rate_m_s),
            },
            Field {
                name: "tension_n",
                kind: FieldKind::PerStrut,
                doc: "tension f, positive pulling the anchors together [N]",
                plot: Some(Plot {
                    title: "strut tension [N]",
                    scale: 1.0,
                }),
                get: |f, _| per_strut(f, |s| s.tension_n),
            },
            Field {
                name: "pressure_difference_pa",
                kind: FieldKind::PerStrut,
                doc: "fluid damper ΔP = P1 − P2 [Pa] (0 for non-fluid laws)",
                plot: Some(Plot {
                    title: "strut ΔP [kPa]",
                    scale: 1e-3,
                }),
                get: |f, _| per_strut(f, |s| s.pressure_difference_pa),
            },
            Field {
                name: "flow_m3_s",
                kind: FieldKind::PerStrut,
                doc: "orifice flow Q [m³/s] (0 for non-fluid laws)",
                plot: Some(Plot {
                    title: "strut orifice flow [mm³/s]",
                    scale: 1e9,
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
                doc: "COM displacement relative to the base [m]",
                plot: Some(Plot {
                    title: "payload COM displacement [µm]",
                    scale: 1e6,
                }),
                get: |f, c| {
                    FieldValue::Vec3(ScenePose::relative_motion(&f.out, &c.payload_com_m).0)
                },
            },
            Field {
                name: "rotation_rad",
                kind: FieldKind::Vec3,
                doc: "rotation relative to the base, as a rotation vector [rad]",
                plot: Some(Plot {
                    title: "payload rotation [µrad]",
                    scale: 1e6,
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
                doc: "COM velocity [m/s]",
                plot: None,
                get: |f, _| FieldValue::Vec3(f.out.payload_velocity_m_s),
            },
            Field {
                name: "angular_velocity_rad_s",
                kind: FieldKind::Vec3,
                doc: "angular velocity [rad/s]",
                plot: Some(Plot {
                    title: "payload angular velocity [mrad/s]",
                    scale: 1e3,
                }),
                get: |f, _| FieldValue::Vec3(f.out.payload_angular_velocity_rad_s),
            },
            Field {
                name: "acceleration_m_s2",
                kind: FieldKind::Vec3,
                doc: "COM acceleration [m/s²]",
                plot: Some(Plot {
                    title: "payload COM acceleration [m/s²]",
                    scale: 1.0,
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
                doc: "force [N]",
                plot: Some(Plot {
                    title: "disturbance force [N]",
                    scale: 1.0,
                }),
                get: |f, _| FieldValue::Vec3(f.disturbance.force_n),
            },
            Field {
                name: "torque_n_m",
                kind: FieldKind::Vec3,
                doc: "torque about the rotor centre [N·m]",
                plot: Some(Plot {
                    title: "disturbance torque [N·m]",
                    scale: 1.0,
                }),
                get: |f, _| FieldValue::Vec3(f.disturbance.torque_n_m),
            },
            Field {
                name: "momentum_n_m_s",
                kind: FieldKind::Vec3,
                doc: "rotor angular momentum [N·m·s]",
                plot: None,
                get: |f, _| FieldValue::Vec3(f.disturbance.momentum_n_m_s),
            },
            Field {
                name: "spin_rate_rpm",
                kind: FieldKind::Number,
                doc: "rotor speed [rpm]",
                plot: Some(Plot {
                    title: "rotor speed [rpm]",
                    scale: 1.0,
                }),
                get: |f, _| {
                    FieldValue::Number(f.disturbance.spin_rate_rad_s * 60.0 / std::f64::consts::TAU)
                },
            },
            Field {
                name: "gimbal_angle_deg",
                kind: FieldKind::Number,
                doc: "gimbal angle [deg]",
                plot: Some(Plot {
                    title: "gimbal angle [deg]",
                    scale: 1.0,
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
                doc: "force [N]",
                plot: Some(Plot {
                    title: "base reaction force [N]",
                    scale: 1.0,
                }),
                get: |f, _| FieldValue::Vec3(f.out.base_reaction_force_n),
            },
            Field {
                name: "torque_n_m",
                kind: FieldKind::Vec3,
                doc: "moment about the base origin [N·m]",
                plot: Some(Plot {
                    title: "base reaction moment [N·m]",
                    scale: 1.0,
                }),
                get: |f, _| FieldValue::Vec3(f.out.base_reaction_torque_n_m),
            },
        ],
    },
];

fn number_schema(doc: &str) -> Value {
    json!({"type": "number", "description": doc})
}

fn vec3_schema(doc: &str) -> Value {
    json!({
        "type": "object",
        "description": doc,
        "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
        "required": ["x", "y", "z"],
    })
}

/// The JSON schema of a message (its `timestamp`, `t_s` and `frame_id`, then its fields).
pub fn json_schema(m: &Message) -> String {
    let mut props = serde_json::Map::new();
    props.insert(
        "timestamp".into(),
        json!({
            "type": "object",
            "description": "simulation time",
            "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}},
            "required": ["sec", "nsec"],
        }),
    );
    props.insert("t_s".into(), number_schema("simulation time [s]"));
    props.insert(
        "frame_id".into(),
        json!({"type": "string", "description": "the frame the vectors are in"}),
    );
    let mut required = vec!["timestamp", "t_s", "frame_id"];
    for f in m.fields {
        let s = match f.kind {
            FieldKind::Number => number_schema(f.doc),
            FieldKind::Vec3 => vec3_schema(f.doc),
            FieldKind::PerStrut => json!({
                "type": "array",
                "description": format!("{}, struts 0–5", f.doc),
                "items": {"type": "number"},
                "minItems": 6,
                "maxItems": 6,
            }),
        };
        props.insert(f.name.into(), s);
        required.push(f.name);
    }
    json!({"title": m.schema, "description": m.doc, "type": "object", "properties": props, "required": required})
        .to_string()
}

/// Writes one message as JSON text into `buf`; a non-finite value is an error (the run has
/// diverged), never a 0.
pub fn write_json(
    m: &Message,
    frame: &Frame,
    ctx: &Context,
    buf: &mut String,
) -> Result<(), RecordError> {
    let t = frame.out.t_s;
    let ns = (t * 1e9).round().max(0.0) as u64;
    buf.clear();
    let _ = write!(
        buf,
        r#"{{"timestamp":{{"sec":{},"nsec":{}}},"t_s":{t},"frame_id":"{}""#,
        ns / 1_000_000_000,
        ns % 1_000_000_000,
        m.frame_id
    );
    for f in m.fields {
        let v = (f.get)(frame, ctx);
        let comps = v.components();
        if comps.iter().any(|x| !x.is_finite()) {
            return Err(RecordError::NonFinite {
                topic: m.topic,
                field: f.name,
                t_s: t,
            });
        }
        let _ = write!(buf, r#","{}":"#, f.name);
        match v {
            FieldValue::Number(x) => {
                let _ = write!(buf, "{x}");
            }
            FieldValue::Vec3(v) => {
                let _ = write!(buf, r#"{{"x":{},"y":{},"z":{}}}"#, v.x, v.y, v.z);
            }
            FieldValue::PerStrut(a) => {
                buf.push('[');
                for (i, x) in a.iter().enumerate() {
                    if i > 0 {
                        buf.push(',');
                    }
                    let _ = write!(buf, "{x}");
                }
                buf.push(']');
            }
        }
    }
    buf.push('}');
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

    /// Every message's JSON is valid and has exactly the properties its schema names.
    #[test]
    fn writer_and_schema_agree() {
        let frame = Frame {
            out: crate::StepOutput {
                t_s: 1.25,
                payload_pose: nalgebra::Isometry3::identity(),
                payload_velocity_m_s: Vector3::new(1.0, 2.0, 3.0),
                payload_angular_velocity_rad_s: Vector3::zeros(),
                payload_acceleration_m_s2: Vector3::zeros(),
                payload_angular_acceleration_rad_s2: Vector3::zeros(),
                base_pose: nalgebra::Isometry3::identity(),
                base_velocity_m_s: Vector3::zeros(),
                base_angular_velocity_rad_s: Vector3::zeros(),
                base_acceleration_m_s2: Vector3::zeros(),
                base_angular_acceleration_rad_s2: Vector3::zeros(),
                struts: Default::default(),
                base_reaction_force_n: Vector3::zeros(),
                base_reaction_torque_n_m: Vector3::zeros(),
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
        let mut buf = String::new();
        for m in MESSAGES.iter().chain([&SENSOR_MESSAGE]) {
            let schema: Value = serde_json::from_str(&json_schema(m)).unwrap();
            write_json(m, &frame, &ctx, &mut buf).unwrap();
            let v: Value = serde_json::from_str(&buf).unwrap();
            let want: Vec<&String> = schema["properties"].as_object().unwrap().keys().collect();
            let got: Vec<&String> = v.as_object().unwrap().keys().collect();
            let (mut a, mut b) = (want.clone(), got.clone());
            a.sort();
            b.sort();
            assert_eq!(a, b, "{}", m.topic);
            assert_eq!(v["t_s"], 1.25);
        }
        let mut bad = frame;
        bad.out.struts[3].tension_n = f64::NAN;
        let e = write_json(&MESSAGES[0], &bad, &ctx, &mut buf).unwrap_err();
        assert!(e.to_string().contains("tension_n"), "{e}");
    }
}
