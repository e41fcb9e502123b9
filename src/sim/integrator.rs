//! The time integrators' history and the explicit combinations of velocities: the
//! tension predictor, the step ratio of the variable-step formulas, and the
//! Adams–Bashforth 2 step velocity (the semi-implicit one is in [`super::implicit`]).

use crate::mesh::Vec3;

/// What the integrators keep from the last step (global vertex numbering).
#[derive(Debug, Clone, Default)]
pub(super) struct History {
    /// Change of the tension over the last step, the predictor of the next: the solve
    /// starts from `ζⁿ + ω (ζⁿ − ζⁿ⁻¹)`, so that the residual it removes is O(dt²) rather
    /// than O(dt).
    pub tension_change: Option<Vec<f64>>,
    /// The explicit vertex velocities `Wⁿ⁻¹` of the last step (Adams–Bashforth 2, SBDF2,
    /// and the oscillation guard).
    pub explicit_velocity: Option<Vec<Vec3>>,
    /// The velocity the vertices actually moved with in the last step, `wⁿ` of SBDF2.
    pub step_velocity: Option<Vec<Vec3>>,
    /// The last step's size (η a³/κ) and the gap between the membranes it ended with (a).
    pub dt: Option<f64>,
    pub gap: Option<f64>,
}

impl History {
    /// The predicted tension change `ω (ζⁿ − ζⁿ⁻¹)` for a step `dt` over `n` vertices
    /// (κ/a²), `ω = dtⁿ/dtⁿ⁻¹`; zero without extrapolation or history.
    pub fn predicted_tension_change(&self, n: usize, dt: f64, extrapolate: bool) -> Vec<f64> {
        match &self.tension_change {
            Some(change) if extrapolate && change.len() == n => {
                // ζⁿ + ω (ζⁿ − ζⁿ⁻¹), ω = dtⁿ/dtⁿ⁻¹ (exactly the change at a constant step)
                match self.dt {
                    Some(last) if last != dt => change.iter().map(|c| c * (dt / last)).collect(),
                    _ => change.clone(),
                }
            }
            _ => vec![0.0; n],
        }
    }

    /// The step ratio `ω = dtⁿ/dtⁿ⁻¹` of the variable-step formulas (1 at a constant
    /// step, and without history).
    pub fn step_ratio(&self, dt: f64) -> f64 {
        self.dt.map_or(1.0, |last| dt / last)
    }

    /// `Wⁿ⁻¹` if the last step had `n` vertices.
    pub fn previous_explicit(&self, n: usize) -> Option<&Vec<Vec3>> {
        self.explicit_velocity.as_ref().filter(|v| v.len() == n)
    }

    /// `(Wⁿ⁻¹, wⁿ)` for SBDF2, if the last step had `n` vertices.
    pub fn implicit_history(&self, n: usize) -> Option<(&[Vec3], &[Vec3])> {
        match (self.previous_explicit(n), &self.step_velocity) {
            (Some(prev), Some(w)) if w.len() == n => Some((prev.as_slice(), w.as_slice())),
            _ => None,
        }
    }
}

/// The Adams–Bashforth 2 step velocity with step ratio `ω`:
/// `(1 + ω/2) Wⁿ − (ω/2) Wⁿ⁻¹`.
pub(super) fn adams_bashforth2(explicit: &[Vec3], previous: &[Vec3], ratio: f64) -> Vec<Vec3> {
    let (a, b) = (1.0 + 0.5 * ratio, 0.5 * ratio);
    explicit
        .iter()
        .zip(previous)
        .map(|(w, q)| w * a - q * b)
        .collect()
}
