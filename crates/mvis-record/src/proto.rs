//! Protobuf for mvis's own MCAP channels: a message is described once ([`MessageDesc`]), and
//! both its schema (the `FileDescriptorSet` Foxglove reads, [`file_descriptor_set`]) and its
//! encoding ([`Encoder`], whose every write names the described field and takes its wire type
//! from it) come from that description, so the schema and the bytes written under it cannot
//! drift.
//!
//! Foxglove's own message types (`foxglove.FrameTransform`, `foxglove.SceneUpdate`, …) come
//! typed from the `foxglove` crate; this module is for the channels it has no type for (strut
//! states, the payload's motion, transmissibility points, sensors). Their timestamps are
//! `google.protobuf.Timestamp`, the same file descriptor Foxglove's schemas carry.
//!
//! Wire format (protobuf encoding guide): a field is its key `number << 3 | wire type` as a
//! varint, then its value: `double` as 8 little-endian bytes (wire type 1), `float` as 4
//! (wire type 5), a string or a nested message as a varint length and the bytes (wire type 2),
//! a repeated number as one packed run (wire type 2). Every field is written, zeros included.

use prost::Message as _;
use prost_types::{
    DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet,
    field_descriptor_proto::{Label, Type},
};

use crate::RecordError;

/// The type of a field's values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `double`: 15–17 significant digits.
    Double,
    /// `float`: 7 significant digits.
    Float,
    /// `string`.
    String,
    /// `google.protobuf.Timestamp` (seconds and nanoseconds).
    Timestamp,
    /// A message described in the same file, by its name (without the package).
    Message(&'static str),
}

/// One field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldDesc {
    /// Its name (with its unit suffix).
    pub name: &'static str,
    /// Its field number (tag): fixed once published, so that old recordings still decode.
    pub number: u32,
    /// Its type.
    pub kind: Kind,
    /// A repeated field (numbers packed).
    pub repeated: bool,
}

impl FieldDesc {
    /// A single field.
    pub const fn one(name: &'static str, number: u32, kind: Kind) -> Self {
        Self {
            name,
            number,
            kind,
            repeated: false,
        }
    }

    /// A repeated field.
    pub const fn many(name: &'static str, number: u32, kind: Kind) -> Self {
        Self {
            name,
            number,
            kind,
            repeated: true,
        }
    }
}

/// One message, in package `mvis`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MessageDesc {
    /// Its name without the package (`StrutStates`).
    pub name: &'static str,
    /// Its fields.
    pub fields: Vec<FieldDesc>,
}

impl MessageDesc {
    /// The field called `name`.
    pub fn field(&self, name: &str) -> Result<&FieldDesc, RecordError> {
        self.fields
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| RecordError::Encode(format!("mvis.{} has no field {name}", self.name)))
    }
}

/// The fields of `mvis.Vector3f`.
const VECTOR3F: [FieldDesc; 3] = [
    FieldDesc::one("x", 1, Kind::Float),
    FieldDesc::one("y", 2, Kind::Float),
    FieldDesc::one("z", 3, Kind::Float),
];

/// The fields of `mvis.Vector3`.
const VECTOR3: [FieldDesc; 3] = [
    FieldDesc::one("x", 1, Kind::Double),
    FieldDesc::one("y", 2, Kind::Double),
    FieldDesc::one("z", 3, Kind::Double),
];

/// `mvis.Vector3f`: a vector of `float`s.
pub fn vector3f() -> MessageDesc {
    MessageDesc {
        name: "Vector3f",
        fields: VECTOR3F.to_vec(),
    }
}

/// `mvis.Vector3`: a vector of `double`s.
pub fn vector3() -> MessageDesc {
    MessageDesc {
        name: "Vector3",
        fields: VECTOR3.to_vec(),
    }
}

const TIMESTAMP_FILE: &str = "google/protobuf/timestamp.proto";

/// The `google/protobuf/timestamp.proto` file descriptor, taken from the Foxglove SDK's own
/// `foxglove.FrameTransform` schema (so that both describe the timestamp identically).
fn timestamp_file() -> Result<FileDescriptorProto, RecordError> {
    use foxglove::Encode as _;
    let schema = foxglove::messages::FrameTransform::get_schema()
        .ok_or_else(|| RecordError::Encode("foxglove.FrameTransform has no schema".into()))?;
    FileDescriptorSet::decode(schema.data.as_ref())
        .map_err(|e| RecordError::Encode(format!("foxglove.FrameTransform's descriptor: {e}")))?
        .file
        .into_iter()
        .find(|f| f.name() == TIMESTAMP_FILE)
        .ok_or_else(|| RecordError::Encode(format!("no {TIMESTAMP_FILE} in Foxglove's schema")))
}

fn descriptor(m: &MessageDesc) -> DescriptorProto {
    DescriptorProto {
        name: Some(m.name.to_string()),
        field: m
            .fields
            .iter()
            .map(|f| {
                let (ty, type_name) = match f.kind {
                    Kind::Double => (Type::Double, None),
                    Kind::Float => (Type::Float, None),
                    Kind::String => (Type::String, None),
                    Kind::Timestamp => (Type::Message, Some(".google.protobuf.Timestamp".into())),
                    Kind::Message(n) => (Type::Message, Some(format!(".mvis.{n}"))),
                };
                FieldDescriptorProto {
                    name: Some(f.name.to_string()),
                    number: Some(f.number as i32),
                    label: Some(if f.repeated {
                        Label::Repeated
                    } else {
                        Label::Optional
                    } as i32),
                    r#type: Some(ty as i32),
                    type_name,
                    json_name: Some(f.name.to_string()),
                    ..Default::default()
                }
            })
            .collect(),
        ..Default::default()
    }
}

/// The schema of `root` as Foxglove reads a protobuf channel's schema: a serialized
/// `FileDescriptorSet` holding `mvis/<root>.proto` (package `mvis`: `root` and the messages it
/// uses, `nested`) and the files it imports.
pub fn file_descriptor_set(
    root: &MessageDesc,
    nested: &[MessageDesc],
) -> Result<Vec<u8>, RecordError> {
    let all: Vec<&MessageDesc> = std::iter::once(root).chain(nested).collect();
    for m in &all {
        for f in &m.fields {
            if let Kind::Message(n) = f.kind
                && !all.iter().any(|x| x.name == n)
            {
                return Err(RecordError::Encode(format!(
                    "mvis.{}.{} uses mvis.{n}, which is not described",
                    m.name, f.name
                )));
            }
        }
    }
    let uses_timestamp = all
        .iter()
        .any(|m| m.fields.iter().any(|f| f.kind == Kind::Timestamp));
    let mut file = Vec::new();
    if uses_timestamp {
        file.push(timestamp_file()?);
    }
    file.push(FileDescriptorProto {
        name: Some(format!("mvis/{}.proto", root.name)),
        package: Some("mvis".into()),
        dependency: if uses_timestamp {
            vec![TIMESTAMP_FILE.into()]
        } else {
            Vec::new()
        },
        message_type: all.iter().map(|m| descriptor(m)).collect(),
        syntax: Some("proto3".into()),
        ..Default::default()
    });
    Ok(FileDescriptorSet { file }.encode_to_vec())
}

/// Writes one message field by field, each write naming its described field.
#[derive(Debug, Default)]
pub struct Encoder {
    buf: Vec<u8>,
}

/// The length of `v` as a varint [bytes].
fn varint_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

fn varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

fn mismatch(f: &FieldDesc, what: &str) -> RecordError {
    RecordError::Encode(format!(
        "field {} ({:?}{}) written as {what}",
        f.name,
        f.kind,
        if f.repeated { ", repeated" } else { "" }
    ))
}

impl Encoder {
    /// An empty message.
    pub fn new() -> Self {
        Self::default()
    }

    /// Clears the message (keeping its buffer).
    pub fn clear(&mut self) {
        self.buf.clear();
    }

    /// The encoded bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }

    fn key(&mut self, f: &FieldDesc, wire: u64) {
        varint(&mut self.buf, (u64::from(f.number) << 3) | wire);
    }

    /// A number, as the field's `double` or `float`.
    pub fn number(&mut self, f: &FieldDesc, v: f64) -> Result<(), RecordError> {
        match (f.kind, f.repeated) {
            (Kind::Double, false) => {
                self.key(f, 1);
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
            (Kind::Float, false) => {
                self.key(f, 5);
                self.buf.extend_from_slice(&(v as f32).to_le_bytes());
            }
            _ => return Err(mismatch(f, "a number")),
        }
        Ok(())
    }

    /// Numbers, packed, as the repeated field's `double`s or `float`s.
    pub fn numbers(&mut self, f: &FieldDesc, v: &[f64]) -> Result<(), RecordError> {
        let width = match (f.kind, f.repeated) {
            (Kind::Double, true) => 8,
            (Kind::Float, true) => 4,
            _ => return Err(mismatch(f, "numbers")),
        };
        self.key(f, 2);
        varint(&mut self.buf, (width * v.len()) as u64);
        for x in v {
            if width == 8 {
                self.buf.extend_from_slice(&x.to_le_bytes());
            } else {
                self.buf.extend_from_slice(&(*x as f32).to_le_bytes());
            }
        }
        Ok(())
    }

    /// A string.
    pub fn string(&mut self, f: &FieldDesc, s: &str) -> Result<(), RecordError> {
        if f.kind != Kind::String || f.repeated {
            return Err(mismatch(f, "a string"));
        }
        self.key(f, 2);
        varint(&mut self.buf, s.len() as u64);
        self.buf.extend_from_slice(s.as_bytes());
        Ok(())
    }

    /// A time in ns, as a `google.protobuf.Timestamp`. Written in place (no buffer of its
    /// own: every message of every frame has one).
    pub fn timestamp(&mut self, f: &FieldDesc, t_ns: u64) -> Result<(), RecordError> {
        if f.kind != Kind::Timestamp || f.repeated {
            return Err(mismatch(f, "a timestamp"));
        }
        let (sec, nsec) = (t_ns / 1_000_000_000, t_ns % 1_000_000_000);
        // Field 1 (seconds) and field 2 (nanos), wire type 0 (varint): one key byte each.
        self.key(f, 2);
        varint(
            &mut self.buf,
            (2 + varint_len(sec) + varint_len(nsec)) as u64,
        );
        varint(&mut self.buf, 1 << 3);
        varint(&mut self.buf, sec);
        varint(&mut self.buf, 2 << 3);
        varint(&mut self.buf, nsec);
        Ok(())
    }

    /// A nested message (one element of a repeated one), written by `body`.
    pub fn message(
        &mut self,
        f: &FieldDesc,
        body: impl FnOnce(&mut Encoder) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        if !matches!(f.kind, Kind::Message(_)) {
            return Err(mismatch(f, "a message"));
        }
        let mut inner = Encoder::new();
        body(&mut inner)?;
        self.key(f, 2);
        varint(&mut self.buf, inner.buf.len() as u64);
        self.buf.extend_from_slice(&inner.buf);
        Ok(())
    }

    /// A vector, as a nested `mvis.Vector3f` or `mvis.Vector3` (by the field's message).
    /// Written in place, its length known from its three fields.
    pub fn vector(&mut self, f: &FieldDesc, v: [f64; 3]) -> Result<(), RecordError> {
        let (xyz, width) = match f.kind {
            Kind::Message("Vector3f") => (&VECTOR3F, 4),
            Kind::Message("Vector3") => (&VECTOR3, 8),
            _ => return Err(mismatch(f, "a vector")),
        };
        let wire = if width == 8 { 1 } else { 5 };
        let len: usize = xyz
            .iter()
            .map(|c| varint_len((u64::from(c.number) << 3) | wire) + width)
            .sum();
        self.key(f, 2);
        varint(&mut self.buf, len as u64);
        for (c, x) in xyz.iter().zip(v) {
            self.number(c, x)?;
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use prost_reflect::{DescriptorPool, DynamicMessage, Value};

    fn point() -> MessageDesc {
        MessageDesc {
            name: "Point",
            fields: vec![
                FieldDesc::one("timestamp", 1, Kind::Timestamp),
                FieldDesc::one("label", 2, Kind::String),
                FieldDesc::one("gain", 3, Kind::Double),
                FieldDesc::many("per_strut", 4, Kind::Float),
                FieldDesc::one("at_m", 5, Kind::Message("Vector3")),
                FieldDesc::many("pairs", 6, Kind::Message("Pair")),
            ],
        }
    }

    fn pair() -> MessageDesc {
        MessageDesc {
            name: "Pair",
            fields: vec![
                FieldDesc::one("input", 1, Kind::String),
                FieldDesc::many("values", 2, Kind::Double),
            ],
        }
    }

    /// The descriptor and the bytes, decoded by prost-reflect (an independent protobuf
    /// implementation), give back every value written.
    #[test]
    fn an_independent_decoder_reads_back_what_was_written() {
        let (p, q) = (point(), pair());
        let set = file_descriptor_set(&p, &[vector3(), q.clone()]).unwrap();
        let pool = DescriptorPool::decode(set.as_slice()).unwrap();
        let md = pool.get_message_by_name("mvis.Point").unwrap();
        let mut e = Encoder::new();
        e.timestamp(p.field("timestamp").unwrap(), 3_250_000_001)
            .unwrap();
        e.string(p.field("label").unwrap(), "strut ΔP").unwrap();
        e.number(p.field("gain").unwrap(), 0.1 + 0.2).unwrap();
        e.numbers(
            p.field("per_strut").unwrap(),
            &[1.5, -2.25, 0.0, 1e-7, 3.0, 4.0],
        )
        .unwrap();
        e.vector(p.field("at_m").unwrap(), [1.0, -0.5, 1e-300])
            .unwrap();
        for k in 0..2 {
            e.message(p.field("pairs").unwrap(), |e| {
                e.string(q.field("input")?, &format!("f{k}"))?;
                e.numbers(q.field("values")?, &[f64::from(k), 7.0])
            })
            .unwrap();
        }
        let m = DynamicMessage::decode(md, e.bytes()).unwrap();
        let ts = m.get_field_by_name("timestamp").unwrap();
        let ts = ts.as_message().unwrap();
        assert_eq!(ts.get_field_by_name("seconds").unwrap().as_i64(), Some(3));
        assert_eq!(
            ts.get_field_by_name("nanos").unwrap().as_i32(),
            Some(250_000_001)
        );
        assert_eq!(
            m.get_field_by_name("label").unwrap().as_str(),
            Some("strut ΔP")
        );
        assert_eq!(
            m.get_field_by_name("gain").unwrap().as_f64(),
            Some(0.1 + 0.2)
        );
        let ps = m.get_field_by_name("per_strut").unwrap();
        let ps: Vec<f32> = ps
            .as_list()
            .unwrap()
            .iter()
            .map(|v| v.as_f32().unwrap())
            .collect();
        assert_eq!(ps, [1.5, -2.25, 0.0, 1e-7, 3.0, 4.0]);
        let at = m.get_field_by_name("at_m").unwrap();
        let at = at.as_message().unwrap();
        assert_eq!(at.get_field_by_name("z").unwrap().as_f64(), Some(1e-300));
        let pairs = m.get_field_by_name("pairs").unwrap();
        let pairs = pairs.as_list().unwrap();
        assert_eq!(pairs.len(), 2);
        let second = pairs[1].as_message().unwrap();
        assert_eq!(
            second.get_field_by_name("input").unwrap().as_str(),
            Some("f1")
        );
        assert_eq!(
            second.get_field_by_name("values").unwrap(),
            std::borrow::Cow::Owned::<Value>(Value::List(vec![Value::F64(1.0), Value::F64(7.0)]))
        );
    }

    /// A write that does not match its described field is an error, not wrong bytes.
    #[test]
    fn a_write_against_the_description_is_refused() {
        let p = point();
        let mut e = Encoder::new();
        assert!(e.string(p.field("gain").unwrap(), "x").is_err());
        assert!(e.number(p.field("per_strut").unwrap(), 1.0).is_err());
        assert!(e.numbers(p.field("gain").unwrap(), &[1.0]).is_err());
        assert!(e.vector(p.field("pairs").unwrap(), [0.0; 3]).is_err());
        assert!(p.field("nope").is_err());
        assert!(
            file_descriptor_set(&p, &[vector3()]).is_err(),
            "Pair missing"
        );
    }
}
