//! Membrane tension: the Lagrange multiplier field of local area conservation.
//!
//! One constraint per vertex: the dual-cell area rate under the full velocity,
//! `(D u)_i = dA_i/dt`, must equal a target (zero, or the small area-drift relaxation
//! rate). The tension ζ (κ/a²) acts through the consistent force `F = −Dᵀ ζ`, the
//! gradient of `−Σ ζ_i A_i`. With `u = u₀ − S_h Dᵀ δ` the increment δ over the previous
//! tension solves
//!
//! ```text
//! M δ = D u₀ − target,      M = D S_h Dᵀ   (symmetric up to quadrature corrections)
//! ```
//!
//! by right-preconditioned restarted GMRES, one single-layer application per iteration,
//! with the [`Preconditioner`] of [`super::preconditioner`].

pub use super::preconditioner::Preconditioner;
use crate::krylov::{dot, Hessenberg};
use crate::mesh::Vec3;
use crate::stokes::{SingleLayer, SurfaceRef};

/// Settings of the tension solve.
#[derive(Debug, Clone, PartialEq)]
pub struct TensionOptions {
    /// Stop when `‖M δ − b‖ ≤ tolerance · max(‖b‖, scale)`, `scale` being the size of
    /// the area rates the imposed flow alone would cause (see [`solve_increment`]).
    pub tolerance: f64,
    /// Total GMRES iterations allowed.
    pub max_iterations: usize,
    /// Krylov basis size before a restart.
    pub restart: usize,
    /// Fix each membrane's mean tension (drop its total-area constraint): needed for a
    /// sphere, whose isotropic tension is undetermined.
    pub pin_mean: bool,
}

impl Default for TensionOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-8,
            max_iterations: 100,
            restart: 30,
            pin_mean: false,
        }
    }
}

/// What one tension solve did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TensionStats {
    /// GMRES iterations (= single-layer applications).
    pub iterations: usize,
    /// Final relative residual `‖M δ − b‖ / ‖b‖`.
    pub residual: f64,
}

/// The tension solve failed.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum TensionError {
    #[error("tension solve did not converge: relative residual {residual:.3e} after {iterations} iterations (tolerance {tolerance:.1e}); reduce the time step or raise solver.tension_max_iterations")]
    NotConverged {
        iterations: usize,
        residual: f64,
        tolerance: f64,
    },
    #[error("tension preconditioner is singular for membrane {membrane}")]
    SingularPreconditioner { membrane: usize },
}

/// The membranes of a scene as the tension problem sees them.
pub struct TensionProblem<'a> {
    pub operator: &'a SingleLayer<'a>,
    pub surfaces: &'a [SurfaceRef<'a>],
}

impl TensionProblem<'_> {
    pub fn n(&self) -> usize {
        self.operator.len()
    }

    /// `−Dᵀ ζ` for global ζ: the tension force at every vertex (κ/a).
    pub fn tension_force(&self, zeta: &[f64], out: &mut [Vec3]) {
        for (s, surf) in self.surfaces.iter().enumerate() {
            let r = self.operator.range(s);
            surf.geometry.area_rates_transpose(
                surf.topology,
                &zeta[r.clone()],
                &mut out[r.clone()],
            );
            out[r].iter_mut().for_each(|f| *f = -*f);
        }
    }

    /// `D u` for global velocities: every dual-cell area rate.
    pub fn area_rates(&self, u: &[Vec3], out: &mut [f64]) {
        for (s, surf) in self.surfaces.iter().enumerate() {
            let r = self.operator.range(s);
            surf.geometry
                .area_rates(surf.topology, &u[r.clone()], &mut out[r]);
        }
    }

    /// `M ζ = D S_h Dᵀ ζ`, and the velocity `S_h Dᵀ ζ` it comes from (one single-layer
    /// application).
    pub fn apply(&self, zeta: &[f64], velocity: &mut [Vec3], out: &mut [f64]) {
        let mut f = vec![Vec3::zeros(); self.n()];
        self.tension_force(zeta, &mut f);
        f.iter_mut().for_each(|x| *x = -*x);
        self.operator.apply(&f, velocity);
        self.area_rates(velocity, out);
    }

    fn project(&self, pin_mean: bool, v: &mut [f64]) {
        if !pin_mean {
            return;
        }
        for s in 0..self.surfaces.len() {
            let r = self.operator.range(s);
            let mean = v[r.clone()].iter().sum::<f64>() / r.len() as f64;
            v[r].iter_mut().for_each(|x| *x -= mean);
        }
    }
}

/// Solves `M δ = D u₀ − target` for the tension increment δ; returns δ, the velocity
/// correction `S_h Dᵀ δ` (so that `u = u₀ − correction`) and the statistics.
///
/// The residual is relative to `max(‖D u₀ − target‖, scale)`; pass as `scale` the norm
/// of the area rates of the imposed flow, `‖D v∞‖` (0 without flow), so that a warm start
/// is not held to a tolerance relative to its own, already small, residual.
pub fn solve_increment(
    problem: &TensionProblem,
    precond: &Preconditioner,
    u0: &[Vec3],
    target: &[f64],
    scale: f64,
    options: &TensionOptions,
) -> Result<(Vec<f64>, Vec<Vec3>, TensionStats), TensionError> {
    let n = problem.n();
    let mut b = vec![0.0; n];
    problem.area_rates(u0, &mut b);
    b.iter_mut().zip(target).for_each(|(x, t)| *x -= t);
    problem.project(options.pin_mean, &mut b);
    // With a warm start b is only what changed since the last step; measure the
    // residual against the natural size of the problem instead when that is larger.
    let b_norm = dot(&b, &b).sqrt().max(scale);
    let mut delta = vec![0.0; n];
    let mut correction = vec![Vec3::zeros(); n];
    if b_norm < 1e-300 {
        return Ok((delta, correction, TensionStats::default()));
    }
    let mut residual = b.clone();
    let mut iterations = 0;
    let mut rel = 1.0;
    let m = options.restart.max(1);
    while iterations < options.max_iterations {
        let beta = dot(&residual, &residual).sqrt();
        rel = beta / b_norm;
        if rel <= options.tolerance {
            break;
        }
        let mut basis: Vec<Vec<f64>> = vec![residual.iter().map(|x| x / beta).collect()];
        let mut zs: Vec<Vec<f64>> = Vec::new();
        let mut vels: Vec<Vec<Vec3>> = Vec::new();
        let mut cycle = Hessenberg::new(m, beta);
        let mut k_used = 0;
        for k in 0..m {
            if iterations >= options.max_iterations {
                break;
            }
            let mut z = vec![0.0; n];
            precond.solve(&basis[k], &mut z);
            problem.project(options.pin_mean, &mut z);
            let mut vel = vec![Vec3::zeros(); n];
            let mut w = vec![0.0; n];
            problem.apply(&z, &mut vel, &mut w);
            problem.project(options.pin_mean, &mut w);
            iterations += 1;
            let (wn, estimate) = cycle.add_column(k, &mut w, &basis);
            zs.push(z);
            vels.push(vel);
            k_used = k + 1;
            rel = estimate / b_norm;
            if rel <= options.tolerance || wn < 1e-300 {
                break;
            }
            basis.push(w.iter().map(|x| x / wn).collect());
        }
        let y = cycle.coefficients(k_used);
        for (j, yj) in y.iter().enumerate() {
            delta.iter_mut().zip(&zs[j]).for_each(|(d, z)| *d += yj * z);
            correction
                .iter_mut()
                .zip(&vels[j])
                .for_each(|(c, v)| *c += v * *yj);
        }
        // true residual b − M δ via the stored products
        let mut md = vec![0.0; n];
        problem.area_rates(&correction, &mut md);
        problem.project(options.pin_mean, &mut md);
        residual = b.iter().zip(&md).map(|(x, y)| x - y).collect();
        rel = dot(&residual, &residual).sqrt() / b_norm;
        if rel <= options.tolerance {
            break;
        }
    }
    if rel > options.tolerance {
        return Err(TensionError::NotConverged {
            iterations,
            residual: rel,
            tolerance: options.tolerance,
        });
    }
    Ok((
        delta,
        correction,
        TensionStats {
            iterations,
            residual: rel,
        },
    ))
}
