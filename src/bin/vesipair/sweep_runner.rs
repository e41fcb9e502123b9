//! Runs the points of a sweep as child processes of the `vesipair` executable
//! (`vesipair run` for a fresh point, `vesipair resume` for an interrupted one), `jobs` at
//! a time, each with `threads` solver threads. A child that fails only fails its point;
//! what happened to a point is read back from its log afterwards, never assumed.
//!
//! Files per point (relative to the sweep directory): `points/<id>.mcap` (the log),
//! `points/<id>.json` (the summary of a completed run) and `points/<id>.failed` (the
//! error of a failed run, so that it is not retried without `--retry-failed`).

use crate::sweep_status::read_progress;
use indicatif::ProgressBar;
use std::collections::{BTreeSet, VecDeque};
use std::fmt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use vesipair::log::format::RunStatus;
use vesipair::log::reader::Log;
use vesipair::sweep::{
    action, format_duration, Action, Manifest, PointState, Shard, SweepError, SweepPoint,
    SCENE_FILE,
};

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The `vesipair` executable (normally `std::env::current_exe()`).
    pub exe: PathBuf,
    /// The sweep directory.
    pub dir: PathBuf,
    /// Points run at the same time (≥ 1).
    pub jobs: usize,
    /// Solver threads per point (≥ 1).
    pub threads: usize,
    /// Relaxation cache passed to the children (`--cache-dir`); theirs by default.
    pub cache_dir: Option<PathBuf>,
    /// Re-run points whose previous run failed.
    pub retry_failed: bool,
    /// The points of this invocation.
    pub shard: Shard,
    /// No progress bar.
    pub quiet: bool,
}

/// What a sweep invocation did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tally {
    /// Points of the shard.
    pub in_shard: usize,
    /// Fresh runs that completed.
    pub done: usize,
    /// Already complete before this invocation.
    pub skipped: usize,
    /// Interrupted runs resumed to completion.
    pub resumed: usize,
    /// Runs of this invocation that failed: (id, reason).
    pub failed: Vec<(String, String)>,
    /// Points that had failed before, left alone (no `--retry-failed`): (id, reason).
    pub previously_failed: Vec<(String, String)>,
    /// Points stopped by an interrupt, or not started because of it (resumable).
    pub interrupted: usize,
    /// Wall time of this invocation (s).
    pub wall_seconds: f64,
}

impl Tally {
    /// Whether every point of the shard is complete.
    pub fn all_complete(&self) -> bool {
        self.done + self.skipped + self.resumed == self.in_shard
    }
}

impl fmt::Display for Tally {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "sweep: {} in this shard: {} done, {} skipped (already complete), {} resumed, {} failed, {} failed before (not retried), {} interrupted; wall time {:.1} s",
            vesipair::cli::count(self.in_shard, "point", "points"),
            self.done,
            self.skipped,
            self.resumed,
            self.failed.len(),
            self.previously_failed.len(),
            self.interrupted,
            self.wall_seconds
        )?;
        for (id, why) in &self.failed {
            writeln!(f, "  failed: {id}: {why}")?;
        }
        for (id, why) in &self.previously_failed {
            writeln!(
                f,
                "  failed before: {id}: {why} (re-run with --retry-failed)"
            )?;
        }
        Ok(())
    }
}

fn path_of(dir: &Path, rel: &str) -> PathBuf {
    dir.join(rel)
}

/// The failure marker of a point.
pub fn failure_marker(dir: &Path, point: &SweepPoint) -> PathBuf {
    path_of(dir, &point.log).with_extension("failed")
}

/// The state of `point` from its files in `dir`.
pub fn point_state(dir: &Path, point: &SweepPoint) -> PointState {
    let log_path = path_of(dir, &point.log);
    let marker = failure_marker(dir, point);
    let failed_reason = || {
        std::fs::read_to_string(&marker)
            .ok()
            .map(|s| s.trim().to_string())
    };
    if !log_path.exists() {
        return match failed_reason() {
            Some(why) => PointState::Failed(why),
            None => PointState::Missing,
        };
    }
    let status = match log_status(&log_path) {
        Ok(s) => s,
        Err(e) => return PointState::Unreadable(e),
    };
    match status {
        Some(RunStatus::Complete) => PointState::Complete,
        Some(RunStatus::Failed) => PointState::Failed(
            failed_reason().unwrap_or_else(|| "the log's summary says failed".into()),
        ),
        _ => match failed_reason() {
            Some(why) => PointState::Failed(why),
            None => PointState::Interrupted,
        },
    }
}

/// The `status` of the log's `summary` metadata record (complete, interrupted, failed;
/// `None` for a log that never got one, e.g. a killed run), or why the log is unreadable.
fn log_status(path: &Path) -> Result<Option<RunStatus>, String> {
    let log = Log::open(path).map_err(|e| e.to_string())?;
    Ok(log.status())
}

/// The last non-empty lines of a child's stderr (its error message).
fn tail(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr);
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && *l != "Caused by:")
        .collect();
    let start = lines.len().saturating_sub(3);
    let t = lines[start..].join(" | ");
    if t.is_empty() {
        "no error message".into()
    } else {
        t
    }
}

fn child(opts: &RunOptions) -> Command {
    let mut c = Command::new(&opts.exe);
    // `vesipair resume` sizes its pool from the environment (its scene's thread count is
    // that of the first run); `run` gets --threads.
    c.env("RAYON_NUM_THREADS", opts.threads.to_string());
    c
}

fn cache_args(opts: &RunOptions, c: &mut Command) {
    if let Some(d) = &opts.cache_dir {
        c.arg("--cache-dir").arg(d);
    }
}

/// Relaxes (or finds cached) the single vesicles every point to run needs, once per
/// distinct relaxation, before the points start in parallel.
fn prerelax(
    manifest: &Manifest,
    opts: &RunOptions,
    points: &[&SweepPoint],
) -> Result<(), SweepError> {
    let mut seen = BTreeSet::new();
    for p in points {
        let scene = manifest.point_scene(p)?;
        for index in 0..2usize {
            if index == 1 && scene.relax_key(1) == scene.relax_key(0) {
                continue;
            }
            if !seen.insert(scene.relax_key(index)) {
                continue;
            }
            let mut c = child(opts);
            c.arg("relax")
                .arg(opts.dir.join(SCENE_FILE))
                .arg("--vesicle")
                .arg((index + 1).to_string())
                .arg("-q");
            for o in p.overrides() {
                c.arg("--set").arg(o);
            }
            cache_args(opts, &mut c);
            // all threads of the machine: nothing else runs yet
            c.env_remove("RAYON_NUM_THREADS");
            let out = c.output().map_err(|source| SweepError::Spawn {
                what: "vesipair relax".into(),
                source,
            })?;
            if !out.status.success() {
                return Err(SweepError::Relax {
                    id: p.id.clone(),
                    message: tail(&out.stderr),
                });
            }
        }
    }
    Ok(())
}

enum Outcome {
    Done,
    Resumed,
    Failed(String),
    Interrupted,
}

fn run_point(opts: &RunOptions, point: &SweepPoint, act: Action) -> Outcome {
    let dir = &opts.dir;
    let log = path_of(dir, &point.log);
    let summary = path_of(dir, &point.summary);
    let marker = failure_marker(dir, point);
    let _ = std::fs::remove_file(&marker);
    let mut c = child(opts);
    match act {
        Action::Resume => {
            c.arg("resume")
                .arg(&log)
                .arg("--json")
                .arg(&summary)
                .arg("--threads")
                .arg(opts.threads.to_string())
                .arg("-q");
        }
        _ => {
            c.arg("run").arg("--scene").arg(dir.join(SCENE_FILE));
            for o in point.overrides() {
                c.arg("--set").arg(o);
            }
            c.arg("--out")
                .arg(&log)
                .arg("--overwrite")
                .arg("--json")
                .arg(&summary)
                .arg("--threads")
                .arg(opts.threads.to_string())
                .arg("-q");
            cache_args(opts, &mut c);
        }
    }
    let out = match c.output() {
        Ok(o) => o,
        Err(e) => {
            let why = format!("cannot start {}: {e}", opts.exe.display());
            let _ = std::fs::write(&marker, &why);
            return Outcome::Failed(why);
        }
    };
    match point_state(dir, point) {
        PointState::Complete if act == Action::Resume => Outcome::Resumed,
        PointState::Complete => Outcome::Done,
        // stopped by Ctrl-C (the log's summary says interrupted) or killed by a signal:
        // resumable
        PointState::Interrupted
            if out.status.code().is_none()
                || log_status(&log).is_ok_and(|s| s == Some(RunStatus::Interrupted)) =>
        {
            Outcome::Interrupted
        }
        _ => {
            let why = tail(&out.stderr);
            let _ = std::fs::write(&marker, &why);
            Outcome::Failed(why)
        }
    }
}

/// Keeps the bar current until `finished`: every few seconds the shard's progress is
/// read from its files (`read_progress`); the ETA is the remaining steps at this
/// invocation's rate of steps.
fn monitor(bar: &ProgressBar, manifest: &Manifest, opts: &RunOptions, finished: &AtomicBool) {
    const REFRESH: Duration = Duration::from_secs(5);
    let Ok(scene) = manifest.scene() else { return };
    let dt = scene.time.dt;
    let clock = Instant::now();
    let mut at_start = None;
    let mut last = None::<Instant>;
    while !finished.load(Ordering::SeqCst) {
        if last.is_none_or(|t| t.elapsed() >= REFRESH) {
            last = Some(Instant::now());
            let p = read_progress(&opts.dir, manifest, opts.shard, dt);
            let start = *at_start.get_or_insert(p.steps_done);
            bar.set_length(p.steps_estimated.max(1.0) as u64);
            bar.set_position(p.steps_done);
            let rate = p.steps_done.saturating_sub(start) as f64 / clock.elapsed().as_secs_f64();
            let remaining = (p.steps_estimated - p.steps_done as f64).max(0.0);
            let eta = if rate > 0.0 {
                format_duration(remaining / rate)
            } else {
                "…".to_string()
            };
            bar.set_message(format!(
                "{}/{} points complete, {} running | ETA ≈ {eta}",
                p.complete, p.points, p.running
            ));
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Runs the points of `opts.shard`; `keep_going` is polled before each point starts
/// (false: start no more, e.g. after Ctrl-C, which also reaches the children).
pub fn run_sweep(
    manifest: &Manifest,
    opts: &RunOptions,
    keep_going: &(dyn Fn() -> bool + Sync),
) -> Result<Tally, SweepError> {
    let clock = Instant::now();
    let mut tally = Tally::default();
    let mut queue = VecDeque::new();
    for (i, p) in manifest.points.iter().enumerate() {
        if !opts.shard.contains(i) {
            continue;
        }
        tally.in_shard += 1;
        let state = point_state(&opts.dir, p);
        match action(&state, opts.retry_failed) {
            Action::Skip => tally.skipped += 1,
            Action::LeaveFailed => {
                let why = match state {
                    PointState::Failed(w) => w,
                    _ => String::new(),
                };
                tally.previously_failed.push((p.id.clone(), why));
            }
            act => queue.push_back((p, act)),
        }
    }
    let todo: Vec<&SweepPoint> = queue.iter().map(|(p, _)| *p).collect();
    if !todo.is_empty() {
        prerelax(manifest, opts, &todo)?;
    }
    let bar = crate::progress::bar(
        opts.quiet,
        1,
        "sweep [{elapsed_precise}] [{bar:30}] {pos}/{len} steps | {msg}",
    );
    let queue = Mutex::new(queue);
    let results = Mutex::new(Vec::new());
    let jobs = opts.jobs.max(1);
    let finished = AtomicBool::new(false);
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..jobs)
            .map(|_| {
                s.spawn(|| loop {
                    if !keep_going() {
                        break;
                    }
                    let next = queue.lock().ok().and_then(|mut q| q.pop_front());
                    let Some((point, act)) = next else { break };
                    let outcome = run_point(opts, point, act);
                    if let Ok(mut r) = results.lock() {
                        r.push((point.id.clone(), outcome));
                    }
                })
            })
            .collect();
        if !opts.quiet {
            s.spawn(|| monitor(&bar, manifest, opts, &finished));
        }
        for w in workers {
            let _ = w.join();
        }
        finished.store(true, Ordering::SeqCst);
    });
    bar.finish_and_clear();
    let not_started = queue.lock().map(|q| q.len()).unwrap_or(0);
    tally.interrupted += not_started;
    for (id, outcome) in results.into_inner().unwrap_or_default() {
        match outcome {
            Outcome::Done => tally.done += 1,
            Outcome::Resumed => tally.resumed += 1,
            Outcome::Interrupted => tally.interrupted += 1,
            Outcome::Failed(why) => tally.failed.push((id, why)),
        }
    }
    tally.failed.sort();
    tally.wall_seconds = clock.elapsed().as_secs_f64();
    Ok(tally)
}
