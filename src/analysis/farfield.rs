//! The asymptotic far-field trajectory (physics.md §7, the paper's section V.A.2):
//!
//! ```text
//! y(x) = y_i + (1/γ̇) [ (x³/(x²+b²)^{3/2} + 1) T_xx/b²  −  2 y_i T_xy/(x²+b²)^{3/2}
//!                      + ((2x²+3b²) x/(x²+b²)^{3/2} + 2) y_i² T_yy/b⁴ ],   b² = y_i² + z_i²
//! ```
//!
//! is linear in `T_xx, T_xy, T_yy`: a least-squares fit over recorded `(x, y)` samples of
//! R12 recovers them. Lengths in a, γ̇ = Ca in solver units, T in κ/(η a²)·a³·γ̇-units such
//! that `T/γ̇` is a length³ (the paper's normalisation).

use nalgebra::{DMatrix, DVector};

/// The three basis functions multiplying `T_xx, T_xy, T_yy / γ̇` at `x`, for the
/// upstream offsets `y_i, z_i` (a).
pub fn basis(x: f64, y_i: f64, z_i: f64) -> [f64; 3] {
    let b2 = y_i * y_i + z_i * z_i;
    let r3 = (x * x + b2).powf(1.5);
    [
        (x * x * x / r3 + 1.0) / b2,
        -2.0 * y_i / r3,
        ((2.0 * x * x + 3.0 * b2) * x / r3 + 2.0) * y_i * y_i / (b2 * b2),
    ]
}

/// `y(x)` of the far-field law for constants `t = [T_xx, T_xy, T_yy]` and shear rate
/// `shear` (γ̇).
pub fn trajectory_y(x: f64, y_i: f64, z_i: f64, t: [f64; 3], shear: f64) -> f64 {
    let p = basis(x, y_i, z_i);
    y_i + (p[0] * t[0] + p[1] * t[1] + p[2] * t[2]) / shear
}

/// Net displacements `(Δy, Δz)` the law predicts between x = −∞ and +∞:
/// `Δy = (2 T_xx/b² + 4 y_i² T_yy/b⁴)/γ̇`, `Δz = Δy z_i/y_i`.
pub fn predicted_displacement(y_i: f64, z_i: f64, t: [f64; 3], shear: f64) -> (f64, f64) {
    let b2 = y_i * y_i + z_i * z_i;
    let dy = (2.0 * t[0] / b2 + 4.0 * y_i * y_i * t[2] / (b2 * b2)) / shear;
    (dy, dy * z_i / y_i)
}

/// Force dipole of one membrane: the symmetric traceless first moment of the force it
/// exerts on the fluid,
///
/// ```text
/// D_jk = Σ_i ½ (F_ij r_ik + F_ik r_ij) − (δ_jk/3) Σ_i F_i · r_i,   r_i = x_i − c
/// ```
///
/// with nodal forces `F_i` (κ/a, already integrated over the dual cells) at `points` and
/// `c` their mean (for a force-free membrane the origin does not matter). Its far field
/// is `u'(r) = (3/8πη) (r·D·r) r / r⁵` (the trace drops out of the Oseen tensor, and the
/// antisymmetric part, a rotlet, vanishes for a torque-free membrane). Units κ.
pub fn force_dipole(points: &[[f64; 3]], forces: &[[f64; 3]]) -> [[f64; 3]; 3] {
    let n = points.len().max(1) as f64;
    let mut c = [0.0; 3];
    for p in points {
        (0..3).for_each(|k| c[k] += p[k] / n);
    }
    let mut m = [[0.0; 3]; 3];
    for (p, f) in points.iter().zip(forces) {
        for j in 0..3 {
            for k in 0..3 {
                m[j][k] += f[j] * (p[k] - c[k]);
            }
        }
    }
    let trace = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
    let mut d = [[0.0; 3]; 3];
    for j in 0..3 {
        for k in 0..3 {
            d[j][k] = 0.5 * (m[j][k] + m[k][j]) - if j == k { trace } else { 0.0 };
        }
    }
    d
}

/// The far-field constants of one vesicle's force dipole `d` ([`force_dipole`]) in a fluid
/// of viscosity 1: `[T_xx, T_xy, T_yy, T_zz] = [D_xx, D_xy, D_yy, D_zz] / 4π`.
///
/// Derivation: each vesicle moves with the other's far field, so
/// `dR12/dt = γ̇ y e_x + 2 u'(R12)`; with `dx/dt ≈ γ̇ y_i` and `R12 ≈ (x, y_i, z_i)`,
/// `dy/dx = (3/4πγ̇) (D_xx x² + 2 D_xy x y_i + D_yy y_i² + D_zz z_i²)/(x² + b²)^{5/2}`
/// (no xz, yz parts by the flow's symmetry), whose integral from x = −∞ is the law of
/// [`trajectory_y`] with `T = D/4π`, plus a `z_i² T_zz` term beside `y_i² T_yy` that the
/// paper's form leaves out (it vanishes at z_i = 0).
pub fn constants_from_dipole(d: &[[f64; 3]; 3]) -> [f64; 4] {
    let k = 1.0 / (4.0 * std::f64::consts::PI);
    [k * d[0][0], k * d[0][1], k * d[1][1], k * d[2][2]]
}

/// One recorded trajectory: R12 samples `(x, y)` (a) and its upstream offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// `y_i, z_i` of the law (a): R12 at the first sample.
    pub y_i: f64,
    pub z_i: f64,
}

/// A least-squares fit of the far-field constants.
#[derive(Debug, Clone, PartialEq)]
pub struct FarFieldFit {
    /// `[T_xx, T_xy, T_yy]`.
    pub t: [f64; 3],
    /// Their standard errors (from the residual variance and `(AᵀA)⁻¹`).
    pub standard_errors: [f64; 3],
    /// Per trajectory, the fitted constant offset of y (a): the law holds from x = −∞,
    /// a recorded run starts at a finite x, so each trajectory gets one free offset.
    pub offsets: Vec<f64>,
    /// Root-mean-square residual (a) and the number of samples.
    pub rms_residual: f64,
    pub samples: usize,
}

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    #[error("a far-field fit needs y_i ≠ 0 (the law's y_i = {y_i} a)")]
    ZeroOffset { y_i: f64 },
    #[error("too few samples for the fit: {samples} for {unknowns} unknowns")]
    TooFewSamples { samples: usize, unknowns: usize },
    #[error("the least-squares system is singular (samples cover too little of x)")]
    Singular,
}

/// Fits `T_xx, T_xy, T_yy` jointly to `trajectories` (the same vesicles and shear rate
/// `shear`), with one free y offset per trajectory.
pub fn fit(trajectories: &[Trajectory], shear: f64) -> Result<FarFieldFit, FitError> {
    let samples: usize = trajectories.iter().map(|t| t.x.len()).sum();
    let unknowns = 3 + trajectories.len();
    if samples < unknowns + 1 {
        return Err(FitError::TooFewSamples { samples, unknowns });
    }
    let mut a = DMatrix::<f64>::zeros(samples, unknowns);
    let mut rhs = DVector::<f64>::zeros(samples);
    let mut row = 0;
    for (j, tr) in trajectories.iter().enumerate() {
        if tr.y_i == 0.0 {
            return Err(FitError::ZeroOffset { y_i: tr.y_i });
        }
        for (&x, &y) in tr.x.iter().zip(&tr.y) {
            let p = basis(x, tr.y_i, tr.z_i);
            for k in 0..3 {
                a[(row, k)] = p[k] / shear;
            }
            a[(row, 3 + j)] = 1.0;
            rhs[row] = y - tr.y_i;
            row += 1;
        }
    }
    // Scale columns to unit norm so the conditioning reflects the data, not the units.
    let scales: Vec<f64> = (0..unknowns)
        .map(|k| a.column(k).norm().max(f64::MIN_POSITIVE))
        .collect();
    for (k, s) in scales.iter().enumerate() {
        a.column_mut(k).scale_mut(1.0 / s);
    }
    let svd = a.clone().svd(true, true);
    let max_sv = svd.singular_values.max();
    if svd.singular_values.min() <= 1e-12 * max_sv {
        return Err(FitError::Singular);
    }
    let solution = svd
        .solve(&rhs, 1e-14 * max_sv)
        .map_err(|_| FitError::Singular)?;
    let residual = &rhs - &a * &solution;
    let rss = residual.norm_squared();
    let dof = (samples - unknowns).max(1) as f64;
    let sigma2 = rss / dof;
    let ata_inv = (a.transpose() * &a)
        .try_inverse()
        .ok_or(FitError::Singular)?;
    let value = |k: usize| solution[k] / scales[k];
    let error = |k: usize| (sigma2 * ata_inv[(k, k)]).max(0.0).sqrt() / scales[k];
    Ok(FarFieldFit {
        t: [value(0), value(1), value(2)],
        standard_errors: [error(0), error(1), error(2)],
        offsets: (0..trajectories.len()).map(|j| value(3 + j)).collect(),
        rms_residual: (rss / samples as f64).sqrt(),
        samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rigid sphere of radius 1 in the pure strain `E` (here the symmetric part of
    /// simple shear) exerts `f = −5 E·n` on the fluid, so `D = −(20/3)π E` and
    /// `T_xy = −(5/6) γ̇`: the discrete dipole of a level-3 mesh matches to its quadrature
    /// error, whatever the mesh's offset.
    #[test]
    fn dipole_of_a_rigid_sphere_in_strain() {
        let mesh = crate::mesh::icosphere(3).unwrap();
        let g = crate::mesh::geometry::Geometry::new(&mesh.topology, &mesh.positions);
        let shear = 2.0;
        let (points, forces): (Vec<[f64; 3]>, Vec<[f64; 3]>) = mesh
            .positions
            .iter()
            .zip(&g.vertex_normals)
            .zip(&g.vertex_areas)
            .map(|((x, n), a)| {
                // E·n with E_xy = E_yx = γ̇/2
                let en = [0.5 * shear * n.y, 0.5 * shear * n.x, 0.0];
                (
                    [x.x + 3.0, x.y - 1.0, x.z + 0.5],
                    [-5.0 * en[0] * a, -5.0 * en[1] * a, -5.0 * en[2] * a],
                )
            })
            .unzip();
        let d = force_dipole(&points, &forces);
        let t = constants_from_dipole(&d);
        let exact = -5.0 / 6.0 * shear;
        let err = (t[1] / exact - 1.0).abs();
        println!("rigid sphere, level 3: T_xy = {:.6} (exact {exact:.6}), rel. error {err:.2e}; T_xx {:.1e}, T_yy {:.1e}", t[1], t[0], t[2]);
        assert!(err < 2e-2, "T_xy relative error {err}");
        assert!(t[0].abs() < 1e-3 && t[2].abs() < 1e-3 && t[3].abs() < 1e-3);
    }

    /// Integrating `dR/dt = γ̇ y e_x + 2 u'(R)` with `u'` the far field of a dipole gives
    /// the trajectory of [`trajectory_y`] with `T = D/4π`, to the asymptotic order: the
    /// relative mismatch of y − y_i falls as the offset b grows.
    #[test]
    fn dipole_far_field_integrates_to_the_trajectory_law() {
        let d = [[-3.0, -20.0, 0.0], [-20.0, 5.0, 0.0], [0.0, 0.0, -2.0]];
        let t4 = constants_from_dipole(&d);
        let t = [t4[0], t4[1], t4[2]];
        let shear = 50.0;
        let rate = |r: [f64; 3]| -> [f64; 3] {
            let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            let mut rdr = 0.0;
            for j in 0..3 {
                for k in 0..3 {
                    rdr += r[j] * d[j][k] * r[k];
                }
            }
            let c = 2.0 * 3.0 / (8.0 * std::f64::consts::PI) * rdr / r2.powf(2.5);
            [shear * r[1] + c * r[0], c * r[1], c * r[2]]
        };
        let mut errors = Vec::new();
        for y_i in [4.0, 8.0, 16.0] {
            // start far upstream on the law's own trajectory
            let x0 = -400.0 * y_i;
            let mut r = [x0, trajectory_y(x0, y_i, 0.0, t, shear), 0.0];
            let dt = 0.5 / (shear * y_i);
            while r[0] < 3.0 * y_i {
                let add = |a: [f64; 3], b: [f64; 3], h: f64| {
                    [a[0] + h * b[0], a[1] + h * b[1], a[2] + h * b[2]]
                };
                let k1 = rate(r);
                let k2 = rate(add(r, k1, 0.5 * dt));
                let k3 = rate(add(r, k2, 0.5 * dt));
                let k4 = rate(add(r, k3, dt));
                for k in 0..3 {
                    r[k] += dt / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]);
                }
            }
            let law = trajectory_y(r[0], y_i, 0.0, t, shear) - y_i;
            let err = ((r[1] - y_i) / law - 1.0).abs();
            println!(
                "b = {y_i}: y − y_i integrated {:.6e}, law {law:.6e}, rel. diff {err:.2e}",
                r[1] - y_i
            );
            errors.push(err);
        }
        assert!(
            errors[2] < 2e-2,
            "relative mismatch at b = 16: {}",
            errors[2]
        );
        assert!(
            errors[2] < errors[0],
            "mismatch does not fall with b: {errors:?}"
        );
    }

    fn synthetic(y_i: f64, z_i: f64, t: [f64; 3], shear: f64, offset: f64) -> Trajectory {
        let x: Vec<f64> = (0..400).map(|k| -20.0 + 0.1 * k as f64).collect();
        let y = x
            .iter()
            .map(|&x| trajectory_y(x, y_i, z_i, t, shear) + offset)
            .collect();
        Trajectory { x, y, y_i, z_i }
    }

    #[test]
    fn a_synthetic_far_field_trajectory_is_fitted_back_to_round_off() {
        let t = [0.8, -0.35, 0.12];
        let shear = 50.0;
        let one = synthetic(3.0, 0.5, t, shear, 0.0);
        let f = fit(&[one], shear).expect("fit");
        let err = (0..3).map(|k| (f.t[k] - t[k]).abs()).fold(0.0, f64::max);
        println!(
            "single-trajectory fit: T = {:?}, largest error {err:.2e}, rms residual {:.2e}",
            f.t, f.rms_residual
        );
        assert!(err < 1e-9, "{err}");
        assert!(f.rms_residual < 1e-12);

        // joint fit, each trajectory with its own offset
        let trs = [
            synthetic(2.0, 0.0, t, shear, 1e-3),
            synthetic(3.0, 1.0, t, shear, -2e-3),
            synthetic(4.0, 2.0, t, shear, 0.0),
        ];
        let f = fit(&trs, shear).expect("fit");
        let err = (0..3).map(|k| (f.t[k] - t[k]).abs()).fold(0.0, f64::max);
        println!(
            "joint fit: T = {:?}, offsets {:?}, largest error {err:.2e}",
            f.t, f.offsets
        );
        assert!(err < 1e-9, "{err}");
        assert!((f.offsets[0] - 1e-3).abs() < 1e-10 && (f.offsets[1] + 2e-3).abs() < 1e-10);
    }

    #[test]
    fn predicted_displacement_is_the_law_between_minus_and_plus_infinity() {
        let t = [0.8, -0.35, 0.12];
        let (y_i, z_i, shear) = (1.5, 0.7, 10.0);
        let (dy, dz) = predicted_displacement(y_i, z_i, t, shear);
        let far = 1e7;
        let numeric =
            trajectory_y(far, y_i, z_i, t, shear) - trajectory_y(-far, y_i, z_i, t, shear);
        assert!(
            (dy - numeric).abs() < 1e-9 * dy.abs().max(1.0),
            "{dy} vs {numeric}"
        );
        assert!((dz - dy * z_i / y_i).abs() < 1e-15);
    }

    #[test]
    fn degenerate_input_is_an_error_not_a_number() {
        let t = synthetic(3.0, 0.0, [1.0, 0.0, 0.0], 1.0, 0.0);
        let short = Trajectory {
            x: t.x[..3].to_vec(),
            y: t.y[..3].to_vec(),
            ..t.clone()
        };
        assert!(matches!(
            fit(&[short], 1.0),
            Err(FitError::TooFewSamples { .. })
        ));
        let zero = Trajectory { y_i: 0.0, ..t };
        assert!(matches!(
            fit(&[zero], 1.0),
            Err(FitError::ZeroOffset { .. })
        ));
    }
}
