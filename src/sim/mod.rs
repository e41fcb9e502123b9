//! The simulation: state, one explicit time step, the blow-up guard, observers.
//!
//! Each step, for every membrane: geometry → bending force `F_b = −∂E/∂x` → single-layer
//! operator → tension solve (local area conservation with the full velocity) → vertex
//! motion with the normal velocity, the membrane's mean velocity and a tangential mesh
//! regularisation → volume correction → guard. Units: lengths `a`, time `η a³/κ`,
//! velocities `κ/(η a²)`, tension `κ/a²`, the shear rate equals `Ca`.

pub mod relax;

use crate::flow;
use crate::krylov::{gmres, KrylovOptions};
use crate::membrane::bending::{Bending, BendingScheme};
use crate::membrane::constraints::restore_area_and_volume;
use crate::membrane::contact::{
    add_contact_forces, contact_pairs, min_gap, overlap, separate_membranes, ContactPair,
};
use crate::membrane::forces::membrane_forces_with;
use crate::membrane::tension::{
    solve_increment, Preconditioner, TensionError, TensionOptions, TensionProblem,
};
use crate::membrane::Vesicle;
use crate::mesh::geometry::{min_angle, Geometry};
use crate::mesh::Vec3;
use crate::stokes::far::Hierarchy;
use crate::stokes::{QuadratureOptions, SelfQuadrature, SingleLayer, SurfaceRef};
use rayon::prelude::*;
use std::time::Instant;

/// Numerical parameters of the time step (all dimensionless in the solver units).
#[derive(Debug, Clone)]
pub struct StepParams {
    /// Capillary number = shear rate `γ̇` in solver units; imposed flow `v∞ = Ca y e_x`.
    pub capillary: f64,
    /// Time step (η a³/κ).
    pub dt: f64,
    pub bending: BendingScheme,
    pub quadrature: QuadratureOptions,
    pub tension: TensionOptions,
    /// Relaxation time τ of the global area drift (η a³/κ): the area-rate target is
    /// `A_i (A⁰/A − 1)/τ`.
    pub area_relaxation_time: f64,
    /// Tangential mesh smoothing rate relative to `max(Ca, 1)`.
    pub mesh_regularization: f64,
    /// Numerical contact repulsion: range in mean edge lengths (0 disables) and strength
    /// relative to `max(Ca, 1)` (the model: see `contact_pairs` in this module).
    pub contact_range: f64,
    pub contact_strength: f64,
    /// Project each membrane back onto its reference area and volume after every step
    /// (see [`restore_area_and_volume`]).
    pub volume_correction: bool,
    /// Steps between rebuilds of the tension preconditioner (it is also rebuilt when a
    /// solve needs more than `preconditioner_iterations` iterations).
    pub preconditioner_refresh: u64,
    pub preconditioner_iterations: usize,
    /// Start each tension solve from the linear extrapolation `ζⁿ + (ζⁿ − ζⁿ⁻¹)` instead
    /// of `ζⁿ` (fewer GMRES iterations; the converged result differs only within the
    /// solve's tolerance).
    pub tension_extrapolation: bool,
    pub integrator: Integrator,
    pub implicit: ImplicitOptions,
    /// Time step while the membranes are close (η a³/κ): when the smallest gap at the
    /// start of a step is below [`CLOSE_GAP_EDGES`] mean edge lengths, the step is
    /// `min(dt, contact_dt)`; 0 keeps `dt` throughout. The integrators use their
    /// variable-step forms across the change.
    pub contact_dt: f64,
    /// Error budget of the far coupling between membranes (see
    /// [`crate::stokes::SingleLayer::use_far_coupling`]): used for a step when the last
    /// estimate of its largest velocity error (renewed every `FAR_CHECK_STEPS` steps,
    /// carried to the current distance in between) is at most `far_tolerance · max(Ca, 1)`
    /// (κ/(η a²)); 0 disables it.
    pub far_tolerance: f64,
    /// A membrane's self quadrature (singular corrections, `S_h[n]`) is reused until a
    /// vertex has moved this many mean edge lengths relative to its centroid.
    pub quadrature_drift: f64,
    pub guard: Guard,
}

/// `Σ A_i u_i / Σ A_i`: the area-weighted mean of a vertex field.
fn area_mean(u: &[Vec3], areas: &[f64]) -> Vec3 {
    let weight: f64 = areas.iter().sum();
    u.iter().zip(areas).map(|(a, w)| a * *w).sum::<Vec3>() / weight
}

/// The part of a membrane velocity the vertices follow: per membrane, the area-weighted
/// mean `ū` plus the normal component of `u − ū` at each vertex.
fn normal_motion(u: &[Vec3], geoms: &[Geometry], ranges: &[std::ops::Range<usize>]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(u.len());
    for (g, r) in geoms.iter().zip(ranges) {
        let uk = &u[r.clone()];
        let mean = area_mean(uk, &g.vertex_areas);
        out.extend(
            uk.iter()
                .zip(&g.vertex_normals)
                .map(|(x, nrm)| mean + nrm * nrm.dot(&(x - mean))),
        );
    }
    out
}

fn as_vec3(v: &[f64]) -> Vec<Vec3> {
    v.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect()
}

/// Reach of the short-range single layer in the semi-implicit step's linear operator
/// (mean edge lengths): see [`crate::stokes::SingleLayer::local_part`].
pub const IMPLICIT_RADIUS_EDGES: f64 = 3.0;

/// Gap (in mean edge lengths) below which a step uses [`StepParams::contact_dt`].
pub const CLOSE_GAP_EDGES: f64 = 3.0;

/// Reversals of the velocity change below `OSCILLATION_NOISE · (1 + Ca)` (rms) are noise.
const OSCILLATION_NOISE: f64 = 1e-4;
/// A run of reversals is an instability once it has grown by this factor ...
const OSCILLATION_GROWTH: f64 = 2.0;
/// ... or has stayed above `OSCILLATION_LARGE · (1 + Ca)` (rms) throughout.
const OSCILLATION_LARGE: f64 = 1e-2;

/// Time integrator of the vertex positions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Forward Euler, `xⁿ⁺¹ = xⁿ + dt vⁿ` (first order).
    #[default]
    Euler,
    /// Second-order Adams–Bashforth, `xⁿ⁺¹ = xⁿ + dt (3/2 vⁿ − 1/2 vⁿ⁻¹)`: one velocity
    /// evaluation per step like Euler, formally O(dt²) (measured: about 1.7 on the pair's
    /// Δy between dt = 2e-4 and 4e-4, about 1 with a 7–10× smaller constant than Euler on
    /// the single-vesicle shape test; docs/speed-accuracy.md); its stability interval on
    /// the negative real axis is half Euler's. The first step, and the first after
    /// [`Simulation::reset_caches`], is an Euler step.
    AdamsBashforth2,
    /// Semi-implicit BDF2 (SBDF2), linearised in the membrane force: with `Wⁿ` the
    /// explicit vertex velocity (the same as Euler's) and `L` an approximation of its
    /// derivative with respect to the positions through the membrane forces,
    ///
    /// ```text
    /// (α − dt L) eⁿ⁺¹ = (1+ω) Wⁿ − ω Wⁿ⁻¹ − wⁿ,   wⁿ⁺¹ = wⁿ + eⁿ⁺¹,   xⁿ⁺¹ = xⁿ + dt wⁿ⁺¹
    /// ```
    ///
    /// (`ω = dtⁿ/dtⁿ⁻¹`, `α = (1+2ω)/(1+ω)`: 3/2 at a constant step), solved by GMRES.
    /// `L δ = P(S̃[J δ − Dᵀ ζ'])` with `J` the derivative of the bending and tension force
    /// `F_b − Dᵀζ` at fixed ζ (a forward difference of the force along δ) plus the contact
    /// repulsion linearised about its current pairs, `ζ'` the tension change that keeps
    /// the linearised velocity area-preserving (`D S̃[…] = 0`, solved together with δ), `P`
    /// the normal projection plus the area-weighted mean, and `S̃` the short-range self
    /// part of the single layer ([`crate::stokes::SingleLayer::local_part`], reach
    /// [`IMPLICIT_RADIUS_EDGES`]) while apart, the full `S` when close. `L` enters only
    /// through `dt L (wⁿ⁺¹ − wⁿ)`, which is O(dt²), so its approximation keeps the scheme
    /// second order; it removes the bending step limit `dt ∝ h³`. Tension, imposed flow
    /// and mesh smoothing are extrapolated explicitly. The first step, and the first after
    /// [`Simulation::reset_caches`], is linearly implicit Euler, `(1 − dt L) w = Wⁿ`.
    /// At a close passage the membranes' sliding past each other, not bending, limits the
    /// step: set [`StepParams::contact_dt`].
    SemiImplicitBdf2,
}

/// What one semi-implicit step solves with (see [`Integrator::SemiImplicitBdf2`]).
struct ImplicitStep<'a> {
    geoms: &'a [Geometry],
    /// ζⁿ⁺¹ of the explicit tension solve (global numbering).
    tension: &'a [f64],
    contacts: &'a [ContactPair],
    /// `Wⁿ`.
    explicit: &'a [Vec3],
    /// `(Wⁿ⁻¹, wⁿ)` after the first step.
    history: Option<(&'a [Vec3], &'a [Vec3])>,
    dt: f64,
    /// `ω = dtⁿ/dtⁿ⁻¹`.
    ratio: f64,
    /// The membranes are close: the full S in the linear operator.
    close: bool,
}

/// Settings of the linear solve of [`Integrator::SemiImplicitBdf2`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplicitOptions {
    /// Relative GMRES tolerance on `‖(α − dt L) e − r‖ / ‖r‖`.
    pub tolerance: f64,
    /// Single-layer applications allowed per step.
    pub max_iterations: usize,
}

impl Default for ImplicitOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-4,
            max_iterations: 60,
        }
    }
}

/// Limits of the blow-up guard.
#[derive(Debug, Clone)]
pub struct Guard {
    /// Largest allowed `max_i |u_i − v∞(x_i)|` (κ/(η a²)) in units of `1 + Ca`.
    pub max_velocity: f64,
    /// Smallest allowed triangle angle (radians).
    pub min_angle: f64,
    /// Smallest allowed gap between two membranes (a).
    pub min_gap: f64,
    /// Time-step instability: the run fails when, for this many consecutive steps, the
    /// step-to-step change of the vertex velocities `dⁿ = vⁿ − vⁿ⁻¹` reverses direction
    /// (`dⁿ·dⁿ⁻¹ < −½ |dⁿ||dⁿ⁻¹|`, rms above `1e-4 (1 + Ca)`) and the oscillation has
    /// either grown ×2 or stayed above `1e-2 (1 + Ca)` rms throughout: the signature of an
    /// explicit integrator beyond its stability limit (growing, or saturated in a limit
    /// cycle). A smooth run has `dⁿ·dⁿ⁻¹ > 0`. 0 disables.
    pub oscillation_steps: u32,
}

/// The simulated system.
#[derive(Debug, Clone)]
pub struct State {
    pub vesicles: Vec<Vesicle>,
    /// Simulation time (η a³/κ).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
}

impl State {
    /// Centroids of every vesicle (a).
    pub fn centroids(&self) -> Vec<Vec3> {
        self.vesicles.iter().map(|v| v.moments().centroid).collect()
    }
    /// `R12 = C2 − C1` (a); zero for one vesicle.
    pub fn r12(&self) -> Vec3 {
        let c = self.centroids();
        if c.len() < 2 {
            Vec3::zeros()
        } else {
            c[1] - c[0]
        }
    }
}

/// Wall-clock split of one step (seconds).
#[derive(Debug, Clone, Copy, Default)]
pub struct StepTimings {
    /// Single-layer set-up and applications outside the tension solve (those of the
    /// semi-implicit solve included).
    pub stokes: f64,
    /// Tension solve (its single-layer applications included) and preconditioner.
    pub tension: f64,
    /// Geometry and bending forces.
    pub forces: f64,
    /// Vertex update, corrections and guard.
    pub other: f64,
}

impl StepTimings {
    pub fn total(&self) -> f64 {
        self.stokes + self.tension + self.forces + self.other
    }
}

/// What a step computed, for observers.
#[derive(Debug, Clone)]
pub struct StepReport {
    /// Step number just completed (1-based) and the time reached.
    pub step: u64,
    pub time: f64,
    /// This step's size (η a³/κ): `dt`, or `contact_dt` at a close passage.
    pub dt: f64,
    /// Full membrane velocity at each vertex of each vesicle, at the start of the step.
    pub velocities: Vec<Vec<Vec3>>,
    pub tension_iterations: usize,
    pub tension_residual: f64,
    /// GMRES iterations of the semi-implicit solve (0 for the explicit integrators).
    pub implicit_iterations: usize,
    pub preconditioner_rebuilt: bool,
    /// Relative drifts `A/A⁰ − 1`, `V/V⁰ − 1` per vesicle that this step made, measured
    /// before the projection back onto `A⁰`, `V⁰` (when that is on; after it both are
    /// below 1e-10, so this is also the largest drift the membrane ever has).
    pub area_drift: Vec<f64>,
    pub volume_drift: Vec<f64>,
    /// Smallest vertex–vertex distance between membranes (a); infinite for one vesicle.
    pub min_gap: f64,
    pub max_velocity: f64,
    /// Vertex–triangle pairs that felt the contact repulsion this step.
    pub contact_pairs: usize,
    /// (target, source triangle) pairs between different membranes given the
    /// near-singular rule this step: the pair terms beyond the direct sum (0 for one
    /// membrane).
    pub near_pairs: usize,
    /// This step coupled the membranes through their coarser levels (the far coupling),
    /// and the estimate of that coupling's largest velocity error relative to `max(Ca, 1)`
    /// that decided it (`None` when the membranes are close, for one membrane, or before
    /// the first estimate).
    pub far_coupling: bool,
    pub far_error: Option<f64>,
    /// Vertices the last-resort non-penetration step moved (closer than
    /// `0.2 · contact_range` mean edges to the other membrane): see [`separate_membranes`].
    pub separations: usize,
    pub timings: StepTimings,
    /// The step started with no cached solver data (see [`Simulation::reset_caches`]).
    pub fresh_caches: bool,
}

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    #[error("numerical blow-up at step {step} (t = {time:.6}): {cause}. Remedy: {remedy}")]
    BlowUp {
        step: u64,
        time: f64,
        cause: String,
        remedy: String,
    },
    #[error("tension solve failed at step {step} (t = {time:.6}): {source}")]
    Tension {
        step: u64,
        time: f64,
        source: TensionError,
    },
}

/// Why an [`Observer`] could not take a step (for example, the log could not be
/// written); the run stops with it.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ObserverError(pub Box<dyn std::error::Error + Send + Sync>);

/// Receives every completed step (recorder, progress bar, summary).
pub trait Observer {
    fn observe(&mut self, state: &State, report: &StepReport) -> Result<(), ObserverError>;
}

/// An observer that ignores every step.
pub struct Silent;

impl Observer for Silent {
    fn observe(&mut self, _: &State, _: &StepReport) -> Result<(), ObserverError> {
        Ok(())
    }
}

/// Steps between estimates of the far coupling's error (in between, the last estimate
/// is carried to the current distance by its power law).
const FAR_CHECK_STEPS: u32 = 8;

/// Smallest distance between the centroids of two membranes (a); infinite for one.
fn centroid_distance(geoms: &[Geometry]) -> f64 {
    let mut d = f64::INFINITY;
    for (a, ga) in geoms.iter().enumerate() {
        for gb in &geoms[a + 1..] {
            d = d.min((ga.centroid - gb.centroid).norm());
        }
    }
    d
}

/// Integrates a [`State`] in time.
pub struct Simulation {
    pub state: State,
    pub params: StepParams,
    bending: Vec<Bending>,
    preconditioner: Option<Preconditioner>,
    steps_since_preconditioner: u64,
    self_quadrature: Vec<Option<SelfQuadrature>>,
    /// Each membrane's coarser mesh levels, for the far coupling (empty if a mesh lacks
    /// them, or for one membrane).
    hierarchies: Vec<Hierarchy>,
    /// The far coupling's last estimated error relative to `max(Ca, 1)`, the distance
    /// between the membranes' centroids (a) then, and the steps since: it decides the
    /// coupling of the following steps. A cache: dropped by [`Simulation::reset_caches`].
    far_error: Option<(f64, f64, u32)>,
    /// GMRES iterations of the first solve after the last preconditioner rebuild.
    iterations_after_rebuild: usize,
    /// Self-quadrature rebuilds so far (all membranes).
    pub quadrature_rebuilds: u64,
    /// No cached solver data carried into the next step (new or just reset).
    fresh_caches: bool,
    /// Change of the tension over the last step (global numbering), the predictor of the
    /// next: the solve starts from `ζⁿ + (ζⁿ − ζⁿ⁻¹)`, so that the residual it removes is
    /// O(dt²) rather than O(dt). A cache: dropped by [`Simulation::reset_caches`].
    tension_change: Option<Vec<f64>>,
    /// Vertex velocities applied in the last step (global numbering), for
    /// [`Integrator::AdamsBashforth2`]. A cache: dropped by [`Simulation::reset_caches`].
    last_velocity: Option<Vec<Vec3>>,
    /// The velocity the vertices actually moved with in the last step, `wⁿ` of
    /// [`Integrator::SemiImplicitBdf2`]. A cache: dropped by [`Simulation::reset_caches`].
    last_step_velocity: Option<Vec<Vec3>>,
    /// The last step's size (for the variable-step integrator formulas) and the gap
    /// between the membranes it ended with (a). Caches: dropped by
    /// [`Simulation::reset_caches`] (the gap is then recomputed from the state).
    last_dt: Option<f64>,
    last_gap: Option<f64>,
    /// The step in progress started with the membranes close (for the remedy of a
    /// blow-up).
    stepping_close: bool,
    /// `dⁿ⁻¹ = vⁿ⁻¹ − vⁿ⁻²` and the number of consecutive growing reversals so far, with
    /// `|d|` when the run of reversals began (see [`Guard::oscillation_steps`]).
    last_velocity_change: Option<Vec<Vec3>>,
    reversals: u32,
    reversal_start: f64,
    reversal_min_rms: f64,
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
        let hierarchies = match hierarchies {
            Some(h) if n > 1 => h,
            _ => Vec::new(),
        };
        Self {
            state,
            params,
            bending,
            preconditioner: None,
            steps_since_preconditioner: 0,
            self_quadrature: vec![None; n],
            hierarchies,
            far_error: None,
            iterations_after_rebuild: 0,
            quadrature_rebuilds: 0,
            fresh_caches: true,
            tension_change: None,
            last_velocity: None,
            last_step_velocity: None,
            last_dt: None,
            last_gap: None,
            stepping_close: false,
            last_velocity_change: None,
            reversals: 0,
            reversal_start: 0.0,
            reversal_min_rms: 0.0,
        }
    }

    /// Drops every cache carried from step to step (tension preconditioner, self
    /// quadrature), so that the next step depends on `state` alone: a simulation reset at
    /// step k continues bitwise like `Simulation::new` of the state at step k. This is what
    /// makes a recorded run resumable from a checkpoint.
    pub fn reset_caches(&mut self) {
        self.preconditioner = None;
        self.steps_since_preconditioner = 0;
        self.self_quadrature.iter_mut().for_each(|q| *q = None);
        self.far_error = None;
        self.iterations_after_rebuild = 0;
        self.fresh_caches = true;
        self.tension_change = None;
        self.last_velocity = None;
        self.last_step_velocity = None;
        self.last_dt = None;
        self.last_gap = None;
        self.last_velocity_change = None;
        self.reversals = 0;
    }

    fn blow_up(&self, cause: String) -> SimError {
        SimError::BlowUp {
            step: self.state.step + 1,
            time: self.state.time,
            cause,
            remedy: self.remedy(),
        }
    }

    /// What to change after a blow-up: the step that was in use.
    fn remedy(&self) -> String {
        let p = &self.params;
        let generic = format!(
            "reduce time.dt (now {:.3e}) or refine the mesh; check the scene parameters",
            p.dt
        );
        if !self.stepping_close {
            generic
        } else if p.contact_dt > 0.0 && p.contact_dt < p.dt {
            format!(
                "the membranes are within {CLOSE_GAP_EDGES} mean edges, where the step is time.contact_dt: reduce it (now {:.3e}) or refine the mesh",
                p.contact_dt
            )
        } else if p.integrator == Integrator::SemiImplicitBdf2 {
            format!(
                "the membranes are within {CLOSE_GAP_EDGES} mean edges and slide past each other by about Ca·|y|·dt per step: set time.contact_dt (about 8e-4 at level 3), or {generic}"
            )
        } else {
            generic
        }
    }

    /// Advances one explicit step.
    pub fn step(&mut self) -> Result<StepReport, SimError> {
        let p = self.params.clone();
        let mut timings = StepTimings::default();
        let t0 = Instant::now();
        let geoms: Vec<Geometry> = self.state.vesicles.iter().map(|v| v.geometry()).collect();
        let counts: Vec<usize> = self
            .state
            .vesicles
            .iter()
            .map(|v| v.mesh.n_vertices())
            .collect();
        let n: usize = counts.iter().sum();
        let close = self.membranes_close(&geoms);
        self.stepping_close = close;
        let dt = if close && p.contact_dt > 0.0 {
            p.dt.min(p.contact_dt)
        } else {
            p.dt
        };
        let mut forces = Vec::with_capacity(n);
        for (v, b) in self.state.vesicles.iter().zip(&self.bending) {
            let mut f = vec![Vec3::zeros(); v.mesh.n_vertices()];
            b.energy_and_forces(&v.mesh.positions, 1.0, &mut f);
            forces.extend(f);
        }
        let contacts = if p.contact_range > 0.0 && self.state.vesicles.len() > 1 {
            contact_pairs(
                &self.state.vesicles,
                &geoms,
                p.contact_range,
                p.contact_strength * p.capillary.max(1.0),
            )
        } else {
            Vec::new()
        };
        add_contact_forces(&contacts, &mut forces);
        let contact_pairs = contacts.len();
        timings.forces = t0.elapsed().as_secs_f64();

        let t1 = Instant::now();
        let surfaces: Vec<SurfaceRef> = self
            .state
            .vesicles
            .iter()
            .zip(&geoms)
            .map(|(v, g)| SurfaceRef {
                topology: &v.mesh.topology,
                positions: &v.mesh.positions,
                geometry: g,
            })
            .collect();
        for (k, surf) in surfaces.iter().enumerate() {
            let stale = match &self.self_quadrature[k] {
                Some(q) => q.drift(surf) > p.quadrature_drift,
                None => true,
            };
            if stale {
                self.self_quadrature[k] = Some(SelfQuadrature::new(surf, &p.quadrature));
                self.quadrature_rebuilds += 1;
            }
        }
        let own: Vec<&SelfQuadrature> = self.self_quadrature.iter().flatten().collect();
        let mut op = SingleLayer::with_self_quadrature(&surfaces, &own, &p.quadrature);
        let near_pairs = op.near_pairs;
        // the far coupling needs membranes apart: no near-singular pairs, no contact
        let far_allowed = p.far_tolerance > 0.0
            && !self.hierarchies.is_empty()
            && near_pairs == 0
            && contacts.is_empty();
        let distance = centroid_distance(&geoms);
        // the last estimate carried to this distance: the error falls off as r^-4.2 at
        // 10–20 a and r^-5 at 3–4 a (src/stokes/far.rs), so scaling it by (r_then / r)^5
        // errs on the safe side where the coupling is used
        let far_error = self
            .far_error
            .filter(|_| far_allowed)
            .map(|(e, then, _)| e * (then / distance).powi(5));
        if far_error.is_some_and(|e| e <= p.far_tolerance) {
            op.use_far_coupling(&self.hierarchies);
        }
        let far_coupling = op.far_coupling();
        let problem = TensionProblem {
            operator: &op,
            surfaces: &surfaces,
        };
        let predicted: Vec<f64> = match &self.tension_change {
            Some(change) if p.tension_extrapolation && change.len() == n => {
                // ζⁿ + ω (ζⁿ − ζⁿ⁻¹), ω = dtⁿ/dtⁿ⁻¹ (exactly the change at a constant step)
                match self.last_dt {
                    Some(last) if last != dt => change.iter().map(|c| c * (dt / last)).collect(),
                    _ => change.clone(),
                }
            }
            _ => vec![0.0; n],
        };
        let zeta: Vec<f64> = self
            .state
            .vesicles
            .iter()
            .flat_map(|v| v.tension.iter().copied())
            .zip(&predicted)
            .map(|(z, d)| z + d)
            .collect();
        let mut tension_force = vec![Vec3::zeros(); n];
        problem.tension_force(&zeta, &mut tension_force);
        let total: Vec<Vec3> = forces
            .iter()
            .zip(&tension_force)
            .map(|(a, b)| a + b)
            .collect();
        let mut u0 = vec![Vec3::zeros(); n];
        op.apply(&total, &mut u0);
        let positions: Vec<Vec3> = self
            .state
            .vesicles
            .iter()
            .flat_map(|v| v.mesh.positions.iter().copied())
            .collect();
        for (u, x) in u0.iter_mut().zip(&positions) {
            u.x += p.capillary * x.y;
        }
        let mut target = Vec::with_capacity(n);
        for (v, g) in self.state.vesicles.iter().zip(&geoms) {
            let rate = (v.reference_area / g.area - 1.0) / p.area_relaxation_time;
            target.extend(g.vertex_areas.iter().map(|a| a * rate));
        }
        timings.stokes = t1.elapsed().as_secs_f64();

        let t2 = Instant::now();
        let flow_scale = {
            let shear: Vec<Vec3> = positions
                .iter()
                .map(|x| Vec3::new(p.capillary * x.y, 0.0, 0.0))
                .collect();
            let mut rates = vec![0.0; n];
            problem.area_rates(&shear, &mut rates);
            rates.iter().map(|r| r * r).sum::<f64>().sqrt()
        };
        let mut rebuilt = false;
        if self.preconditioner.is_none()
            || self.steps_since_preconditioner >= p.preconditioner_refresh
        {
            self.preconditioner = Some(self.build_preconditioner(&problem)?);
            rebuilt = true;
        }
        let solved = match self.preconditioner.as_ref() {
            Some(pc) => solve_increment(&problem, pc, &u0, &target, flow_scale, &p.tension),
            None => unreachable!("preconditioner built above"),
        };
        let (delta, correction, stats) = match solved {
            Ok(x) => x,
            Err(TensionError::NotConverged { .. }) if !rebuilt => {
                // a stale preconditioner: rebuild once and retry
                let pc = self.build_preconditioner(&problem)?;
                rebuilt = true;
                let r = solve_increment(&problem, &pc, &u0, &target, flow_scale, &p.tension);
                self.preconditioner = Some(pc);
                r.map_err(|source| SimError::Tension {
                    step: self.state.step + 1,
                    time: self.state.time,
                    source,
                })?
            }
            Err(source) => {
                return Err(SimError::Tension {
                    step: self.state.step + 1,
                    time: self.state.time,
                    source,
                })
            }
        };
        if rebuilt {
            self.steps_since_preconditioner = 0;
            self.iterations_after_rebuild = stats.iterations;
        } else if stats.iterations
            > p.preconditioner_iterations
                .max(2 * self.iterations_after_rebuild)
        {
            // converged, but much more slowly than with a fresh preconditioner (the shape
            // has changed): refresh before the next step. Iterations that a fresh
            // block-diagonal preconditioner cannot remove (strong coupling between
            // membranes) do not trigger this.
            self.steps_since_preconditioner = p.preconditioner_refresh;
        }
        self.steps_since_preconditioner += 1;
        let u: Vec<Vec3> = u0.iter().zip(&correction).map(|(a, b)| a - b).collect();
        // the far coupling's error, estimated every FAR_CHECK_STEPS steps on the forces
        // this step ends with (the tension increment included), decides the coupling of
        // the next ones
        self.far_error = match self.far_error {
            _ if !far_allowed => None,
            Some((e, then, age)) if age + 1 < FAR_CHECK_STEPS => Some((e, then, age + 1)),
            _ => {
                let mut increment = vec![Vec3::zeros(); n];
                problem.tension_force(&delta, &mut increment);
                let applied: Vec<Vec3> = total.iter().zip(&increment).map(|(a, b)| a + b).collect();
                op.far_coupling_error(&self.hierarchies, &applied)
                    .map(|e| (e / p.capillary.max(1.0), distance, 0))
            }
        };
        timings.tension = t2.elapsed().as_secs_f64();

        let t3 = Instant::now();
        let mut max_velocity: f64 = 0.0;
        for (ui, x) in u.iter().zip(&positions) {
            let rel = (ui - Vec3::new(p.capillary * x.y, 0.0, 0.0)).norm();
            if !rel.is_finite() {
                return Err(self.blow_up("non-finite membrane velocity".into()));
            }
            max_velocity = max_velocity.max(rel);
        }
        let limit = p.guard.max_velocity * (1.0 + p.capillary);
        if max_velocity > limit {
            return Err(self.blow_up(format!("membrane velocity relative to the imposed flow reached {max_velocity:.3e}, above the limit {limit:.3e} (guard.max_velocity·(1+Ca))")));
        }
        // explicit vertex velocities Wⁿ: normal part, the membrane's mean velocity and
        // the tangential smoothing
        let reg_rate = p.mesh_regularization * p.capillary.max(1.0);
        let mut explicit = Vec::with_capacity(n);
        let mut offset = 0;
        for (k, v) in self.state.vesicles.iter().enumerate() {
            let g = &geoms[k];
            let nk = counts[k];
            let uk = &u[offset..offset + nk];
            let mean_u = area_mean(uk, &g.vertex_areas);
            let topo = &v.mesh.topology;
            explicit.extend((0..nk).map(|i| {
                let x = v.mesh.positions[i];
                let nrm = g.vertex_normals[i];
                let rel = uk[i] - mean_u;
                let nb = topo.neighbors(i);
                let centre =
                    nb.iter().map(|&j| v.mesh.positions[j]).sum::<Vec3>() / nb.len() as f64;
                let lap = centre - x;
                let tangential = (lap - nrm * nrm.dot(&lap)) * reg_rate;
                mean_u + nrm * rel.dot(&nrm) + tangential
            }));
            offset += nk;
        }
        let previous = self.last_velocity.as_ref().filter(|v| v.len() == n);
        // step ratio ω = dtⁿ/dtⁿ⁻¹ of the variable-step formulas (1 at a constant step)
        let ratio = self.last_dt.map_or(1.0, |last| dt / last);
        let mut implicit_iterations = 0;
        let mut implicit_seconds = 0.0;
        let step_velocity: Vec<Vec3> = match (p.integrator, previous) {
            (Integrator::Euler, _) | (Integrator::AdamsBashforth2, None) => explicit.clone(),
            (Integrator::AdamsBashforth2, Some(prev)) => {
                // xⁿ⁺¹ = xⁿ + dt ((1 + ω/2) Wⁿ − (ω/2) Wⁿ⁻¹)
                let (a, b) = (1.0 + 0.5 * ratio, 0.5 * ratio);
                explicit
                    .iter()
                    .zip(prev)
                    .map(|(w, q)| w * a - q * b)
                    .collect()
            }
            (Integrator::SemiImplicitBdf2, _) => {
                let t4 = Instant::now();
                let history = match (previous, &self.last_step_velocity) {
                    (Some(prev), Some(w)) if w.len() == n => Some((prev.as_slice(), w.as_slice())),
                    _ => None,
                };
                let tension: Vec<f64> = zeta.iter().zip(&delta).map(|(z, d)| z + d).collect();
                let (w, iterations) = self.semi_implicit_velocity(
                    &problem,
                    ImplicitStep {
                        geoms: &geoms,
                        tension: &tension,
                        contacts: &contacts,
                        explicit: &explicit,
                        history,
                        dt,
                        ratio,
                        close,
                    },
                )?;
                implicit_iterations = iterations;
                implicit_seconds = t4.elapsed().as_secs_f64();
                timings.stokes += implicit_seconds;
                w
            }
        };
        // split per vesicle and move the vertices
        let mut velocities = Vec::with_capacity(counts.len());
        let mut offset = 0;
        let mut area_drift = Vec::new();
        let mut volume_drift = Vec::new();
        for (k, v) in self.state.vesicles.iter_mut().enumerate() {
            let nk = counts[k];
            for (i, z) in v.tension.iter_mut().enumerate() {
                *z += predicted[offset + i] + delta[offset + i];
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
        let applied = explicit;
        let separations = if p.contact_range > 0.0 && self.state.vesicles.len() > 1 {
            let h = geoms.iter().map(|g| g.mean_edge).fold(0.0, f64::max);
            let moved = separate_membranes(&mut self.state.vesicles, 0.2 * p.contact_range * h);
            if moved > 0 && p.volume_correction {
                for v in &mut self.state.vesicles {
                    restore_area_and_volume(v, !p.tension.pin_mean);
                }
            }
            moved
        } else {
            0
        };
        for v in &self.state.vesicles {
            let angle = min_angle(&v.mesh.topology, &v.mesh.positions);
            if angle < p.guard.min_angle || !angle.is_finite() {
                return Err(self.blow_up(format!(
                    "mesh quality lost: smallest triangle angle {:.2}° is below guard.min_angle_degrees = {:.2}°",
                    angle.to_degrees(),
                    p.guard.min_angle.to_degrees()
                )));
            }
        }
        let min_gap = self.min_gap();
        if min_gap < p.guard.min_gap {
            return Err(self.blow_up(format!(
                "the membranes came within {min_gap:.3e} a, below guard.min_gap = {:.3e} a",
                p.guard.min_gap
            )));
        }
        // mean edges from the start of the step: they change by O(dt) within it
        let close = geoms.iter().map(|g| 2.0 * g.mean_edge).fold(0.0, f64::max);
        if min_gap < close {
            if let Some((i, a, b, depth)) = overlap(&self.state.vesicles) {
                return Err(self.blow_up(format!("the membranes overlap: vertex {i} of vesicle {} lies {depth:.2e} a inside vesicle {} (vertex–vertex gap {min_gap:.3e} a)", a + 1, b + 1)));
            }
        }
        if let Some(err) = self.check_oscillation(&applied) {
            return Err(err);
        }
        self.last_velocity = Some(applied);
        self.last_step_velocity = Some(step_velocity);
        self.tension_change = Some(predicted.iter().zip(&delta).map(|(a, b)| a + b).collect());
        self.state.step += 1;
        self.state.time += dt;
        self.last_dt = Some(dt);
        self.last_gap = Some(min_gap);
        timings.other = t3.elapsed().as_secs_f64() - implicit_seconds;
        Ok(StepReport {
            step: self.state.step,
            time: self.state.time,
            dt,
            velocities,
            tension_iterations: stats.iterations,
            tension_residual: stats.residual,
            implicit_iterations,
            preconditioner_rebuilt: rebuilt,
            area_drift,
            volume_drift,
            min_gap,
            max_velocity,
            contact_pairs,
            near_pairs,
            far_coupling,
            far_error,
            separations,
            timings,
            fresh_caches: std::mem::replace(&mut self.fresh_caches, false),
        })
    }

    /// Whether the membranes start this step within [`CLOSE_GAP_EDGES`] mean edges of
    /// each other (the step is then [`StepParams::contact_dt`], if smaller than `dt`).
    fn membranes_close(&self, geoms: &[Geometry]) -> bool {
        if geoms.len() < 2 {
            return false;
        }
        let gap = match self.last_gap {
            Some(g) => g,
            None => self.min_gap(),
        };
        let h = geoms.iter().map(|g| g.mean_edge).fold(0.0, f64::max);
        gap < CLOSE_GAP_EDGES * h
    }

    /// The step velocity of [`Integrator::SemiImplicitBdf2`] from the explicit velocities
    /// `Wⁿ` and, after the first step, `(Wⁿ⁻¹, wⁿ)`; returns it with the GMRES iterations.
    fn semi_implicit_velocity(
        &self,
        problem: &TensionProblem,
        input: ImplicitStep,
    ) -> Result<(Vec<Vec3>, usize), SimError> {
        let ImplicitStep {
            geoms,
            tension,
            contacts,
            explicit,
            history,
            dt,
            ratio,
            close,
        } = input;
        let p = &self.params;
        let op = problem.operator;
        let Some(tension_precond) = self.preconditioner.as_ref() else {
            unreachable!("the tension solve of this step built the preconditioner")
        };
        // variable-step SBDF2 with ω = dtⁿ/dtⁿ⁻¹: α e − dt L e = (1+ω)Wⁿ − ωWⁿ⁻¹ − wⁿ,
        // α = (1+2ω)/(1+ω) (3/2 at a constant step)
        let (alpha, rhs): (f64, Vec<Vec3>) = match history {
            Some((prev, w)) => (
                (1.0 + 2.0 * ratio) / (1.0 + ratio),
                explicit
                    .iter()
                    .zip(prev)
                    .zip(w)
                    .map(|((a, b), c)| a * (1.0 + ratio) - b * ratio - c)
                    .collect(),
            ),
            None => (1.0, explicit.to_vec()),
        };
        let ranges: Vec<std::ops::Range<usize>> = (0..geoms.len()).map(|s| op.range(s)).collect();
        let h = geoms.iter().map(|g| g.mean_edge).fold(0.0, f64::max);
        // apart, the short-range self blocks stand in for S (the stiff modes are those of
        // a few edges); close, the membranes' coupling through S is stiff too: the full S
        let local = (!close).then(|| op.local_part(IMPLICIT_RADIUS_EDGES * h));
        // the membrane force F_b − Dᵀζ at fixed ζ, per membrane
        let membrane_force = |k: usize, positions: &[Vec3]| -> Vec<Vec3> {
            membrane_forces_with(
                &self.bending[k],
                &self.state.vesicles[k].mesh.topology,
                positions,
                &tension[ranges[k].clone()],
            )
        };
        let base: Vec<Vec<Vec3>> = (0..geoms.len())
            .into_par_iter()
            .map(|k| membrane_force(k, &self.state.vesicles[k].mesh.positions))
            .collect();
        let n = explicit.len();
        let mut tension_force = vec![Vec3::zeros(); n];
        let mut force_change = vec![Vec3::zeros(); n];
        let mut velocity = vec![Vec3::zeros(); n];
        let mut rates = vec![0.0; n];
        // unknowns [e (3n), ζ' (n)]: the velocity increment and the tension change
        // (times dt) that keeps the linearised velocity change area-preserving,
        // D S[dt J e − Dᵀ ζ'] = 0
        let apply = |x: &[f64], out: &mut [f64]| {
            let (e, zeta) = x.split_at(3 * n);
            let e = as_vec3(e);
            problem.tension_force(zeta, &mut tension_force);
            // J e by a forward difference, displacing the vertices by at most 1e-6 h
            let largest = e.iter().map(|x| x.norm()).fold(0.0, f64::max);
            let eps = if largest > 0.0 {
                1e-6 * h / largest
            } else {
                1.0
            };
            let changed: Vec<Vec<Vec3>> = (0..geoms.len())
                .into_par_iter()
                .map(|k| {
                    let trial: Vec<Vec3> = self.state.vesicles[k]
                        .mesh
                        .positions
                        .iter()
                        .zip(&e[ranges[k].clone()])
                        .map(|(x, d)| x + d * eps)
                        .collect();
                    membrane_force(k, &trial)
                })
                .collect();
            for (k, r) in ranges.iter().enumerate() {
                for (i, f) in force_change[r.clone()].iter_mut().enumerate() {
                    *f = (changed[k][i] - base[k][i]) * (dt / eps) + tension_force[r.start + i];
                }
            }
            // the contact repulsion, linearised about its current pairs
            for c in contacts {
                let change = c.force_change(&e) * dt;
                force_change[c.vertex] += change;
                for k in 0..3 {
                    force_change[c.corners[k]] -= change * c.weights[k];
                }
            }
            match &local {
                Some(local) => local.apply(&force_change, &mut velocity),
                None => op.apply(&force_change, &mut velocity),
            }
            let moved = normal_motion(&velocity, geoms, &ranges);
            let (out_e, out_zeta) = out.split_at_mut(3 * n);
            for ((o, ei), m) in out_e.chunks_exact_mut(3).zip(&e).zip(&moved) {
                let v = ei * alpha - m;
                o.copy_from_slice(v.as_slice());
            }
            problem.area_rates(&velocity, &mut rates);
            out_zeta.copy_from_slice(&rates);
        };
        // block diagonal: 1/α on e, −M⁻¹ (the tension preconditioner) on ζ'
        let precondition = |v: &[f64], out: &mut [f64]| {
            let (v_e, v_zeta) = v.split_at(3 * n);
            let (out_e, out_zeta) = out.split_at_mut(3 * n);
            out_e.iter_mut().zip(v_e).for_each(|(o, x)| *o = x / alpha);
            tension_precond.solve(v_zeta, out_zeta);
            out_zeta.iter_mut().for_each(|x| *x = -*x);
        };
        let mut b: Vec<f64> = rhs.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
        b.resize(4 * n, 0.0);
        let options = KrylovOptions {
            tolerance: p.implicit.tolerance,
            max_iterations: p.implicit.max_iterations,
            restart: p.implicit.max_iterations,
        };
        let (e, stats) = gmres(apply, precondition, &b, &options).map_err(|stats| {
            self.blow_up(format!(
                "the semi-implicit solve did not converge: relative residual {:.3e} after {} iterations (solver.implicit_tolerance = {:.1e})",
                stats.residual, stats.iterations, p.implicit.tolerance
            ))
        })?;
        let e = as_vec3(&e[..3 * n]);
        let w = match history {
            Some((_, w)) => w.iter().zip(&e).map(|(a, b)| a + b).collect(),
            None => e,
        };
        Ok((w, stats.iterations))
    }

    /// Updates the reversal count of [`Guard::oscillation_steps`] with this step's vertex
    /// velocities; the blow-up error once the count is reached.
    fn check_oscillation(&mut self, velocity: &[Vec3]) -> Option<SimError> {
        let p = &self.params;
        let change: Option<Vec<Vec3>> = self
            .last_velocity
            .as_ref()
            .filter(|v| v.len() == velocity.len())
            .map(|v| velocity.iter().zip(v).map(|(a, b)| a - b).collect());
        let previous = std::mem::replace(&mut self.last_velocity_change, change);
        let (Some(now), Some(before)) = (&self.last_velocity_change, previous) else {
            self.reversals = 0;
            return None;
        };
        let norm = |d: &[Vec3]| d.iter().map(|x| x.norm_squared()).sum::<f64>().sqrt();
        let (a, b) = (norm(now), norm(&before));
        let dot: f64 = now.iter().zip(&before).map(|(x, y)| x.dot(y)).sum();
        let rms = a / (now.len().max(1) as f64).sqrt();
        let scale = 1.0 + p.capillary;
        if !(dot < -0.5 * a * b && rms > OSCILLATION_NOISE * scale) {
            self.reversals = 0;
            return None;
        }
        if self.reversals == 0 {
            self.reversal_start = b;
            self.reversal_min_rms = rms;
        }
        self.reversals += 1;
        self.reversal_min_rms = self.reversal_min_rms.min(rms);
        let growth = a / self.reversal_start;
        let large = self.reversal_min_rms > OSCILLATION_LARGE * scale;
        if p.guard.oscillation_steps > 0
            && self.reversals >= p.guard.oscillation_steps
            && (growth >= OSCILLATION_GROWTH || large)
        {
            let what = if growth >= OSCILLATION_GROWTH {
                format!("grew ×{growth:.2}")
            } else {
                format!(
                    "stayed above {OSCILLATION_LARGE:.0e}·(1 + Ca) (rms change {rms:.3e} κ/(η a²) per step)"
                )
            };
            return Some(self.blow_up(format!(
                "time-step instability: the vertex velocities reversed direction in each of the last {} steps and {what}: the explicit integrator is past its stability limit (guard.oscillation_steps = {})",
                self.reversals, p.guard.oscillation_steps
            )));
        }
        None
    }

    fn build_preconditioner(&self, problem: &TensionProblem) -> Result<Preconditioner, SimError> {
        Preconditioner::build(problem, self.params.tension.pin_mean).map_err(|source| {
            SimError::Tension {
                step: self.state.step + 1,
                time: self.state.time,
                source,
            }
        })
    }

    /// Smallest vertex–vertex distance between different membranes (a).
    pub fn min_gap(&self) -> f64 {
        min_gap(&self.state.vesicles)
    }
}
