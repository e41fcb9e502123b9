//! A ν = 1 vesicle pushed through still fluid by a uniform traction, settled into its
//! rigid motion: the mobility measurements behind the wall's known answers (Brenner's
//! drag, the Lorentz and Faxén corrections). Units: lengths a, forces κ/a, velocities
//! κ/(η a²); the mobility is relative to the free rigid sphere's `1/(6πηa)`.

use crate::flow::ImposedFlow;
use crate::krylov::{gmres, KrylovOptions};
use crate::membrane::tension::TensionOptions;
use crate::membrane::Vesicle;
use crate::mesh::geometry::Geometry;
use crate::mesh::{icosphere, MeshError, Vec3};
use crate::sim::{Integrator, SimError, Simulation, State, StepParams};
use crate::stokes::{QuadratureOptions, SingleLayer, SurfaceRef};
use crate::wall::Wall;

/// Pinned isotropic tension of the settled sphere (κ/a²).
pub const SPHERE_TENSION: f64 = 100.0;
/// Steps (of [`SPHERE_DT`]) before the velocity is measured.
pub const SETTLE_STEPS: u64 = 200;
/// Time step of the settling run (η a³/κ).
pub const SPHERE_DT: f64 = 1e-3;

/// What a settled mobility run measured.
#[derive(Debug, Clone, Copy)]
pub struct Mobility {
    /// `6πηa U·e/|F|`, with `U` the area-weighted mean membrane velocity and `e = F/|F|`.
    pub mobility: f64,
    /// Height of the centroid above the wall when measured (a); infinite in free space.
    pub height: f64,
}

/// Why a mobility run failed.
#[derive(Debug, thiserror::Error)]
pub enum MobilityError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Step(#[from] SimError),
    #[error("the rigid resistance solve stopped at relative residual {residual:.2e} after {iterations} GMRES iterations")]
    ResistanceNotConverged { iterations: usize, residual: f64 },
}

/// The mobility of a level-`level` unit icosphere (a ν = 1 vesicle) centred at the
/// origin, pushed by a uniform traction of total force `force` (κ/a) through still
/// fluid, with `wall` or in free space, measured after [`SETTLE_STEPS`] SBDF2 steps.
///
/// Local inextensibility alone leaves a sphere free to deform at first order (a sphere's
/// area changes only at second order in its shape change), and near a wall the uniform
/// traction does deform it. What makes a ν = 1 vesicle rigid is its isotropic tension,
/// which the area constraint sends to infinity as ν → 1. It is pinned here at
/// [`SPHERE_TENSION`], which stiffens every shape mode within about 0.2 η a³/κ; at 1000
/// κ/a² the drag factor 0.5 a from the wall moves by 0.4 %, because the error of the
/// image sums in `S[σ Dᵀ1]` grows with σ.
pub fn settled_sphere_mobility(
    level: u32,
    wall: Option<Wall>,
    force: Vec3,
) -> Result<Mobility, MobilityError> {
    let flow = match wall {
        Some(wall) => ImposedFlow::WallShear {
            capillary: 0.0,
            wall,
        },
        None => ImposedFlow::Shear { capillary: 0.0 },
    };
    let params = settling_params(
        flow,
        vec![force],
        StepParams::default().quadrature,
        SPHERE_DT,
    );
    let state = State::initial(vec![pinned_sphere(level, Vec3::zeros(), SPHERE_TENSION)?]);
    let mut sim = Simulation::new(state, params);
    for _ in 1..SETTLE_STEPS {
        sim.step()?;
    }
    let g = sim.state.vesicles[0].geometry();
    let report = sim.step()?;
    let mean = g.area_mean(&report.velocities[0]);
    let e = force.normalize();
    Ok(Mobility {
        mobility: 6.0 * std::f64::consts::PI * mean.dot(&e) / force.norm(),
        height: wall.map_or(f64::INFINITY, |w| w.height(&g.centroid)),
    })
}

/// Brenner's (1961) exact drag factor `F/(6πηaU)` of a rigid sphere moving towards a
/// plane wall, its centre `h` (in units of its radius) from it: with `cosh α = h/a`,
/// `λ = (4/3) sinh α Σₙ n(n+1)/((2n−1)(2n+3)) [(2 sinh(2n+1)α + (2n+1) sinh 2α) /
/// (4 sinh²(n+½)α − (2n+1)² sinh²α) − 1]`.
pub fn brenner_drag(h: f64) -> f64 {
    let alpha = h.acosh();
    let sum: f64 = (1..400).map(|n| brenner_term(f64::from(n), alpha)).sum();
    4.0 / 3.0 * alpha.sinh() * sum
}

/// Brenner's drag factor written with every term divided by `e^{(2n+1)α}`, which keeps
/// the series finite far from the wall.
fn brenner_term(n: f64, alpha: f64) -> f64 {
    let k = 2.0 * n + 1.0;
    let e = |x: f64| (x * alpha).exp();
    // 2 sinh(kα) e^{−kα}, (k sinh 2α) e^{−kα}, 4 sinh²(kα/2) e^{−kα}, (k sinh α)² e^{−kα}
    let num = (1.0 - e(-2.0 * k)) + k * (e(2.0 - k) - e(-2.0 - k)) / 2.0;
    let den = (1.0 - e(-k)).powi(2) - k * k * (e(1.0 - k / 2.0) - e(-1.0 - k / 2.0)).powi(2) / 4.0;
    n * (n + 1.0) / ((2.0 * n - 1.0) * (2.0 * n + 3.0)) * (num / den - 1.0)
}

/// How a ν = 1 vesicle is settled: its pinned tension and the step of the
/// [`SETTLE_STEPS`] SBDF2 steps. Its shape modes settle in about `20/σ` (η a³/κ, σ in
/// κ/a²), so a higher tension needs a proportionally shorter step, for that shorter
/// time and for stability (1000 κ/a² fails at 1e-3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settling {
    /// Pinned isotropic tension (κ/a²).
    pub tension: f64,
    /// Time step (η a³/κ).
    pub dt: f64,
}

impl Default for Settling {
    /// [`SPHERE_TENSION`] at [`SPHERE_DT`].
    fn default() -> Self {
        Self {
            tension: SPHERE_TENSION,
            dt: SPHERE_DT,
        }
    }
}

/// The settling runs' steps: SBDF2 at `dt` in `flow`, the mean tension pinned, the
/// contact repulsion off, `body_forces` per membrane.
fn settling_params(
    flow: ImposedFlow,
    body_forces: Vec<Vec3>,
    quadrature: QuadratureOptions,
    dt: f64,
) -> StepParams {
    StepParams {
        flow,
        quadrature,
        dt,
        tension: TensionOptions {
            pin_mean: true,
            tolerance: 1e-10,
            max_iterations: 400,
            ..Default::default()
        },
        contact_range: 0.0,
        integrator: Integrator::SemiImplicitBdf2,
        body_forces,
        ..StepParams::default()
    }
}

/// A level-`level` unit icosphere centred at `centre`, its tension at `tension` (κ/a²).
fn pinned_sphere(level: u32, centre: Vec3, tension: f64) -> Result<Vesicle, MeshError> {
    let mut v = Vesicle::new(icosphere(level)?);
    v.translate(centre);
    v.tension = vec![tension; v.mesh.n_vertices()];
    Ok(v)
}

/// What a settled head-on approach of two ν = 1 vesicles measured.
#[derive(Debug, Clone, Copy)]
pub struct Approach {
    /// Gap between the two spheres' centroids less two radii (a), when measured.
    pub gap: f64,
    /// The drag factor `F/(6πηaU)`, with `F` the force on each and `U` half the relative
    /// approach velocity it adds (κ/(η a²)), the run with the forces less the run without.
    pub drag: f64,
    /// Half the relative approach velocity of the run without forces (κ/(η a²)), exactly
    /// 0: the flow the pinned tension's exactly balanced normal force makes across the
    /// gap through the discretisation's error.
    pub unforced: f64,
}

/// Two level-`level` unit icospheres (ν = 1 vesicles) a `gap` apart along x, pushed
/// head-on by equal and opposite uniform tractions of total force `force` (κ/a, > 0),
/// with the contact repulsion off and the quadrature `quadrature`, each measured after
/// [`SETTLE_STEPS`] SBDF2 steps as `settling` says, and the same two without the forces. By
/// symmetry each moves as a sphere towards a free surface, Brenner's
/// [`free_surface_drag`]. The unforced run separates the pinned tension's spurious flow
/// (a normal force of 2σ per unit area whose single layer vanishes only in the exact
/// problem) from the response to the forces, by linearity.
pub fn settled_pair_approach(
    level: u32,
    gap: f64,
    force: f64,
    quadrature: QuadratureOptions,
    settling: Settling,
) -> Result<Approach, MobilityError> {
    let forced = approach_velocity(level, gap, force, quadrature.clone(), settling)?;
    let unforced = approach_velocity(level, gap, 0.0, quadrature, settling)?;
    Ok(Approach {
        gap: forced.0,
        drag: force / (6.0 * std::f64::consts::PI * (forced.1 - unforced.1)),
        unforced: unforced.1,
    })
}

/// The gap (a) and half the relative approach velocity (κ/(η a²)) of two settled
/// spheres pushed together by `force` each.
fn approach_velocity(
    level: u32,
    gap: f64,
    force: f64,
    quadrature: QuadratureOptions,
    settling: Settling,
) -> Result<(f64, f64), MobilityError> {
    let push = Vec3::new(force, 0.0, 0.0);
    let still = ImposedFlow::Shear { capillary: 0.0 };
    let params = settling_params(still, vec![push, -push], quadrature, settling.dt);
    let half = Vec3::new(1.0 + 0.5 * gap, 0.0, 0.0);
    let state = State::initial(vec![
        pinned_sphere(level, -half, settling.tension)?,
        pinned_sphere(level, half, settling.tension)?,
    ]);
    let mut sim = Simulation::new(state, params);
    for _ in 1..SETTLE_STEPS {
        sim.step()?;
    }
    let geoms: Vec<_> = sim.state.vesicles.iter().map(|v| v.geometry()).collect();
    let report = sim.step()?;
    let mean = |k: usize| {
        report.velocities[k]
            .iter()
            .zip(&geoms[k].vertex_areas)
            .map(|(u, a)| u * *a)
            .sum::<Vec3>()
            / geoms[k].area
    };
    let gap = (geoms[1].centroid - geoms[0].centroid).norm() - 2.0;
    Ok((gap, 0.5 * (mean(0).x - mean(1).x)))
}

/// Brenner's (1961) exact drag factor `F/(6πηaU)` of a rigid sphere moving towards a
/// plane free surface (no shear stress), its centre `h` (in units of its radius) from it:
/// by symmetry, either of two equal spheres pushed head-on with equal and opposite
/// forces, `2h` apart. With `cosh α = h/a`,
/// `λ = (4/3) sinh α Σₙ n(n+1)/((2n−1)(2n+3)) [(4 cosh²(n+½)α + (2n+1)² sinh²α) /
/// (2 sinh(2n+1)α − (2n+1) sinh 2α) − 1]`; `λ → 1 + (3/4) a/h` far away, and
/// `λ → a/(4δ)` at a small gap `δ = h − a` (the lubrication force `(3π/2)ηa²V/g` of the
/// relative velocity `V = 2U` across the gap `g = 2δ`).
pub fn free_surface_drag(h: f64) -> f64 {
    let alpha = h.acosh();
    let sum: f64 = (1..4000)
        .map(|n| free_surface_term(f64::from(n), alpha))
        .sum();
    4.0 / 3.0 * alpha.sinh() * sum
}

/// The free-surface series' term with numerator and denominator divided by `e^{kα}`,
/// `k = 2n + 1`.
fn free_surface_term(n: f64, alpha: f64) -> f64 {
    let k = 2.0 * n + 1.0;
    let e = |x: f64| (x * alpha).exp();
    // 4 cosh²(kα/2) e^{−kα}, (k sinh α)² e^{−kα}, 2 sinh(kα) e^{−kα}, (k sinh 2α) e^{−kα}
    let num = (1.0 + e(-k)).powi(2) + k * k * (e(1.0 - k / 2.0) - e(-1.0 - k / 2.0)).powi(2) / 4.0;
    let den = (1.0 - e(-2.0 * k)) - k * (e(2.0 - k) - e(-2.0 - k)) / 2.0;
    n * (n + 1.0) / ((2.0 * n - 1.0) * (2.0 * n + 3.0)) * (num / den - 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brenner's (1961) table: α = 0.5 to 3 (h/a = cosh α).
    #[test]
    fn brenners_series_gives_his_tabulated_drag_factors() {
        let table = [
            (0.5f64, 9.2518),
            (1.0, 3.0361),
            (1.5, 1.8375),
            (2.0, 1.4129),
            (2.5, 1.2220),
            (3.0, 1.1252),
        ];
        for (alpha, table) in table {
            let lambda = brenner_drag(alpha.cosh());
            assert!((lambda - table).abs() < 1e-4, "α = {alpha}: {lambda}");
        }
        // far away: 1 + (9/8) a/h + O((a/h)²)
        let h = 1e3;
        assert!(((brenner_drag(h) - 1.0) * h - 9.0 / 8.0).abs() < 2e-3);
    }

    /// The free-surface series between its two limits: `1 + (3/4) a/h` far away (the
    /// other sphere's Stokeslet), `a/(4δ)` at small gaps δ (lubrication), and above 1.
    #[test]
    fn the_free_surface_series_has_the_far_and_lubrication_limits() {
        let h = 1e3;
        let far = (free_surface_drag(h) - 1.0) * h;
        let lubrication: Vec<f64> = [1e-2, 1e-3, 1e-4]
            .iter()
            .map(|&d| free_surface_drag(1.0 + d) * 4.0 * d)
            .collect();
        println!("far: (λ − 1) h/a = {far:.5} (3/4); near: 4δλ/a = {lubrication:.4?} at δ = 1e-2, 1e-3, 1e-4 (→ 1)");
        assert!((far - 0.75).abs() < 2e-3, "{far}");
        // the next term of the lubrication expansion is logarithmic: (a/δ)·O(1/ln(a/δ))⁻¹
        assert!(lubrication
            .windows(2)
            .all(|w| (w[1] - 1.0).abs() < (w[0] - 1.0).abs()));
        assert!((lubrication[2] - 1.0).abs() < 0.05, "{lubrication:?}");
        for h in [1.01, 1.1, 1.5, 2.0, 4.0] {
            assert!(free_surface_drag(h) > 1.0 && free_surface_drag(h) < brenner_drag(h));
        }
    }
}

/// Two rigid spheres pushed head-on through the single layer: what
/// [`rigid_pair_drag`] measured.
#[derive(Debug, Clone, Copy)]
pub struct RigidDrag {
    /// Mean edge length of the meshes (a).
    pub mean_edge: f64,
    /// Either sphere's drag factor `F/(6πηaU)`; Brenner's exact value is
    /// [`free_surface_drag`]`(1 + g/2)`.
    pub drag: f64,
    /// GMRES iterations (single-layer applications) of the resistance solve.
    pub iterations: usize,
}

/// Two level-`level` unit icospheres a `gap` (a) apart along x, moving rigidly towards
/// each other at unit speed: the nodal forces `F` (κ/a) solve the first-kind problem
/// `S_h F = U` with the quadrature `quadrature` (restarted GMRES to a relative residual
/// of 1e-7; `S_h` is singular only along each sphere's normal force, which carries no
/// net force), and the drag factor is the left sphere's `Σ F_x / 6π` (η = a = U = 1).
/// A rigid surface has no tangential slip, so this isolates the single layer's error
/// across the gap from the membrane mechanics of [`settled_pair_approach`].
pub fn rigid_pair_drag(
    level: u32,
    gap: f64,
    quadrature: &QuadratureOptions,
) -> Result<RigidDrag, MobilityError> {
    let mesh = icosphere(level)?;
    let left_geometry = Geometry::new(&mesh.topology, &mesh.positions);
    let shift = Vec3::new(2.0 + gap, 0.0, 0.0);
    let right: Vec<Vec3> = mesh.positions.iter().map(|p| p + shift).collect();
    let right_geometry = Geometry::new(&mesh.topology, &right);
    let surfaces = [
        SurfaceRef {
            topology: &mesh.topology,
            positions: &mesh.positions,
            geometry: &left_geometry,
        },
        SurfaceRef {
            topology: &mesh.topology,
            positions: &right,
            geometry: &right_geometry,
        },
    ];
    let op = SingleLayer::new(&surfaces, quadrature);
    let n = mesh.n_vertices();
    let mut velocity = vec![0.0; 6 * n];
    for i in 0..n {
        velocity[3 * i] = 1.0;
        velocity[3 * (n + i)] = -1.0;
    }
    let apply = |x: &[f64], out: &mut [f64]| {
        let forces: Vec<Vec3> = x.chunks(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
        let mut u = vec![Vec3::zeros(); forces.len()];
        op.apply(&forces, &mut u);
        for (o, v) in out.chunks_mut(3).zip(&u) {
            o.copy_from_slice(v.as_slice());
        }
    };
    let options = KrylovOptions {
        tolerance: 1e-7,
        max_iterations: 3000,
        restart: 200,
    };
    let identity = |v: &[f64], out: &mut [f64]| out.copy_from_slice(v);
    let (forces, stats) = gmres(apply, identity, &velocity, &options).map_err(|s| {
        MobilityError::ResistanceNotConverged {
            iterations: s.iterations,
            residual: s.residual,
        }
    })?;
    let force_x: f64 = (0..n).map(|i| forces[3 * i]).sum();
    Ok(RigidDrag {
        mean_edge: left_geometry.mean_edge,
        drag: force_x / (6.0 * std::f64::consts::PI),
        iterations: stats.iterations,
    })
}
