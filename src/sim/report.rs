//! What a simulation holds and tells: the [`State`], each step's [`StepReport`] with its
//! [`StepTimings`], why a run stops ([`SimError`]), and the [`Observer`]s that receive
//! every step.

use crate::membrane::tension::TensionError;
use crate::membrane::Vesicle;
use crate::mesh::Vec3;

/// The simulated system.
#[derive(Debug, Clone)]
pub struct State {
    pub vesicles: Vec<Vesicle>,
    /// Simulation time (η a³/κ).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Largest size of the next step set by the step control (η a³/κ; `None`: the
    /// scene's step). Part of the state, not of the caches, so that a run reset or
    /// resumed at a checkpoint continues with the steps it would have taken.
    pub step_limit: Option<f64>,
}

impl State {
    /// `vesicles` at time 0, before any step.
    pub fn initial(vesicles: Vec<Vesicle>) -> Self {
        Self {
            vesicles,
            time: 0.0,
            step: 0,
            step_limit: None,
        }
    }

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
    /// This step's size (η a³/κ): `dt`, or `contact_dt` at a close passage, or less
    /// where the step control limits it.
    pub dt: f64,
    /// The step control's local error estimate of this step (a; `None` without step
    /// control or before the velocity history it needs) and the limit it set for the
    /// next step (η a³/κ): see [`super::step_control`].
    pub step_error: Option<f64>,
    pub step_limit: Option<f64>,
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
    /// Rate of work of the contact repulsion on the membranes moving with the step
    /// velocity (κ²/(η a³); [`crate::membrane::contact::ContactPair::power`]).
    pub contact_power: f64,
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
    /// Vertices the last-resort non-penetration step moved (closer than a fifth of the
    /// contact range to the other membrane): see
    /// [`crate::membrane::contact::separate_membranes`].
    pub separations: usize,
    pub timings: StepTimings,
    /// The step started with no cached solver data (see [`super::Simulation::reset_caches`]).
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

    /// Called by a relaxation after each window of strain with how far it is from
    /// steady (`sim::relax`); ignored by default.
    fn relax_window(&mut self, _window: &RelaxWindow) {}
}

/// How far a relaxation is from steady tank-treading after one window of strain.
#[derive(Debug, Clone, PartialEq)]
pub struct RelaxWindow {
    /// Strain `γ̇ t` reached.
    pub strain: f64,
    /// Change of the inclination ψ over the window (rad).
    pub angle_change: f64,
    /// Largest relative change of the inertia eigenvalues over the window.
    pub shape_change: f64,
    /// `max(angle_change / angle_tolerance, shape_change / shape_tolerance)`: steady
    /// below 1.
    pub excess: f64,
    /// Fraction of the way to steady, on a log scale from the first window's excess
    /// `e₁` to 1: `ln(e₁/e) / ln(e₁)`, clamped to [0, 1] (1 once steady).
    pub progress: f64,
}

/// An observer that ignores every step.
pub struct Silent;

impl Observer for Silent {
    fn observe(&mut self, _: &State, _: &StepReport) -> Result<(), ObserverError> {
        Ok(())
    }
}
