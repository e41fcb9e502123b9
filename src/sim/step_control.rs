//! Error control of the step size: after each step, an estimate of its local error sets
//! the largest size of the next one, so that a run shortens its steps where the
//! dynamics is fast or an explicit integrator nears its stability limit (a near-sphere's
//! large tension, a close passage) and returns to `time.dt` elsewhere.
//!
//! The estimate is the distance between the step taken and a first-order step with the
//! last step's velocity, `ε = (dt/2) maxᵢ |wᵢⁿ⁺¹ − wᵢⁿ|` (a): `(dt²/2)|ẍ|` for a smooth
//! motion, and of the order of the oscillation itself once a step is unstable, whose
//! step-to-step velocity change then grows geometrically. The next step is
//! `dt · clamp(0.9 (tol/ε)^{1/2}, 1/5, 5/4)` (ε ∝ dt²), at most the scene's step. Steps
//! are not repeated for their error: the estimate only limits the next step, so a run
//! is a deterministic function of its state and its last step limit. A step is retried
//! at half its size only when its semi-implicit solve does not converge
//! ([`IMPLICIT_HALVINGS`]): the system's stiff part, `dt` times the bending stiffness,
//! grows as `h⁻³`, so that a finer mesh needs a shorter step or more GMRES iterations.

use crate::mesh::Vec3;

/// Safety factor on the step the estimate allows.
const SAFETY: f64 = 0.9;
/// Largest decrease and increase of the step limit from one step to the next.
const SHRINK: f64 = 0.2;
const GROW: f64 = 1.25;
/// How many times a step whose semi-implicit solve does not converge is halved and
/// retried before the run fails (under the step control only).
pub const IMPLICIT_HALVINGS: u32 = 4;
/// The run fails once the step limit falls below this fraction of `time.dt`.
pub const SMALLEST_STEP_FRACTION: f64 = 1e-4;

/// The local error estimate `ε = (dt/2) maxᵢ |wᵢⁿ⁺¹ − wᵢⁿ|` (a) of a step of size `dt`
/// that moved the vertices with `step_velocity` after a step that moved them with
/// `previous` (κ/(η a²)).
pub fn step_error(previous: &[Vec3], step_velocity: &[Vec3], dt: f64) -> f64 {
    let largest = previous
        .iter()
        .zip(step_velocity)
        .map(|(a, b)| (b - a).norm())
        .fold(0.0, f64::max);
    0.5 * dt * largest
}

/// The largest size of the next step (η a³/κ) after a step of size `dt` with error
/// estimate `error` (a), for a tolerance `tolerance` (a) and the scene's step `largest`.
pub fn next_step_limit(dt: f64, error: f64, tolerance: f64, largest: f64) -> f64 {
    let factor = if error > 0.0 {
        (SAFETY * (tolerance / error).sqrt()).clamp(SHRINK, GROW)
    } else {
        GROW
    };
    (dt * factor).min(largest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_is_half_the_step_times_the_largest_velocity_change() {
        let previous = [Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        let now = [Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 4.0, 4.0)];
        assert_eq!(step_error(&previous, &now, 0.1), 0.05 * 5.0);
    }

    #[test]
    fn the_limit_follows_the_square_root_of_the_error_ratio_within_its_bounds() {
        // ε four times the tolerance: the step halves (times the safety factor)
        assert!((next_step_limit(1e-3, 4e-6, 1e-6, 1.0) - 0.45e-3).abs() < 1e-15);
        // a vastly larger ε shrinks it by 5 at most, a tiny one grows it by 1.25
        assert_eq!(next_step_limit(1e-3, 1.0, 1e-6, 1.0), 0.2e-3);
        assert_eq!(next_step_limit(1e-3, 1e-12, 1e-6, 1.0), 1.25e-3);
        assert_eq!(next_step_limit(1e-3, 0.0, 1e-6, 1.0), 1.25e-3);
        // never above the scene's step
        assert_eq!(next_step_limit(1e-3, 1e-12, 1e-6, 1.1e-3), 1.1e-3);
    }

    /// A stiff pair `ẋ = −x`, `ẏ = −5000 y` with `y` at noise level, as a smooth shape
    /// mode beside a mesh mode: at the fixed step (λ dt = −2 for `y`, beyond
    /// Adams–Bashforth 2's limit −1) the noise grows without bound; under control it
    /// stays near the tolerance, and `x` follows `e^{−t}`.
    #[test]
    fn the_control_holds_a_stiff_mode_an_explicit_step_would_amplify() {
        let rates = Vec3::new(-1.0, -5000.0, 0.0);
        let largest: f64 = 4e-4;
        let end = 0.5;
        let run = |tolerance: f64| {
            let (mut x, mut t, mut limit) = (Vec3::new(1.0, 1e-9, 0.0), 0.0, largest);
            let mut last: Option<(Vec3, Vec3, f64)> = None; // (v, w, dt) of the last step
            let mut largest_y: f64 = 0.0;
            let mut steps = 0;
            while t < end - 1e-12 {
                let dt = limit.min(end - t);
                let v = x.component_mul(&rates);
                // variable-step AB2, ω = dtⁿ/dtⁿ⁻¹
                let w = match last {
                    Some((vp, _, dtp)) => {
                        let ratio = dt / dtp;
                        v * (1.0 + 0.5 * ratio) - vp * (0.5 * ratio)
                    }
                    None => v,
                };
                x += w * dt;
                t += dt;
                if let (Some((_, wp, _)), true) = (last, tolerance > 0.0) {
                    limit = next_step_limit(dt, step_error(&[wp], &[w], dt), tolerance, largest);
                }
                last = Some((v, w, dt));
                largest_y = largest_y.max(x.y.abs());
                steps += 1;
            }
            (x, largest_y, steps)
        };
        let (fixed, _, _) = run(0.0);
        let (controlled, largest_y, steps) = run(1e-6);
        let error = (controlled.x / (-end).exp() - 1.0).abs();
        println!("fixed step: y = {:e}; controlled, {steps} steps: largest |y| {largest_y:e}, relative error of x {error:e}", fixed.y);
        // overflowed to NaN, or at least grown a billionfold
        assert!(
            fixed.y.is_nan() || fixed.y.abs() > 1.0,
            "fixed step: y = {:e}",
            fixed.y
        );
        assert!(largest_y < 1e-5, "controlled: largest |y| = {largest_y:e}");
        assert!(error < 1e-4, "controlled: x is {error:e} off e^-t");
    }
}
