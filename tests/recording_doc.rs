//! docs/recording.md lists exactly the fields of every mvis message in `run.mcap`: name,
//! field number and protobuf type, from the descriptions the schemas and the writer come
//! from (`mvis_record::messages::proto_desc`, `mcap_sink::transmissibility_desc`).

#![allow(clippy::unwrap_used, missing_docs)]

use mvis_record::messages::{MESSAGES, SENSOR_MESSAGE, proto_desc};
use mvis_record::proto::{Kind, MessageDesc};
use mvis_test_support::repo_path;

/// (field, number, type) of the doc table under the heading that names `mvis.<name>`.
fn doc_rows(doc: &str, name: &str) -> Vec<(String, String, String)> {
    let heading = doc
        .lines()
        .position(|l| {
            l.starts_with("### ")
                && (l.ends_with(&format!("(`mvis.{name}`)")) || l == format!("### `mvis.{name}`"))
        })
        .unwrap_or_else(|| panic!("docs/recording.md has no heading for mvis.{name}"));
    doc.lines()
        .skip(heading + 1)
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(|l| {
            let c: Vec<String> = l
                .split('|')
                .map(|c| c.trim().trim_matches('`').to_string())
                .collect();
            (c[1].clone(), c[2].clone(), c[3].clone())
        })
        .collect()
}

fn rows(d: &MessageDesc) -> Vec<(String, String, String)> {
    d.fields
        .iter()
        .map(|f| {
            let ty = match f.kind {
                Kind::Double => "double".to_string(),
                Kind::Float => "float".into(),
                Kind::String => "string".into(),
                Kind::Timestamp => "google.protobuf.Timestamp".into(),
                Kind::Message(n) => format!("mvis.{n}"),
            };
            let ty = if f.repeated {
                format!("repeated {ty}")
            } else {
                ty
            };
            (f.name.to_string(), f.number.to_string(), ty)
        })
        .collect()
}

#[test]
fn every_mvis_message_is_documented_field_by_field() {
    let doc = std::fs::read_to_string(repo_path("docs/recording.md")).unwrap();
    let mut descs: Vec<MessageDesc> = MESSAGES
        .iter()
        .chain([&SENSOR_MESSAGE])
        .map(|m| proto_desc(m).0)
        .collect();
    let (point, pair) = mvis_record::mcap_sink::transmissibility_desc();
    descs.push(point);
    descs.push(pair);
    for d in &descs {
        assert_eq!(doc_rows(&doc, d.name), rows(d), "mvis.{}", d.name);
    }
    // Every topic the sink writes is in the topic table.
    for t in mvis_record::mcap_sink::TOPICS {
        assert!(doc.contains(&format!("`{t}`")), "{t}");
    }
}
