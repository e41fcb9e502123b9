//! The stages of one time step, each a function of its own inputs, in the order
//! [`super::Simulation::step`] calls them: membrane geometry and loads, the single-layer
//! operator, the velocity before the tension solve, the area-rate targets, the vertex
//! velocities, and the vertex update with its corrections. Units: lengths a, time
//! η a³/κ, velocities κ/(η a²), forces κ/a, tensions κ/a².

use super::params::{StepParams, CLOSE_GAP_EDGES, WALL_IMAGE_TOLERANCE};
use crate::flow::ImposedFlow;
use crate::membrane::bending::Bending;
use crate::membrane::constraints::restore_area_and_volume;
use crate::membrane::contact::{
    add_contact_forces, contact_pairs, separate_membranes, ContactPair, ContactRange,
};
use crate::membrane::tension::TensionProblem;
use crate::membrane::Vesicle;
use crate::mesh::geometry::Geometry;
use crate::mesh::Vec3;
use crate::stokes::blake::image_level;
use crate::stokes::far::Hierarchy;
use crate::stokes::{SelfQuadrature, SurfaceRef};
use crate::wall::Wall;

/// `Σ A_i u_i / Σ A_i`: the area-weighted mean of a vertex field.
pub(super) fn area_mean(u: &[Vec3], areas: &[f64]) -> Vec3 {
    let weight: f64 = areas.iter().sum();
    u.iter().zip(areas).map(|(a, w)| a * *w).sum::<Vec3>() / weight
}

/// The largest mean edge length of the membranes (a).
pub(super) fn largest_mean_edge(geoms: &[Geometry]) -> f64 {
    geoms.iter().map(|g| g.mean_edge).fold(0.0, f64::max)
}

/// Whether the membranes are within [`CLOSE_GAP_EDGES`] mean edges of each other, with
/// `gap` (a) the smallest gap between them.
pub(super) fn membranes_close(geoms: &[Geometry], gap: impl FnOnce() -> f64) -> bool {
    if geoms.len() < 2 {
        return false;
    }
    gap() < CLOSE_GAP_EDGES * largest_mean_edge(geoms)
}

/// The step size (η a³/κ): `dt`, or `min(dt, contact_dt)` while the membranes are close.
pub(super) fn step_size(p: &StepParams, close: bool) -> f64 {
    if close && p.contact_dt > 0.0 {
        p.dt.min(p.contact_dt)
    } else {
        p.dt
    }
}

/// The bending force of every membrane, its body force `F A_i / A` if it has one, plus
/// the contact repulsion between them (global numbering, κ/a), and the contact pairs.
pub(super) fn bending_and_contact_forces(
    vesicles: &[Vesicle],
    bending: &[Bending],
    geoms: &[Geometry],
    p: &StepParams,
) -> (Vec<Vec3>, Vec<ContactPair>) {
    let n = vesicles.iter().map(|v| v.mesh.n_vertices()).sum();
    let mut forces = Vec::with_capacity(n);
    for (k, (v, b)) in vesicles.iter().zip(bending).enumerate() {
        let mut f = vec![Vec3::zeros(); v.mesh.n_vertices()];
        b.energy_and_forces(&v.mesh.positions, 1.0, &mut f);
        if let Some(body) = p.body_forces.get(k) {
            let g = &geoms[k];
            for (fi, area) in f.iter_mut().zip(&g.vertex_areas) {
                *fi += body * (area / g.area);
            }
        }
        forces.extend(f);
    }
    let contacts = match contact_range(p) {
        Some(range) if vesicles.len() > 1 => contact_pairs(
            vesicles,
            geoms,
            range,
            p.contact_strength * p.flow.capillary().max(1.0),
        ),
        _ => Vec::new(),
    };
    add_contact_forces(&contacts, &mut forces);
    (forces, contacts)
}

/// The membranes as the single layer sees them.
pub(super) fn surfaces<'a>(vesicles: &'a [Vesicle], geoms: &'a [Geometry]) -> Vec<SurfaceRef<'a>> {
    vesicles
        .iter()
        .zip(geoms)
        .map(|(v, g)| SurfaceRef {
            topology: &v.mesh.topology,
            positions: &v.mesh.positions,
            geometry: g,
        })
        .collect()
}

/// Rebuilds each membrane's self quadrature that is missing or has drifted more than
/// `quadrature_drift` mean edges; returns how many were rebuilt.
pub(super) fn refresh_self_quadrature(
    cache: &mut [Option<SelfQuadrature>],
    surfaces: &[SurfaceRef],
    p: &StepParams,
) -> u64 {
    let mut rebuilt = 0;
    for (k, surf) in surfaces.iter().enumerate() {
        let stale = match &cache[k] {
            Some(q) => q.drift(surf) > p.quadrature_drift,
            None => true,
        };
        if stale {
            cache[k] = Some(SelfQuadrature::new(surf, &p.quadrature));
            rebuilt += 1;
        }
    }
    rebuilt
}

/// Smallest distance between the centroids of two membranes (a); infinite for one.
pub(super) fn centroid_distance(geoms: &[Geometry]) -> f64 {
    let mut d = f64::INFINITY;
    for (a, ga) in geoms.iter().enumerate() {
        for gb in &geoms[a + 1..] {
            d = d.min((ga.centroid - gb.centroid).norm());
        }
    }
    d
}

/// The tension the solve starts from: each vertex's `ζⁿ` plus the predicted change.
pub(super) fn starting_tension(vesicles: &[Vesicle], predicted: &[f64]) -> Vec<f64> {
    vesicles
        .iter()
        .flat_map(|v| v.tension.iter().copied())
        .zip(predicted)
        .map(|(z, d)| z + d)
        .collect()
}

/// All vertex positions in global numbering (a).
pub(super) fn positions(vesicles: &[Vesicle]) -> Vec<Vec3> {
    vesicles
        .iter()
        .flat_map(|v| v.mesh.positions.iter().copied())
        .collect()
}

/// The hierarchy level the wall's images are summed on this step ([`image_level`] with
/// [`WALL_IMAGE_TOLERANCE`], the lowest vertex and the largest mean edge of any
/// membrane); 0 (every vertex) without hierarchies.
pub(super) fn wall_image_level(
    wall: &Wall,
    vesicles: &[Vesicle],
    geoms: &[Geometry],
    hierarchies: &[Hierarchy],
) -> usize {
    if hierarchies.len() != vesicles.len() {
        return 0;
    }
    let lowest = vesicles
        .iter()
        .flat_map(|v| v.mesh.positions.iter().map(|x| wall.height(x)))
        .fold(f64::INFINITY, f64::min);
    let edge = geoms.iter().map(|g| g.mean_edge).fold(0.0, f64::max);
    let depth = hierarchies.iter().map(Hierarchy::depth).min().unwrap_or(0);
    image_level(edge, lowest, depth, WALL_IMAGE_TOLERANCE)
}

/// The velocity before the tension solve, `u0 = S[F − Dᵀζ] + v∞` (κ/(η a²)), with the
/// total force `F − Dᵀζ` (κ/a) it was made of.
pub(super) fn velocity_at_tension(
    problem: &TensionProblem,
    forces: &[Vec3],
    zeta: &[f64],
    positions: &[Vec3],
    flow: &ImposedFlow,
) -> (Vec<Vec3>, Vec<Vec3>) {
    let n = forces.len();
    let mut tension_force = vec![Vec3::zeros(); n];
    problem.tension_force(zeta, &mut tension_force);
    let total: Vec<Vec3> = forces
        .iter()
        .zip(&tension_force)
        .map(|(a, b)| a + b)
        .collect();
    let mut u0 = vec![Vec3::zeros(); n];
    problem.operator.apply(&total, &mut u0);
    flow.add_to(positions, &mut u0);
    (total, u0)
}

/// The area rate each vertex's dual cell is asked for (a²/(η a³/κ)): `A_i (A⁰/A − 1)/τ`,
/// which relaxes the global area drift with time `τ = area_relaxation_time`.
pub(super) fn area_rate_targets(vesicles: &[Vesicle], geoms: &[Geometry], tau: f64) -> Vec<f64> {
    let n = vesicles.iter().map(|v| v.mesh.n_vertices()).sum();
    let mut target = Vec::with_capacity(n);
    for (v, g) in vesicles.iter().zip(geoms) {
        let rate = (v.reference_area / g.area - 1.0) / tau;
        target.extend(g.vertex_areas.iter().map(|a| a * rate));
    }
    target
}

/// The scale of the area rates the tension must cancel: `‖D v∞‖` of the imposed flow.
pub(super) fn flow_scale(problem: &TensionProblem, positions: &[Vec3], flow: &ImposedFlow) -> f64 {
    let shear: Vec<Vec3> = positions.iter().map(|x| flow.velocity(x)).collect();
    let mut rates = vec![0.0; positions.len()];
    problem.area_rates(&shear, &mut rates);
    rates.iter().map(|r| r * r).sum::<f64>().sqrt()
}

/// The explicit vertex velocities `Wⁿ` from the membrane velocities `u`: per membrane,
/// its area-weighted mean velocity, the normal part of the rest, and the tangential mesh
/// smoothing `reg_rate · (Δx)_tangential` (the umbrella Laplacian).
pub(super) fn vertex_velocities(
    vesicles: &[Vesicle],
    geoms: &[Geometry],
    u: &[Vec3],
    reg_rate: f64,
) -> Vec<Vec3> {
    let mut explicit = Vec::with_capacity(u.len());
    let mut offset = 0;
    for (v, g) in vesicles.iter().zip(geoms) {
        let nk = v.mesh.n_vertices();
        let uk = &u[offset..offset + nk];
        let mean_u = area_mean(uk, &g.vertex_areas);
        let topo = &v.mesh.topology;
        explicit.extend((0..nk).map(|i| {
            let x = v.mesh.positions[i];
            let nrm = g.vertex_normals[i];
            let rel = uk[i] - mean_u;
            let nb = topo.neighbors(i);
            let centre = nb.iter().map(|&j| v.mesh.positions[j]).sum::<Vec3>() / nb.len() as f64;
            let lap = centre - x;
            let tangential = (lap - nrm * nrm.dot(&lap)) * reg_rate;
            mean_u + nrm * rel.dot(&nrm) + tangential
        }));
        offset += nk;
    }
    explicit
}

/// What [`advance`] measured, per membrane.
pub(super) struct Advanced {
    /// The membrane velocities at the start of the step (κ/(η a²)).
    pub velocities: Vec<Vec<Vec3>>,
    /// `A/A⁰ − 1` and `V/V⁰ − 1` after the move, before the projection.
    pub area_drift: Vec<f64>,
    pub volume_drift: Vec<f64>,
}

/// Moves every membrane: tensions by `predicted + increment`, vertices by
/// `dt · step_velocity`; measures the drifts, then projects back onto the reference area
/// and volume if `volume_correction` (the volume only under an imposed mean tension).
pub(super) fn advance(
    vesicles: &mut [Vesicle],
    tension_change: (&[f64], &[f64]),
    step_velocity: &[Vec3],
    u: &[Vec3],
    dt: f64,
    p: &StepParams,
) -> Advanced {
    let (predicted, increment) = tension_change;
    let mut velocities = Vec::with_capacity(vesicles.len());
    let mut area_drift = Vec::new();
    let mut volume_drift = Vec::new();
    let mut offset = 0;
    for v in vesicles.iter_mut() {
        let nk = v.mesh.n_vertices();
        for (i, z) in v.tension.iter_mut().enumerate() {
            *z += predicted[offset + i] + increment[offset + i];
        }
        for (x, w) in v
            .mesh
            .positions
            .iter_mut()
            .zip(&step_velocity[offset..offset + nk])
        {
            *x += w * dt;
        }
        let g_new = Geometry::new(&v.mesh.topology, &v.mesh.positions);
        volume_drift.push(g_new.volume / v.reference_volume - 1.0);
        area_drift.push(g_new.area / v.reference_area - 1.0);
        if p.volume_correction {
            // with an imposed mean tension the total area is free: fix the volume only
            restore_area_and_volume(v, !p.tension.pin_mean);
        }
        velocities.push(u[offset..offset + nk].to_vec());
        offset += nk;
    }
    Advanced {
        velocities,
        area_drift,
        volume_drift,
    }
}

/// The contact repulsion's range: `contact_distance` (a) if set, else `contact_range`
/// mean edges; `None` when both are 0 (no repulsion).
pub(super) fn contact_range(p: &StepParams) -> Option<ContactRange> {
    if p.contact_distance > 0.0 {
        Some(ContactRange::Distance(p.contact_distance))
    } else if p.contact_range > 0.0 {
        Some(ContactRange::Edges(p.contact_range))
    } else {
        None
    }
}

/// The last-resort non-penetration step (vertices closer than a fifth of the contact
/// range, at the step's start, to the other membrane), followed by the area and volume
/// projection; returns the vertices moved.
pub(super) fn separate(vesicles: &mut [Vesicle], geoms: &[Geometry], p: &StepParams) -> usize {
    let Some(range) = contact_range(p).filter(|_| vesicles.len() > 1) else {
        return 0;
    };
    let fine = geoms.iter().map(|g| g.fine_edge).fold(0.0, f64::max);
    let moved = separate_membranes(vesicles, 0.2 * range.at(fine));
    if moved > 0 && p.volume_correction {
        for v in vesicles.iter_mut() {
            restore_area_and_volume(v, !p.tension.pin_mean);
        }
    }
    moved
}
