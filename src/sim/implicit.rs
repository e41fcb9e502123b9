//! The semi-implicit BDF2 step velocity (see [`super::Integrator::SemiImplicitBdf2`]): the
//! linearised membrane force through the short-range single layer, solved with GMRES.

use super::params::{ImplicitOptions, IMPLICIT_RADIUS_EDGES};
use super::stages::area_mean;
use crate::krylov::{gmres, KrylovOptions, KrylovStats};
use crate::membrane::bending::Bending;
use crate::membrane::contact::ContactPair;
use crate::membrane::forces::membrane_forces_with;
use crate::membrane::tension::{Preconditioner, TensionProblem};
use crate::membrane::Vesicle;
use crate::mesh::geometry::Geometry;
use crate::mesh::Vec3;
use rayon::prelude::*;

/// What one semi-implicit step solves with (see [`super::Integrator::SemiImplicitBdf2`]).
pub(super) struct ImplicitStep<'a> {
    pub geoms: &'a [Geometry],
    /// ζⁿ⁺¹ of the explicit tension solve (global numbering).
    pub tension: &'a [f64],
    pub contacts: &'a [ContactPair],
    /// `Wⁿ`.
    pub explicit: &'a [Vec3],
    /// `(Wⁿ⁻¹, wⁿ)` after the first step.
    pub history: Option<(&'a [Vec3], &'a [Vec3])>,
    pub dt: f64,
    /// `ω = dtⁿ/dtⁿ⁻¹`.
    pub ratio: f64,
    /// The membranes are close: the full S in the linear operator.
    pub close: bool,
}

/// The membranes the linearised force is taken of, with their bending operators.
#[derive(Clone, Copy)]
pub(super) struct Membranes<'a> {
    pub vesicles: &'a [Vesicle],
    pub bending: &'a [Bending],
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

/// The variable-step SBDF2 system with `ω = dtⁿ/dtⁿ⁻¹`:
/// `α e − dt L e = (1+ω)Wⁿ − ωWⁿ⁻¹ − wⁿ`, `α = (1+2ω)/(1+ω)` (3/2 at a constant step);
/// without history, implicit Euler `(1 − dt L) e = Wⁿ`. Returns `α` and the right-hand
/// side.
fn bdf2_system(
    explicit: &[Vec3],
    history: Option<(&[Vec3], &[Vec3])>,
    ratio: f64,
) -> (f64, Vec<Vec3>) {
    match history {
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
    }
}

/// Adds `dt` times the contact repulsion's change for the displacements `e`, linearised
/// about its current pairs, to `force_change` (the opposite to each triangle's corners).
fn add_contact_change(contacts: &[ContactPair], e: &[Vec3], dt: f64, force_change: &mut [Vec3]) {
    for c in contacts {
        let change = c.force_change(e) * dt;
        force_change[c.vertex] += change;
        for k in 0..3 {
            force_change[c.corners[k]] -= change * c.weights[k];
        }
    }
}

/// `‖b‖ / ‖Wⁿ‖`: the right-hand side's norm in units of the explicit velocity's. The
/// increment `e` is accurate enough once its residual is small against the velocity
/// itself (the system is `α e − dt L e` with `L` dissipative, so the error in `e` is at
/// most the residual over `α`). Against `‖b‖` instead, which falls as the motion becomes
/// steady while what is left of it is the stiffest modes', the iterations grow with no
/// gain in the step's accuracy. 1 without history (`b = Wⁿ`).
fn rhs_in_velocity_units(explicit: &[Vec3], b: &[f64]) -> f64 {
    let velocity = explicit
        .iter()
        .map(|v| v.norm_squared())
        .sum::<f64>()
        .sqrt();
    let rhs = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    if velocity > 0.0 {
        rhs / velocity
    } else {
        1.0
    }
}

/// The step velocity of [`super::Integrator::SemiImplicitBdf2`] from the explicit velocities
/// `Wⁿ` and, after the first step, `(Wⁿ⁻¹, wⁿ)`; returns it with the GMRES iterations,
/// or the solver's figures when it did not converge (the residual relative to ‖Wⁿ‖).
pub(super) fn step_velocity(
    problem: &TensionProblem,
    input: ImplicitStep,
    membranes: Membranes,
    tension_precond: &Preconditioner,
    options: &ImplicitOptions,
) -> Result<(Vec<Vec3>, usize), KrylovStats> {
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
    let op = problem.operator;
    let (alpha, rhs) = bdf2_system(explicit, history, ratio);
    let ranges: Vec<std::ops::Range<usize>> = (0..geoms.len()).map(|s| op.range(s)).collect();
    let h = geoms.iter().map(|g| g.mean_edge).fold(0.0, f64::max);
    // apart, the short-range self blocks stand in for S (the stiff modes are those of
    // a few edges); close, the membranes' coupling through S is stiff too: the full S
    let local = (!close).then(|| op.local_part(IMPLICIT_RADIUS_EDGES * h));
    // the membrane force F_b − Dᵀζ at fixed ζ, per membrane
    let membrane_force = |k: usize, positions: &[Vec3]| -> Vec<Vec3> {
        membrane_forces_with(
            &membranes.bending[k],
            &membranes.vesicles[k].mesh.topology,
            positions,
            &tension[ranges[k].clone()],
        )
    };
    let base: Vec<Vec<Vec3>> = (0..geoms.len())
        .into_par_iter()
        .map(|k| membrane_force(k, &membranes.vesicles[k].mesh.positions))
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
                let trial: Vec<Vec3> = membranes.vesicles[k]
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
        add_contact_change(contacts, &e, dt, &mut force_change);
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
    // GMRES measures its residual against ‖b‖; the tolerance is against ‖Wⁿ‖
    let scale = rhs_in_velocity_units(explicit, &b);
    let krylov = KrylovOptions {
        tolerance: (options.tolerance / scale).min(0.5).max(options.tolerance),
        max_iterations: options.max_iterations,
        restart: options.max_iterations,
    };
    let (e, stats) = gmres(apply, precondition, &b, &krylov).map_err(|stats| KrylovStats {
        residual: stats.residual * scale,
        ..stats
    })?;
    let e = as_vec3(&e[..3 * n]);
    let w = match history {
        Some((_, w)) => w.iter().zip(&e).map(|(a, b)| a + b).collect(),
        None => e,
    };
    Ok((w, stats.iterations))
}
