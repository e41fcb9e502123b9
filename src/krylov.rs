//! Matrix-free restarted GMRES (right-preconditioned, zero initial guess).
//!
//! Solves `A x = b` for an operator given as a closure `apply(x, out) = A x` and a right
//! preconditioner `precondition(v, out) ≈ A⁻¹ v`: the Krylov space is built for
//! `A P⁻¹`, and `x = P⁻¹ y`, so the residual it tracks (the Givens estimate, recomputed
//! exactly at each restart) is that of `A x = b` itself.

/// What a solve did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct KrylovStats {
    /// Operator applications.
    pub iterations: usize,
    /// Final relative residual `‖b − A x‖ / ‖b‖`.
    pub residual: f64,
}

/// Settings of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KrylovOptions {
    /// Stop when `‖b − A x‖ ≤ tolerance · ‖b‖`.
    pub tolerance: f64,
    /// Operator applications allowed in total.
    pub max_iterations: usize,
    /// Krylov basis size before a restart.
    pub restart: usize,
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The Hessenberg matrix of one GMRES restart cycle, kept in QR form by Givens rotations:
/// the part of GMRES shared by [`gmres`] and the tension solve.
pub(crate) struct Hessenberg {
    h: Vec<Vec<f64>>,
    cs: Vec<f64>,
    sn: Vec<f64>,
    g: Vec<f64>,
}

impl Hessenberg {
    /// An empty cycle of at most `m` columns for a residual of norm `beta`.
    pub(crate) fn new(m: usize, beta: f64) -> Self {
        let mut g = vec![0.0; m + 1];
        g[0] = beta;
        Self {
            h: vec![vec![0.0; m]; m + 1],
            cs: vec![0.0; m],
            sn: vec![0.0; m],
            g,
        }
    }

    /// Column `k`: orthogonalises `w = A z_k` against the basis (modified Gram–Schmidt,
    /// in place), rotates the column into triangular form and returns `‖w‖` before
    /// normalisation and the new residual estimate `|g_{k+1}|`.
    pub(crate) fn add_column(&mut self, k: usize, w: &mut [f64], basis: &[Vec<f64>]) -> (f64, f64) {
        let h = &mut self.h;
        for (j, v) in basis.iter().enumerate() {
            let hjk = dot(w, v);
            h[j][k] = hjk;
            w.iter_mut().zip(v).for_each(|(a, b)| *a -= hjk * b);
        }
        let wn = dot(w, w).sqrt();
        h[k + 1][k] = wn;
        for j in 0..k {
            let t = self.cs[j] * h[j][k] + self.sn[j] * h[j + 1][k];
            h[j + 1][k] = -self.sn[j] * h[j][k] + self.cs[j] * h[j + 1][k];
            h[j][k] = t;
        }
        let r = (h[k][k] * h[k][k] + h[k + 1][k] * h[k + 1][k]).sqrt();
        self.cs[k] = h[k][k] / r;
        self.sn[k] = h[k + 1][k] / r;
        h[k][k] = r;
        h[k + 1][k] = 0.0;
        self.g[k + 1] = -self.sn[k] * self.g[k];
        self.g[k] *= self.cs[k];
        (wn, self.g[k + 1].abs())
    }

    /// The coefficients `y` of the first `used` preconditioned directions (back
    /// substitution).
    pub(crate) fn coefficients(&self, used: usize) -> Vec<f64> {
        let mut y = vec![0.0; used];
        for i in (0..used).rev() {
            let s: f64 = ((i + 1)..used).map(|j| self.h[i][j] * y[j]).sum();
            y[i] = (self.g[i] - s) / self.h[i][i];
        }
        y
    }
}

/// Solves `A x = b`. Returns `x` and the statistics, or `Err` with the statistics when
/// the tolerance was not reached within `max_iterations`.
pub fn gmres(
    mut apply: impl FnMut(&[f64], &mut [f64]),
    mut precondition: impl FnMut(&[f64], &mut [f64]),
    b: &[f64],
    options: &KrylovOptions,
) -> Result<(Vec<f64>, KrylovStats), KrylovStats> {
    let n = b.len();
    let mut x = vec![0.0; n];
    let b_norm = dot(b, b).sqrt();
    if b_norm < 1e-300 {
        return Ok((x, KrylovStats::default()));
    }
    let m = options.restart.max(1);
    let mut residual = b.to_vec();
    let mut iterations = 0;
    let mut rel = 1.0;
    let mut scratch = vec![0.0; n];
    while iterations < options.max_iterations {
        let beta = dot(&residual, &residual).sqrt();
        rel = beta / b_norm;
        if rel <= options.tolerance {
            break;
        }
        let mut basis: Vec<Vec<f64>> = vec![residual.iter().map(|v| v / beta).collect()];
        let mut preconditioned: Vec<Vec<f64>> = Vec::new();
        let mut cycle = Hessenberg::new(m, beta);
        let mut used = 0;
        for k in 0..m {
            if iterations >= options.max_iterations {
                break;
            }
            let mut z = vec![0.0; n];
            precondition(&basis[k], &mut z);
            let mut w = vec![0.0; n];
            apply(&z, &mut w);
            iterations += 1;
            let (wn, estimate) = cycle.add_column(k, &mut w, &basis);
            preconditioned.push(z);
            used = k + 1;
            rel = estimate / b_norm;
            if rel <= options.tolerance || wn < 1e-300 {
                break;
            }
            basis.push(w.iter().map(|v| v / wn).collect());
        }
        let y = cycle.coefficients(used);
        for (yj, z) in y.iter().zip(&preconditioned) {
            x.iter_mut().zip(z).for_each(|(a, b)| *a += yj * b);
        }
        if rel <= options.tolerance || iterations >= options.max_iterations {
            // the Givens estimate of the residual (exact in exact arithmetic)
            break;
        }
        // restart from the true residual, at the cost of one application
        apply(&x, &mut scratch);
        iterations += 1;
        residual = b.iter().zip(&scratch).map(|(p, q)| p - q).collect();
        rel = dot(&residual, &residual).sqrt() / b_norm;
        if rel <= options.tolerance {
            break;
        }
    }
    let stats = KrylovStats {
        iterations,
        residual: rel,
    };
    if rel <= options.tolerance {
        Ok((x, stats))
    } else {
        Err(stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A non-symmetric tridiagonal system with a known solution, with and without a
    /// Jacobi preconditioner and with restarts.
    #[test]
    fn gmres_solves_a_nonsymmetric_system_to_its_tolerance() {
        let n = 60;
        let apply = |x: &[f64], out: &mut [f64]| {
            for i in 0..n {
                let left = if i > 0 { x[i - 1] } else { 0.0 };
                let right = if i + 1 < n { x[i + 1] } else { 0.0 };
                out[i] = (2.0 + i as f64 * 0.1) * x[i] - 1.3 * left - 0.4 * right;
            }
        };
        let exact: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; n];
        apply(&exact, &mut b);
        for (restart, jacobi) in [(80, false), (10, false), (10, true)] {
            let options = KrylovOptions {
                tolerance: 1e-10,
                max_iterations: 500,
                restart,
            };
            let precondition = |v: &[f64], out: &mut [f64]| {
                for i in 0..n {
                    out[i] = if jacobi {
                        v[i] / (2.0 + i as f64 * 0.1)
                    } else {
                        v[i]
                    };
                }
            };
            let (x, stats) = gmres(apply, precondition, &b, &options).expect("converges");
            let err = x
                .iter()
                .zip(&exact)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            println!(
                "gmres restart {restart} jacobi {jacobi}: {} iterations, residual {:.2e}, max error {err:.2e}",
                stats.iterations, stats.residual
            );
            assert!(stats.residual <= 1e-10);
            assert!(err < 1e-8, "error {err}");
        }
    }
}
