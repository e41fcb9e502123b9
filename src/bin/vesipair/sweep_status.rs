//! The progress of a sweep read from its files alone, so that it works for a sweep
//! running elsewhere (e.g. on a cluster): `vesipair::sweep::SweepProgress`, with each
//! point's state, steps done and wall time taken from its log and summary.

use std::path::Path;
use std::time::{Duration, SystemTime};
use vesipair::log::format::topics;
use vesipair::log::reader::{Log, Selection};
use vesipair::sweep::{Manifest, PointProgress, PointState, Shard, SweepPoint, SweepProgress};

use crate::sweep_runner::point_state;

/// A point whose log was written within this long counts as running.
const ACTIVE_WINDOW: Duration = Duration::from_secs(60);

/// The summary JSON's `steps` and `wall_seconds`.
fn summary_counts(path: &Path) -> Option<(u64, f64)> {
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some((v.get("steps")?.as_u64()?, v.get("wall_seconds")?.as_f64()?))
}

/// The last step with a `/pair` record in a log (0 if none can be read), and whether
/// the log has its `summary` status (the run ended: interrupted or failed, not running).
fn log_progress(path: &Path) -> (u64, bool) {
    let Ok(log) = Log::open(path) else {
        return (0, false);
    };
    let mut last = 0;
    let _ = log.scan(Some(topics::PAIR), Selection::All, &mut |f| {
        last = last.max(f.step)
    });
    (last, log.status().is_some())
}

fn written_recently(path: &Path) -> bool {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
        .is_some_and(|age| age < ACTIVE_WINDOW)
}

fn point_progress(dir: &Path, point: &SweepPoint, dt: f64) -> PointProgress {
    let state = point_state(dir, point);
    let log = dir.join(&point.log);
    let counts = match state {
        PointState::Complete => summary_counts(&dir.join(&point.summary)),
        _ => None,
    };
    let (steps_done, ended) = match (&state, counts) {
        (_, Some((steps, _))) => (steps, true),
        (PointState::Missing, _) => (0, true),
        _ => log_progress(&log),
    };
    PointProgress {
        active: !ended && written_recently(&log),
        state,
        steps_done,
        raw_estimate: point.estimated_steps(dt),
        wall_seconds: counts.map(|(_, w)| w),
    }
}

/// Reads the progress of `shard` of the sweep in `dir` from its files.
pub fn read_progress(dir: &Path, manifest: &Manifest, shard: Shard, dt: f64) -> SweepProgress {
    let points: Vec<PointProgress> = manifest
        .points
        .iter()
        .enumerate()
        .filter(|(i, _)| shard.contains(*i))
        .map(|(_, p)| point_progress(dir, p, dt))
        .collect();
    SweepProgress::of(&points)
}
