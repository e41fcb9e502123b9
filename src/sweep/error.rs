//! The errors of sweep set-up and bookkeeping.

use std::path::PathBuf;

use super::{MANIFEST_FILE, MANIFEST_FORMAT};
use crate::config::SceneError;

/// Errors of sweep set-up and bookkeeping.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    #[error("unknown region `{0}` (allowed: A, B, C)")]
    UnknownRegion(String),
    #[error("bad spacing `{text}`: {reason} (expected e.g. A=0.5,B=1,C=2, lengths in a)")]
    BadSpacing { text: String, reason: String },
    #[error("bad list `{text}`: {reason}")]
    BadList { text: String, reason: String },
    #[error("bad shard `{text}`: {reason} (expected K/N with 1 ≤ K ≤ N, e.g. --shard 1/4)")]
    BadShard { text: String, reason: String },
    #[error("invalid sweep parameter `{field}`: {value} (allowed: {allowed})")]
    Invalid {
        field: String,
        value: String,
        allowed: String,
    },
    #[error("point {id}: {source}")]
    PointScene {
        id: String,
        #[source]
        source: SceneError,
    },
    #[error("the base scene of the sweep: {0}")]
    BaseScene(#[source] SceneError),
    #[error("cannot read the sweep manifest {}: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{} is not a valid sweep manifest: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("{} has format `{found}`; this program reads `{MANIFEST_FORMAT}`", path.display())]
    Format { path: PathBuf, found: String },
    #[error("no sweep manifest in {} (expected {}): create one with `vesipair sweep {}`", dir.display(), dir.join(MANIFEST_FILE).display(), dir.display())]
    NoManifest { dir: PathBuf },
    #[error("cannot start {what}: {source}")]
    Spawn {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("relaxing the vesicle for point {id} failed: {message}")]
    Relax { id: String, message: String },
    #[error("the sweep in {} was created with other parameters; they differ in: {}. Use another directory, or drop the differing options to reuse the existing sweep", dir.display(), differences.join("; "))]
    Mismatch {
        dir: PathBuf,
        differences: Vec<String>,
    },
}

impl From<crate::lattice::UnknownRegion> for SweepError {
    fn from(e: crate::lattice::UnknownRegion) -> Self {
        SweepError::UnknownRegion(e.0)
    }
}
