//! Relaxation of one vesicle in shear to steady tank-treading.
//!
//! The vesicle is integrated alone (no pair terms) until, over a window of strain
//! `window_strain`, its inclination ψ (long axis against the flow, in the shear plane)
//! changes by less than `angle_tolerance` and the eigenvalues of its surface inertia by
//! less than `shape_tolerance` (relative).

use super::{Observer, RelaxWindow, SimError, Simulation, State, StepParams, StepReport};
use crate::membrane::Vesicle;
use crate::mesh::geometry::{cross_section, inclination_and_moments};

/// Slack, in scene steps, of the comparisons of the time reached with a window's end:
/// far above the rounding of a sum of steps, far below one step.
const ROUNDING: f64 = 1e-6;

/// When the relaxation counts as steady.
#[derive(Debug, Clone)]
pub struct RelaxSettings {
    /// Give up after this strain `γ̇ t`.
    pub max_strain: f64,
    /// Strain over which steadiness is judged.
    pub window_strain: f64,
    /// Largest change of ψ over a window (rad).
    pub angle_tolerance: f64,
    /// Largest relative change of the inertia eigenvalues over a window.
    pub shape_tolerance: f64,
}

/// The steady state reached.
#[derive(Debug, Clone)]
pub struct RelaxOutcome {
    pub vesicle: Vesicle,
    /// Steady inclination ψ (rad).
    pub inclination: f64,
    /// Tank-treading period: time for membrane material to go once round the xy
    /// cross-section (η a³/κ).
    pub period: f64,
    /// Radius of the xy cross-section through the centroid, `R0 = perimeter/2π` (a).
    pub cross_section_radius: f64,
    /// Strain and steps taken.
    pub strain: f64,
    pub steps: u64,
}

/// Relaxation failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RelaxError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("no steady tank-treading after strain {strain:.1} (relax.max_strain): over the last window ψ changed by {angle_change:.2e} rad (tolerance {angle_tolerance:.1e}) and the shape by {shape_change:.2e} (tolerance {shape_tolerance:.1e}); raise relax.max_strain or loosen the tolerances")]
    NotSteady {
        strain: f64,
        angle_change: f64,
        shape_change: f64,
        angle_tolerance: f64,
        shape_tolerance: f64,
    },
    #[error("relaxation stopped: {0}")]
    Observer(#[from] super::ObserverError),
    #[error("relaxation needs a positive capillary number (flow.capillary = {capillary})")]
    NoFlow { capillary: f64 },
}

/// Relaxes `vesicle` (centred at the origin) in free shear at the shear rate of
/// `params.flow` (a wall in it is left out); `observer` sees every step.
pub fn relax(
    vesicle: Vesicle,
    params: StepParams,
    settings: &RelaxSettings,
    observer: &mut dyn Observer,
) -> Result<RelaxOutcome, RelaxError> {
    let rate = params.flow.capillary();
    if rate <= 0.0 {
        return Err(RelaxError::NoFlow { capillary: rate });
    }
    // the steady shape of free shear, whatever wall the pair will have
    let params = StepParams {
        flow: params.flow.free_space(),
        ..params
    };
    // windows and the limit are whole numbers of the scene's step; with the step control
    // a window is the same stretch of time in more, shorter steps
    let window_time = ((settings.window_strain / (rate * params.dt)).ceil()).max(1.0) * params.dt;
    let max_time = (settings.max_strain / (rate * params.dt)).ceil() * params.dt;
    let slack = ROUNDING * params.dt;
    let reached = |time: f64, end: f64| time >= end - slack;
    let mut sim = Simulation::new(State::initial(vec![vesicle]), params);
    let shape = |sim: &Simulation| {
        let v = &sim.state.vesicles[0];
        inclination_and_moments(&v.geometry(), &v.mesh.positions)
    };
    let (mut psi, mut moments) = shape(&sim);
    let mut last: Option<StepReport> = None;
    let (mut angle_change, mut shape_change) = (f64::INFINITY, f64::INFINITY);
    let mut first_excess: Option<f64> = None;
    while !reached(sim.state.time, max_time) {
        let window_end = sim.state.time + window_time;
        while !reached(sim.state.time, window_end) {
            let report = sim.step()?;
            observer.observe(&sim.state, &report)?;
            last = Some(report);
        }
        let (psi_new, moments_new) = shape(&sim);
        angle_change = (psi_new - psi).abs();
        shape_change = (0..3)
            .map(|k| ((moments_new[k] - moments[k]) / moments[k]).abs())
            .fold(0.0, f64::max);
        psi = psi_new;
        moments = moments_new;
        let excess =
            (angle_change / settings.angle_tolerance).max(shape_change / settings.shape_tolerance);
        let first = *first_excess.get_or_insert(excess);
        observer.relax_window(&RelaxWindow {
            strain: sim.state.time * rate,
            angle_change,
            shape_change,
            excess,
            progress: window_progress(first, excess),
        });
        if angle_change < settings.angle_tolerance && shape_change < settings.shape_tolerance {
            let v = sim.state.vesicles[0].clone();
            let g = v.geometry();
            let velocities = last.map(|r| r.velocities.into_iter().next().unwrap_or_default());
            let cs = cross_section(
                &v.mesh.topology,
                &v.mesh.positions,
                velocities.as_deref(),
                g.centroid.z,
            );
            return Ok(RelaxOutcome {
                inclination: psi,
                period: cs.circulation_period(),
                cross_section_radius: cs.radius(),
                strain: sim.state.time * rate,
                steps: sim.state.step,
                vesicle: v,
            });
        }
    }
    Err(RelaxError::NotSteady {
        strain: sim.state.time * rate,
        angle_change,
        shape_change,
        angle_tolerance: settings.angle_tolerance,
        shape_tolerance: settings.shape_tolerance,
    })
}

/// [`RelaxWindow::progress`]: `ln(first/excess) / ln(first)` clamped to [0, 1], and 1 once
/// `excess < 1` (steady) or when the first window is already within 1.
fn window_progress(first: f64, excess: f64) -> f64 {
    if excess < 1.0 || first <= 1.0 {
        return 1.0;
    }
    ((first / excess).ln() / first.ln()).clamp(0.0, 1.0)
}
