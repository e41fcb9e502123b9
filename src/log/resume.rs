//! The state a recorded run can continue from: its last checkpoint (a step at which the
//! run reset its solver caches and recorded every membrane), with the run statistics of
//! the steps before it rebuilt from the log.

use super::reader::{Frame, Log, ReplayError, Selection};
use crate::log::format::topics;
use crate::log::proto::v1;
use crate::membrane::Vesicle;
use crate::mesh::{Mesh, Topology};
use crate::protocol::{PairStart, PairStats};
use crate::sim::{State, StepReport, StepTimings};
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

/// Finds the last checkpoint of `log` and rebuilds the run's state there.
pub fn resume_point(log: &Log) -> Result<ResumePoint, ReplayError> {
    // One pass over the log: the run record, every pair and solver record, the mesh
    // topologies, and the vesicle states at checkpoint steps.
    let mut info: Option<v1::RunInfo> = None;
    let mut pairs: Vec<Frame<v1::PairState>> = Vec::new();
    let mut solver: Vec<Frame<v1::SolverStats>> = Vec::new();
    let mut meshes: Vec<Vec<v1::MeshTopology>> = vec![Vec::new(); 2];
    let mut states: Vec<BTreeMap<u64, v1::VesicleState>> = vec![BTreeMap::new(); 2];
    let state_topics = [topics::state(0), topics::state(1)];
    let mesh_topics = [topics::mesh(0), topics::mesh(1)];
    let mut failure: Option<ReplayError> = None;
    log.scan(None, Selection::All, &mut |f| {
        if failure.is_some() {
            return;
        }
        let decode_error = |e: prost::DecodeError| ReplayError::Decode {
            path: log.path().to_path_buf(),
            topic: f.topic.clone(),
            step: f.step,
            detail: e.to_string(),
        };
        let (step, time) = (f.step, super::format::sim_time(f.log_time));
        let every = info.as_ref().map_or(1, |i| i.checkpoint_every.max(1));
        let result = if f.topic == topics::RUN {
            v1::RunInfo::decode(f.data.as_slice()).map(|m| info = Some(m))
        } else if f.topic == topics::PAIR {
            v1::PairState::decode(f.data.as_slice()).map(|message| {
                pairs.push(Frame {
                    step,
                    time,
                    message,
                })
            })
        } else if f.topic == topics::SOLVER {
            v1::SolverStats::decode(f.data.as_slice()).map(|message| {
                solver.push(Frame {
                    step,
                    time,
                    message,
                })
            })
        } else if let Some(i) = mesh_topics.iter().position(|t| *t == f.topic) {
            v1::MeshTopology::decode(f.data.as_slice()).map(|m| meshes[i].push(m))
        } else if let Some(i) = state_topics.iter().position(|t| *t == f.topic) {
            if f.step % every == 0 {
                v1::VesicleState::decode(f.data.as_slice()).map(|m| {
                    states[i].insert(f.step, m);
                })
            } else {
                Ok(())
            }
        } else {
            Ok(())
        };
        if let Err(e) = result {
            failure = Some(decode_error(e));
        }
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    let info = info.ok_or_else(|| ReplayError::MissingTopic {
        path: log.path().to_path_buf(),
        topic: topics::RUN.to_string(),
    })?;
    let every = info.checkpoint_every.max(1);
    states
        .iter_mut()
        .for_each(|m| m.retain(|step, _| step % every == 0));
    let last_recorded_step = pairs.last().map_or(0, |f| f.step);
    if states.iter().any(BTreeMap::is_empty) {
        return Err(corrupt(
            log,
            "a pair log has states of two vesicles; one or both are missing".into(),
        ));
    }
    // The last checkpoint step at which every vesicle's state and the step's pair and
    // solver records are all present (the solver and pair records of every earlier step
    // are needed for the run statistics).
    let complete_steps: std::collections::BTreeSet<u64> = pairs.iter().map(|f| f.step).collect();
    let step = states[0]
        .keys()
        .rev()
        .copied()
        .find(|s| {
            states.iter().all(|m| m.contains_key(s))
                && (*s == 0 || complete_steps.contains(s))
                && (1..=*s).all(|k| complete_steps.contains(&k))
        })
        .ok_or_else(|| corrupt(log, "no complete checkpoint state (not even step 0)".into()))?;

    let mut vesicles = Vec::new();
    for (i, by_step) in states.iter().enumerate() {
        let s = &by_step[&step];
        let mesh = meshes[i]
            .iter()
            .rev()
            .find(|m| m.step <= step)
            .ok_or_else(|| corrupt(log, format!("no mesh topology of vesicle {i}")))?;
        let faces: Vec<[usize; 3]> = mesh
            .triangles
            .chunks_exact(3)
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
            .collect();
        let mut topology = Topology::from_faces(faces, mesh.vertex_count as usize)
            .map_err(|e| corrupt(log, format!("mesh topology of vesicle {i}: {e}")))?;
        topology.level = Some(mesh.mesh_level).filter(|&l| l > 0);
        let n = mesh.vertex_count as usize;
        if s.positions.len() != 3 * n || s.tension.len() != n {
            return Err(corrupt(
                log,
                format!(
                    "state of vesicle {i} at step {step} has {} coordinates and {} tensions for {n} vertices",
                    s.positions.len(),
                    s.tension.len()
                ),
            ));
        }
        vesicles.push(Vesicle {
            mesh: Mesh {
                topology: Arc::new(topology),
                positions: s
                    .positions
                    .chunks_exact(3)
                    .map(|p| crate::mesh::Vec3::new(p[0], p[1], p[2]))
                    .collect(),
            },
            tension: s.tension.clone(),
            reference_area: mesh.reference_area,
            reference_volume: mesh.reference_volume,
        });
    }
    let time = states[0][&step].time;

    let mut stats = PairStats::default();
    let pair_by_step: BTreeMap<u64, &v1::PairState> =
        pairs.iter().map(|f| (f.step, &f.message)).collect();
    for f in solver.iter().filter(|f| f.step >= 1 && f.step <= step) {
        let s = &f.message;
        let Some(p) = pair_by_step.get(&f.step) else {
            continue;
        };
        let report = StepReport {
            step: s.step,
            time: s.time,
            dt: s.dt,
            velocities: Vec::new(),
            tension_iterations: s.tension_iterations as usize,
            tension_residual: s.tension_residual,
            implicit_iterations: s.implicit_iterations as usize,
            preconditioner_rebuilt: s.preconditioner_rebuilt,
            area_drift: s.area_drift.clone(),
            volume_drift: s.volume_drift.clone(),
            min_gap: p.min_gap,
            max_velocity: s.max_velocity,
            contact_pairs: p.contact_pairs as usize,
            // not recorded; the run statistics rebuilt here do not use it
            near_pairs: 0,
            far_coupling: s.far_coupling,
            far_error: (s.far_error >= 0.0).then_some(s.far_error),
            separations: s.separations as usize,
            timings: StepTimings {
                stokes: s.stokes_seconds,
                tension: s.tension_seconds,
                forces: s.forces_seconds,
                other: s.other_seconds,
            },
            fresh_caches: s.checkpoint,
        };
        stats.add(&report, p.r12.unwrap_or_default().into());
    }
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
            },
            r12_initial,
            r0: info.r0,
            stats,
        },
        info,
        step,
        last_recorded_step,
    })
}
