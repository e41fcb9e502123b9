//! `vesipair inspect`: what a log holds, in text and as JSON.

use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::Path;
use vesipair::cli::{check_optional_output, number};
use vesipair::log::format::topics;
use vesipair::log::proto::v1;
use vesipair::log::reader::{Log, LogLine, Selection};

/// Values at a few recorded steps, for comparison with readers written elsewhere.
pub(crate) fn inspect_samples(log: &Log) -> Result<serde_json::Value> {
    let pairs = log.frames::<v1::PairState>(topics::PAIR, Selection::All)?;
    let mut samples = Vec::new();
    if !pairs.is_empty() {
        let picks = [0, pairs.len() / 2, pairs.len() - 1];
        for &k in &picks {
            let p = &pairs[k];
            let r = p.message.r12.unwrap_or_default();
            let mut vesicles = Vec::new();
            for i in 0..2 {
                let frames = log.frames::<v1::VesicleState>(
                    &topics::state(i),
                    Selection::Steps(p.step, p.step),
                )?;
                if let Some(f) = frames.first() {
                    let m = &f.message;
                    vesicles.push(serde_json::json!({
                        "vesicle": i, "area": m.area, "volume": m.volume,
                        "position0": m.positions.get(..3),
                        "tension0": m.tension.first(),
                        "velocity0": m.velocities.get(..3),
                        "tension_sum": m.tension.iter().sum::<f64>(),
                    }));
                }
            }
            samples.push(serde_json::json!({
                "step": p.step, "time": p.message.time, "log_time": vesipair::log::format::log_time(p.message.time),
                "r12": [r.x, r.y, r.z], "min_gap": p.message.min_gap, "vesicles": vesicles,
            }));
        }
    }
    Ok(serde_json::Value::Array(samples))
}

pub(crate) fn cmd_inspect(path: &Path, json: Option<&Path>) -> Result<()> {
    let log = Log::open(path)?;
    check_optional_output("--json", json)?;
    println!(
        "{}: {:.2} MB, {}",
        path.display(),
        log.file_bytes() as f64 / 1e6,
        if log.is_indexed() {
            "indexed (summary and chunk index present)"
        } else {
            "not indexed: recovered"
        }
    );
    if let Some(w) = log.warning() {
        println!("warning: {w}");
    }
    for d in log.damage() {
        println!("damaged: {d}");
    }
    let topics_found = log.topics()?;
    println!(
        "\n{:<22} {:<28} {:>9} {:>17} {:>23} {:>11}",
        "topic", "schema", "messages", "steps", "time (η a³/κ)", "kB/message"
    );
    for t in &topics_found {
        println!(
            "{:<22} {:<28} {:>9} {:>17} {:>23} {:>11.2}",
            t.topic,
            t.schema,
            t.messages,
            format!("{}..{}", t.first_step, t.last_step),
            format!("{:.5}..{:.5}", t.first_time, t.last_time),
            t.bytes as f64 / 1e3 / t.messages.max(1) as f64
        );
    }
    if topics_found.is_empty() {
        println!("(no messages)");
    }
    if let Ok(info) = log.frames::<v1::RunInfo>(topics::RUN, Selection::All) {
        if let Some(f) = info.last() {
            let i = &f.message;
            let r = i.r12_initial.unwrap_or_default();
            println!(
                "\nrun: {}; initial R12 = ({}, {}, {}) a, R0 = {:.5} a; checkpoints every {} steps, states every {}, viewer topics every {}",
                i.code_version, number(r.x), number(r.y), number(r.z), i.r0, i.checkpoint_every, i.record_every, i.viz_every
            );
        }
    }
    let lines = log.log_lines()?;
    if !lines.is_empty() {
        println!("\nlog lines (/log):");
        for l in &lines {
            println!(
                "  step {} (t = {:.5}) {}: {}",
                l.step,
                l.time,
                l.level.as_str(),
                l.text
            );
        }
    }
    for (name, m) in log.metadata_records() {
        println!("\nmetadata `{name}` ({} entries):", m.len());
        for (k, v) in m {
            println!("  {k} = {}", for_people(v));
        }
    }
    for a in log.attachments() {
        println!(
            "\nattachment `{}` ({}, {} bytes)",
            a.name,
            a.media_type,
            a.data.len()
        );
    }
    if let Some(out) = json {
        write_inspect_json(&log, &topics_found, &lines, path, out)?;
    }
    Ok(())
}

/// A metadata value for people: a real number at [`number`]'s precision (the `--json`
/// output keeps every digit), anything else as stored.
fn for_people(text: &str) -> String {
    match text.parse::<f64>() {
        Ok(x) if text.contains(['.', 'e']) => number(x),
        _ => text.to_string(),
    }
}

/// A metadata value (MCAP metadata are text) as the JSON value it spells: a number, a
/// boolean or a list where it is one (`1.03`, `false`, `[3, 3]`), else the text.
fn typed_value(text: &str) -> serde_json::Value {
    match serde_json::from_str::<serde_json::Value>(text) {
        Ok(
            v @ (serde_json::Value::Number(_)
            | serde_json::Value::Bool(_)
            | serde_json::Value::Array(_)),
        ) => v,
        _ => serde_json::Value::String(text.to_string()),
    }
}

pub(crate) fn write_inspect_json(
    log: &Log,
    topics_found: &[vesipair::log::reader::TopicSummary],
    log_lines: &[LogLine],
    path: &Path,
    out: &Path,
) -> Result<()> {
    let topics_json: Vec<serde_json::Value> = topics_found
        .iter()
        .map(|t| {
            serde_json::json!({
                "topic": t.topic, "schema": t.schema, "messages": t.messages,
                "first_step": t.first_step, "last_step": t.last_step,
                "first_time": t.first_time, "last_time": t.last_time,
            })
        })
        .collect();
    let metadata: BTreeMap<&str, BTreeMap<&str, serde_json::Value>> = log
        .metadata_records()
        .iter()
        .map(|(n, m)| {
            let typed = m
                .iter()
                .map(|(k, v)| (k.as_str(), typed_value(v)))
                .collect();
            (n.as_str(), typed)
        })
        .collect();
    let lines: Vec<serde_json::Value> = log_lines
        .iter()
        .map(|l| {
            serde_json::json!({
                "step": l.step, "time": l.time, "level": l.level.as_str(), "text": l.text,
            })
        })
        .collect();
    let attachments: Vec<serde_json::Value> = log
        .attachments()
        .iter()
        .map(|a| serde_json::json!({"name": a.name, "media_type": a.media_type, "bytes": a.data.len()}))
        .collect();
    let damage: Vec<serde_json::Value> = log
        .damage()
        .iter()
        .map(|d| {
            serde_json::json!({
                "chunk": d.chunk, "offset": d.offset, "topics": d.topics,
                "first_step": d.steps.0, "last_step": d.steps.1,
                "start_time": vesipair::log::format::sim_time(d.start_time),
                "end_time": vesipair::log::format::sim_time(d.end_time),
                "cause": d.cause,
            })
        })
        .collect();
    let v = serde_json::json!({
        "path": path.display().to_string(),
        "indexed": log.is_indexed(),
        "warning": log.warning(),
        "chunks": log.chunk_count(),
        "damaged_chunks": log.damage().len(),
        "damage": damage,
        "topics": topics_json,
        "metadata": metadata,
        "log_lines": lines,
        "attachments": attachments,
        "samples": inspect_samples(log)?,
    });
    std::fs::write(out, serde_json::to_string_pretty(&v)? + "\n")
        .with_context(|| format!("cannot write {}", out.display()))
}
