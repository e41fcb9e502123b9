//! The numerical parameters of a time step: the integrator, its implicit solve, the
//! blow-up guard's limits and the step-size rules near contact (solver units: lengths a,
//! time η a³/κ). A scene becomes these through `config::step_params`, the only such
//! conversion.

use crate::flow::ImposedFlow;
use crate::membrane::bending::BendingScheme;
use crate::membrane::tension::TensionOptions;
use crate::stokes::QuadratureOptions;

/// Numerical parameters of the time step (all dimensionless in the solver units).
#[derive(Debug, Clone)]
pub struct StepParams {
    /// The imposed flow; its capillary number (the shear rate `γ̇` in solver units, at
    /// the wall if there is one) also scales the contact, smoothing and guard limits.
    pub flow: ImposedFlow,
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
    /// relative to `max(Ca, 1)` (the model: see [`crate::membrane::contact::contact_pairs`]).
    pub contact_range: f64,
    pub contact_strength: f64,
    /// A range fixed in a instead (> 0 replaces `contact_range`; gaps then to the curved
    /// patches, [`crate::membrane::contact::ContactRange::Distance`]).
    pub contact_distance: f64,
    /// An external force on each membrane (κ/a), spread over its vertices in proportion
    /// to their dual areas, `f_i = F A_i / A`: a uniform traction `F/A`, as gravity on a
    /// density mismatch or an optical trap would apply. Empty: none (the scenes); the
    /// mobility and drainage tests push membranes with it.
    pub body_forces: Vec<crate::mesh::Vec3>,
    /// Project each membrane back onto its reference area and volume after every step
    /// (see [`crate::membrane::constraints::restore_area_and_volume`]).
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
    /// Tolerance of the step control (a): the largest local error estimate
    /// `(dt/2) maxᵢ |wᵢⁿ⁺¹ − wᵢⁿ|` a step may have before the next is shortened (see
    /// [`super::step_control`]); 0 keeps the step fixed.
    pub step_tolerance: f64,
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

/// Reach of the short-range single layer in the semi-implicit step's linear operator
/// (mean edge lengths): see [`crate::stokes::SingleLayer::local_part`].
pub const IMPLICIT_RADIUS_EDGES: f64 = 3.0;

/// Largest error of the wall's images relative to the largest image velocity that the
/// choice of their summation level allows ([`crate::stokes::blake::image_level`]). The
/// images are a correction of the order of a/h to the free single layer, so this keeps
/// their error near 10⁻³ of the velocity at the paper's heights (h ≈ 3.6 a).
pub const WALL_IMAGE_TOLERANCE: f64 = 1e-2;

/// Gap (in mean edge lengths) below which a step uses [`StepParams::contact_dt`].
pub const CLOSE_GAP_EDGES: f64 = 3.0;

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
    /// [`super::Simulation::reset_caches`], is an Euler step.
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
    /// [`super::Simulation::reset_caches`], is linearly implicit Euler, `(1 − dt L) w = Wⁿ`.
    /// At a close passage the membranes' sliding past each other, not bending, limits the
    /// step: set [`StepParams::contact_dt`].
    SemiImplicitBdf2,
}

/// Settings of the linear solve of [`Integrator::SemiImplicitBdf2`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplicitOptions {
    /// GMRES tolerance on `‖(α − dt L) e − r‖ / ‖Wⁿ‖` (relative to the explicit velocity).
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
