//! Reading run logs back: open an MCAP log (indexed, or recovered when it has no summary
//! or footer, e.g. after a crash), iterate typed frames per topic, select a step or time
//! range through the chunk index, and decode any message generically (prost-reflect).

use super::integrity::{self, ChunkDamage};
use crate::log::format::topics;
use mcap::read::Options;
use prost_reflect::{DescriptorPool, DynamicMessage};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A log could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    #[error("cannot open the log {path}: {source}")]
    Open {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is a directory, not a log file: give one of the .mcap files in it")]
    Directory { path: PathBuf },
    #[error("{path} is not an MCAP file ({detail})")]
    NotMcap { path: PathBuf, detail: String },
    #[error("{path}: {detail}")]
    Corrupt { path: PathBuf, detail: String },
    #[error("{path} has no topic {topic}: is it a vesipair log?")]
    MissingTopic { path: PathBuf, topic: String },
    #[error("{path}: cannot decode a message of {topic} at step {step}: {detail}")]
    Decode {
        path: PathBuf,
        topic: String,
        step: u64,
        detail: String,
    },
}

/// One message: its topic, step (`sequence`), `log_time` (ns) and encoded bytes.
#[derive(Debug, Clone)]
pub struct RawFrame {
    pub topic: String,
    pub schema: String,
    pub step: u64,
    pub log_time: u64,
    pub data: Vec<u8>,
}

/// One line of a run's `/log` topic.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    pub step: u64,
    /// Simulated time (η a³/κ).
    pub time: f64,
    pub level: super::format::LogLevel,
    pub text: String,
}

/// A decoded message with the step and time of its record.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame<T> {
    pub step: u64,
    /// `log_time` in simulation units (η a³/κ).
    pub time: f64,
    pub message: T,
}

/// Which messages to read: all, a step range or a time range (both inclusive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Selection {
    All,
    Steps(u64, u64),
    /// Simulation times (η a³/κ).
    Times(f64, f64),
}

/// An attachment of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct AttachmentInfo {
    pub name: String,
    pub media_type: String,
    pub data: Vec<u8>,
}

/// An open log.
pub struct Log {
    path: PathBuf,
    map: memmap2::Mmap,
    summary: Option<mcap::Summary>,
    warning: Option<String>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
    attachments: Vec<AttachmentInfo>,
    /// Chunks that did not read back intact (indexed logs; see [`super::integrity`]).
    damage: Vec<ChunkDamage>,
}

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

impl Log {
    /// Opens `path`. A log without a summary or footer (a killed run) is recovered: every
    /// complete chunk is read, and [`Log::warning`] says what was lost.
    pub fn open(path: &Path) -> Result<Log, ReplayError> {
        if path.is_dir() {
            return Err(ReplayError::Directory {
                path: path.to_path_buf(),
            });
        }
        let file = File::open(path).map_err(|source| ReplayError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        // SAFETY: the file is only read; a log being appended to by a running recorder
        // only grows, and the reader never trusts lengths beyond the mapped size.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|source| ReplayError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        if map.len() < MAGIC.len() || &map[..MAGIC.len()] != MAGIC {
            return Err(ReplayError::NotMcap {
                path: path.to_path_buf(),
                detail: format!("{} bytes, does not start with the MCAP magic", map.len()),
            });
        }
        let (summary, mut warning) = match mcap::Summary::read(&map) {
            Ok(Some(s)) if !s.chunk_indexes.is_empty() || s.stats.is_some() => (Some(s), None),
            Ok(_) => (
                None,
                Some("the log has no summary section (the run did not finish writing it); recovered by a linear scan".to_string()),
            ),
            Err(e) => (
                None,
                Some(format!("the log has no readable summary or footer ({e}): it was not finished (killed run?); recovered by a linear scan of its complete chunks")),
            ),
        };
        let mut log = Log {
            path: path.to_path_buf(),
            map,
            summary,
            warning: None,
            metadata: Vec::new(),
            attachments: Vec::new(),
            damage: Vec::new(),
        };
        if let Some(summary) = &log.summary {
            log.damage = integrity::verify(summary, &log.map);
        }
        if let Some(first) = log.damage.first() {
            let n = log.damage.len();
            let total = log.summary.as_ref().map_or(0, |s| s.chunk_indexes.len());
            let note =
                format!("{n} of {total} chunks are damaged and were skipped, the first: {first}");
            warning = Some(match warning.take() {
                Some(w) => format!("{w}; {note}"),
                None => note,
            });
        }
        if let Some(lost) = log.scan_records() {
            if log.summary.is_none() {
                let w = warning.take().unwrap_or_default();
                warning = Some(format!("{w}; the scan stopped at {lost}"));
            }
        }
        log.warning = warning;
        Ok(log)
    }

    /// Collects metadata and attachments by a linear scan of the records (chunks are
    /// skipped whole). Returns where the scan stopped early, if it did.
    fn scan_records(&mut self) -> Option<String> {
        let reader = match mcap::read::LinearReader::new_with_options(
            &self.map,
            Options::IgnoreEndMagic.into(),
        ) {
            Ok(r) => r,
            Err(e) => return Some(e.to_string()),
        };
        for record in reader {
            match record {
                Ok(mcap::records::Record::Metadata(m)) => {
                    self.metadata.push((m.name, m.metadata));
                }
                Ok(mcap::records::Record::Attachment { header, data, .. }) => {
                    self.attachments.push(AttachmentInfo {
                        name: header.name,
                        media_type: header.media_type,
                        data: data.into_owned(),
                    })
                }
                Ok(_) => {}
                Err(e) => return Some(format!("an incomplete last record, dropped ({e})")),
            }
        }
        None
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Why the log had to be recovered, if it had to.
    pub fn warning(&self) -> Option<&str> {
        self.warning.as_deref()
    }

    /// The chunks that did not read back intact: their messages are skipped by every
    /// read (empty for an intact log, and for a recovered one, whose scan stops at its
    /// first unreadable chunk instead).
    pub fn damage(&self) -> &[ChunkDamage] {
        &self.damage
    }

    /// Chunks in the chunk index (0 for a recovered log).
    pub fn chunk_count(&self) -> usize {
        self.summary.as_ref().map_or(0, |s| s.chunk_indexes.len())
    }

    /// Whether the log has its summary section (and so a chunk index).
    pub fn is_indexed(&self) -> bool {
        self.summary.is_some()
    }

    /// Size of the file (bytes).
    pub fn file_bytes(&self) -> u64 {
        self.map.len() as u64
    }

    /// Metadata record `name` (the last one of that name).
    pub fn metadata(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }

    /// How the run ended: the `status` of the [`super::format::SUMMARY_RECORD`] (`None`
    /// for a log that never got one, e.g. a killed run, or an unknown status).
    pub fn status(&self) -> Option<super::format::RunStatus> {
        self.metadata(super::format::SUMMARY_RECORD)
            .and_then(|m| m.get(super::format::STATUS_KEY))
            .and_then(|s| s.parse().ok())
    }

    /// All metadata records, in file order.
    pub fn metadata_records(&self) -> &[(String, BTreeMap<String, String>)] {
        &self.metadata
    }

    pub fn attachments(&self) -> &[AttachmentInfo] {
        &self.attachments
    }

    /// Every message selected by `selection` on `topic` (all topics if `None`), in file
    /// order. A step or time range reads only the chunks the chunk index places there;
    /// a recovered log is scanned.
    pub fn raw(
        &self,
        topic: Option<&str>,
        selection: Selection,
    ) -> Result<Vec<RawFrame>, ReplayError> {
        let mut out = Vec::new();
        self.scan(topic, selection, &mut |f| out.push(f))?;
        Ok(out)
    }

    /// Like [`Log::raw`], but hands each message to `visit` instead of collecting them:
    /// one pass over the log for readers that want several topics.
    pub fn scan(
        &self,
        topic: Option<&str>,
        selection: Selection,
        visit: &mut dyn FnMut(RawFrame),
    ) -> Result<(), ReplayError> {
        let keep = |m: &mcap::Message| {
            topic.is_none_or(|t| m.channel.topic == t)
                && match selection {
                    Selection::All => true,
                    Selection::Steps(a, b) => (a..=b).contains(&u64::from(m.sequence)),
                    Selection::Times(a, b) => {
                        let t = super::format::sim_time(m.log_time);
                        t >= a - 0.5e-9 && t <= b + 0.5e-9
                    }
                }
        };
        let mut push = |m: mcap::Message| {
            if keep(&m) {
                visit(RawFrame {
                    topic: m.channel.topic.clone(),
                    schema: m
                        .channel
                        .schema
                        .as_ref()
                        .map(|s| s.name.clone())
                        .unwrap_or_default(),
                    step: u64::from(m.sequence),
                    log_time: m.log_time,
                    data: m.data.into_owned(),
                });
            }
        };
        let corrupt = |e: mcap::McapError| ReplayError::Corrupt {
            path: self.path.clone(),
            detail: e.to_string(),
        };
        match (&self.summary, selection) {
            (Some(summary), Selection::Times(..) | Selection::Steps(..)) => {
                let (t0, t1) = self.time_window(selection);
                let wanted: Option<u16> = topic.and_then(|t| {
                    summary
                        .channels
                        .values()
                        .find(|c| c.topic == t)
                        .map(|c| c.id)
                });
                for index in &summary.chunk_indexes {
                    if index.message_end_time < t0 || index.message_start_time > t1 {
                        continue;
                    }
                    if let Some(id) = wanted {
                        if !index.message_index_offsets.contains_key(&id) {
                            continue;
                        }
                    }
                    if self.is_damaged(index) {
                        continue;
                    }
                    for m in summary.stream_chunk(&self.map, index).map_err(corrupt)? {
                        push(m.map_err(corrupt)?);
                    }
                }
            }
            (Some(summary), Selection::All) => {
                let mut chunks: Vec<&mcap::records::ChunkIndex> =
                    summary.chunk_indexes.iter().collect();
                chunks.sort_by_key(|c| c.chunk_start_offset);
                for index in chunks {
                    if self.is_damaged(index) {
                        continue;
                    }
                    for m in summary.stream_chunk(&self.map, index).map_err(corrupt)? {
                        push(m.map_err(corrupt)?);
                    }
                }
            }
            (None, _) => {
                let stream = mcap::MessageStream::new_with_options(
                    &self.map,
                    Options::IgnoreEndMagic | Options::ValidateChunkCrcs,
                )
                .map_err(corrupt)?;
                // A recovered log ends at its first incomplete record.
                for m in stream {
                    match m {
                        Ok(m) => push(m),
                        Err(_) => break,
                    }
                }
            }
        }
        Ok(())
    }

    fn is_damaged(&self, index: &mcap::records::ChunkIndex) -> bool {
        self.damage
            .iter()
            .any(|d| d.offset == index.chunk_start_offset)
    }

    /// The `log_time` window (ns) holding `selection`. The chunk index holds times only:
    /// a step range maps to times through the run's `time.dt` (metadata record `run`; the
    /// lower end through `min(dt, time.contact_dt)`, the step at a close passage, or the
    /// shortest step the step control allows when `time.tolerance` is on), widened
    /// by two steps, and the messages are then filtered by step exactly.
    fn time_window(&self, selection: Selection) -> (u64, u64) {
        match selection {
            Selection::All => (0, u64::MAX),
            Selection::Times(a, b) => (
                super::format::log_time(a).saturating_sub(1),
                super::format::log_time(b).saturating_add(1),
            ),
            Selection::Steps(a, b) => {
                let key = |k: &str| {
                    self.metadata(super::format::RUN_RECORD)
                        .and_then(|m| m.get(k))
                        .and_then(|v| v.parse::<f64>().ok())
                        .filter(|dt| *dt > 0.0)
                };
                let dt = key("time.dt");
                let smallest = match (dt, key("time.contact_dt")) {
                    (Some(dt), Some(close)) => Some(dt.min(close)),
                    (dt, _) => dt,
                };
                // under step control a step may be as short as the control allows
                let smallest = match key("time.tolerance") {
                    Some(_) => dt.map(|dt| dt * crate::sim::step_control::SMALLEST_STEP_FRACTION),
                    None => smallest,
                };
                match (dt, smallest) {
                    (Some(dt), Some(smallest)) => (
                        super::format::log_time((a as f64 - 2.0) * smallest),
                        super::format::log_time((b as f64 + 2.0) * dt),
                    ),
                    _ => (0, u64::MAX),
                }
            }
        }
    }

    /// Decoded messages of `topic` (type `T`), with their steps and times.
    pub fn frames<T: prost::Message + Default>(
        &self,
        topic: &str,
        selection: Selection,
    ) -> Result<Vec<Frame<T>>, ReplayError> {
        self.raw(Some(topic), selection)?
            .into_iter()
            .map(|f| {
                T::decode(f.data.as_slice())
                    .map(|message| Frame {
                        step: f.step,
                        time: super::format::sim_time(f.log_time),
                        message,
                    })
                    .map_err(|e| ReplayError::Decode {
                        path: self.path.clone(),
                        topic: topic.to_string(),
                        step: f.step,
                        detail: e.to_string(),
                    })
            })
            .collect()
    }

    /// The run's `/log` lines (warnings, notes, the error that ended a failed run), in
    /// order.
    pub fn log_lines(&self) -> Result<Vec<LogLine>, ReplayError> {
        Ok(self
            .frames::<foxglove::messages::Log>(topics::LOG, Selection::All)?
            .into_iter()
            .map(|f| LogLine {
                step: f.step,
                time: f.time,
                level: super::format::LogLevel::from_code(f.message.level),
                text: f.message.message,
            })
            .collect())
    }

    /// Like [`Log::frames`], but an error if the topic has no message at all.
    pub fn require<T: prost::Message + Default>(
        &self,
        topic: &str,
    ) -> Result<Vec<Frame<T>>, ReplayError> {
        let frames = self.frames(topic, Selection::All)?;
        if frames.is_empty() {
            return Err(ReplayError::MissingTopic {
                path: self.path.clone(),
                topic: topic.to_string(),
            });
        }
        Ok(frames)
    }

    /// Per topic: schema, message count, first and last step and time.
    pub fn topics(&self) -> Result<Vec<TopicSummary>, ReplayError> {
        let mut by: BTreeMap<String, TopicSummary> = BTreeMap::new();
        for f in self.raw(None, Selection::All)? {
            let t = super::format::sim_time(f.log_time);
            let e = by.entry(f.topic.clone()).or_insert_with(|| TopicSummary {
                topic: f.topic.clone(),
                schema: f.schema.clone(),
                messages: 0,
                first_step: f.step,
                last_step: f.step,
                first_time: t,
                last_time: t,
                bytes: 0,
            });
            e.messages += 1;
            e.first_step = e.first_step.min(f.step);
            e.last_step = e.last_step.max(f.step);
            e.first_time = e.first_time.min(t);
            e.last_time = e.last_time.max(t);
            e.bytes += f.data.len() as u64;
        }
        Ok(by.into_values().collect())
    }
}

/// What [`Log::topics`] reports of one topic.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicSummary {
    pub topic: String,
    pub schema: String,
    pub messages: u64,
    pub first_step: u64,
    pub last_step: u64,
    pub first_time: f64,
    pub last_time: f64,
    /// Uncompressed payload (bytes).
    pub bytes: u64,
}

/// Decodes messages of any protobuf schema from the schema data in the log.
#[derive(Default)]
pub struct DynamicDecoder {
    pools: HashMap<Vec<u8>, Arc<DescriptorPool>>,
}

impl DynamicDecoder {
    /// Decodes `data` as the message `schema_name` described by the serialized
    /// FileDescriptorSet `schema_data`.
    pub fn decode(
        &mut self,
        schema_name: &str,
        schema_data: &[u8],
        data: &[u8],
    ) -> Result<DynamicMessage, String> {
        let pool = match self.pools.get(schema_data) {
            Some(p) => p.clone(),
            None => {
                let p = Arc::new(DescriptorPool::decode(schema_data).map_err(|e| e.to_string())?);
                self.pools.insert(schema_data.to_vec(), p.clone());
                p
            }
        };
        let descriptor = pool
            .get_message_by_name(schema_name)
            .ok_or_else(|| format!("schema {schema_name} is not in its descriptor set"))?;
        DynamicMessage::decode(descriptor, data).map_err(|e| e.to_string())
    }
}

impl Log {
    /// Schema name and data of every channel's schema, by topic.
    pub fn schemas(&self) -> BTreeMap<String, (String, Vec<u8>)> {
        let mut out = BTreeMap::new();
        let mut add = |c: &mcap::Channel| {
            if let Some(s) = &c.schema {
                out.insert(c.topic.clone(), (s.name.clone(), s.data.to_vec()));
            }
        };
        match &self.summary {
            Some(s) => s.channels.values().for_each(|c| add(c)),
            None => {
                if let Ok(stream) = mcap::read::RawMessageStream::new_with_options(
                    &self.map,
                    Options::IgnoreEndMagic.into(),
                ) {
                    let mut stream = stream;
                    let mut seen = std::collections::HashSet::new();
                    while let Some(Ok(m)) = stream.next() {
                        if seen.insert(m.header.channel_id) {
                            if let Some(c) = stream.get_channel(m.header.channel_id) {
                                add(&c);
                            }
                        }
                    }
                }
            }
        }
        out
    }

    /// Topics a vesipair pair log must have.
    pub fn check_vesipair(&self) -> Result<(), ReplayError> {
        let schemas = self.schemas();
        for t in [topics::RUN, topics::PAIR, topics::SOLVER] {
            if !schemas.contains_key(t) {
                return Err(ReplayError::MissingTopic {
                    path: self.path.clone(),
                    topic: t.to_string(),
                });
            }
        }
        Ok(())
    }
}
