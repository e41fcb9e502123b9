//! Recorder → log → reader round trips on a short level-2 pair.
use super::format::topics;
use super::reader::*;
use crate::config::step_params;
use crate::config::Scene;
use crate::log::proto::v1;
use crate::log::writer::{Recorder, TensionColors};
use crate::mesh::Vec3;
use crate::protocol::{initial_vesicle, place_pair};
use crate::sim::{Observer, Simulation};
use std::collections::BTreeMap;
use std::path::PathBuf;

struct TempFile(PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Records `steps` steps with states every 3 steps, viewer topics every 5, checkpoints
/// every 10, and a chunk per message (so that range selection has chunks to skip).
fn recorded_log(name: &str, steps: u64) -> (TempFile, Vec<v1::PairState>) {
    recorded_log_with(name, steps, &[])
}

/// [`recorded_log`] with further scene overrides.
fn recorded_log_with(name: &str, steps: u64, extra: &[&str]) -> (TempFile, Vec<v1::PairState>) {
    let path = std::env::temp_dir().join(format!("vesipair-{name}-{}.mcap", std::process::id()));
    let set: Vec<String> = [
        "vesicle.mesh_level=2",
        "pair.x0=-3",
        "record.every=3",
        "record.viz_every=5",
        "record.checkpoint_every=10",
        "record.flush_seconds=1e-9",
    ]
    .iter()
    .chain(extra)
    .map(|s| s.to_string())
    .collect();
    let scene = Scene::from_toml_str(Scene::DEFAULT_TOML, &set).expect("scene");
    let v = initial_vesicle(&scene, 0).expect("mesh");
    let state = place_pair(&v, &v, Vec3::new(-3.0, 0.5, 0.0));
    let mut recorder =
        Recorder::create(&path, &scene, 2, TensionColors::for_state(&state)).expect("log created");
    recorder
        .begin(&v1::RunInfo::default(), &state)
        .expect("begin");
    let mut sim = Simulation::new(state, step_params(&scene));
    let mut pairs = Vec::new();
    for _ in 0..steps {
        let report = sim.step().expect("stable");
        recorder.observe(&sim.state, &report).expect("recorded");
        pairs.push(v1::PairState {
            step: report.step,
            time: report.time,
            r12: Some(sim.state.r12().into()),
            min_gap: report.min_gap,
            contact_pairs: report.contact_pairs as u32,
        });
    }
    recorder
        .finish(None, BTreeMap::new())
        .expect("log finished");
    (TempFile(path), pairs)
}

#[test]
fn a_recorded_log_reads_back_exactly_and_by_range() {
    let (file, pairs) = recorded_log("roundtrip", 24);
    let log = Log::open(&file.0).expect("opens");
    assert!(log.is_indexed() && log.warning().is_none());
    let read: Vec<v1::PairState> = log
        .frames::<v1::PairState>(topics::PAIR, Selection::All)
        .expect("decodes")
        .into_iter()
        .map(|f| f.message)
        .collect();
    assert_eq!(read, pairs, "every /pair message back, bit for bit");

    let steps = |topic: &str, sel| -> Vec<u64> {
        log.raw(Some(topic), sel)
            .expect("reads")
            .iter()
            .map(|f| f.step)
            .collect()
    };
    // states: step 0, every 3rd, the checkpoints 10 and 20
    assert_eq!(
        steps(&topics::state(0), Selection::All),
        vec![0, 3, 6, 9, 10, 12, 15, 18, 20, 21, 24]
    );
    assert_eq!(steps(topics::SCENE, Selection::All), vec![0, 5, 10, 15, 20]);
    assert_eq!(
        steps(topics::PAIR, Selection::Steps(7, 12)),
        (7..=12).collect::<Vec<_>>()
    );
    let t = |k: usize| pairs[k - 1].time;
    assert_eq!(
        steps(topics::PAIR, Selection::Times(t(5), t(8))),
        (5..=8).collect::<Vec<_>>()
    );

    // generic decoding from the schema stored in the log
    let schemas = log.schemas();
    let (name, data) = &schemas[topics::PAIR];
    assert_eq!(name, "vesipair.v1.PairState");
    let raw = &log
        .raw(Some(topics::PAIR), Selection::Steps(4, 4))
        .expect("reads")[0];
    let message = DynamicDecoder::default()
        .decode(name, data, &raw.data)
        .expect("decodes");
    let r12 = message.get_field_by_name("r12").expect("r12");
    let y = r12
        .as_message()
        .and_then(|m| m.get_field_by_name("y"))
        .and_then(|y| y.as_f64())
        .expect("r12.y");
    assert_eq!(y, pairs[3].r12.unwrap_or_default().y);
    let (scene_schema, scene_data) = &schemas[topics::SCENE];
    let raw = &log
        .raw(Some(topics::SCENE), Selection::Steps(5, 5))
        .expect("reads")[0];
    let scene = DynamicDecoder::default()
        .decode(scene_schema, scene_data, &raw.data)
        .expect("foxglove schema decodes");
    let entities = scene.get_field_by_name("entities").expect("entities");
    assert_eq!(entities.as_list().map(|l| l.len()), Some(3));
}

#[test]
fn a_truncated_log_is_recovered_with_a_warning() {
    let (file, pairs) = recorded_log("truncated", 12);
    let bytes = std::fs::read(&file.0).expect("read");
    let cut = TempFile(file.0.with_extension("cut.mcap"));
    std::fs::write(&cut.0, &bytes[..bytes.len() * 3 / 5]).expect("write");
    let log = Log::open(&cut.0).expect("opens");
    assert!(!log.is_indexed());
    let warning = log.warning().expect("warns");
    println!("{warning}");
    let read = log
        .frames::<v1::PairState>(topics::PAIR, Selection::All)
        .expect("complete chunks decode");
    assert!(
        !read.is_empty() && read.len() < pairs.len(),
        "{} of {}",
        read.len(),
        pairs.len()
    );
    for (f, p) in read.iter().zip(&pairs) {
        assert_eq!(&f.message, p, "a recovered prefix, exactly");
    }
    assert!(
        log.metadata("run").is_some(),
        "the run parameters come first"
    );
    assert!(log.attachments().iter().any(|a| a.name == "scene.toml"));
}

#[test]
fn a_file_that_is_not_mcap_is_named_in_the_error() {
    let path = std::env::temp_dir().join(format!("vesipair-junk-{}.mcap", std::process::id()));
    std::fs::write(&path, b"hello").expect("write");
    let file = TempFile(path);
    match Log::open(&file.0) {
        Err(ReplayError::NotMcap { path, .. }) => assert_eq!(path, file.0),
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("junk accepted"),
    }
}

/// Each chunk's steps, from the intact file.
fn chunk_steps(bytes: &[u8]) -> Vec<(u64, BTreeMap<u64, ()>, Vec<String>)> {
    let summary = mcap::Summary::read(bytes)
        .expect("summary")
        .expect("indexed");
    let mut chunks: Vec<_> = summary.chunk_indexes.iter().collect();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    chunks
        .iter()
        .map(|index| {
            let mut steps = BTreeMap::new();
            let mut topics = std::collections::BTreeSet::new();
            for m in summary.stream_chunk(bytes, index).expect("chunk") {
                let m = m.expect("message");
                steps.insert(u64::from(m.sequence), ());
                topics.insert(m.channel.topic.clone());
            }
            (
                index.chunk_start_offset,
                steps,
                topics.into_iter().collect(),
            )
        })
        .collect()
}

/// Flipped bytes in one chunk: an LZ4 chunk (its decompression fails) and an
/// uncompressed one (only its CRC shows the damage).
#[test]
fn a_damaged_chunk_is_reported_with_its_steps_and_topics_and_skipped() {
    for compression in ["lz4", "none"] {
        let setting = format!("record.compression={compression}");
        let (file, pairs) = recorded_log_with(&format!("damaged-{compression}"), 24, &[&setting]);
        damaged_chunk_case(&file, &pairs, compression);
    }
}

fn damaged_chunk_case(file: &TempFile, pairs: &[v1::PairState], compression: &str) {
    let intact = std::fs::read(&file.0).expect("read");
    let chunks = chunk_steps(&intact);
    assert!(chunks.len() > 10, "{} chunks", chunks.len());
    // a chunk in the middle that holds a /pair message
    let (k, (offset, steps, topics)) = chunks
        .iter()
        .enumerate()
        .skip(chunks.len() / 2)
        .find(|(_, c)| c.2.iter().any(|t| t == topics::PAIR))
        .expect("a chunk with /pair");
    let (first, last) = (
        *steps.keys().next().expect("steps"),
        *steps.keys().last().expect("steps"),
    );
    for flips in [3usize, 200] {
        let mut bytes = intact.clone();
        // inside the chunk's compressed records, past its header
        let at = *offset as usize + 80;
        for b in &mut bytes[at..at + flips] {
            *b ^= 0x5a;
        }
        std::fs::write(&file.0, &bytes).expect("write");
        let log = Log::open(&file.0).expect("opens");
        let damage = log.damage();
        println!(
            "{flips} bytes flipped: {}",
            log.warning().unwrap_or("no warning")
        );
        assert_eq!(damage.len(), 1, "{damage:?}");
        let d = &damage[0];
        assert_eq!((d.chunk, d.offset), (k, *offset));
        assert_eq!(&d.topics, topics);
        // the chunk's own steps lie inside the range, which reaches no further than its
        // neighbours' messages
        let (a, b) = (d.steps.0, d.steps.1.expect("chunks follow"));
        assert!(
            a <= first && b >= last,
            "{a}..={b} against {first}..={last}"
        );
        assert!(
            b - a <= last - first + 2,
            "{a}..={b} against {first}..={last}"
        );
        assert!(log.warning().is_some_and(|w| w.contains("damaged")));
        if compression == "none" && flips == 3 {
            // payload bytes: the records still parse, the CRC does not match
            assert!(d.cause.contains("CRC"), "{}", d.cause);
        }
        // a tool refuses to compute over the gap unless asked
        let refused = super::runlog::RunLog::open(&file.0, false)
            .err()
            .map(|e| e.to_string());
        assert!(
            refused
                .as_deref()
                .is_some_and(|e| e.contains("--allow-gaps")),
            "{refused:?}"
        );
        assert!(super::runlog::RunLog::open(&file.0, true).is_ok());
        // every other /pair message reads back exactly
        let read: Vec<v1::PairState> = log
            .frames::<v1::PairState>(topics::PAIR, Selection::All)
            .expect("the rest decodes")
            .into_iter()
            .map(|f| f.message)
            .collect();
        let expected: Vec<v1::PairState> = pairs
            .iter()
            .filter(|p| !steps.contains_key(&p.step))
            .cloned()
            .collect();
        assert_eq!(read, expected);
    }
}
