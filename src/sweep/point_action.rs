//! The state of a point's files and what to do with the point.

/// What a point's files say about it.
#[derive(Debug, Clone, PartialEq)]
pub enum PointState {
    /// No log.
    Missing,
    /// A log that cannot be read (e.g. killed before its header reached the disk).
    Unreadable(String),
    /// The log's summary status is `complete`.
    Complete,
    /// The run failed (log summary `failed`, or a failure marker without a log).
    Failed(String),
    /// A log without a `complete` summary: interrupted or killed.
    Interrupted,
}

/// What to do with a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Already complete.
    Skip,
    /// Start a fresh run (replacing any unusable log).
    Run,
    /// Continue an interrupted log with `vesipair resume`.
    Resume,
    /// Failed before; left alone (reported) unless retried.
    LeaveFailed,
}

/// The action for a point in `state`; failed points are re-run only if `retry_failed`.
pub fn action(state: &PointState, retry_failed: bool) -> Action {
    match state {
        PointState::Complete => Action::Skip,
        PointState::Missing | PointState::Unreadable(_) => Action::Run,
        PointState::Interrupted => Action::Resume,
        PointState::Failed(_) if retry_failed => Action::Run,
        PointState::Failed(_) => Action::LeaveFailed,
    }
}
