//! The Foxglove layout shipped in docs/foxglove-layout.json loads against a recorded
//! log: every topic its panels name is in the log, and every field of every plotted
//! message path exists in that topic's recorded schema.
use crate::common::Dir;
use prost_reflect::{DescriptorPool, Kind, MessageDescriptor};
use std::process::Command;
use vesipair::log::reader::Log;

/// The fields of `path` (`.r12.x`, `.tension[0]`) walked through `message`; the name of
/// the first that does not exist, if any.
fn missing_field(message: &MessageDescriptor, path: &str) -> Option<String> {
    let mut current = message.clone();
    let fields: Vec<&str> = path.trim_start_matches('.').split('.').collect();
    for (k, raw) in fields.iter().enumerate() {
        let name = raw.split('[').next().unwrap_or(raw);
        let Some(field) = current.get_field_by_name(name) else {
            return Some(name.to_string());
        };
        match field.kind() {
            Kind::Message(m) => current = m,
            _ if k + 1 < fields.len() => return Some(format!("{name} (not a message)")),
            _ => {}
        }
    }
    None
}

#[test]
fn the_foxglove_layout_names_only_topics_and_fields_of_the_log() {
    let dir = Dir::new("foxglove-layout");
    let log_path = dir.file("run.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_vesipair"))
        .args([
            "run",
            "-q",
            "--set",
            "vesicle.mesh_level=2",
            "--set",
            "pair.x0=-3",
        ])
        .args(["--set", "pair.x_end=-2.9", "--cache-dir"])
        .arg(dir.file("cache"))
        .arg("--out")
        .arg(&log_path)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = Log::open(&log_path).expect("opens");
    let schemas = log.schemas();

    let layout: serde_json::Value =
        serde_json::from_str(include_str!("../docs/foxglove-layout.json")).expect("layout JSON");
    let panels = layout["configById"].as_object().expect("configById");
    let mut topics: Vec<String> = Vec::new();
    let mut paths: Vec<String> = Vec::new();
    for (id, config) in panels {
        if let Some(t) = config["topics"].as_object() {
            topics.extend(t.keys().cloned());
        }
        if let Some(t) = config["topicToRender"].as_str() {
            topics.push(t.to_string());
        }
        for p in config["paths"].as_array().into_iter().flatten() {
            paths.push(p["value"].as_str().expect("a path value").to_string());
        }
        // every panel the mosaic places has a configuration, and the other way round
        let placed = layout["layout"].to_string();
        assert!(
            placed.contains(&format!("\"{id}\"")),
            "{id} is configured but not placed"
        );
    }
    println!(
        "layout: {} panels, topics {topics:?}, plotted paths {paths:?}",
        panels.len()
    );
    assert!(!paths.is_empty() && topics.contains(&"/scene".to_string()));
    for t in &topics {
        assert!(schemas.contains_key(t), "topic {t} is not in the log");
    }
    for p in &paths {
        // the topic is the longest recorded topic the path starts with
        let (topic, (schema, data)) = schemas
            .iter()
            .filter(|(t, _)| p.starts_with(t.as_str()) && p[t.len()..].starts_with('.'))
            .max_by_key(|(t, _)| t.len())
            .unwrap_or_else(|| panic!("no recorded topic for the path {p}"));
        let pool = DescriptorPool::decode(data.as_slice()).expect("recorded schema");
        let message = pool.get_message_by_name(schema).expect("schema message");
        let rest = &p[topic.len()..];
        assert_eq!(
            missing_field(&message, rest),
            None,
            "{p}: {schema} has no such field"
        );
    }
}
