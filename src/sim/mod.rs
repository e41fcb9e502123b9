//! The simulation: a [`State`] integrated in time, one step at a time, with the
//! blow-up guard and the observers that see every step.
//!
//! Each step, for every membrane: geometry → bending and contact forces → single-layer
//! operator → tension solve (local area conservation with the full velocity) → vertex
//! velocities (the normal velocity, the membrane's mean velocity and a tangential mesh
//! regularisation) → the integrator's step velocity → vertex update with the area and
//! volume projection → non-penetration → guard. Units: lengths `a`, time `η a³/κ`,
//! velocities `κ/(η a²)`, tension `κ/a²`, the shear rate equals `Ca`.

mod caches;
mod guard;
mod implicit;
mod integrator;
pub mod params;
pub mod relax;
pub mod report;
mod stages;
pub mod step_control;

pub use params::{
    Guard, ImplicitOptions, Integrator, StepParams, CLOSE_GAP_EDGES, IMPLICIT_RADIUS_EDGES,
};
pub use report::{
    Observer, ObserverError, RelaxWindow, Silent, SimError, State, StepReport, StepTimings,
};

use crate::krylov::KrylovStats;
use crate::membrane::bending::Bending;
use crate::membrane::contact::{min_gap, ContactPair};
use crate::membrane::tension::{TensionProblem, TensionStats};
use crate::mesh::geometry::Geometry;
use crate::mesh::Vec3;
use crate::stokes::far::Hierarchy;
use crate::stokes::{SelfQuadrature, SingleLayer};
use caches::{Caches, FarEstimate};
use implicit::{ImplicitStep, Membranes};
use std::time::Instant;

/// Integrates a [`State`] in time.
pub struct Simulation {
    pub state: State,
    pub params: StepParams,
    /// Each membrane's bending operator (fixed by its topology).
    bending: Vec<Bending>,
    /// Each membrane's coarser mesh levels, for the far coupling (empty if a mesh lacks
    /// them, or for one membrane).
    hierarchies: Vec<Hierarchy>,
    caches: Caches,
    /// Self-quadrature rebuilds so far (all membranes).
    pub quadrature_rebuilds: u64,
}

/// What the velocity stages of a step computed (global vertex numbering).
struct Velocities {
    /// The step size these velocities are for (η a³/κ).
    dt: f64,
    /// Membrane velocities `u = u0 − S[Dᵀ δζ]` (κ/(η a²)).
    u: Vec<Vec3>,
    /// Explicit vertex velocities `Wⁿ` and the step velocity the integrator made of them.
    explicit: Vec<Vec3>,
    step_velocity: Vec<Vec3>,
    /// Predicted tension change and the solve's increment (κ/a²).
    predicted: Vec<f64>,
    increment: Vec<f64>,
    stats: TensionStats,
    rebuilt: bool,
    max_velocity: f64,
    implicit_iterations: usize,
    /// Wall time of the semi-implicit solve (s), counted as Stokes time.
    implicit_seconds: f64,
    contact_pairs: usize,
    /// Rate of work of the contact repulsion with the step velocity (κ²/(η a³)).
    contact_power: f64,
    coupling: Coupling,
    /// When the step's "other" wall time started.
    other_start: Instant,
}

/// What the single layer of a step was built with.
struct Coupling {
    near_pairs: usize,
    /// The far coupling may be used: the membranes are apart (no near-singular pairs,
    /// no contact) and it is enabled.
    far_allowed: bool,
    /// Distance between the centroids (a).
    distance: f64,
    /// The last error estimate carried to `distance`, when the far coupling is allowed.
    far_error: Option<f64>,
    /// The membranes are coupled through their coarser levels this step.
    far_coupling: bool,
}

impl Simulation {
    pub fn new(state: State, params: StepParams) -> Self {
        // Sequential dense factorisations: bitwise reproducible whatever the thread count.
        faer::set_global_parallelism(faer::Par::Seq);
        let bending = state
            .vesicles
            .iter()
            .map(|v| Bending::new(params.bending, &v.mesh.topology))
            .collect();
        let n = state.vesicles.len();
        let hierarchies: Option<Vec<Hierarchy>> = state
            .vesicles
            .iter()
            .map(|v| Hierarchy::new(&v.mesh.topology, 2))
            .collect();
        // for the far coupling between membranes, and for the wall's coarse images
        let hierarchies = match hierarchies {
            Some(h) if n > 1 || params.flow.wall().is_some() => h,
            _ => Vec::new(),
        };
        Self {
            state,
            params,
            bending,
            hierarchies,
            caches: Caches::new(n),
            quadrature_rebuilds: 0,
        }
    }

    /// Drops every cache carried from step to step (tension preconditioner, self
    /// quadrature, the integrators' history), so that the next step depends on `state`
    /// alone: a simulation reset at step k continues bitwise like `Simulation::new` of
    /// the state at step k. This is what makes a recorded run resumable from a
    /// checkpoint.
    pub fn reset_caches(&mut self) {
        self.caches = Caches::new(self.state.vesicles.len());
    }

    /// Smallest vertex–vertex distance between different membranes (a).
    pub fn min_gap(&self) -> f64 {
        min_gap(&self.state.vesicles)
    }

    /// Advances one step.
    pub fn step(&mut self) -> Result<StepReport, SimError> {
        let p = self.params.clone();
        let mut timings = StepTimings::default();
        let t0 = Instant::now();
        let vesicles = &self.state.vesicles;
        let geoms: Vec<Geometry> = vesicles.iter().map(|v| v.geometry()).collect();
        let close = stages::membranes_close(&geoms, || {
            self.caches.history.gap.unwrap_or_else(|| min_gap(vesicles))
        });
        let dt = stages::step_size(&p, close).min(self.state.step_limit.unwrap_or(f64::INFINITY));
        let v = self.velocities(&p, &geoms, (dt, close), t0, &mut timings)?;
        // smaller than asked if the semi-implicit solve needed a shorter step
        let dt = v.dt;
        let advanced = stages::advance(
            &mut self.state.vesicles,
            (&v.predicted, &v.increment),
            &v.step_velocity,
            &v.u,
            dt,
            &p,
        );
        let separations = stages::separate(&mut self.state.vesicles, &geoms, &p);
        let blow_up = |cause: String| guard::blow_up(&self.state, &p, close, cause);
        guard::mesh_quality(&self.state.vesicles, &p.guard).map_err(blow_up)?;
        let min_gap = self.min_gap();
        guard::separation(&self.state.vesicles, &geoms, &p.guard, min_gap).map_err(blow_up)?;
        let history = &mut self.caches.history;
        self.caches
            .oscillation
            .update(&p, history.explicit_velocity.as_ref(), &v.explicit)
            .map_err(blow_up)?;
        let step_error = history
            .step_velocity
            .as_ref()
            .filter(|w| p.step_tolerance > 0.0 && w.len() == v.step_velocity.len())
            .map(|w| step_control::step_error(w, &v.step_velocity, dt));
        if let Some(error) = step_error {
            let limit = step_control::next_step_limit(dt, error, p.step_tolerance, p.dt);
            if limit < step_control::SMALLEST_STEP_FRACTION * p.dt {
                return Err(blow_up(format!(
                    "the step control cut the step to {limit:.3e}, below {} of time.dt: the local error estimate was {error:.3e} a against time.tolerance = {:.1e} a",
                    step_control::SMALLEST_STEP_FRACTION,
                    p.step_tolerance
                )));
            }
            self.state.step_limit = (limit < p.dt).then_some(limit);
        }
        history.tension_change = Some(
            v.predicted
                .iter()
                .zip(&v.increment)
                .map(|(a, b)| a + b)
                .collect(),
        );
        history.explicit_velocity = Some(v.explicit);
        history.step_velocity = Some(v.step_velocity);
        history.dt = Some(dt);
        history.gap = Some(min_gap);
        self.state.step += 1;
        self.state.time += dt;
        timings.other = v.other_start.elapsed().as_secs_f64() - v.implicit_seconds;
        Ok(StepReport {
            step: self.state.step,
            time: self.state.time,
            dt,
            step_error,
            step_limit: self.state.step_limit,
            velocities: advanced.velocities,
            tension_iterations: v.stats.iterations,
            tension_residual: v.stats.residual,
            implicit_iterations: v.implicit_iterations,
            preconditioner_rebuilt: v.rebuilt,
            area_drift: advanced.area_drift,
            volume_drift: advanced.volume_drift,
            min_gap,
            max_velocity: v.max_velocity,
            contact_pairs: v.contact_pairs,
            contact_power: v.contact_power,
            near_pairs: v.coupling.near_pairs,
            far_coupling: v.coupling.far_coupling,
            far_error: v.coupling.far_error,
            separations,
            timings,
            fresh_caches: std::mem::replace(&mut self.caches.fresh, false),
        })
    }

    /// The velocity stages of a step of size `dt` (`close`: the membranes start it
    /// close), from the state's `geoms`: forces, the single layer, the tension solve, the
    /// velocity guard, the vertex velocities and the integrator's step velocity. Adds
    /// their wall times to `timings` (the forces' counted from `start`).
    fn velocities(
        &mut self,
        p: &StepParams,
        geoms: &[Geometry],
        (dt, close): (f64, bool),
        start: Instant,
        timings: &mut StepTimings,
    ) -> Result<Velocities, SimError> {
        let vesicles = &self.state.vesicles;
        let n: usize = vesicles.iter().map(|v| v.mesh.n_vertices()).sum();
        let (forces, contacts) =
            stages::bending_and_contact_forces(vesicles, &self.bending, geoms, p);
        timings.forces = start.elapsed().as_secs_f64();

        let t1 = Instant::now();
        let surfaces = stages::surfaces(vesicles, geoms);
        self.quadrature_rebuilds +=
            stages::refresh_self_quadrature(&mut self.caches.quadrature, &surfaces, p);
        let own: Vec<&SelfQuadrature> = self.caches.quadrature.iter().flatten().collect();
        let mut op = SingleLayer::with_self_quadrature(&surfaces, &own, &p.quadrature);
        if let Some(wall) = p.flow.wall() {
            let level = stages::wall_image_level(&wall, vesicles, geoms, &self.hierarchies);
            op.use_wall(wall, (level > 0).then_some((&self.hierarchies[..], level)));
        }
        let coupling = choose_coupling(
            &mut op,
            &self.hierarchies,
            self.caches.far,
            &contacts,
            geoms,
            p,
        );
        let problem = TensionProblem {
            operator: &op,
            surfaces: &surfaces,
        };
        let history = &self.caches.history;
        let predicted = history.predicted_tension_change(n, dt, p.tension_extrapolation);
        let zeta = stages::starting_tension(vesicles, &predicted);
        let positions = stages::positions(vesicles);
        let (total, u0) =
            stages::velocity_at_tension(&problem, &forces, &zeta, &positions, &p.flow);
        let target = stages::area_rate_targets(vesicles, geoms, p.area_relaxation_time);
        timings.stokes = t1.elapsed().as_secs_f64();

        let t2 = Instant::now();
        let flow_scale = stages::flow_scale(&problem, &positions, &p.flow);
        let solution = self
            .caches
            .tension
            .solve(&problem, &u0, &target, flow_scale, p)
            .map_err(|source| SimError::Tension {
                step: self.state.step + 1,
                time: self.state.time,
                source,
            })?;
        let delta = &solution.increment;
        let u: Vec<Vec3> = u0
            .iter()
            .zip(&solution.correction)
            .map(|(a, b)| a - b)
            .collect();
        // the far coupling's error, estimated every few steps on the forces this step
        // ends with (the tension increment included), decides the coupling of the next
        let estimate = || {
            let mut increment = vec![Vec3::zeros(); n];
            problem.tension_force(delta, &mut increment);
            let applied: Vec<Vec3> = total.iter().zip(&increment).map(|(a, b)| a + b).collect();
            op.far_coupling_error(&self.hierarchies, &applied)
        };
        let far = self.caches.far;
        self.caches.far = FarEstimate::next(
            far,
            coupling.far_allowed,
            coupling.distance,
            p.flow.capillary(),
            estimate,
        );
        timings.tension = t2.elapsed().as_secs_f64();

        let other_start = Instant::now();
        let max_velocity = guard::relative_velocity(p, &u, &positions)
            .map_err(|cause| guard::blow_up(&self.state, p, close, cause))?;
        let reg_rate = p.mesh_regularization * p.flow.capillary().max(1.0);
        let explicit = stages::vertex_velocities(vesicles, geoms, &u, reg_rate);
        let t4 = Instant::now();
        let (step_velocity, implicit_iterations, dt) = self.controlled_step_velocity(
            &problem,
            &explicit,
            (&zeta, delta),
            &contacts,
            geoms,
            (dt, close),
        )?;
        let implicit_seconds = match p.integrator {
            Integrator::SemiImplicitBdf2 => t4.elapsed().as_secs_f64(),
            _ => 0.0,
        };
        timings.stokes += implicit_seconds;
        let contact_power = contacts.iter().map(|c| c.power(&step_velocity)).sum();
        Ok(Velocities {
            dt,
            u,
            explicit,
            step_velocity,
            predicted,
            increment: solution.increment,
            stats: solution.stats,
            rebuilt: solution.rebuilt,
            max_velocity,
            implicit_iterations,
            implicit_seconds,
            contact_pairs: contacts.len(),
            contact_power,
            coupling,
            other_start,
        })
    }

    /// [`Self::step_velocity`] with the step control's remedy for a semi-implicit solve
    /// that does not converge: under `time.tolerance` the step is retried at half its
    /// size, up to [`step_control::IMPLICIT_HALVINGS`] times (the stiff part of the
    /// system, `dt` times the bending stiffness, halves each time). Returns the step
    /// velocity, the GMRES iterations of every attempt and the step size it is for.
    fn controlled_step_velocity(
        &self,
        problem: &TensionProblem,
        explicit: &[Vec3],
        tension: (&[f64], &[f64]),
        contacts: &[ContactPair],
        geoms: &[Geometry],
        (dt, close): (f64, bool),
    ) -> Result<(Vec<Vec3>, usize, f64), SimError> {
        let p = &self.params;
        let halvings = if p.step_tolerance > 0.0 {
            step_control::IMPLICIT_HALVINGS
        } else {
            0
        };
        let mut spent = 0;
        let mut size = dt;
        let mut attempt = 0;
        loop {
            match self.step_velocity(problem, explicit, tension, contacts, geoms, (size, close)) {
                Ok((w, iterations)) => return Ok((w, spent + iterations, size)),
                Err(stats) if attempt < halvings => {
                    spent += stats.iterations;
                    size *= 0.5;
                    attempt += 1;
                }
                Err(stats) => {
                    let tried = if halvings > 0 {
                        format!(", also at {halvings} halvings of the step down to {size:.3e}")
                    } else {
                        String::new()
                    };
                    return Err(SimError::BlowUp {
                        step: self.state.step + 1,
                        time: self.state.time,
                        cause: format!(
                            "the semi-implicit solve did not converge: residual {:.3e} of the explicit velocity's norm after {} iterations (solver.implicit_tolerance = {:.1e}){tried}",
                            stats.residual, stats.iterations, p.implicit.tolerance
                        ),
                        // a finer mesh makes it worse: its bending is stiffer
                        remedy: format!(
                            "raise solver.implicit_max_iterations (now {}) or reduce time.dt (now {:.3e}); a finer mesh needs more iterations or a shorter step",
                            p.implicit.max_iterations, p.dt
                        ),
                    });
                }
            }
        }
    }

    /// The velocity the vertices move with this step, from the explicit vertex
    /// velocities `Wⁿ` by the integrator (with the GMRES iterations of the semi-implicit
    /// solve; 0 for the explicit integrators). `tension` is `(ζ, δζ)` of this step's
    /// solve, `step` its size and whether the membranes are close.
    fn step_velocity(
        &self,
        problem: &TensionProblem,
        explicit: &[Vec3],
        tension: (&[f64], &[f64]),
        contacts: &[ContactPair],
        geoms: &[Geometry],
        (dt, close): (f64, bool),
    ) -> Result<(Vec<Vec3>, usize), KrylovStats> {
        let p = &self.params;
        let n = explicit.len();
        let history = &self.caches.history;
        let previous = history.previous_explicit(n);
        let ratio = history.step_ratio(dt);
        match (p.integrator, previous) {
            (Integrator::Euler, _) | (Integrator::AdamsBashforth2, None) => {
                Ok((explicit.to_vec(), 0))
            }
            (Integrator::AdamsBashforth2, Some(prev)) => {
                Ok((integrator::adams_bashforth2(explicit, prev, ratio), 0))
            }
            (Integrator::SemiImplicitBdf2, _) => {
                let (zeta, delta) = tension;
                let tension: Vec<f64> = zeta.iter().zip(delta).map(|(z, d)| z + d).collect();
                let Some(preconditioner) = self.caches.tension.preconditioner() else {
                    unreachable!("the tension solve of this step built the preconditioner")
                };
                let step = ImplicitStep {
                    geoms,
                    tension: &tension,
                    contacts,
                    explicit,
                    history: history.implicit_history(n),
                    dt,
                    ratio,
                    close,
                };
                let membranes = Membranes {
                    vesicles: &self.state.vesicles,
                    bending: &self.bending,
                };
                implicit::step_velocity(problem, step, membranes, preconditioner, &p.implicit)
            }
        }
    }
}

/// Builds the far coupling into `op` when the last estimate `far`, carried to the
/// current distance, is within `far_tolerance`, and says what the coupling was built
/// with. The far coupling needs the membranes apart: no near-singular pairs, no contact.
fn choose_coupling<'a>(
    op: &mut SingleLayer<'a>,
    hierarchies: &'a [Hierarchy],
    far: Option<FarEstimate>,
    contacts: &[ContactPair],
    geoms: &[Geometry],
    p: &StepParams,
) -> Coupling {
    let near_pairs = op.near_pairs;
    let far_allowed =
        p.far_tolerance > 0.0 && hierarchies.len() > 1 && near_pairs == 0 && contacts.is_empty();
    let distance = stages::centroid_distance(geoms);
    let far_error = far.filter(|_| far_allowed).map(|f| f.at(distance));
    if far_error.is_some_and(|e| e <= p.far_tolerance) {
        op.use_far_coupling(hierarchies);
    }
    Coupling {
        near_pairs,
        far_allowed,
        distance,
        far_error,
        far_coupling: op.far_coupling(),
    }
}
