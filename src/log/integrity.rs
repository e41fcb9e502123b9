//! Chunk-by-chunk verification of an indexed log. Every chunk the summary indexes is
//! read back whole — decompressed, its CRC checked, every record parsed — before any of
//! its messages is trusted; a chunk that fails is reported with the topics and the steps
//! it held, and the reader skips it and reads the rest. (The MCAP crate's plain message
//! stream checks no CRC, so flipped bytes would otherwise pass silently, and one bad
//! chunk would end the stream.)

use mcap::records::ChunkIndex;
use std::fmt;

/// One chunk that did not read back intact.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkDamage {
    /// Position of the chunk among the log's chunks (0-based, file order).
    pub chunk: usize,
    /// Byte offset of the chunk record in the file.
    pub offset: u64,
    /// `log_time` range of its messages (ns), from the chunk index.
    pub start_time: u64,
    pub end_time: u64,
    /// Topics with messages in it, from the chunk index.
    pub topics: Vec<String>,
    /// Steps (`sequence`) whose messages it held, first and last inclusive (`None`: to
    /// the end of the log), bounded by the intact chunks around it.
    pub steps: (u64, Option<u64>),
    /// What failed.
    pub cause: String,
}

impl ChunkDamage {
    /// The steps as text: `12..=37`, or `12..` (to the end).
    pub fn step_range(&self) -> String {
        match self.steps {
            (a, Some(b)) => format!("{a}..={b}"),
            (a, None) => format!("{a}.."),
        }
    }
}

impl fmt::Display for ChunkDamage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "chunk {} (byte {}) is damaged ({}): steps {} of {} lost (t = {:.6} to {:.6})",
            self.chunk,
            self.offset,
            self.cause,
            self.step_range(),
            self.topics.join(", "),
            super::format::sim_time(self.start_time),
            super::format::sim_time(self.end_time),
        )
    }
}

/// The first and last `(log_time, sequence)` of an intact chunk's messages.
type Span = ((u64, u64), (u64, u64));

/// Reads every chunk of `summary` back from `map`; returns the damaged ones, in file
/// order.
pub(super) fn verify(summary: &mcap::Summary, map: &[u8]) -> Vec<ChunkDamage> {
    let mut chunks: Vec<&ChunkIndex> = summary.chunk_indexes.iter().collect();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    let read: Vec<Result<Option<Span>, String>> = chunks
        .iter()
        .map(|index| read_chunk(summary, map, index))
        .collect();
    let intact = |k: usize| read[k].as_ref().ok().copied().flatten();
    let mut damaged = Vec::new();
    for (k, index) in chunks.iter().enumerate() {
        let Err(cause) = &read[k] else {
            continue;
        };
        // a step whose messages straddle the chunk's edge is lost in part, so it counts
        let previous = (0..k).rev().find_map(intact).map(|(_, last)| last);
        let first = match previous {
            Some((time, seq)) if time == index.message_start_time => seq,
            Some((_, seq)) => seq + 1,
            None => 0,
        };
        let next = (k + 1..chunks.len())
            .find_map(intact)
            .map(|(first, _)| first);
        let last = next.map(|(time, seq)| {
            if time == index.message_end_time {
                seq
            } else {
                seq.saturating_sub(1)
            }
        });
        let topics = index
            .message_index_offsets
            .keys()
            .filter_map(|id| summary.channels.get(id).map(|c| c.topic.clone()))
            .collect();
        damaged.push(ChunkDamage {
            chunk: k,
            offset: index.chunk_start_offset,
            start_time: index.message_start_time,
            end_time: index.message_end_time,
            topics,
            steps: (first, last),
            cause: cause.clone(),
        });
    }
    damaged
}

/// Reads one chunk whole: the span of its messages (`None` if it has none), or why it
/// cannot be read.
fn read_chunk(
    summary: &mcap::Summary,
    map: &[u8],
    index: &ChunkIndex,
) -> Result<Option<Span>, String> {
    let mut span: Option<Span> = None;
    for m in summary.stream_chunk(map, index).map_err(describe)? {
        let m = m.map_err(describe)?;
        let here = (m.log_time, u64::from(m.sequence));
        span = Some(match span {
            None => (here, here),
            Some((first, _)) => (first, here),
        });
    }
    Ok(span)
}

fn describe(e: mcap::McapError) -> String {
    match e {
        mcap::McapError::BadChunkCrc { saved, calculated } => {
            format!("CRC mismatch: stored {saved:#010x}, computed {calculated:#010x}")
        }
        mcap::McapError::Io(io) => format!("cannot decompress it ({io})"),
        other => other.to_string(),
    }
}
