//! The blow-up guard: the checks that end a run with a diagnosis and a remedy instead of
//! letting it produce garbage — non-finite or runaway velocities, lost mesh quality,
//! membranes closer than allowed or overlapping, and the velocity oscillation of an
//! explicit integrator past its stability limit. Each check returns the cause; the step
//! turns it into [`SimError::BlowUp`] with [`blow_up`].

use super::params::{Guard, Integrator, StepParams, CLOSE_GAP_EDGES};
use super::report::{SimError, State};
use crate::membrane::contact::overlap;
use crate::membrane::Vesicle;
use crate::mesh::geometry::{min_angle, Geometry};
use crate::mesh::Vec3;

/// Reversals of the velocity change below `OSCILLATION_NOISE · (1 + Ca)` (rms) are noise.
const OSCILLATION_NOISE: f64 = 1e-4;
/// A run of reversals is an instability once it has grown by this factor ...
const OSCILLATION_GROWTH: f64 = 2.0;
/// ... or has stayed above `OSCILLATION_LARGE · (1 + Ca)` (rms) throughout.
const OSCILLATION_LARGE: f64 = 1e-2;

/// The blow-up error of the step after `state` with `cause`, and what to change: the
/// step that was in use (`close`: the step started with the membranes close).
pub(super) fn blow_up(state: &State, params: &StepParams, close: bool, cause: String) -> SimError {
    SimError::BlowUp {
        step: state.step + 1,
        time: state.time,
        cause,
        remedy: remedy(params, close),
    }
}

/// What to change after a blow-up: the step that was in use.
fn remedy(p: &StepParams, stepping_close: bool) -> String {
    let generic = format!(
        "reduce time.dt (now {:.3e}) or refine the mesh; check the scene parameters",
        p.dt
    );
    if !stepping_close {
        match p.integrator {
            Integrator::SemiImplicitBdf2 => generic,
            // apart, what limits an explicit step is bending, or a near-sphere's tension
            _ => format!("{generic}; or take the integrator \"sbdf2\" (time.integrator; relax.integrator for the relaxation), which has neither the bending nor the tension step limit of an explicit integrator"),
        }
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

/// `max_i |u_i − v∞(x_i)|` (κ/(η a²)) of the membrane velocities `u` at `positions`, or
/// the cause of a blow-up: a non-finite velocity, or one above
/// `guard.max_velocity · (1 + Ca)`.
pub(super) fn relative_velocity(
    p: &StepParams,
    u: &[Vec3],
    positions: &[Vec3],
) -> Result<f64, String> {
    let mut max_velocity: f64 = 0.0;
    for (ui, x) in u.iter().zip(positions) {
        let rel = (ui - p.flow.velocity(x)).norm();
        if !rel.is_finite() {
            return Err("non-finite membrane velocity".into());
        }
        max_velocity = max_velocity.max(rel);
    }
    let limit = p.guard.max_velocity * (1.0 + p.flow.capillary());
    if max_velocity > limit {
        return Err(format!("membrane velocity relative to the imposed flow reached {max_velocity:.3e}, above the limit {limit:.3e} (guard.max_velocity·(1+Ca))"));
    }
    Ok(max_velocity)
}

/// The cause of a blow-up if a triangle of any membrane has an angle below
/// `guard.min_angle` (or a non-finite one).
pub(super) fn mesh_quality(vesicles: &[Vesicle], guard: &Guard) -> Result<(), String> {
    for v in vesicles {
        let angle = min_angle(&v.mesh.topology, &v.mesh.positions);
        if angle < guard.min_angle || !angle.is_finite() {
            return Err(format!(
                "mesh quality lost: smallest triangle angle {:.2}° is below guard.min_angle_degrees = {:.2}°",
                angle.to_degrees(),
                guard.min_angle.to_degrees()
            ));
        }
    }
    Ok(())
}

/// The cause of a blow-up if the smallest gap `min_gap` (a) is below `guard.min_gap`, or
/// if, with the gap below two mean edges of `geoms` (the step's start), a vertex of one
/// membrane lies inside another.
pub(super) fn separation(
    vesicles: &[Vesicle],
    geoms: &[Geometry],
    guard: &Guard,
    min_gap: f64,
) -> Result<(), String> {
    if min_gap < guard.min_gap {
        return Err(format!(
            "the membranes came within {min_gap:.3e} a, below guard.min_gap = {:.3e} a",
            guard.min_gap
        ));
    }
    // mean edges from the start of the step: they change by O(dt) within it
    let close = geoms.iter().map(|g| 2.0 * g.mean_edge).fold(0.0, f64::max);
    if min_gap < close {
        if let Some((i, a, b, depth)) = overlap(vesicles) {
            return Err(format!("the membranes overlap: vertex {i} of vesicle {} lies {depth:.2e} a inside vesicle {} (vertex–vertex gap {min_gap:.3e} a)", a + 1, b + 1));
        }
    }
    Ok(())
}

/// The run of velocity reversals of [`Guard::oscillation_steps`]: `dⁿ⁻¹ = vⁿ⁻¹ − vⁿ⁻²`,
/// the number of consecutive reversals so far, and `|d|` and the smallest rms when the
/// run began.
#[derive(Debug, Clone, Default)]
pub(super) struct Oscillation {
    last_velocity_change: Option<Vec<Vec3>>,
    reversals: u32,
    reversal_start: f64,
    reversal_min_rms: f64,
}

impl Oscillation {
    /// Counts this step's reversal, if it is one, from the vertex velocities `velocity`
    /// and those of the last step `last`; the cause of a blow-up once the count is
    /// reached.
    pub(super) fn update(
        &mut self,
        p: &StepParams,
        last: Option<&Vec<Vec3>>,
        velocity: &[Vec3],
    ) -> Result<(), String> {
        let change: Option<Vec<Vec3>> = last
            .filter(|v| v.len() == velocity.len())
            .map(|v| velocity.iter().zip(v).map(|(a, b)| a - b).collect());
        let previous = std::mem::replace(&mut self.last_velocity_change, change);
        let (Some(now), Some(before)) = (&self.last_velocity_change, previous) else {
            self.reversals = 0;
            return Ok(());
        };
        let norm = |d: &[Vec3]| d.iter().map(|x| x.norm_squared()).sum::<f64>().sqrt();
        let (a, b) = (norm(now), norm(&before));
        let dot: f64 = now.iter().zip(&before).map(|(x, y)| x.dot(y)).sum();
        let rms = a / (now.len().max(1) as f64).sqrt();
        let scale = 1.0 + p.flow.capillary();
        if !(dot < -0.5 * a * b && rms > OSCILLATION_NOISE * scale) {
            self.reversals = 0;
            return Ok(());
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
            return Err(format!(
                "time-step instability: the vertex velocities reversed direction in each of the last {} steps and {what}: the explicit integrator is past its stability limit (guard.oscillation_steps = {})",
                self.reversals, p.guard.oscillation_steps
            ));
        }
        Ok(())
    }
}
