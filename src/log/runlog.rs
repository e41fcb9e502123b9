//! The typed view of a recorded pair run that offline tools read: the run record, the
//! whole scene it ran, how it ended, the mesh topologies, the vesicle states, the pair
//! samples and the solver records — decoded once, in domain types, through
//! [`super::convert`]. Tools read runs through this view and never simulate.

use super::convert::{self, ConvertError};
use super::format::{topics, RunStatus};
use super::proto::v1;
use super::reader::{Frame, Log, ReplayError, Selection};
use crate::analysis::displacement::PairSample;
use crate::config::{Scene, SceneError};
use crate::mesh::{Topology, Vec3};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A recorded run could not be read as such.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunLogError {
    #[error(transparent)]
    Read(#[from] ReplayError),
    #[error("{path} is not a vesipair run log: {cause}")]
    NotARun { path: PathBuf, cause: ReplayError },
    #[error("{path}: the scene recorded in /run does not read: {cause}")]
    Scene { path: PathBuf, cause: SceneError },
    #[error("{path}: {cause}")]
    Convert { path: PathBuf, cause: ConvertError },
    #[error("{path}: no {what}")]
    Missing { path: PathBuf, what: String },
    #[error("{path} has {} damaged chunks, so a result would be computed over a gap: {}. Pass --allow-gaps to compute it from the intact chunks", damage.len(), damage.iter().map(|d| d.to_string()).collect::<Vec<_>>().join("; "))]
    Gaps {
        path: PathBuf,
        damage: Vec<super::integrity::ChunkDamage>,
    },
}

/// The mesh of one membrane as recorded: its connectivity and its record (reference
/// area a², volume a³, level).
#[derive(Debug, Clone)]
pub struct RecordedMesh {
    pub topology: Arc<Topology>,
    pub record: v1::MeshTopology,
}

/// One recorded membrane state in domain types.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedState {
    /// Vertex positions (a).
    pub positions: Vec<Vec3>,
    /// Full membrane velocities (κ/(η a²)) of the step that ended here; empty at step 0.
    pub velocities: Vec<Vec3>,
    /// Vertex tensions (κ/a²).
    pub tension: Vec<f64>,
    /// Area (a²), volume (a³) and centroid (a).
    pub area: f64,
    pub volume: f64,
    pub centroid: Vec3,
}

impl From<v1::VesicleState> for RecordedState {
    fn from(s: v1::VesicleState) -> Self {
        RecordedState {
            positions: convert::vectors(&s.positions),
            velocities: convert::vectors(&s.velocities),
            tension: s.tension,
            area: s.area,
            volume: s.volume,
            centroid: s.centroid.unwrap_or_default().into(),
        }
    }
}

/// A recorded pair run.
pub struct RunLog {
    log: Log,
    info: v1::RunInfo,
    scene: Scene,
}

impl RunLog {
    /// Opens the run log at `path` (a truncated log is recovered, see [`Log::warning`]),
    /// checks that it is a vesipair run and reads its run record and scene. A log with
    /// damaged chunks ([`Log::damage`]) is refused unless `allow_gaps`: what it lost would
    /// be missing from any result.
    pub fn open(path: &Path, allow_gaps: bool) -> Result<RunLog, RunLogError> {
        let log = Log::open(path)?;
        if !allow_gaps && !log.damage().is_empty() {
            return Err(RunLogError::Gaps {
                path: path.to_path_buf(),
                damage: log.damage().to_vec(),
            });
        }
        log.check_vesipair().map_err(|cause| RunLogError::NotARun {
            path: path.to_path_buf(),
            cause,
        })?;
        let info = log
            .require::<v1::RunInfo>(topics::RUN)?
            .pop()
            .map(|f| f.message)
            .ok_or_else(|| RunLogError::Missing {
                path: path.to_path_buf(),
                what: "/run record".into(),
            })?;
        let scene =
            Scene::from_toml_str(&info.scene_toml, &[]).map_err(|cause| RunLogError::Scene {
                path: path.to_path_buf(),
                cause,
            })?;
        Ok(RunLog { log, info, scene })
    }

    /// The log underneath, for what this view does not cover.
    pub fn log(&self) -> &Log {
        &self.log
    }

    pub fn path(&self) -> &Path {
        self.log.path()
    }

    /// Why the log had to be recovered, if it had to.
    pub fn warning(&self) -> Option<&str> {
        self.log.warning()
    }

    /// The run record (`/run`).
    pub fn info(&self) -> &v1::RunInfo {
        &self.info
    }

    /// The resolved scene the run ran.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// How the run ended (`None`: it never wrote its summary, e.g. it was killed).
    pub fn status(&self) -> Option<RunStatus> {
        self.log.status()
    }

    /// The run reached `pair.x_end`.
    pub fn complete(&self) -> bool {
        self.status() == Some(RunStatus::Complete)
    }

    fn missing(&self, what: String) -> RunLogError {
        RunLogError::Missing {
            path: self.path().to_path_buf(),
            what,
        }
    }

    /// The last recorded mesh of membrane `vesicle` (0-based).
    pub fn mesh(&self, vesicle: usize) -> Result<RecordedMesh, RunLogError> {
        let record = self
            .log
            .require::<v1::MeshTopology>(&topics::mesh(vesicle))?
            .pop()
            .map(|f| f.message)
            .ok_or_else(|| self.missing(format!("mesh topology of vesicle {vesicle}")))?;
        let topology =
            convert::topology(vesicle, &record).map_err(|cause| RunLogError::Convert {
                path: self.path().to_path_buf(),
                cause,
            })?;
        Ok(RecordedMesh {
            topology: Arc::new(topology),
            record,
        })
    }

    /// The recorded states of membrane `vesicle` in `selection`.
    pub fn states(
        &self,
        vesicle: usize,
        selection: Selection,
    ) -> Result<Vec<Frame<RecordedState>>, RunLogError> {
        let frames = self
            .log
            .frames::<v1::VesicleState>(&topics::state(vesicle), selection)?;
        Ok(frames
            .into_iter()
            .map(|f| Frame {
                step: f.step,
                time: f.time,
                message: f.message.into(),
            })
            .collect())
    }

    /// R12 along the run: the initial R12 of `/run` (step 0, gap unknown: ∞) followed by
    /// every `/pair` record.
    pub fn pair_samples(&self) -> Result<Vec<PairSample>, RunLogError> {
        let r = self.info.r12_initial.unwrap_or_default();
        let mut out = vec![PairSample {
            step: 0,
            time: 0.0,
            r12: [r.x, r.y, r.z],
            min_gap: f64::INFINITY,
        }];
        for f in self.log.require::<v1::PairState>(topics::PAIR)? {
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

    /// Every `/solver` record.
    pub fn solver(&self) -> Result<Vec<Frame<v1::SolverStats>>, RunLogError> {
        Ok(self
            .log
            .frames::<v1::SolverStats>(topics::SOLVER, Selection::All)?)
    }
}
