//! The run log: every step of a pair run as typed protobuf messages in an MCAP file,
//! plus Foxglove viewer topics. The [`Recorder`] is an [`Observer`] of the run loop; the
//! physics knows nothing of it.
//!
//! Conventions (docs/log-format.md): `log_time = publish_time = round(t · 1e9)` with `t`
//! the simulation time in η a³/κ, `sequence = step`, and every message carries its exact
//! step and time. The solver's thread builds and encodes a step's messages and hands them
//! over in one batch; compression and writing run on a writer thread.

use crate::config::{imposed_flow, LogCompression, Record, Scene};
use crate::log::proto::{self, v1};
use crate::mesh::geometry::Moments;
use crate::mesh::{Topology, Vec3};
use crate::sim::{Observer, ObserverError, State, StepReport};
use crate::wall::Wall;
use mcap::records::Metadata;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use super::convert;
use super::format::{
    log_time, topics, RunStatus, REASON_KEY, RUN_RECORD, SCENE_ATTACHMENT, STATUS_KEY,
    SUMMARY_RECORD,
};
pub use super::viz::TensionColors;
use super::write_thread::{lower_priority, write_loop, Command, Message, BATCH_MESSAGES};
pub use super::write_thread::{thread_cpu_seconds, WriteStats};

/// The log could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    #[error("cannot create the log {path}: {source}")]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write the log {path}: {source}")]
    Write {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("cannot write the log {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the log writer of {path} stopped unexpectedly")]
    WriterGone { path: PathBuf },
    #[error("cannot encode a {message} message: {detail}")]
    Encode { message: String, detail: String },
}

/// The `summary` metadata record of a run: `status` (complete, interrupted, failed),
/// `reason` (why a run that did not complete stopped) and, for a completed run, every
/// field of its [`crate::protocol::PairSummary`] as text.
pub fn summary_record(
    status: RunStatus,
    summary: Option<&crate::protocol::PairSummary>,
    reason: Option<&str>,
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert(STATUS_KEY.to_string(), status.as_str().to_string());
    if let Some(reason) = reason {
        m.insert(REASON_KEY.to_string(), reason.to_string());
    }
    if let Some(Ok(serde_json::Value::Object(fields))) = summary.map(serde_json::to_value) {
        m.extend(fields.into_iter().map(|(k, v)| (k, v.to_string())));
    }
    m
}

/// Channel ids, in registration order (the same for every log of a given scene).
#[derive(Debug, Clone)]
struct Channels {
    run: u16,
    pair: u16,
    solver: u16,
    log: u16,
    scene: u16,
    mesh: Vec<u16>,
    state: Vec<u16>,
    points: Vec<u16>,
    by_topic: BTreeMap<String, u16>,
}

/// Writes a pair run to an MCAP log; see the module documentation.
pub struct Recorder {
    path: PathBuf,
    /// How often and how the log is written (the scene's `[record]`).
    options: Record,
    channels: Channels,
    colors: TensionColors,
    sender: Option<SyncSender<Command>>,
    /// Messages not yet handed to the writer thread (see [`BATCH_MESSAGES`]).
    pending: Vec<Message>,
    writer: Option<JoinHandle<Result<WriteStats, RecordError>>>,
    x_end: f64,
    max_steps: u64,
    topologies: Vec<Option<Arc<Topology>>>,
    last_state_step: Option<u64>,
    warned_contact: bool,
    /// The scene's wall, drawn in `/scene`.
    wall: Option<Wall>,
}

impl Recorder {
    /// Creates the log at `path` (replacing any file there) for a run of `scene` with
    /// `n_vesicles` membranes; writes the run-parameters metadata record and the scene
    /// attachment, and registers every channel. Nothing of the run is written yet: see
    /// [`Recorder::begin`] (a new run) or [`Recorder::write_raw`] (a resumed one).
    pub fn create(
        path: &Path,
        scene: &Scene,
        n_vesicles: usize,
        colors: TensionColors,
    ) -> Result<Recorder, RecordError> {
        let options = scene.record.clone();
        let mut writer = open_writer(path, &options)?;
        write_run_records(&mut writer, path, scene, colors)?;
        let channels = register_channels(&mut writer, path, n_vesicles)?;

        let (sender, receiver) = sync_channel(64);
        let flush_every = Duration::from_secs_f64(options.flush_seconds);
        let thread_path = path.to_path_buf();
        let handle = std::thread::Builder::new()
            .name("vesipair-log".into())
            .spawn(move || {
                lower_priority();
                write_loop(writer, receiver, flush_every, thread_path)
            })
            .map_err(|source| RecordError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Recorder {
            path: path.to_path_buf(),
            options,
            channels,
            colors,
            sender: Some(sender),
            pending: Vec::new(),
            writer: Some(handle),
            x_end: scene.pair.x_end,
            max_steps: scene.time.max_steps,
            topologies: vec![None; n_vesicles],
            last_state_step: None,
            warned_contact: false,
            wall: imposed_flow(scene).wall(),
        })
    }

    /// Creates the log of a new pair run from `start` and records its beginning: the
    /// [`v1::RunInfo`], each mesh topology and the initial state (step 0).
    pub fn start_run(
        path: &Path,
        scene: &Scene,
        start: &crate::protocol::PairStart,
    ) -> Result<Recorder, RecordError> {
        let colors = TensionColors::for_state(&start.state);
        let mut recorder = Recorder::create(path, scene, start.state.vesicles.len(), colors)?;
        let info = v1::RunInfo {
            code_version: proto::code_version(),
            scene_toml: scene.to_toml_string(),
            r12_initial: Some(start.r12_initial.into()),
            r0: start.r0,
            checkpoint_every: scene.record.checkpoint_every,
            record_every: scene.record.every,
            viz_every: scene.record.viz_every,
            tension_color_min: colors.min,
            tension_color_max: colors.max,
        };
        recorder.begin(&info, &start.state)?;
        Ok(recorder)
    }

    /// Records the start of a new run: its [`v1::RunInfo`], each mesh topology, and the
    /// initial state (step 0).
    pub fn begin(&mut self, info: &v1::RunInfo, state: &State) -> Result<(), RecordError> {
        let t = log_time(state.time);
        self.send(self.channels.run, state.step, t, info);
        let moments = moments_of(state);
        self.record_state(state, None, &moments);
        self.record_viz(state, &moments);
        self.hand_over()
    }

    /// Copies one message of an earlier log of the same run (same topics) verbatim.
    pub fn write_raw(
        &mut self,
        topic: &str,
        step: u64,
        time_ns: u64,
        data: Vec<u8>,
    ) -> Result<(), RecordError> {
        let Some(&channel) = self.channels.by_topic.get(topic) else {
            return Ok(());
        };
        self.queue(channel, step, time_ns, data);
        if self.pending.len() >= BATCH_MESSAGES {
            self.hand_over()?;
        }
        Ok(())
    }

    /// Writes everything sent so far through to the file (it then survives a killed
    /// process) before returning.
    pub fn sync(&mut self) -> Result<(), RecordError> {
        self.acknowledged(Command::Sync)
    }

    /// Waits until the writer thread has taken in every message sent so far (without
    /// finishing the open chunk): for benchmarks that must not let the writer's work
    /// spill into what they time next.
    pub fn drain(&mut self) -> Result<(), RecordError> {
        self.acknowledged(Command::Drain)
    }

    /// Sends the command `make(ack)` and waits for the writer thread's acknowledgement; if
    /// the thread has stopped, returns its error.
    fn acknowledged(&mut self, make: fn(SyncSender<()>) -> Command) -> Result<(), RecordError> {
        self.hand_over()?;
        let (ack, done) = sync_channel(1);
        let sent = self
            .sender
            .as_ref()
            .is_some_and(|s| s.send(make(ack)).is_ok());
        if sent && done.recv().is_ok() {
            return Ok(());
        }
        match self.join() {
            Err(e) => Err(e),
            Ok(_) => Err(RecordError::WriterGone {
                path: self.path.clone(),
            }),
        }
    }

    /// Marks `state` as already recorded (a resumed run starts from a recorded state).
    pub fn mark_recorded(&mut self, state: &State) {
        self.last_state_step = Some(state.step);
        for (i, v) in state.vesicles.iter().enumerate() {
            self.topologies[i] = Some(v.mesh.topology.clone());
        }
    }

    /// Records a warning or error as `foxglove.Log` at simulation time `time`.
    pub fn log(&mut self, level: LogLevel, step: u64, time: f64, message: &str) {
        let msg = foxglove::messages::Log {
            timestamp: Some(super::viz::timestamp(time)),
            level: level as i32,
            message: message.to_string(),
            name: "vesipair".into(),
            file: String::new(),
            line: 0,
        };
        // A log line that cannot be written is reported by `finish`.
        self.send(self.channels.log, step, log_time(time), &msg);
        let _ = self.hand_over();
    }

    /// Writes the final state if not yet recorded and the `summary` metadata record, then
    /// finishes the file (summary section, footer) and waits for it to reach the disk.
    pub fn finish(
        mut self,
        state: Option<&State>,
        summary: BTreeMap<String, String>,
    ) -> Result<WriteStats, RecordError> {
        if let Some(state) = state {
            if self.last_state_step != Some(state.step) {
                self.record_state(state, None, &moments_of(state));
            }
        }
        self.hand_over()?;
        if let Some(sender) = self.sender.take() {
            // An error here means the writer already stopped; its error follows below.
            let _ = sender.send(Command::Metadata(Metadata {
                name: SUMMARY_RECORD.into(),
                metadata: summary,
            }));
        }
        self.join()
    }

    fn join(&mut self) -> Result<WriteStats, RecordError> {
        self.sender = None;
        match self.writer.take() {
            Some(handle) => handle.join().map_err(|_| RecordError::WriterGone {
                path: self.path.clone(),
            })?,
            None => Err(RecordError::WriterGone {
                path: self.path.clone(),
            }),
        }
    }

    /// Queues `data` for the writer thread (sent by [`Recorder::hand_over`]).
    fn queue(&mut self, channel: u16, step: u64, time_ns: u64, data: Vec<u8>) {
        self.pending.push(Message {
            channel,
            step,
            time_ns,
            data,
        });
    }

    /// Hands the queued messages to the writer thread; if the thread has stopped, returns
    /// its error.
    fn hand_over(&mut self) -> Result<(), RecordError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let batch = std::mem::take(&mut self.pending);
        let delivered = match &self.sender {
            Some(s) => s.send(Command::Messages(batch)).is_ok(),
            None => false,
        };
        if delivered {
            return Ok(());
        }
        match self.join() {
            Err(e) => Err(e),
            Ok(_) => Err(RecordError::WriterGone {
                path: self.path.clone(),
            }),
        }
    }

    fn send(&mut self, channel: u16, step: u64, time_ns: u64, message: &impl prost::Message) {
        self.queue(channel, step, time_ns, message.encode_to_vec());
    }

    fn record_state(
        &mut self,
        state: &State,
        velocities: Option<&[Vec<Vec3>]>,
        moments: &[Moments],
    ) {
        let t = log_time(state.time);
        for ((i, v), g) in state.vesicles.iter().enumerate().zip(moments) {
            let topology = &v.mesh.topology;
            let known = self.topologies[i]
                .as_ref()
                .is_some_and(|t| Arc::ptr_eq(t, topology));
            if !known {
                self.topologies[i] = Some(topology.clone());
                let mesh = convert::mesh_topology(i, state.step, v);
                self.send(self.channels.mesh[i], state.step, t, &mesh);
            }
            let message = convert::vesicle_state(
                i,
                (state.step, state.time),
                v,
                velocities.and_then(|u| u.get(i)).map(Vec::as_slice),
                g,
            );
            self.send(self.channels.state[i], state.step, t, &message);
        }
        self.last_state_step = Some(state.step);
    }

    fn record_viz(&mut self, state: &State, moments: &[Moments]) {
        let t = log_time(state.time);
        let scene = super::viz::scene_update(state, moments, &self.colors, self.wall.as_ref());
        self.send(self.channels.scene, state.step, t, &scene);
        for (i, v) in state.vesicles.iter().enumerate() {
            let cloud = super::viz::point_cloud(v, state.time, &self.colors);
            self.send(self.channels.points[i], state.step, t, &cloud);
        }
    }

    fn record_step(&mut self, state: &State, report: &StepReport) -> Result<(), RecordError> {
        let step = report.step;
        let t = log_time(report.time);
        let o = &self.options;
        // The last step of a run (R12.x past x_end, or the step cap) is always recorded.
        // each membrane's geometry once (R12 from it is bitwise State::r12)
        let moments = moments_of(state);
        let r12 = r12_of(&moments);
        let last = r12.x >= self.x_end || step >= self.max_steps;
        if step % o.every == 0 || step % o.checkpoint_every == 0 || last {
            self.record_state(state, Some(&report.velocities), &moments);
        }
        let pair = convert::pair_state(report, r12);
        self.send(self.channels.pair, step, t, &pair);
        let solver = convert::solver_stats(report);
        self.send(self.channels.solver, step, t, &solver);
        if step % self.options.viz_every == 0 {
            self.record_viz(state, &moments);
        }
        if report.separations > 0 {
            let text = format!(
                "step {step}: the non-penetration step moved {} vertices (gap {:.4} a); the gap is below the mesh resolution",
                report.separations, report.min_gap
            );
            self.log(LogLevel::Warning, step, report.time, &text);
        }
        if report.contact_pairs > 0 && !self.warned_contact {
            self.warned_contact = true;
            let text = format!(
                "step {step}: contact repulsion active (gap {:.4} a, {} vertex pairs in range)",
                report.min_gap, report.contact_pairs
            );
            self.log(LogLevel::Info, step, report.time, &text);
        }
        self.hand_over()
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // Dropped without `finish` (an error path): still close the file properly.
        if self.writer.is_some() {
            let _ = self.join();
        }
    }
}

impl Observer for Recorder {
    fn observe(&mut self, state: &State, report: &StepReport) -> Result<(), ObserverError> {
        self.record_step(state, report)
            .map_err(|e| ObserverError(Box::new(e)))
    }
}

pub use super::format::LogLevel;

fn moments_of(state: &State) -> Vec<Moments> {
    state.vesicles.iter().map(|v| v.moments()).collect()
}

/// `C2 − C1` from the membranes' moments (zero for one membrane), as [`State::r12`].
fn r12_of(moments: &[Moments]) -> Vec3 {
    match moments {
        [a, b, ..] => b.centroid - a.centroid,
        _ => Vec3::zeros(),
    }
}

/// The MCAP writer of a log file.
type McapWriter = mcap::Writer<BufWriter<File>>;

fn write_error(path: &Path) -> impl Fn(mcap::McapError) -> RecordError + '_ {
    move |source| RecordError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Creates the file at `path` and its MCAP writer with the chunk compression of
/// `options` (1 MiB chunks).
fn open_writer(path: &Path, options: &Record) -> Result<McapWriter, RecordError> {
    let file = File::create(path).map_err(|source| RecordError::Create {
        path: path.to_path_buf(),
        source,
    })?;
    mcap::WriteOptions::new()
        .compression(match options.compression {
            LogCompression::Zstd => Some(mcap::Compression::Zstd),
            LogCompression::Lz4 => Some(mcap::Compression::Lz4),
            LogCompression::None => None,
        })
        .compression_level(match options.compression {
            LogCompression::Zstd => options.compression_level,
            // lz4's fast mode
            _ => 0,
        })
        .compression_threads(0)
        .chunk_size(Some(1 << 20))
        .profile("")
        .library(proto::code_version())
        .create(BufWriter::with_capacity(1 << 20, file))
        .map_err(write_error(path))
}

/// Writes the run-parameters metadata record (every scene key, the code version, the
/// time mapping, units and the tension colour range) and the scene attachment.
fn write_run_records(
    writer: &mut McapWriter,
    path: &Path,
    scene: &Scene,
    colors: TensionColors,
) -> Result<(), RecordError> {
    let write_err = write_error(path);
    let mut parameters = crate::config::scene_keys(scene);
    parameters.insert("code_version".into(), proto::code_version());
    parameters.insert(
        "time_mapping".into(),
        "log_time = publish_time = round(t * 1e9) ns, t in units of eta a^3/kappa (1 unit shown as 1 s); sequence = step".into(),
    );
    parameters.insert(
        "units".into(),
        "length a, time eta a^3/kappa, velocity kappa/(eta a^2), tension kappa/a^2".into(),
    );
    parameters.insert(
        "tension_color_range".into(),
        format!(
            "{} .. {} kappa/a^2 (blue at min, red at max)",
            colors.min, colors.max
        ),
    );
    writer
        .write_metadata(&Metadata {
            name: RUN_RECORD.into(),
            metadata: parameters,
        })
        .map_err(&write_err)?;
    let scene_toml = scene.to_toml_string();
    writer
        .attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: SCENE_ATTACHMENT.into(),
            media_type: "application/toml".into(),
            data: std::borrow::Cow::Borrowed(scene_toml.as_bytes()),
        })
        .map_err(write_err)
}

/// Registers the schemas and every channel of a run with `n_vesicles` membranes.
fn register_channels(
    writer: &mut McapWriter,
    path: &Path,
    n_vesicles: usize,
) -> Result<Channels, RecordError> {
    let write_err = write_error(path);
    let mut schema = |name: &str| {
        writer
            .add_schema(
                &format!("{}.{name}", proto::PACKAGE),
                "protobuf",
                proto::DESCRIPTOR_SET,
            )
            .map_err(&write_err)
    };
    let run_schema = schema("RunInfo")?;
    let mesh_schema = schema("MeshTopology")?;
    let state_schema = schema("VesicleState")?;
    let pair_schema = schema("PairState")?;
    let solver_schema = schema("SolverStats")?;
    let mut foxglove_schema = |s: Option<foxglove::Schema>| -> Result<u16, RecordError> {
        let s = s.ok_or_else(|| RecordError::Encode {
            message: "foxglove".into(),
            detail: "the foxglove crate returned no schema".into(),
        })?;
        writer
            .add_schema(&s.name, &s.encoding, &s.data)
            .map_err(&write_err)
    };
    use foxglove::Encode as _;
    let log_schema = foxglove_schema(foxglove::messages::Log::get_schema())?;
    let scene_schema = foxglove_schema(foxglove::messages::SceneUpdate::get_schema())?;
    let points_schema = foxglove_schema(foxglove::messages::PointCloud::get_schema())?;

    let mut by_topic = BTreeMap::new();
    let mut channel = |schema_id: u16, topic: String| -> Result<u16, RecordError> {
        let id = writer
            .add_channel(schema_id, &topic, "protobuf", &BTreeMap::new())
            .map_err(&write_err)?;
        by_topic.insert(topic, id);
        Ok(id)
    };
    let run = channel(run_schema, topics::RUN.into())?;
    let pair = channel(pair_schema, topics::PAIR.into())?;
    let solver = channel(solver_schema, topics::SOLVER.into())?;
    let log = channel(log_schema, topics::LOG.into())?;
    let scene_channel = channel(scene_schema, topics::SCENE.into())?;
    let mut mesh = Vec::new();
    let mut state = Vec::new();
    let mut points = Vec::new();
    for i in 0..n_vesicles {
        mesh.push(channel(mesh_schema, topics::mesh(i))?);
        state.push(channel(state_schema, topics::state(i))?);
        points.push(channel(points_schema, topics::points(i))?);
    }
    Ok(Channels {
        run,
        pair,
        solver,
        log,
        scene: scene_channel,
        mesh,
        state,
        points,
        by_topic,
    })
}
