//! What every offline tool shares: the `--allow-gaps` option, the report of an error,
//! opening a run log with its warnings, refusing a run given twice, and writing CSV, JSON
//! and SVG outputs.
#![allow(dead_code)]

use anyhow::{bail, Context, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vesipair::log::runlog::RunLog;

/// The end of a tool's `main`: the error of `result`, if any, said once on stderr
/// (`error: …`, then each cause it does not already quote) and a failing exit code.
pub fn exit(result: Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let e: &(dyn std::error::Error + 'static) = e.as_ref();
            vesipair::cli::print_error(e);
            ExitCode::FAILURE
        }
    }
}

/// Checks, before any work, every output file given (`(option, path)`): a result must
/// not be computed only to be lost to a missing folder.
pub fn check_outputs(outputs: &[(&str, Option<&Path>)]) -> Result<()> {
    for (option, path) in outputs {
        vesipair::cli::check_optional_output(option, *path)?;
    }
    Ok(())
}

/// The second chart of a tool that writes two from one `--plot FILE.svg`: `FILE-SUFFIX.svg`
/// beside it (the extension of `path`, `svg` if it has none).
pub fn sibling_chart(path: &Path, suffix: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(|| "chart".into(), |s| s.to_string_lossy());
    let ext = path
        .extension()
        .map_or_else(|| "svg".into(), |e| e.to_string_lossy());
    path.with_file_name(format!("{stem}-{suffix}.{ext}"))
}

/// An initial offset (a) for people: [`vesipair::cli::number`] of it, with 0 for what is
/// below 1e-9 a. Offsets are recovered from the membrane centroids, so one set to 0 reads
/// back as round-off (5e-17), which is not a value anyone set.
pub fn offset_text(x: f64) -> String {
    vesipair::cli::number(if x.abs() < 1e-9 { 0.0 } else { x })
}

/// The width of a table's `log` column: the longest name, at least that of the header.
pub fn name_width<'a>(names: impl Iterator<Item = &'a str>) -> usize {
    names.map(|n| n.chars().count()).fold(3, usize::max)
}

/// Refuses a run given twice: the same file (by its canonical path), or two logs of the
/// same run (a copy; equal `physics`, the scene keys that change a trajectory with the
/// offsets: [`vesipair::config::physics_keys`]). Either would count one run twice in a
/// fit. `physics` are the physics keys of the logs at `paths`, in order.
pub fn refuse_repeats(paths: &[PathBuf], physics: &[BTreeMap<String, String>]) -> Result<()> {
    let logs: Vec<(&Path, &BTreeMap<String, String>)> =
        paths.iter().map(PathBuf::as_path).zip(physics).collect();
    let canonical: Vec<PathBuf> = logs
        .iter()
        .map(|(p, _)| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()))
        .collect();
    for j in 1..logs.len() {
        for i in 0..j {
            let (a, b) = (logs[i].0.display(), logs[j].0.display());
            if canonical[i] == canonical[j] {
                let also = if logs[i].0 == logs[j].0 {
                    String::new()
                } else {
                    format!(" (also as {b})")
                };
                bail!("the log {a} is given twice{also}: it would count twice");
            }
            if logs[i].1 == logs[j].1 {
                bail!(
                    "{a} and {b} hold the same run (every scene key that changes the physics is equal, the offsets pair.y0 and pair.z0 included; a copy?): it would count twice, so give one of them"
                );
            }
        }
    }
    Ok(())
}

/// Per key of `keys`, the line `key: V1 in a.mcap, b.mcap; V2 in c.mcap` over `logs`
/// (`(name, scene keys)`), for an error that names what differs and where.
pub fn describe_differences(
    logs: &[(String, &BTreeMap<String, String>)],
    keys: &[String],
) -> String {
    let mut lines = Vec::new();
    for key in keys {
        let mut by_value: Vec<(String, Vec<&str>)> = Vec::new();
        for (name, set) in logs {
            let value = set.get(key).map_or("(not set)".to_string(), Clone::clone);
            match by_value.iter_mut().find(|(v, _)| *v == value) {
                Some((_, names)) => names.push(name),
                None => by_value.push((value, vec![name])),
            }
        }
        let parts: Vec<String> = by_value
            .iter()
            .map(|(v, names)| format!("{v} in {}", names.join(", ")))
            .collect();
        lines.push(format!("  {key}: {}", parts.join("; ")));
    }
    lines.join("\n")
}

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
