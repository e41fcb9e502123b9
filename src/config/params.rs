//! The only conversion of a scene into solver parameters: [`step_params`] (and
//! `StepParams::default()`, the default scene's), [`relax_settings`], the numerical
//! constants that are not scene keys, and the relaxation cache key — a hash of the
//! serialised inputs of the single-vesicle relaxation, so that any new input changes it.

use super::{
    BendingSchemeName, CouplingPointsName, FlowProfile, IntegratorName, KernelPrecisionName, Scene,
    Solver, Time,
};
use crate::flow::ImposedFlow;
use crate::membrane::bending::BendingScheme;
use crate::membrane::tension::TensionOptions;
use crate::sim::relax::RelaxSettings;
use crate::sim::{Guard, ImplicitOptions, Integrator, StepParams};
use crate::stokes::{CouplingPoints, QuadratureOptions, SumPrecision};
use crate::wall::Wall;
use serde::Serialize;

/// Every step projects each membrane back onto its reference area and volume.
pub const VOLUME_CORRECTION: bool = true;
/// A tension solve that needs more GMRES iterations than this (or twice those right
/// after the last rebuild) has the preconditioner rebuilt before the next step.
pub const PRECONDITIONER_ITERATIONS: usize = 6;
/// A membrane's self quadrature is reused until a vertex has drifted this many mean edge
/// lengths relative to its centroid.
pub const QUADRATURE_DRIFT: f64 = 0.02;
/// Version of the relaxation cache key: raise it when the relaxation changes in a way
/// its inputs do not show (v4: the key hashes the serialised inputs).
pub const RELAX_KEY_VERSION: u32 = 4;

/// The imposed flow of a scene: free shear, or with `[wall]` the wall's shear or channel
/// profile, the fluid on the side of the vesicles (validation puts both on one side).
pub fn imposed_flow(scene: &Scene) -> ImposedFlow {
    let capillary = scene.flow.capillary;
    let Some(w) = &scene.wall else {
        return ImposedFlow::Shear { capillary };
    };
    // vesicle 1 starts at y = −pair.y0/2
    let wall = Wall::new(w.position, -0.5 * scene.pair.y0 > w.position);
    match scene.flow.profile {
        FlowProfile::Shear => ImposedFlow::WallShear { capillary, wall },
        FlowProfile::Quadratic => ImposedFlow::Channel {
            capillary,
            wall,
            width: scene.flow.channel_width,
        },
    }
}

/// Time-step parameters from a scene.
pub fn step_params(scene: &Scene) -> StepParams {
    let s = &scene.solver;
    StepParams {
        flow: imposed_flow(scene),
        dt: scene.time.dt,
        bending: match s.bending_scheme {
            BendingSchemeName::Cotangent => BendingScheme::Cotangent,
            BendingSchemeName::VoronoiCotangent => BendingScheme::VoronoiCotangent,
            BendingSchemeName::Julicher => BendingScheme::Julicher,
        },
        quadrature: QuadratureOptions {
            near_field_edges: s.near_field_edges,
            window_edges: s.quadrature_window,
            subdivision_ratio: s.near_subdivision_ratio,
            max_subdivision: s.near_subdivision_depth,
            precision: match s.kernel_precision {
                KernelPrecisionName::F64 => SumPrecision::F64,
                KernelPrecisionName::Mixed => SumPrecision::Mixed,
            },
            coupling_points: match s.coupling_points {
                CouplingPointsName::HatCentroid => CouplingPoints::HatCentroid,
                CouplingPointsName::Vertex => CouplingPoints::Vertex,
            },
            subtract_cross_normal: s.cross_normal_subtraction,
            ..Default::default()
        },
        tension: TensionOptions {
            tolerance: s.tension_tolerance,
            max_iterations: s.tension_max_iterations as usize,
            ..Default::default()
        },
        area_relaxation_time: s.area_relaxation_time,
        mesh_regularization: s.mesh_regularization,
        contact_range: s.contact_range,
        contact_strength: s.contact_strength,
        contact_distance: s.contact_distance,
        body_forces: Vec::new(),
        volume_correction: VOLUME_CORRECTION,
        preconditioner_refresh: u64::from(s.preconditioner_refresh),
        preconditioner_iterations: PRECONDITIONER_ITERATIONS,
        tension_extrapolation: s.tension_extrapolation,
        integrator: integrator(scene.time.integrator),
        contact_dt: scene.time.contact_dt,
        step_tolerance: scene.time.tolerance,
        implicit: ImplicitOptions {
            tolerance: s.implicit_tolerance,
            max_iterations: s.implicit_max_iterations as usize,
        },
        far_tolerance: s.far_tolerance,
        quadrature_drift: QUADRATURE_DRIFT,
        guard: Guard {
            max_velocity: scene.guard.max_velocity,
            min_angle: scene.guard.min_angle_degrees.to_radians(),
            min_gap: scene.guard.min_gap,
            oscillation_steps: scene.guard.oscillation_steps,
        },
    }
}

/// The step parameters of the single-vesicle relaxation: the pair stage's, with
/// `relax.integrator`.
pub fn relax_params(scene: &Scene) -> StepParams {
    StepParams {
        integrator: integrator(scene.relax.integrator),
        ..step_params(scene)
    }
}

fn integrator(name: IntegratorName) -> Integrator {
    match name {
        IntegratorName::Euler => Integrator::Euler,
        IntegratorName::Ab2 => Integrator::AdamsBashforth2,
        IntegratorName::Sbdf2 => Integrator::SemiImplicitBdf2,
    }
}

impl Default for StepParams {
    /// The default scene's parameters.
    fn default() -> Self {
        step_params(&Scene::default_scene())
    }
}

/// Relaxation settings from a scene.
pub fn relax_settings(scene: &Scene) -> RelaxSettings {
    let r = &scene.relax;
    RelaxSettings {
        max_strain: r.max_strain,
        window_strain: r.window_strain,
        angle_tolerance: r.angle_tolerance,
        shape_tolerance: r.shape_tolerance,
    }
}

/// Everything the relaxation of one vesicle depends on, as hashed by
/// [`Scene::relax_key`]. The sections are serialised whole, so a new key enters the
/// hash by itself; only the keys a single membrane cannot feel are set to their defaults.
#[derive(Serialize)]
struct RelaxInputs<'a> {
    version: u32,
    vesicle: super::VesicleParams,
    flow: super::Flow,
    time: Time,
    relax: &'a super::Relax,
    solver: Solver,
    volume_correction: bool,
    preconditioner_iterations: usize,
    quadrature_drift: f64,
}

impl Scene {
    /// Stable 16-hex-digit key (FNV-1a 64) of everything the single-vesicle relaxation
    /// of vesicle `index` depends on: that vesicle's resolved parameters, `[flow]`,
    /// `[time]`, `[relax]`, `[solver]` and the constants above, serialised as JSON (floats
    /// exactly). Keys a single membrane cannot feel are left out: `time.max_steps`,
    /// `time.contact_dt` and `time.integrator` (the pair stage's), `solver.threads` (results do not depend on
    /// it), `solver.coupling_points`, `solver.far_tolerance`,
    /// `solver.cross_normal_subtraction` and `solver.contact_distance` (no other
    /// membrane), and
    /// `flow.profile`, `flow.channel_width` and `[wall]` (the relaxation is in free shear).
    /// Vesicles with identical parameters share a key.
    pub fn relax_key(&self, index: usize) -> String {
        format!("{:016x}", fnv1a64(self.relax_canonical(index).as_bytes()))
    }

    /// The canonical text hashed by [`Scene::relax_key`].
    pub fn relax_canonical(&self, index: usize) -> String {
        let defaults = Solver::default();
        let time_defaults = Time::default();
        let inputs = RelaxInputs {
            version: RELAX_KEY_VERSION,
            vesicle: self.vesicle(index),
            // the relaxation runs in free shear: the profile and the wall do not enter
            flow: super::Flow {
                profile: FlowProfile::Shear,
                channel_width: 0.0,
                ..self.flow.clone()
            },
            time: Time {
                max_steps: time_defaults.max_steps,
                contact_dt: time_defaults.contact_dt,
                // the relaxation has its own, relax.integrator
                integrator: time_defaults.integrator,
                ..self.time.clone()
            },
            relax: &self.relax,
            solver: Solver {
                threads: defaults.threads,
                coupling_points: defaults.coupling_points,
                far_tolerance: defaults.far_tolerance,
                cross_normal_subtraction: defaults.cross_normal_subtraction,
                contact_distance: defaults.contact_distance,
                ..self.solver.clone()
            },
            volume_correction: VOLUME_CORRECTION,
            preconditioner_iterations: PRECONDITIONER_ITERATIONS,
            quadrature_drift: QUADRATURE_DRIFT,
        };
        match serde_json::to_string(&inputs) {
            Ok(text) => text,
            Err(e) => unreachable!("scene sections always serialise to JSON: {e}"),
        }
    }
}

fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
