//! How far a sweep has got: points by state, steps done against the estimate, the wall
//! time per step of the completed points, and an ETA (the numbers `vesipair sweep` shows
//! in its bar and prints with `--status`; the command reads them from the sweep's files).
//!
//! Steps done: a completed point's `steps` (its summary); a point in progress, the last
//! `/pair` step of its log. Steps estimated: a completed point's own count; any other
//! point `estimated_steps(dt)` (R12.x advancing at Ca·y0) times the ratio of actual to
//! estimated steps over the completed points (the step control makes the far field's
//! steps longer than `time.dt` suggests), and never fewer than it has done.

use super::PointState;

/// One point's progress.
#[derive(Debug, Clone)]
pub struct PointProgress {
    pub state: PointState,
    pub steps_done: u64,
    /// The dt-based estimate (`SweepPoint::estimated_steps`), before calibration.
    pub raw_estimate: f64,
    /// Wall time (s) of a completed run, from its summary.
    pub wall_seconds: Option<f64>,
    /// Its log is being written (recently modified): the point is running.
    pub active: bool,
}

/// The progress of a sweep's shard.
#[derive(Debug, Clone, Default)]
pub struct SweepProgress {
    pub points: usize,
    pub complete: usize,
    /// Logs without a `complete` summary written within the last minute.
    pub running: usize,
    /// Logs without a `complete` summary, not written for a minute (stopped or killed).
    pub stopped: usize,
    pub failed: usize,
    pub not_started: usize,
    pub steps_done: u64,
    /// Steps estimated for the whole shard (see the module comment).
    pub steps_estimated: f64,
    /// Completed points: total wall time (s) and steps.
    pub complete_wall_seconds: f64,
    pub complete_steps: u64,
}

impl SweepProgress {
    /// The progress of a shard whose points are `points`.
    pub fn of(points: &[PointProgress]) -> SweepProgress {
        let mut s = SweepProgress {
            points: points.len(),
            ..SweepProgress::default()
        };
        let mut complete_raw = 0.0;
        for p in points {
            s.steps_done += p.steps_done;
            match &p.state {
                PointState::Complete => {
                    s.complete += 1;
                    s.complete_steps += p.steps_done;
                    s.complete_wall_seconds += p.wall_seconds.unwrap_or(0.0);
                    complete_raw += p.raw_estimate;
                }
                PointState::Failed(_) => s.failed += 1,
                PointState::Missing => s.not_started += 1,
                PointState::Interrupted | PointState::Unreadable(_) if p.active => s.running += 1,
                PointState::Interrupted | PointState::Unreadable(_) => s.stopped += 1,
            }
        }
        let ratio = if complete_raw > 0.0 {
            s.complete_steps as f64 / complete_raw
        } else {
            1.0
        };
        s.steps_estimated = points
            .iter()
            .map(|p| match p.state {
                PointState::Complete => p.steps_done as f64,
                _ => (p.raw_estimate * ratio).max(p.steps_done as f64),
            })
            .sum();
        s
    }

    /// Wall time per step (s) of the completed points, if any completed.
    pub fn seconds_per_step(&self) -> Option<f64> {
        (self.complete_steps > 0).then(|| self.complete_wall_seconds / self.complete_steps as f64)
    }

    /// Remaining wall time (s): the remaining steps at the completed points' wall time
    /// per step, shared among `parallel` points at a time.
    pub fn eta_seconds(&self, parallel: usize) -> Option<f64> {
        let remaining = (self.steps_estimated - self.steps_done as f64).max(0.0);
        self.seconds_per_step()
            .map(|s| remaining * s / parallel.max(1) as f64)
    }

    /// The report of `vesipair sweep DIR --status`.
    pub fn report(&self) -> String {
        let share = if self.steps_estimated > 0.0 {
            100.0 * self.steps_done as f64 / self.steps_estimated
        } else {
            100.0
        };
        let mut out = format!(
            "points: {} complete, {} running (log written in the last minute), {} stopped (interrupted or killed: resumed by the next `vesipair sweep`), {} failed, {} not started; {} in all\n",
            self.complete, self.running, self.stopped, self.failed, self.not_started, self.points
        );
        out += &format!(
            "steps: {} done of about {:.0} ({share:.0} %; the estimate is scaled by the completed points' steps)\n",
            self.steps_done, self.steps_estimated
        );
        match (self.seconds_per_step(), self.eta_seconds(self.running)) {
            (Some(per_step), Some(eta)) => {
                out += &format!(
                    "wall time: {:.1} ms per step over the completed points ({:.0} s in all); ETA ≈ {} at {} point(s) at a time\n",
                    per_step * 1e3,
                    self.complete_wall_seconds,
                    format_duration(eta),
                    self.running.max(1)
                );
            }
            _ => out += "wall time: no point has completed yet: no ETA\n",
        }
        out
    }
}

/// `1 h 05 min`, `12 min 30 s`, `45 s`.
pub fn format_duration(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match (s / 3600, (s % 3600) / 60, s % 60) {
        (0, 0, sec) => format!("{sec} s"),
        (0, min, sec) => format!("{min} min {sec:02} s"),
        (h, min, _) => format!("{h} h {min:02} min"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(state: PointState, done: u64, raw: f64, wall: Option<f64>) -> PointProgress {
        PointProgress {
            active: matches!(state, PointState::Interrupted),
            state,
            steps_done: done,
            raw_estimate: raw,
            wall_seconds: wall,
        }
    }

    #[test]
    fn the_estimate_is_calibrated_by_the_completed_points() {
        // one point done in half its raw estimate: the others are expected at half theirs
        let s = SweepProgress::of(&[
            point(PointState::Complete, 500, 1000.0, Some(5.0)),
            point(PointState::Interrupted, 300, 400.0, None),
            point(PointState::Missing, 0, 2000.0, None),
        ]);
        assert_eq!((s.complete, s.running, s.not_started), (1, 1, 1));
        assert_eq!(s.steps_done, 800);
        // 500 + max(200, 300) + 1000
        assert_eq!(s.steps_estimated, 1800.0);
        assert_eq!(s.seconds_per_step(), Some(0.01));
        // 1000 steps left at 10 ms, one point running
        assert_eq!(s.eta_seconds(s.running), Some(10.0));
        assert!(s.report().contains("ETA ≈ 10 s"), "{}", s.report());
        assert_eq!(format_duration(3725.0), "1 h 02 min");
    }
}
