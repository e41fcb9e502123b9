//! Turning a validated scene into simulations: parameters, initial shapes, the pair set-up
//! and the pair run loop with its summary. No file I/O here (see `cache` and `main`).

pub mod cache;
pub mod contact_sensitivity;
pub mod facing;
pub mod mobility;
pub mod step_limit;

use crate::config::{imposed_flow, step_params, ContactPolicy, MeshReducedVolume, Scene};
use crate::membrane::contact::overlapping;
use crate::membrane::Vesicle;
use crate::mesh::geometry::cross_section;
use crate::mesh::{icosphere_reduced_volume, prolate_vesicle, MeshError, Vec3};
use crate::sim::{Observer, ObserverError, SimError, Simulation, State, StepReport};
use crate::wall::Wall;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The initial shape of vesicle `index` (0 or 1): an equal-volume prolate spheroid at the
/// scene's initial inclination, centred at the origin.
pub fn initial_vesicle(scene: &Scene, index: usize) -> Result<Vesicle, MeshError> {
    let p = scene.vesicle(index);
    let nu = p.reduced_volume * round_reduced_volume(scene, index)?;
    Ok(Vesicle::new(prolate_vesicle(
        p.mesh_level,
        nu,
        p.radius,
        scene.relax.initial_inclination,
    )?))
}

/// The mesh ν that stands for ν = 1 under `solver.mesh_reduced_volume`: 1 (`flat`), or
/// the icosphere's of vesicle `index`'s level (`relative`). A mesh of ν_h stands for
/// the reduced volume `ν_h / round_reduced_volume`.
pub fn round_reduced_volume(scene: &Scene, index: usize) -> Result<f64, MeshError> {
    match scene.solver.mesh_reduced_volume {
        MeshReducedVolume::Flat => Ok(1.0),
        MeshReducedVolume::Relative => icosphere_reduced_volume(scene.vesicle(index).mesh_level),
    }
}

/// Places copies of two relaxed vesicles so that `R12 = C2 − C1 = r12`, symmetric about
/// the origin (C1 = −r12/2, C2 = +r12/2).
pub fn place_pair(first: &Vesicle, second: &Vesicle, r12: Vec3) -> State {
    let mut a = first.clone();
    let mut b = second.clone();
    let ca = a.geometry().centroid;
    let cb = b.geometry().centroid;
    a.translate(-r12 * 0.5 - ca);
    b.translate(r12 * 0.5 - cb);
    State::initial(vec![a, b])
}

/// The start of a fresh pair run: copies of the two relaxed vesicles, refined where they
/// will face each other if `pair.refine_levels > 0` ([`facing`]), placed at the scene's
/// `R12 = (pair.x0, pair.y0, pair.z0)` (a) by [`place_pair`], checked not to overlap.
/// Every pair run starts here.
pub fn start_pair(
    scene: &Scene,
    first: &Vesicle,
    second: &Vesicle,
) -> Result<PairStart, OverlapError> {
    let r12 = Vec3::new(scene.pair.x0, scene.pair.y0, scene.pair.z0);
    let refine = |v: &Vesicle, index: usize| -> Vesicle {
        let p = &scene.pair;
        match facing::FacingPath::new(r12, index) {
            Some(path) if p.refine_levels > 0 => {
                // refining a closed manifold mesh gives one: a failure is a bug
                facing::refine_facing(v, path, p.refine_levels, p.refine_width)
                    .expect("a refined closed mesh")
            }
            _ => v.clone(),
        }
    };
    let state = place_pair(&refine(first, 0), &refine(second, 1), r12);
    check_no_overlap(&state)?;
    if let Some(wall) = imposed_flow(scene).wall() {
        check_clear_of_wall(&state, &wall)?;
    }
    Ok(PairStart::fresh(state))
}

/// The initial vesicles intersect each other or the wall.
#[derive(Debug, thiserror::Error)]
pub enum OverlapError {
    #[error("the initial vesicles overlap at R12 = ({x:.3}, {y:.3}, {z:.3}) a (pair.x0, pair.y0, pair.z0): move them apart")]
    Vesicles { x: f64, y: f64, z: f64 },
    #[error("invalid value for wall.position: {position} (allowed: a plane no vesicle crosses; vesicle {vesicle} reaches {depth:.3} a past it: move the wall or the pair)")]
    Wall {
        position: f64,
        vesicle: usize,
        depth: f64,
    },
}

/// Checks that a placed pair does not intersect.
pub fn check_no_overlap(state: &State) -> Result<(), OverlapError> {
    if overlapping(&state.vesicles) {
        let r = state.r12();
        return Err(OverlapError::Vesicles {
            x: r.x,
            y: r.y,
            z: r.z,
        });
    }
    Ok(())
}

/// Checks that every vertex of every placed vesicle lies in the fluid, above the wall.
pub fn check_clear_of_wall(state: &State, wall: &Wall) -> Result<(), OverlapError> {
    for (k, v) in state.vesicles.iter().enumerate() {
        let lowest = v
            .mesh
            .positions
            .iter()
            .map(|x| wall.height(x))
            .fold(f64::INFINITY, f64::min);
        if lowest <= 0.0 {
            return Err(OverlapError::Wall {
                position: wall.position,
                vesicle: k + 1,
                depth: -lowest,
            });
        }
    }
    Ok(())
}

/// The JSON summary of a pair run (lengths in a, time in η a³/κ).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PairSummary {
    /// Net transverse displacements of R12: `y_f − y_i`, `z_f − z_i` (a).
    pub delta_y: f64,
    pub delta_z: f64,
    /// Radius of the xy cross-section of vesicle 1 before the interaction (a).
    pub r0: f64,
    pub x0: f64,
    pub y0: f64,
    pub z0: f64,
    /// Final R12 (a).
    pub r12_final: [f64; 3],
    pub steps: u64,
    pub sim_time: f64,
    pub wall_seconds: f64,
    /// Mean wall time per step (ms).
    pub step_ms_mean: f64,
    /// Largest `|A/A⁰ − 1|` and `|V/V⁰ − 1|` of any vesicle over the run, measured each
    /// step before the projection back onto `A⁰`, `V⁰` (which leaves both below 1e-10).
    pub area_drift_max: f64,
    pub volume_drift_max: f64,
    /// Smallest vertex–vertex distance between the membranes over the run (a).
    pub min_gap: f64,
    /// R12.x where the gap was smallest (a).
    pub min_gap_x: f64,
    pub tension_iterations_mean: f64,
    pub tension_residual_max: f64,
    /// Steps in which the contact repulsion acted, and vertices moved by the last-resort
    /// non-penetration step over the run (0 unless the gap closed below the mesh scale).
    pub contact_steps: u64,
    pub separations: u64,
    /// Steps that coupled the membranes through their coarser mesh levels
    /// (`solver.far_tolerance`).
    #[serde(default)]
    pub far_coupling_steps: u64,
    pub capillary: f64,
    pub dt: f64,
    pub mesh_levels: [u32; 2],
    pub reduced_volumes: [f64; 2],
    /// Largest mean edge length of the two meshes at the start of the run (a; of their
    /// finest faces if locally refined; of the same meshes for a resumed run).
    #[serde(default)]
    pub mean_edge: f64,
    /// Whether the close passage was resolved by the meshes: the gap never fell below one
    /// mean edge length and the contact repulsion never acted. When false, Δy depends on
    /// the contact regularisation (`solver.contact_range`; by how much at the run's level
    /// and offset: [`contact_sensitivity`]): refine the mesh to resolve it.
    #[serde(default = "resolved_by_default")]
    pub contact_resolved: bool,
    /// `solver.contact_distance` (a): the contact range fixed in units of a, or 0 when
    /// it is `solver.contact_range` mean edges.
    #[serde(default)]
    pub contact_distance: f64,
    /// `time.tolerance` (a): the step control's local error target, 0 for fixed steps.
    #[serde(default)]
    pub tolerance: f64,
    /// Work of the contact repulsion on the membranes over the run (κ): its force times
    /// the membranes' relative velocity at each contact pair, summed over the steps.
    /// Negative while it holds them apart on the approach, positive as it lets go.
    #[serde(default)]
    pub contact_work: f64,
}

fn resolved_by_default() -> bool {
    true
}

impl PairSummary {
    /// The warning for an unresolved close passage, if there was one.
    pub fn contact_warning(&self) -> Option<String> {
        if self.contact_resolved {
            return None;
        }
        let level = self.mesh_levels[0].max(self.mesh_levels[1]);
        let dependence = if self.contact_distance > 0.0 {
            format!(
                "solver.contact_distance (here {} a; measured at mesh levels 3 and 4",
                self.contact_distance
            )
        } else {
            let sensitivity = match contact_sensitivity::nearest(level, self.y0) {
                Some(s) => format!(
                    "measured at mesh level {}, y0 = {} a: Δy changed by {:.0} % when the range went from 1 to 2 edges",
                    s.level,
                    s.y0,
                    100.0 * s.relative_change
                ),
                None => "not measured".into(),
            };
            format!("solver.contact_range ({sensitivity}")
        };
        Some(format!(
            "the close passage was not resolved by the meshes: the gap fell to {:.3e} a = {:.2} mean edge lengths (h = {:.4} a) at x = {:.3} a and the contact repulsion acted in {} steps, so Δy depends on {dependence}; docs/near-contact.md). Refine the meshes (vesicle.mesh_level) until the gap exceeds an edge, or set guard.unresolved_contact = \"error\" to stop such runs",
            self.min_gap,
            self.min_gap / self.mean_edge.max(f64::MIN_POSITIVE),
            self.mean_edge,
            self.min_gap_x,
            self.contact_steps
        ))
    }
}

/// Running statistics of a pair run; an [`Observer`].
#[derive(Debug, Clone, Default)]
pub struct PairStats {
    pub steps: u64,
    pub area_drift_max: f64,
    pub volume_drift_max: f64,
    pub min_gap: f64,
    pub min_gap_x: f64,
    pub iterations_total: u64,
    pub residual_max: f64,
    pub contact_steps: u64,
    pub separations: u64,
    pub far_coupling_steps: u64,
    /// Work of the contact repulsion on the membranes, Σ power · dt (κ).
    pub contact_work: f64,
    /// Sum of the steps' wall times (s).
    pub wall_seconds: f64,
    pub last_r12: Vec3,
}

impl PairStats {
    /// Adds one step's figures; `r12` is R12 after the step.
    pub fn add(&mut self, report: &StepReport, r12: Vec3) {
        if self.steps == 0 {
            self.min_gap = f64::INFINITY;
        }
        self.steps += 1;
        self.area_drift_max = report
            .area_drift
            .iter()
            .fold(self.area_drift_max, |m, d| m.max(d.abs()));
        self.volume_drift_max = report
            .volume_drift
            .iter()
            .fold(self.volume_drift_max, |m, d| m.max(d.abs()));
        if report.min_gap < self.min_gap {
            self.min_gap = report.min_gap;
            self.min_gap_x = r12.x;
        }
        self.iterations_total += report.tension_iterations as u64;
        self.residual_max = self.residual_max.max(report.tension_residual);
        self.contact_steps += u64::from(report.contact_pairs > 0);
        self.separations += report.separations as u64;
        self.far_coupling_steps += u64::from(report.far_coupling);
        self.contact_work += report.contact_power * report.dt;
        self.wall_seconds += report.timings.total();
        self.last_r12 = r12;
    }
}

impl Observer for PairStats {
    fn observe(&mut self, state: &State, report: &StepReport) -> Result<(), ObserverError> {
        self.add(report, state.r12());
        Ok(())
    }
}

/// Where a pair run starts: a fresh placement, or a checkpoint of a recorded run.
#[derive(Debug, Clone)]
pub struct PairStart {
    pub state: State,
    /// R12 at the start of the whole run (a).
    pub r12_initial: Vec3,
    /// xy cross-section radius of vesicle 1 at the start of the whole run (a).
    pub r0: f64,
    /// Statistics of the steps already taken (empty for a fresh start).
    pub stats: PairStats,
    /// The larger of the two membranes' mean edge lengths at the start of the whole run
    /// (a; of their finest faces if locally refined): the length a gap must exceed to
    /// count as resolved by the meshes.
    pub mean_edge: f64,
}

impl PairStart {
    /// A run from `state` at step 0.
    pub fn fresh(state: State) -> Self {
        let first = &state.vesicles[0];
        let g = first.geometry();
        let r0 = cross_section(
            &first.mesh.topology,
            &first.mesh.positions,
            None,
            g.centroid.z,
        )
        .radius();
        PairStart {
            r12_initial: state.r12(),
            r0,
            mean_edge: largest_fine_edge(&state.vesicles),
            state,
            stats: PairStats::default(),
        }
    }
}

/// The largest of the membranes' finest-face edge lengths (a): their mean edges
/// unless locally refined ([`crate::mesh::geometry::Geometry::fine_edge`]).
pub fn largest_fine_edge(vesicles: &[crate::membrane::Vesicle]) -> f64 {
    vesicles
        .iter()
        .map(|v| v.geometry().fine_edge)
        .fold(0.0, f64::max)
}

/// A pair run stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("the run reached time.max_steps = {max_steps} with R12.x = {x:.3} a still below pair.x_end = {x_end} a; raise time.max_steps")]
    MaxSteps { max_steps: u64, x: f64, x_end: f64 },
    #[error("interrupted at step {step}")]
    Interrupted { step: u64 },
    #[error("stopped at step {step}: {source}")]
    Observer { step: u64, source: ObserverError },
    #[error("unresolved close passage at step {step} (R12.x = {x:.3} a): the meshes no longer resolve the gap (vertex–vertex gap {gap:.3e} a, mean edge length h = {edge:.4} a{contact}), so Δy would depend on the contact regularisation (guard.unresolved_contact = \"error\"); refine the meshes (vesicle.mesh_level), start further apart in y0, or set guard.unresolved_contact = \"warn\"")]
    UnresolvedContact {
        step: u64,
        x: f64,
        gap: f64,
        edge: f64,
        contact: String,
    },
}

/// Integrates a placed pair until `R12.x ≥ x_end`, calling `observer` every step and
/// `keep_going` before each (return false to stop, e.g. on Ctrl-C). Solver caches are
/// reset every `record.checkpoint_every` steps, so a recorded run can be resumed bitwise
/// from any multiple of it.
pub fn run_pair(
    scene: &Scene,
    start: PairStart,
    observer: &mut dyn Observer,
    keep_going: &dyn Fn() -> bool,
) -> Result<PairSummary, RunError> {
    let clock = Instant::now();
    let PairStart {
        state,
        r12_initial,
        r0,
        mut stats,
        mean_edge,
    } = start;
    let prior_wall = stats.wall_seconds;
    let levels = [scene.vesicle(0).mesh_level, scene.vesicle(1).mesh_level];
    let nus = [
        scene.vesicle(0).reduced_volume,
        scene.vesicle(1).reduced_volume,
    ];
    let checkpoint_every = scene.record.checkpoint_every.max(1);
    let mut sim = Simulation::new(state, step_params(scene));
    let mut r12 = sim.state.r12();
    loop {
        if r12.x >= scene.pair.x_end {
            break;
        }
        if sim.state.step >= scene.time.max_steps {
            return Err(RunError::MaxSteps {
                max_steps: scene.time.max_steps,
                x: r12.x,
                x_end: scene.pair.x_end,
            });
        }
        if !keep_going() {
            return Err(RunError::Interrupted {
                step: sim.state.step,
            });
        }
        if sim.state.step % checkpoint_every == 0 {
            sim.reset_caches();
        }
        let report = sim.step()?;
        r12 = sim.state.r12();
        stats.add(&report, r12);
        observer
            .observe(&sim.state, &report)
            .map_err(|source| RunError::Observer {
                step: report.step,
                source,
            })?;
        let unresolved = report.min_gap < mean_edge || report.contact_pairs > 0;
        if unresolved && scene.guard.unresolved_contact == ContactPolicy::Error {
            return Err(RunError::UnresolvedContact {
                step: report.step,
                x: r12.x,
                gap: report.min_gap,
                edge: mean_edge,
                contact: if report.contact_pairs > 0 {
                    format!(
                        "; the contact repulsion acts on {} vertices",
                        report.contact_pairs
                    )
                } else {
                    String::new()
                },
            });
        }
    }
    let wall = prior_wall + clock.elapsed().as_secs_f64();
    Ok(PairSummary {
        delta_y: r12.y - r12_initial.y,
        delta_z: r12.z - r12_initial.z,
        r0,
        x0: r12_initial.x,
        y0: r12_initial.y,
        z0: r12_initial.z,
        r12_final: [r12.x, r12.y, r12.z],
        steps: sim.state.step,
        sim_time: sim.state.time,
        wall_seconds: wall,
        step_ms_mean: 1e3 * wall / sim.state.step.max(1) as f64,
        area_drift_max: stats.area_drift_max,
        volume_drift_max: stats.volume_drift_max,
        min_gap: stats.min_gap,
        min_gap_x: stats.min_gap_x,
        tension_iterations_mean: stats.iterations_total as f64 / stats.steps.max(1) as f64,
        tension_residual_max: stats.residual_max,
        contact_steps: stats.contact_steps,
        far_coupling_steps: stats.far_coupling_steps,
        separations: stats.separations,
        capillary: scene.flow.capillary,
        dt: scene.time.dt,
        mesh_levels: levels,
        reduced_volumes: nus,
        mean_edge,
        contact_resolved: stats.min_gap >= mean_edge
            && stats.contact_steps == 0
            && stats.separations == 0,
        contact_distance: scene.solver.contact_distance,
        tolerance: scene.time.tolerance,
        contact_work: stats.contact_work,
    })
}
