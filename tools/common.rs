//! What every offline tool shares: opening a log with its recovery warning, and writing
//! CSV, JSON and SVG outputs.
#![allow(dead_code)]

use anyhow::{Context, Result};
use std::path::Path;
use vesipair::log::reader::Log;

/// Restores the default SIGPIPE action, so that output piped into `head` ends the tool
/// quietly instead of a panic in `println!`.
pub fn quiet_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: sets a signal disposition to its default before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Opens `path`, printing the recovery warning of a truncated log, and checks that it is
/// a vesipair pair log.
pub fn open_log(path: &Path) -> Result<Log> {
    let log = Log::open(path)?;
    if let Some(w) = log.warning() {
        eprintln!("warning: {}: {w}", path.display());
    }
    log.check_vesipair()
        .with_context(|| format!("{} is not a vesipair run log", path.display()))?;
    Ok(log)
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

/// R12 along a run: the initial R12 of `/run` (step 0, gap unknown: ∞) followed by
/// every `/pair` message.
pub fn pair_samples(log: &Log) -> Result<Vec<vesipair::analysis::displacement::PairSample>> {
    use vesipair::analysis::displacement::PairSample;
    use vesipair::log::format::topics;
    use vesipair::log::proto::v1;
    let info = run_info(log)?;
    let r = info.r12_initial.unwrap_or_default();
    let mut out = vec![PairSample {
        step: 0,
        time: 0.0,
        r12: [r.x, r.y, r.z],
        min_gap: f64::INFINITY,
    }];
    for f in log.require::<v1::PairState>(topics::PAIR)? {
        let p = f.message;
        let r = p.r12.unwrap_or_default();
        out.push(PairSample {
            step: p.step,
            time: p.time,
            r12: [r.x, r.y, r.z],
            min_gap: p.min_gap,
        });
    }
    Ok(out)
}

/// The run's `/run` record.
pub fn run_info(log: &Log) -> Result<vesipair::log::proto::v1::RunInfo> {
    use vesipair::log::format::topics;
    use vesipair::log::proto::v1;
    log.require::<v1::RunInfo>(topics::RUN)?
        .pop()
        .map(|f| f.message)
        .with_context(|| format!("{}: no /run record", log.path().display()))
}

/// A scene parameter of the run (metadata record `run`), parsed as a number.
pub fn run_number(log: &Log, key: &str) -> Result<f64> {
    log.metadata("run")
        .and_then(|m| m.get(key))
        .and_then(|v| v.parse::<f64>().ok())
        .with_context(|| format!("{}: run parameter {key} missing", log.path().display()))
}

/// Whether the run finished (metadata `summary` status `complete`).
pub fn completed(log: &Log) -> bool {
    log.metadata("summary")
        .and_then(|m| m.get("status"))
        .is_some_and(|s| s == "complete")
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
