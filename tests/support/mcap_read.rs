//! run.mcap read back for the tests: each message decoded from its channel's protobuf schema
//! by prost-reflect (a protobuf implementation independent of mvis's encoder and of the
//! Foxglove SDK), and shown as JSON with the schema's field names (every field, defaults
//! included; enums as numbers; a `google.protobuf.Timestamp` as its RFC 3339 string).
//!
//! Included with `#[path = "support/mcap_read.rs"] mod mcap_read;` (it uses the
//! dev-dependencies `mcap`, `prost-reflect` and `serde_json`).

#![allow(dead_code, clippy::unwrap_used)]

use std::collections::HashMap;

use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor, SerializeOptions};

/// One decoded message.
pub struct Decoded {
    /// Its topic.
    pub topic: String,
    /// Its schema's name.
    pub schema: String,
    /// Its log time [ns].
    pub log_time: u64,
    /// Its top-level `timestamp` field [ns], if it has one.
    pub stamp_ns: Option<u64>,
    /// The message as JSON.
    pub value: serde_json::Value,
}

/// Every message of the file (in file order), decoded; panics on a message that does not
/// decode under its schema or leaves bytes its schema does not describe.
pub fn decode_all(bytes: &[u8]) -> Vec<Decoded> {
    let mut pools: HashMap<u16, MessageDescriptor> = HashMap::new();
    let options = SerializeOptions::new()
        .use_proto_field_name(true)
        .skip_default_fields(false)
        .stringify_64_bit_integers(false)
        .use_enum_numbers(true);
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let schema = m
                .channel
                .schema
                .as_ref()
                .expect("every channel has a schema");
            assert_eq!(
                m.channel.message_encoding, "protobuf",
                "{}",
                m.channel.topic
            );
            assert_eq!(schema.encoding, "protobuf", "{}", m.channel.topic);
            let md = pools
                .entry(m.channel.id)
                .or_insert_with(|| {
                    DescriptorPool::decode(schema.data.as_ref())
                        .unwrap()
                        .get_message_by_name(&schema.name)
                        .unwrap_or_else(|| panic!("{} not in its own schema", schema.name))
                })
                .clone();
            let msg = DynamicMessage::decode(md, m.data.as_ref())
                .unwrap_or_else(|e| panic!("{}: {e}", m.channel.topic));
            assert_eq!(
                msg.unknown_fields().count(),
                0,
                "{}: bytes its schema does not describe",
                m.channel.topic
            );
            let stamp_ns = msg.get_field_by_name("timestamp").and_then(|t| {
                let t = t.as_message()?.clone();
                let s = t.get_field_by_name("seconds")?.as_i64()?;
                let n = t.get_field_by_name("nanos")?.as_i32()?;
                Some(s as u64 * 1_000_000_000 + n as u64)
            });
            // Straight to a Value: through JSON text, serde_json's parser (no
            // `float_roundtrip`) read some doubles one ulp off.
            let value = msg
                .serialize_with_options(serde_json::value::Serializer, &options)
                .unwrap();
            Decoded {
                topic: m.channel.topic.clone(),
                schema: schema.name.clone(),
                log_time: m.log_time,
                stamp_ns,
                value,
            }
        })
        .collect()
}

/// The messages of one topic: (log time [s], JSON).
pub fn messages(bytes: &[u8], topic: &str) -> Vec<(f64, serde_json::Value)> {
    decode_all(bytes)
        .into_iter()
        .filter(|d| d.topic == topic)
        .map(|d| (d.log_time as f64 * 1e-9, d.value))
        .collect()
}
