//! Quadrature rules: Gauss–Legendre on [0, 1], the Duffy map for a 1/r singularity at a
//! triangle corner, and uniformly subdivided triangle rules for near-singular sources.

use crate::mesh::Vec3;

/// Gauss–Legendre nodes and weights on [0, 1] (`n` points, exact to degree 2n − 1),
/// computed by Newton iteration on the Legendre polynomial.
pub fn gauss_legendre_unit(n: usize) -> Vec<(f64, f64)> {
    let mut rule = Vec::with_capacity(n);
    for k in 0..n {
        let mut x = (std::f64::consts::PI * (k as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for m in 2..=n {
                let p2 = ((2 * m - 1) as f64 * x * p1 - (m - 1) as f64 * p0) / m as f64;
                p0 = p1;
                p1 = p2;
            }
            let p = if n == 0 { 1.0 } else { p1 };
            dp = n as f64 * (x * p - p0) / (x * x - 1.0);
            let dx = p / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        rule.push((0.5 * (1.0 - x), 0.5 * w));
    }
    rule.sort_by(|a, b| a.0.total_cmp(&b.0));
    rule
}

/// A quadrature point on a triangle: barycentric weights of its three corners and the
/// weight as a fraction of the triangle's area (weights sum to 1).
#[derive(Debug, Clone, Copy)]
pub struct TrianglePoint {
    pub bary: [f64; 3],
    pub weight: f64,
}

/// Duffy rule for integrands with a 1/r singularity at corner 0: the square
/// (u, v) ∈ [0,1]² maps to `x = x0 + u (x1 − x0) + u v (x2 − x1)` with Jacobian `2A u`,
/// which cancels the singularity. `n × n` Gauss points.
pub fn duffy_rule(n: usize) -> Vec<TrianglePoint> {
    let gl = gauss_legendre_unit(n);
    let mut pts = Vec::with_capacity(n * n);
    for &(u, wu) in &gl {
        for &(v, wv) in &gl {
            pts.push(TrianglePoint {
                bary: [1.0 - u, u * (1.0 - v), u * v],
                weight: 2.0 * u * wu * wv,
            });
        }
    }
    pts
}

/// Maps a barycentric point onto the triangle with corners `x`.
pub fn map_point(p: &TrianglePoint, x: &[Vec3; 3]) -> Vec3 {
    x[0] * p.bary[0] + x[1] * p.bary[1] + x[2] * p.bary[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        let rule = gauss_legendre_unit(5);
        for k in 0..10 {
            let q: f64 = rule.iter().map(|(x, w)| w * x.powi(k)).sum();
            assert!(
                (q - 1.0 / (k as f64 + 1.0)).abs() < 1e-14,
                "degree {k}: {q}"
            );
        }
    }

    #[test]
    fn triangle_rules_integrate_quadratics() {
        // ∫ over the unit right triangle of s·t = 1/24 (area 1/2, so mean 1/12)
        for rule in [duffy_rule(4), duffy_rule(6)] {
            let sum_w: f64 = rule.iter().map(|p| p.weight).sum();
            let mean_st: f64 = rule.iter().map(|p| p.weight * p.bary[1] * p.bary[2]).sum();
            assert!((sum_w - 1.0).abs() < 1e-14);
            assert!((mean_st - 1.0 / 12.0).abs() < 1e-14, "{mean_st}");
        }
    }
}
