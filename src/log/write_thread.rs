//! The log's writer thread: it receives each step's encoded messages in one batch,
//! writes them into compressed chunks, and syncs complete chunks to the file at least
//! every `record.flush_seconds`, so that a killed run leaves them readable.

use super::writer::RecordError;
use mcap::records::{MessageHeader, Metadata};
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::{Duration, Instant};

/// What the log's writer thread reports when it has finished the file.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WriteStats {
    pub messages: u64,
    /// Uncompressed message payload (bytes).
    pub payload_bytes: u64,
    /// Size of the finished file (bytes).
    pub file_bytes: u64,
    /// Wall time the writer thread spent encoding, compressing and writing (s).
    pub busy_seconds: f64,
    /// CPU time of the writer thread over its whole life (s), where the platform can
    /// measure it ([`thread_cpu_seconds`]); 0 otherwise.
    pub cpu_seconds: f64,
}

/// CPU time consumed so far by the calling thread (s), from
/// `clock_gettime(CLOCK_THREAD_CPUTIME_ID)`; `None` where that clock is unavailable.
/// Unlike wall time it does not grow while the thread waits or is preempted, so it
/// measures what recording costs even on a busy machine.
pub fn thread_cpu_seconds() -> Option<f64> {
    #[cfg(unix)]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is a valid, writable timespec owned by this frame.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
        (rc == 0).then_some(t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// One encoded message for the writer thread.
pub(super) struct Message {
    pub channel: u16,
    pub step: u64,
    pub time_ns: u64,
    pub data: Vec<u8>,
}

/// Messages are handed to the writer thread in batches (one per step, or
/// [`BATCH_MESSAGES`] when copying a log), so it wakes once per step rather than once per
/// message: each wake-up takes a core from the solver's parallel loops.
pub(super) const BATCH_MESSAGES: usize = 64;

pub(super) enum Command {
    Messages(Vec<Message>),
    Metadata(Metadata),
    /// Finish the open chunk and hand it to the OS (it then survives the process), then
    /// acknowledge.
    Sync(SyncSender<()>),
    /// Acknowledge once every earlier command is written into the open chunk.
    Drain(SyncSender<()>),
}

/// Gives the calling (writer) thread the lowest scheduling priority, so that compression
/// runs in the solver's idle moments (its serial phases) instead of taking a core from
/// the parallel ones. Linux applies `setpriority(PRIO_PROCESS, tid)` to one thread; where
/// that fails the thread keeps the normal priority.
pub(super) fn lower_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: plain system calls on the calling thread's own id; no memory is shared.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, 19);
    }
}

pub(super) fn write_loop(
    mut writer: mcap::Writer<BufWriter<File>>,
    commands: Receiver<Command>,
    flush_every: Duration,
    path: PathBuf,
) -> Result<WriteStats, RecordError> {
    let write_err = |source| RecordError::Write {
        path: path.clone(),
        source,
    };
    let mut stats = WriteStats::default();
    let mut last_flush = Instant::now();
    let mut summary = None;
    for command in commands {
        let busy = Instant::now();
        match command {
            Command::Messages(batch) => {
                for m in batch {
                    let header = MessageHeader {
                        channel_id: m.channel,
                        sequence: u32::try_from(m.step).unwrap_or(u32::MAX),
                        log_time: m.time_ns,
                        publish_time: m.time_ns,
                    };
                    writer
                        .write_to_known_channel(&header, &m.data)
                        .map_err(write_err)?;
                    stats.messages += 1;
                    stats.payload_bytes += m.data.len() as u64;
                }
            }
            Command::Metadata(m) => summary = Some(m),
            Command::Sync(ack) => {
                writer.flush().map_err(write_err)?;
                last_flush = Instant::now();
                let _ = ack.send(());
            }
            Command::Drain(ack) => {
                let _ = ack.send(());
            }
        }
        if last_flush.elapsed() >= flush_every {
            writer.flush().map_err(write_err)?;
            last_flush = Instant::now();
        }
        stats.busy_seconds += busy.elapsed().as_secs_f64();
    }
    let busy = Instant::now();
    if let Some(m) = summary {
        writer.write_metadata(&m).map_err(write_err)?;
    }
    writer.finish().map_err(write_err)?;
    let io_err = |source| RecordError::Io {
        path: path.clone(),
        source,
    };
    let file = writer
        .into_inner()
        .into_inner()
        .map_err(|e| io_err(e.into_error()))?;
    file.sync_all().map_err(io_err)?;
    stats.busy_seconds += busy.elapsed().as_secs_f64();
    stats.cpu_seconds = thread_cpu_seconds().unwrap_or(0.0);
    // From the handle, not the path: a resumed log is renamed while being written.
    stats.file_bytes = file.metadata().map_err(io_err)?.len();
    Ok(stats)
}
