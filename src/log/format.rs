//! The log's format, shared by the writer and the reader: topic names, the names of the
//! metadata records and the attachment, the mapping between simulation time and
//! `log_time` (both ways), and the run status of the `summary` record (docs/log-format.md).

use std::fmt;
use std::str::FromStr;

/// Topic names: hierarchical and stable.
pub mod topics {
    /// [`crate::log::proto::v1::RunInfo`], once at step 0.
    pub const RUN: &str = "/run";
    /// [`crate::log::proto::v1::PairState`], every step.
    pub const PAIR: &str = "/pair";
    /// [`crate::log::proto::v1::SolverStats`], every step.
    pub const SOLVER: &str = "/solver";
    /// `foxglove.Log`: warnings and errors.
    pub const LOG: &str = "/log";
    /// `foxglove.SceneUpdate`: both membranes coloured by tension and an arrow for R12.
    pub const SCENE: &str = "/scene";

    /// [`crate::log::proto::v1::MeshTopology`] of vesicle `i` (0-based).
    pub fn mesh(i: usize) -> String {
        format!("/vesicle/{i}/mesh")
    }

    /// [`crate::log::proto::v1::VesicleState`] of vesicle `i` (0-based).
    pub fn state(i: usize) -> String {
        format!("/vesicle/{i}/state")
    }

    /// `foxglove.PointCloud` of vesicle `i` (0-based): x, y, z and tension per vertex.
    pub fn points(i: usize) -> String {
        format!("/vesicle/{i}/points")
    }
}

/// Metadata record holding every scene key as text, the code version and the units.
pub const RUN_RECORD: &str = "run";
/// Metadata record written when the run ends: its [`RunStatus`] and summary fields.
pub const SUMMARY_RECORD: &str = "summary";
/// Key of the [`RunStatus`] in the [`SUMMARY_RECORD`].
pub const STATUS_KEY: &str = "status";
/// Key of the [`SUMMARY_RECORD`] saying why a run that did not complete stopped.
pub const REASON_KEY: &str = "reason";
/// Attachment holding the resolved scene as TOML.
pub const SCENE_ATTACHMENT: &str = "scene.toml";

/// `log_time` of simulation time `t` (η a³/κ shown as seconds): `round(t · 1e9)` ns.
pub fn log_time(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

/// Simulation time (η a³/κ) of a `log_time` (ns): `log_time · 1e-9`, the inverse of
/// [`log_time`] to within its rounding (0.5e-9).
pub fn sim_time(log_time: u64) -> f64 {
    log_time as f64 * 1e-9
}

/// How a recorded run ended (`status` of the [`SUMMARY_RECORD`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// The pair reached `pair.x_end`.
    Complete,
    /// Stopped by the user (Ctrl-C); `vesipair resume` continues it.
    Interrupted,
    /// Stopped by an error (blow-up, step limit, unresolved contact, a failed write).
    Failed,
}

impl RunStatus {
    /// The text stored in the log.
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Complete => "complete",
            RunStatus::Interrupted => "interrupted",
            RunStatus::Failed => "failed",
        }
    }
}

impl fmt::Display for RunStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Severity of a `foxglove.Log` line on [`topics::LOG`] (foxglove's level codes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    Info = 2,
    Warning = 3,
    Error = 4,
}

impl LogLevel {
    /// The level of a recorded code (debug and fatal, which vesipair never writes, read
    /// as the nearest of its own).
    pub fn from_code(code: i32) -> LogLevel {
        match code {
            i32::MIN..=2 => LogLevel::Info,
            3 => LogLevel::Warning,
            _ => LogLevel::Error,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            LogLevel::Info => "info",
            LogLevel::Warning => "warning",
            LogLevel::Error => "error",
        }
    }
}

/// A `status` text that is none of the [`RunStatus`] values.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown run status {0:?}: allowed complete, interrupted, failed")]
pub struct UnknownStatus(pub String);

impl FromStr for RunStatus {
    type Err = UnknownStatus;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "complete" => Ok(RunStatus::Complete),
            "interrupted" => Ok(RunStatus::Interrupted),
            "failed" => Ok(RunStatus::Failed),
            other => Err(UnknownStatus(other.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_round_trips_and_unknown_is_refused() {
        for s in [
            RunStatus::Complete,
            RunStatus::Interrupted,
            RunStatus::Failed,
        ] {
            assert_eq!(s.as_str().parse::<RunStatus>(), Ok(s));
        }
        assert!("done".parse::<RunStatus>().is_err());
    }

    #[test]
    fn time_mapping_round_trips_within_its_rounding() {
        for t in [0.0, 4e-4, 0.123456789, 17.5] {
            assert!((sim_time(log_time(t)) - t).abs() <= 0.5e-9 + 1e-15 * t);
        }
    }
}
