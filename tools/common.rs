//! What every offline tool shares: the `--allow-gaps` option, opening a run log with its
//! warnings, and writing CSV, JSON and SVG outputs.
#![allow(dead_code)]

use anyhow::{Context, Result};
use std::path::Path;
use vesipair::log::runlog::RunLog;

/// Restores the default SIGPIPE action, so that output piped into `head` ends the tool
/// quietly instead of a panic in `println!`.
pub fn quiet_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: sets a signal disposition to its default before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The option every tool has for a log with damaged chunks.
#[derive(clap::Args)]
pub struct GapOption {
    /// Compute over the intact chunks of a log with damaged chunks (reported on stderr);
    /// without it such a log is refused.
    #[arg(long)]
    pub allow_gaps: bool,
}

/// Opens the run log at `path` as a [`RunLog`] (refused if it has damaged chunks, unless
/// `allow_gaps`), and prints on stderr what the tool's results will lack: the recovery
/// warning of a truncated log, or each damaged chunk (whose messages every read skips).
pub fn open_run(path: &Path, allow_gaps: bool) -> Result<RunLog> {
    let run = RunLog::open(path, allow_gaps)?;
    let damage = run.log().damage();
    if damage.is_empty() {
        if let Some(w) = run.warning() {
            eprintln!("warning: {}: {w}", path.display());
        }
    }
    // the warning of a log with damaged chunks only names the first of them
    for d in damage {
        eprintln!("warning: {}: {d}", path.display());
    }
    Ok(run)
}

/// Writes `text` to `path`, naming the file in any error.
pub fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// Writes a CSV file: a header line and one line per row.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut text = header.join(",");
    text.push('\n');
    for r in rows {
        text.push_str(&r.join(","));
        text.push('\n');
    }
    write(path, &text)
}

/// Writes pretty JSON.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    write(path, &(serde_json::to_string_pretty(value)? + "\n"))
}

/// `(min, max)` of `values` padded by 5 % (a unit range if empty or flat).
pub fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    (lo - pad, hi + pad)
}

/// At most about `max` of `points`, evenly spread, first and last kept: chart series stay
/// small files whatever the run length.
pub fn thin<T: Clone>(points: &[T], max: usize) -> Vec<T> {
    let stride = points.len().div_ceil(max.max(1)).max(1);
    let mut out: Vec<T> = points.iter().step_by(stride).cloned().collect();
    if let Some(last) = points.last() {
        if (points.len() - 1) % stride != 0 {
            out.push(last.clone());
        }
    }
    out
}

/// Distinct colours for chart series.
pub const PALETTE: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];
