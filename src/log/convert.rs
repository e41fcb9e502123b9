//! Conversions between the domain types and the protobuf messages of the log, written
//! once in both directions: meshes, vesicle states, the per-step pair and solver records.
//! Lengths in a, velocities κ/(η a²), tensions κ/a², times η a³/κ.

use super::proto::v1;
use crate::membrane::Vesicle;
use crate::mesh::geometry::Moments;
use crate::mesh::{Mesh, MeshError, Topology, Vec3};
use crate::sim::{StepReport, StepTimings};
use std::sync::Arc;

/// `far_error` of a [`v1::SolverStats`] for a step without an estimate (the schema's
/// field is a plain double; error estimates are never negative).
pub const NO_FAR_ERROR: f64 = -1.0;

/// `step_error` of a [`v1::SolverStats`] for a step without an estimate, and
/// `step_limit` for a next step at the scene's size (both plain doubles in the schema).
pub const NO_STEP_ERROR: f64 = -1.0;
pub const NO_STEP_LIMIT: f64 = 0.0;

/// The step control's limit on the step after the one `s` records.
pub fn step_limit(s: &v1::SolverStats) -> Option<f64> {
    (s.step_limit > NO_STEP_LIMIT).then_some(s.step_limit)
}

/// A recorded message does not describe a valid domain object.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConvertError {
    #[error("mesh topology of vesicle {vesicle}: {source}")]
    Topology { vesicle: usize, source: MeshError },
    #[error("state of vesicle {vesicle} at step {step} has {coordinates} coordinates and {tensions} tensions for {vertices} vertices")]
    StateSize {
        vesicle: usize,
        step: u64,
        coordinates: usize,
        tensions: usize,
        vertices: usize,
    },
    #[error("mesh topology of vesicle {vesicle} has {generations} face generations for {faces} triangles")]
    FaceGenerations {
        vesicle: usize,
        generations: usize,
        faces: usize,
    },
}

/// `[x0, y0, z0, x1, …]` of vectors.
pub fn flat(v: &[Vec3]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

/// Vectors of `[x0, y0, z0, x1, …]` (a trailing partial triple is dropped).
pub fn vectors(flat: &[f64]) -> Vec<Vec3> {
    flat.chunks_exact(3)
        .map(|p| Vec3::new(p[0], p[1], p[2]))
        .collect()
}

/// The [`v1::MeshTopology`] record of membrane `vesicle` from `step` on.
pub fn mesh_topology(vesicle: usize, step: u64, v: &Vesicle) -> v1::MeshTopology {
    let topology = &v.mesh.topology;
    v1::MeshTopology {
        vesicle: vesicle as u32,
        step,
        vertex_count: topology.n_vertices as u32,
        triangles: topology
            .faces
            .iter()
            .flat_map(|f| f.map(|i| i as u32))
            .collect(),
        mesh_level: topology.level.unwrap_or(0),
        reference_area: v.reference_area,
        reference_volume: v.reference_volume,
        face_generation: topology.generation.clone(),
    }
}

/// The connectivity of a [`v1::MeshTopology`] record of membrane `vesicle`.
pub fn topology(vesicle: usize, mesh: &v1::MeshTopology) -> Result<Topology, ConvertError> {
    let faces: Vec<[usize; 3]> = mesh
        .triangles
        .chunks_exact(3)
        .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
        .collect();
    let mut topology = Topology::from_faces(faces, mesh.vertex_count as usize)
        .map_err(|source| ConvertError::Topology { vesicle, source })?;
    topology.level = Some(mesh.mesh_level).filter(|&l| l > 0);
    if !mesh.face_generation.is_empty() && mesh.face_generation.len() != topology.n_faces() {
        return Err(ConvertError::FaceGenerations {
            vesicle,
            generations: mesh.face_generation.len(),
            faces: topology.n_faces(),
        });
    }
    topology.generation = mesh.face_generation.clone();
    Ok(topology)
}

/// The [`v1::VesicleState`] record of membrane `vesicle` at `step` and `time`, with its
/// membrane velocities if given and its area, volume and centroid from `moments`.
pub fn vesicle_state(
    vesicle: usize,
    (step, time): (u64, f64),
    v: &Vesicle,
    velocities: Option<&[Vec3]>,
    moments: &Moments,
) -> v1::VesicleState {
    v1::VesicleState {
        vesicle: vesicle as u32,
        step,
        time,
        positions: flat(&v.mesh.positions),
        velocities: velocities.map(flat).unwrap_or_default(),
        tension: v.tension.clone(),
        area: moments.area,
        volume: moments.volume,
        centroid: Some(moments.centroid.into()),
    }
}

/// The membrane `vesicle` of a recorded state on its recorded mesh (`topology` built
/// from `mesh` by [`topology`]).
pub fn vesicle(
    vesicle: usize,
    mesh: &v1::MeshTopology,
    topology: Arc<Topology>,
    state: &v1::VesicleState,
) -> Result<Vesicle, ConvertError> {
    let n = mesh.vertex_count as usize;
    if state.positions.len() != 3 * n || state.tension.len() != n {
        return Err(ConvertError::StateSize {
            vesicle,
            step: state.step,
            coordinates: state.positions.len(),
            tensions: state.tension.len(),
            vertices: n,
        });
    }
    Ok(Vesicle {
        mesh: Mesh {
            topology,
            positions: vectors(&state.positions),
        },
        tension: state.tension.clone(),
        reference_area: mesh.reference_area,
        reference_volume: mesh.reference_volume,
    })
}

/// The [`v1::PairState`] record of a step that ended with `r12` (a).
pub fn pair_state(report: &StepReport, r12: Vec3) -> v1::PairState {
    v1::PairState {
        step: report.step,
        time: report.time,
        r12: Some(r12.into()),
        min_gap: report.min_gap,
        contact_pairs: report.contact_pairs as u32,
    }
}

/// The [`v1::SolverStats`] record of a step.
pub fn solver_stats(report: &StepReport) -> v1::SolverStats {
    let timings = &report.timings;
    v1::SolverStats {
        step: report.step,
        time: report.time,
        dt: report.dt,
        tension_iterations: report.tension_iterations as u32,
        tension_residual: report.tension_residual,
        preconditioner_rebuilt: report.preconditioner_rebuilt,
        wall_seconds: timings.total(),
        stokes_seconds: timings.stokes,
        tension_seconds: timings.tension,
        forces_seconds: timings.forces,
        other_seconds: timings.other,
        area_drift: report.area_drift.clone(),
        volume_drift: report.volume_drift.clone(),
        max_velocity: report.max_velocity,
        separations: report.separations as u32,
        checkpoint: report.fresh_caches,
        implicit_iterations: report.implicit_iterations as u32,
        far_coupling: report.far_coupling,
        far_error: report.far_error.unwrap_or(NO_FAR_ERROR),
        step_error: report.step_error.unwrap_or(NO_STEP_ERROR),
        step_limit: report.step_limit.unwrap_or(NO_STEP_LIMIT),
        contact_power: report.contact_power,
    }
}

/// The [`StepReport`] a step's solver and pair records hold: everything but the
/// velocities (in the vesicle states) and `near_pairs` (not recorded: 0).
pub fn step_report(s: &v1::SolverStats, p: &v1::PairState) -> StepReport {
    StepReport {
        step: s.step,
        time: s.time,
        dt: s.dt,
        step_error: (s.step_error >= 0.0).then_some(s.step_error),
        step_limit: step_limit(s),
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
        contact_power: s.contact_power,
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::icosphere;

    #[test]
    fn a_vesicle_round_trips_through_its_records() {
        let mut v = Vesicle::new(icosphere(2).unwrap());
        v.tension
            .iter_mut()
            .enumerate()
            .for_each(|(i, z)| *z = 0.1 * i as f64);
        let mesh = mesh_topology(1, 7, &v);
        let state = vesicle_state(1, (7, 0.25), &v, None, &v.moments());
        let topo = Arc::new(topology(1, &mesh).unwrap());
        let back = vesicle(1, &mesh, topo, &state).unwrap();
        assert_eq!(back.mesh.positions, v.mesh.positions);
        assert_eq!(back.tension, v.tension);
        assert_eq!(*back.mesh.topology, *v.mesh.topology);
        assert_eq!(back.reference_area.to_bits(), v.reference_area.to_bits());
        let mut short = state.clone();
        short.tension.pop();
        assert!(matches!(
            vesicle(1, &mesh, back.mesh.topology.clone(), &short),
            Err(ConvertError::StateSize { vertices: 162, .. })
        ));
    }

    /// A locally refined mesh keeps its face generations, and a record whose generations
    /// do not match its triangles is refused.
    #[test]
    fn a_refined_topology_round_trips_with_its_generations() {
        let v = Vesicle::new(icosphere(2).unwrap());
        let normals = v.geometry().vertex_normals;
        let marked: Vec<bool> = (0..v.mesh.topology.n_faces()).map(|f| f < 10).collect();
        let refined = crate::mesh::refine::refine_marked(&v.mesh, &normals, &marked).unwrap();
        let v = Vesicle::new(refined.mesh);
        let mut mesh = mesh_topology(0, 0, &v);
        let back = topology(0, &mesh).unwrap();
        assert_eq!(back, *v.mesh.topology);
        assert!(back.generation.contains(&1));
        mesh.face_generation.pop();
        assert!(matches!(
            topology(0, &mesh),
            Err(ConvertError::FaceGenerations { vesicle: 0, .. })
        ));
    }

    #[test]
    fn a_missing_far_error_round_trips() {
        let p = v1::PairState {
            min_gap: 0.5,
            ..Default::default()
        };
        for far in [None, Some(0.0), Some(3e-6)] {
            let s = v1::SolverStats {
                far_error: far.unwrap_or(NO_FAR_ERROR),
                ..Default::default()
            };
            assert_eq!(step_report(&s, &p).far_error, far);
        }
    }
}
