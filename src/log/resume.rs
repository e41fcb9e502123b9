//! The state a recorded run can continue from: its last checkpoint (a step at which the
//! run reset its solver caches and recorded every membrane), with the run statistics of
//! the steps before it rebuilt from the log.

use super::convert;
use super::format::topics;
use super::proto::v1;
use super::reader::{Frame, Log, ReplayError, Selection};
use crate::membrane::Vesicle;
use crate::protocol::{PairStart, PairStats};
use crate::sim::State;
use prost::Message as _;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Where and how a recorded run continues.
#[derive(Debug, Clone)]
pub struct ResumePoint {
    pub info: v1::RunInfo,
    /// Step of the checkpoint the run continues from.
    pub step: u64,
    pub start: PairStart,
    /// Last step found in the log (≥ `step`).
    pub last_recorded_step: u64,
}

fn corrupt(log: &Log, detail: String) -> ReplayError {
    ReplayError::Corrupt {
        path: log.path().to_path_buf(),
        detail,
    }
}

/// What one pass over a log gathers for resuming: the run record, every pair and solver
/// record, the mesh topologies, and the vesicle states at checkpoint steps.
#[derive(Default)]
struct Gathered {
    info: Option<v1::RunInfo>,
    pairs: Vec<Frame<v1::PairState>>,
    solver: Vec<Frame<v1::SolverStats>>,
    meshes: [Vec<v1::MeshTopology>; 2],
    states: [BTreeMap<u64, v1::VesicleState>; 2],
}

fn gather(log: &Log) -> Result<Gathered, ReplayError> {
    let mut g = Gathered::default();
    let state_topics = [topics::state(0), topics::state(1)];
    let mesh_topics = [topics::mesh(0), topics::mesh(1)];
    let mut failure: Option<ReplayError> = None;
    log.scan(None, Selection::All, &mut |f| {
        if failure.is_some() {
            return;
        }
        let (step, time) = (f.step, super::format::sim_time(f.log_time));
        let every = g.info.as_ref().map_or(1, |i| i.checkpoint_every.max(1));
        let data = f.data.as_slice();
        let result = if f.topic == topics::RUN {
            v1::RunInfo::decode(data).map(|m| g.info = Some(m))
        } else if f.topic == topics::PAIR {
            v1::PairState::decode(data).map(|message| {
                g.pairs.push(Frame {
                    step,
                    time,
                    message,
                })
            })
        } else if f.topic == topics::SOLVER {
            v1::SolverStats::decode(data).map(|message| {
                g.solver.push(Frame {
                    step,
                    time,
                    message,
                })
            })
        } else if let Some(i) = mesh_topics.iter().position(|t| *t == f.topic) {
            v1::MeshTopology::decode(data).map(|m| g.meshes[i].push(m))
        } else if let Some(i) = state_topics.iter().position(|t| *t == f.topic) {
            if f.step % every == 0 {
                v1::VesicleState::decode(data).map(|m| {
                    g.states[i].insert(f.step, m);
                })
            } else {
                Ok(())
            }
        } else {
            Ok(())
        };
        if let Err(e) = result {
            failure = Some(ReplayError::Decode {
                path: log.path().to_path_buf(),
                topic: f.topic.clone(),
                step: f.step,
                detail: e.to_string(),
            });
        }
    })?;
    match failure {
        Some(e) => Err(e),
        None => Ok(g),
    }
}

/// The last checkpoint step at which every vesicle's state and the step's pair and
/// solver records are all present (the solver and pair records of every earlier step
/// are needed for the run statistics).
fn last_checkpoint(log: &Log, g: &Gathered) -> Result<u64, ReplayError> {
    if g.states.iter().any(BTreeMap::is_empty) {
        return Err(corrupt(
            log,
            "a pair log has states of two vesicles; one or both are missing".into(),
        ));
    }
    let complete_steps: std::collections::BTreeSet<u64> = g.pairs.iter().map(|f| f.step).collect();
    g.states[0]
        .keys()
        .rev()
        .copied()
        .find(|s| {
            g.states.iter().all(|m| m.contains_key(s))
                && (*s == 0 || complete_steps.contains(s))
                && (1..=*s).all(|k| complete_steps.contains(&k))
        })
        .ok_or_else(|| corrupt(log, "no complete checkpoint state (not even step 0)".into()))
}

/// Both membranes at checkpoint `step`, on the meshes recorded at or before it.
fn vesicles_at(log: &Log, g: &Gathered, step: u64) -> Result<Vec<Vesicle>, ReplayError> {
    let mut vesicles = Vec::new();
    for (i, by_step) in g.states.iter().enumerate() {
        let mesh = g.meshes[i]
            .iter()
            .rev()
            .find(|m| m.step <= step)
            .ok_or_else(|| corrupt(log, format!("no mesh topology of vesicle {i}")))?;
        let topology = convert::topology(i, mesh).map_err(|e| corrupt(log, e.to_string()))?;
        let state = by_step
            .get(&step)
            .ok_or_else(|| corrupt(log, format!("no state of vesicle {i} at step {step}")))?;
        let v = convert::vesicle(i, mesh, Arc::new(topology), state)
            .map_err(|e| corrupt(log, e.to_string()))?;
        vesicles.push(v);
    }
    Ok(vesicles)
}

/// The run statistics of steps 1 to `step`, rebuilt from their solver and pair records.
fn stats_until(g: &Gathered, step: u64) -> PairStats {
    let mut stats = PairStats::default();
    let pair_by_step: BTreeMap<u64, &v1::PairState> =
        g.pairs.iter().map(|f| (f.step, &f.message)).collect();
    for f in g.solver.iter().filter(|f| f.step >= 1 && f.step <= step) {
        let Some(p) = pair_by_step.get(&f.step) else {
            continue;
        };
        stats.add(
            &convert::step_report(&f.message, p),
            p.r12.unwrap_or_default().into(),
        );
    }
    stats
}

/// The step control's limit on the step after `step`, as its solver record holds it.
fn step_limit_after(g: &Gathered, step: u64) -> Option<f64> {
    g.solver
        .iter()
        .find(|f| f.step == step)
        .and_then(|f| convert::step_limit(&f.message))
}

/// Finds the last checkpoint of `log` and rebuilds the run's state there.
pub fn resume_point(log: &Log) -> Result<ResumePoint, ReplayError> {
    let mut g = gather(log)?;
    let info = g.info.take().ok_or_else(|| ReplayError::MissingTopic {
        path: log.path().to_path_buf(),
        topic: topics::RUN.to_string(),
    })?;
    let every = info.checkpoint_every.max(1);
    g.states
        .iter_mut()
        .for_each(|m| m.retain(|step, _| step % every == 0));
    let last_recorded_step = g.pairs.last().map_or(0, |f| f.step);
    let step = last_checkpoint(log, &g)?;
    let vesicles = vesicles_at(log, &g, step)?;
    // the resolution test compares gaps with the mesh of the run's start, as an
    // uninterrupted run does
    let mean_edge = if step == 0 {
        crate::protocol::largest_fine_edge(&vesicles)
    } else {
        crate::protocol::largest_fine_edge(&vesicles_at(log, &g, 0)?)
    };
    let time = g.states[0][&step].time;
    let stats = stats_until(&g, step);
    let r12_initial = info
        .r12_initial
        .ok_or_else(|| corrupt(log, "run information lacks the initial R12".into()))?
        .into();
    Ok(ResumePoint {
        start: PairStart {
            state: State {
                vesicles,
                time,
                step,
                step_limit: step_limit_after(&g, step),
            },
            r12_initial,
            r0: info.r0,
            stats,
            mean_edge,
        },
        info,
        step,
        last_recorded_step,
    })
}
