//! What a simulation carries from one step to the next besides its [`super::State`]:
//! every item is a cache (it makes steps cheaper, or it is the integrator's history),
//! and [`Caches`] is dropped as a whole at a checkpoint, so that the steps after it
//! depend on the recorded state alone.

use super::guard::Oscillation;
use super::integrator::History;
use super::params::StepParams;
use crate::membrane::tension::{
    solve_increment, Preconditioner, TensionError, TensionProblem, TensionStats,
};
use crate::mesh::Vec3;
use crate::stokes::SelfQuadrature;

/// Steps between estimates of the far coupling's error (in between, the last estimate
/// is carried to the current distance by its power law).
const FAR_CHECK_STEPS: u32 = 8;

/// Everything carried between steps; see the module documentation.
pub(super) struct Caches {
    /// Each membrane's self quadrature (singular corrections, `S_h[n]`), rebuilt when a
    /// vertex has drifted `quadrature_drift` mean edges.
    pub quadrature: Vec<Option<SelfQuadrature>>,
    pub tension: TensionCache,
    /// The far coupling's last error estimate: it decides the coupling of the following
    /// steps.
    pub far: Option<FarEstimate>,
    pub history: History,
    pub oscillation: Oscillation,
    /// No cached solver data carried into the next step (new or just reset).
    pub fresh: bool,
}

impl Caches {
    /// Empty caches for `membranes` membranes.
    pub fn new(membranes: usize) -> Self {
        Caches {
            quadrature: vec![None; membranes],
            tension: TensionCache::default(),
            far: None,
            history: History::default(),
            oscillation: Oscillation::default(),
            fresh: true,
        }
    }
}

/// The tension preconditioner and when to rebuild it: every `preconditioner_refresh`
/// steps, and before the next step when a solve needed more than
/// `preconditioner_iterations` (or twice the iterations right after the last rebuild).
#[derive(Default)]
pub(super) struct TensionCache {
    preconditioner: Option<Preconditioner>,
    steps_since_rebuild: u64,
    /// GMRES iterations of the first solve after the last preconditioner rebuild.
    iterations_after_rebuild: usize,
}

/// A converged tension solve: the increment `δζ` (κ/a²), the velocity correction
/// `S[Dᵀ δζ]` it makes (κ/(η a²)), the solver's figures, and whether the
/// preconditioner was rebuilt for it.
pub(super) struct TensionSolution {
    pub increment: Vec<f64>,
    pub correction: Vec<Vec3>,
    pub stats: TensionStats,
    pub rebuilt: bool,
}

impl TensionCache {
    /// The tension increment that makes the velocity `u0 − S[Dᵀ δζ]` meet the area-rate
    /// `target` (see [`solve_increment`]), rebuilding the preconditioner when due, and
    /// once more, to retry, when a solve with a stale one does not converge.
    pub fn solve(
        &mut self,
        problem: &TensionProblem,
        u0: &[Vec3],
        target: &[f64],
        flow_scale: f64,
        p: &StepParams,
    ) -> Result<TensionSolution, TensionError> {
        let pin_mean = p.tension.pin_mean;
        let mut rebuilt = false;
        let preconditioner = match self.preconditioner.take() {
            Some(pc) if self.steps_since_rebuild < p.preconditioner_refresh => pc,
            _ => {
                rebuilt = true;
                Preconditioner::build(problem, pin_mean)?
            }
        };
        let solved = solve_increment(problem, &preconditioner, u0, target, flow_scale, &p.tension);
        let (increment, correction, stats) = match solved {
            Ok(x) => {
                self.preconditioner = Some(preconditioner);
                x
            }
            Err(TensionError::NotConverged { .. }) if !rebuilt => {
                // a stale preconditioner: rebuild once and retry
                let fresh = match Preconditioner::build(problem, pin_mean) {
                    Ok(pc) => pc,
                    Err(e) => {
                        self.preconditioner = Some(preconditioner);
                        return Err(e);
                    }
                };
                rebuilt = true;
                let r = solve_increment(problem, &fresh, u0, target, flow_scale, &p.tension);
                self.preconditioner = Some(fresh);
                r?
            }
            Err(e) => {
                self.preconditioner = Some(preconditioner);
                return Err(e);
            }
        };
        if rebuilt {
            self.steps_since_rebuild = 0;
            self.iterations_after_rebuild = stats.iterations;
        } else if stats.iterations
            > p.preconditioner_iterations
                .max(2 * self.iterations_after_rebuild)
        {
            // converged, but much more slowly than with a fresh preconditioner (the shape
            // has changed): refresh before the next step. Iterations that a fresh
            // block-diagonal preconditioner cannot remove (strong coupling between
            // membranes) do not trigger this.
            self.steps_since_rebuild = p.preconditioner_refresh;
        }
        self.steps_since_rebuild += 1;
        Ok(TensionSolution {
            increment,
            correction,
            stats,
            rebuilt,
        })
    }

    /// The preconditioner of the last solve (what the semi-implicit step reuses).
    pub fn preconditioner(&self) -> Option<&Preconditioner> {
        self.preconditioner.as_ref()
    }
}

/// An estimate of the far coupling's largest velocity error relative to `max(Ca, 1)`,
/// the distance between the membranes' centroids (a) when it was made, and the steps
/// since.
#[derive(Debug, Clone, Copy)]
pub(super) struct FarEstimate {
    error: f64,
    distance: f64,
    age: u32,
}

impl FarEstimate {
    /// The estimate carried to `distance` (a): the error falls off as r^-4.2 at 10–20 a
    /// and r^-5 at 3–4 a (src/stokes/far.rs), so scaling it by `(r_then / r)^5` errs on
    /// the safe side where the coupling is used.
    pub fn at(&self, distance: f64) -> f64 {
        self.error * (self.distance / distance).powi(5)
    }

    /// The estimate for the next steps: none where the far coupling is not `allowed`,
    /// the last one aged by a step while it is younger than [`FAR_CHECK_STEPS`], else a
    /// new one from `estimate` (the error in κ/(η a²), if it can be estimated) made at
    /// `distance`.
    pub fn next(
        last: Option<FarEstimate>,
        allowed: bool,
        distance: f64,
        capillary: f64,
        estimate: impl FnOnce() -> Option<f64>,
    ) -> Option<FarEstimate> {
        match last {
            _ if !allowed => None,
            Some(e) if e.age + 1 < FAR_CHECK_STEPS => Some(FarEstimate {
                age: e.age + 1,
                ..e
            }),
            _ => estimate().map(|e| FarEstimate {
                error: e / capillary.max(1.0),
                distance,
                age: 0,
            }),
        }
    }
}
