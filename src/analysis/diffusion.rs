//! Shear-induced self-diffusion coefficients from a sweep of pair passages
//! (physics.md §4, the paper's Table 1):
//!
//! ```text
//! D_s,α = φ γ̇ a² f_α,   f_α = (3/2π) ∫∫_{[0,∞)²} Δ_l,α² y0 dy0 dz0,   Δ_l = Δ/2,
//! ```
//!
//! α = y, z; Δ = (Δy, Δz) the net displacement of R12 over one passage (a), Δ_l that of
//! one of the two identical vesicles in the lab frame; lengths in a, f dimensionless.
//! The integral is the trapezoid rule of the sweep lattice ([`crate::sweep`]): each point
//! carries a weight per region, `f_α(R) = (3/2π) Σ_points w_R (Δ_α/2)² y0`.
//!
//! **Tail beyond the lattice.** Far from the origin (b = √(y0² + z0²) ≫ 1) the far-field
//! trajectory of physics.md §7 gives `Δy = (2 T_xx/b² + 4 y0² T_yy/b⁴)/γ̇` and
//! `Δz = Δy z0/y0` (`analysis::farfield::predicted_displacement`), i.e.
//!
//! ```text
//! Δy = (c1 + c2 cos²θ)/r²,   Δz = Δy tan θ,   y0 = r cos θ, z0 = r sin θ,
//! ```
//!
//! (the paper's Δy = O((y0² − z0²)/b⁴) is the case c2 = −2 c1). `c1, c2` are fitted by
//! least squares to the recorded Δy of the points with b ≥ `min_distance`; then the part
//! of the integral outside the square [0, L]² (L the lattice's outer side) is, with
//! `r ≥ R(θ) = L / max(cos θ, sin θ)`,
//!
//! ```text
//! f_y,tail = (3/2π) (1/4) ∫₀^{π/2} (c1 + c2 cos²θ)² cos θ / R(θ) dθ,
//! f_z,tail = (3/2π) (1/4) ∫₀^{π/2} (c1 + c2 cos²θ)² sin²θ / cos θ / r_lo(θ) dθ,
//! r_lo = max(R(θ), y_min / cos θ),
//! ```
//!
//! both O(1/L). Without the cut-off y0 ≥ y_min the f_z tail diverges logarithmically
//! (Δz decays slowly for y0 ≪ 1: the paper's remark that f_z does not converge on
//! [0,8]²), so it is reported for y_min = the smallest lattice y0, and only as an
//! indication; the far-field law does not hold at small y0 anyway.

use crate::lattice::Region;
use std::collections::BTreeMap;

/// `3/(2π)`.
pub const PREFACTOR: f64 = 3.0 / (2.0 * std::f64::consts::PI);

/// One lattice point: its offsets (a), trapezoid weights per region (a²), and the net
/// displacement `(Δy, Δz)` of R12 (a) if its run is complete.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub y0: f64,
    pub z0: f64,
    pub weights: BTreeMap<Region, f64>,
    pub delta: Option<(f64, f64)>,
}

/// The integrand `(Δ/2)² y0` of `f` (without the 3/2π).
pub fn integrand(delta: f64, y0: f64) -> f64 {
    0.25 * delta * delta * y0
}

/// `f_y, f_z` of one region (or the total).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Coefficients {
    pub f_y: f64,
    pub f_z: f64,
    /// Points of the region with a displacement, and without one (left out of the sum:
    /// the figures are then lower bounds of the lattice's value).
    pub points: usize,
    pub missing: usize,
}

/// Per region, the trapezoid sums `f_α = (3/2π) Σ w (Δ_α/2)² y0`.
pub fn by_region(samples: &[Sample]) -> BTreeMap<Region, Coefficients> {
    let mut out: BTreeMap<Region, Coefficients> = BTreeMap::new();
    for s in samples {
        for (region, w) in &s.weights {
            let c = out.entry(*region).or_default();
            match s.delta {
                Some((dy, dz)) => {
                    c.f_y += PREFACTOR * w * integrand(dy, s.y0);
                    c.f_z += PREFACTOR * w * integrand(dz, s.y0);
                    c.points += 1;
                }
                None => c.missing += 1,
            }
        }
    }
    out
}

/// The sum over regions (a point on a boundary counts once in `points`/`missing`).
pub fn total(samples: &[Sample], regions: &BTreeMap<Region, Coefficients>) -> Coefficients {
    Coefficients {
        f_y: regions.values().map(|c| c.f_y).sum(),
        f_z: regions.values().map(|c| c.f_z).sum(),
        points: samples.iter().filter(|s| s.delta.is_some()).count(),
        missing: samples.iter().filter(|s| s.delta.is_none()).count(),
    }
}

/// The far-field decay `Δy = (c1 + c2 cos²θ)/r² = (c1 b² + c2 y0²)/b⁴` fitted to the
/// recorded points far out, and the tail it implies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tail {
    /// `c1 = 2 T_xx/γ̇`, `c2 = 4 T_yy/γ̇` (a²).
    pub c1: f64,
    pub c2: f64,
    /// Points used, and the rms residual of the fit (a).
    pub points: usize,
    pub rms_residual: f64,
    /// Outer side L of the lattice (a) and the y0 cut-off of the f_z tail (a).
    pub side: f64,
    pub y_min: f64,
    pub f_y: f64,
    pub f_z: f64,
}

/// Least-squares `(c1, c2)` of `Δy = (c1 b² + c2 y0²)/b⁴` over `(y0, z0, Δy)` (`None`
/// for fewer than two points or a singular system).
pub fn fit_decay(points: &[(f64, f64, f64)]) -> Option<(f64, f64, f64)> {
    if points.len() < 2 {
        return None;
    }
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let basis = |y: f64, z: f64| {
        let b2 = y * y + z * z;
        (1.0 / b2, y * y / (b2 * b2))
    };
    for &(y, z, d) in points {
        let (g1, g2) = basis(y, z);
        a11 += g1 * g1;
        a12 += g1 * g2;
        a22 += g2 * g2;
        b1 += g1 * d;
        b2 += g2 * d;
    }
    let det = a11 * a22 - a12 * a12;
    if det.abs() <= 1e-12 * a11 * a22 || !det.is_finite() {
        return None;
    }
    let c1 = (a22 * b1 - a12 * b2) / det;
    let c2 = (a11 * b2 - a12 * b1) / det;
    let rss: f64 = points
        .iter()
        .map(|&(y, z, d)| {
            let (g1, g2) = basis(y, z);
            (d - c1 * g1 - c2 * g2).powi(2)
        })
        .sum();
    Some((c1, c2, (rss / points.len() as f64).sqrt()))
}

/// The tail integrals (formulas in the module docs) outside [0, `side`]² for the decay
/// constants `c1, c2`, the f_z one cut at y0 ≥ `y_min`; midpoint rule in θ.
pub fn tail_integrals(c1: f64, c2: f64, side: f64, y_min: f64) -> (f64, f64) {
    let n = 200_000;
    let h = std::f64::consts::FRAC_PI_2 / n as f64;
    let (mut fy, mut fz) = (0.0, 0.0);
    for k in 0..n {
        let t = (k as f64 + 0.5) * h;
        let (s, c) = t.sin_cos();
        let amp = (c1 + c2 * c * c).powi(2);
        let r_lo = side / c.max(s);
        fy += amp * c / r_lo;
        let r_lo_z = r_lo.max(y_min / c);
        fz += amp * s * s / c / r_lo_z;
    }
    (PREFACTOR * 0.25 * fy * h, PREFACTOR * 0.25 * fz * h)
}

/// Fits the decay to the samples with `b ≥ min_distance` and integrates the tail outside
/// [0, `side`]², f_z cut at the smallest sampled y0.
pub fn tail(samples: &[Sample], side: f64, min_distance: f64) -> Option<Tail> {
    let far: Vec<(f64, f64, f64)> = samples
        .iter()
        .filter(|s| (s.y0 * s.y0 + s.z0 * s.z0).sqrt() >= min_distance)
        .filter_map(|s| s.delta.map(|(dy, _)| (s.y0, s.z0, dy)))
        .collect();
    let (c1, c2, rms) = fit_decay(&far)?;
    let y_min = samples.iter().map(|s| s.y0).fold(f64::INFINITY, f64::min);
    let (f_y, f_z) = tail_integrals(c1, c2, side, y_min);
    Some(Tail {
        c1,
        c2,
        points: far.len(),
        rms_residual: rms,
        side,
        y_min,
        f_y,
        f_z,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{LatticeSpec, Region};

    fn lattice(h: f64, refine: Vec<f64>) -> Vec<(f64, f64, BTreeMap<Region, f64>)> {
        let spec = LatticeSpec {
            regions: Region::ALL.to_vec(),
            spacing: Region::ALL.iter().map(|&r| (r, h)).collect(),
            refine_y: refine,
            extent: 40.0,
            extent_near: 80.0,
            near_y: 0.1,
            capillaries: vec![50.0],
            reduced_volumes: vec![0.95],
        };
        spec.validate().expect("valid spec");
        spec.nodes()
            .into_iter()
            .map(|n| (n.y0, n.z0, n.weights))
            .collect()
    }

    /// Δy = exp(−(y² + z²)), Δz = Δy/2: f_y = (3/2π)(1/4) ∫₀⁸ y e^{−2y²} dy ∫₀⁸ e^{−2z²} dz.
    fn gaussian_samples(h: f64, refine: Vec<f64>) -> Vec<Sample> {
        lattice(h, refine)
            .into_iter()
            .map(|(y0, z0, weights)| {
                let d = (-(y0 * y0 + z0 * z0)).exp();
                Sample {
                    y0,
                    z0,
                    weights,
                    delta: Some((d, 0.5 * d)),
                }
            })
            .collect()
    }

    fn gaussian_exact() -> f64 {
        // ∫₀⁸ y e^{−2y²} = (1 − e^{−128})/4; ∫₀⁸ e^{−2z²} = √(π/2)/2 · erf(8√2) (erf = 1 to
        // double precision there)
        let iy = (1.0 - (-128.0f64).exp()) / 4.0;
        let iz = 0.5 * (std::f64::consts::FRAC_PI_2).sqrt();
        PREFACTOR * 0.25 * iy * iz
    }

    #[test]
    fn trapezoid_sum_of_a_gaussian_field_converges_at_second_order() {
        let exact = gaussian_exact();
        let mut errors = Vec::new();
        for h in [0.5, 0.25, 0.125] {
            let s = gaussian_samples(h, vec![]);
            let regions = by_region(&s);
            let t = total(&s, &regions);
            let e = (t.f_y - exact).abs() / exact;
            println!(
                "h = {h}: f_y = {:.10} (exact {exact:.10}), relative error {e:.3e}; f_z/f_y = {:.6}",
                t.f_y,
                t.f_z / t.f_y
            );
            assert!((t.f_z / t.f_y - 0.25).abs() < 1e-12);
            assert_eq!(t.missing, 0);
            errors.push(e);
        }
        let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        println!("observed orders: {orders:?}");
        assert!(errors[2] < 1e-2, "{errors:?}");
        for o in orders {
            assert!((1.8..2.3).contains(&o), "order {o}");
        }
        // the paper's refinement at y0 = 0.1 keeps the rule consistent
        let s = gaussian_samples(0.25, vec![0.1]);
        let t = total(&s, &by_region(&s));
        assert!((t.f_y - exact).abs() / exact < errors[1], "{}", t.f_y);
    }

    #[test]
    fn regions_split_the_integral_of_a_separable_field() {
        // integrand (Δ/2)² y with Δ = 2: ∫∫ y over each region, exact for the trapezoid rule
        let samples: Vec<Sample> = lattice(0.5, vec![0.1])
            .into_iter()
            .map(|(y0, z0, weights)| Sample {
                y0,
                z0,
                weights,
                delta: Some((2.0, 0.0)),
            })
            .collect();
        let r = by_region(&samples);
        let want = [(Region::A, 4.0), (Region::B, 28.0), (Region::C, 224.0)];
        for (region, area_moment) in want {
            let got = r[&region].f_y / PREFACTOR;
            println!("region {region}: ∫∫ y = {got} (exact {area_moment})");
            assert!((got - area_moment).abs() < 1e-9, "{region}: {got}");
        }
        // a missing point is counted and left out
        let mut s2 = samples.clone();
        s2[0].delta = None;
        let t = total(&s2, &by_region(&s2));
        assert_eq!(t.missing, 1);
        assert!(t.f_y < total(&samples, &r).f_y);
    }

    #[test]
    fn decay_fit_and_tail_match_a_direct_integration() {
        let (c1, c2) = (0.3, -0.6);
        let pts: Vec<(f64, f64, f64)> =
            [(4.0, 0.0), (6.0, 2.0), (8.0, 8.0), (2.0, 6.0), (5.0, 7.0)]
                .iter()
                .map(|&(y, z)| {
                    let b2: f64 = y * y + z * z;
                    (y, z, (c1 * b2 + c2 * y * y) / (b2 * b2))
                })
                .collect();
        let (f1, f2, rms) = fit_decay(&pts).expect("fit");
        assert!((f1 - c1).abs() < 1e-12 && (f2 - c2).abs() < 1e-12 && rms < 1e-14);
        // tail(8) − tail(16) = the integral over [0,16]² \ [0,8]², midpoint rule
        let y_min = 0.1;
        let (ty8, tz8) = tail_integrals(c1, c2, 8.0, y_min);
        let (ty16, tz16) = tail_integrals(c1, c2, 16.0, y_min);
        let n = 1600;
        let h = 16.0 / n as f64;
        let (mut iy, mut iz) = (0.0, 0.0);
        for i in 0..n {
            let y = (i as f64 + 0.5) * h;
            for j in 0..n {
                let z = (j as f64 + 0.5) * h;
                if y < 8.0 && z < 8.0 {
                    continue;
                }
                let b2 = y * y + z * z;
                let dy = (c1 * b2 + c2 * y * y) / (b2 * b2);
                iy += integrand(dy, y);
                if y >= y_min {
                    iz += integrand(dy * z / y, y);
                }
            }
        }
        let (iy, iz) = (PREFACTOR * iy * h * h, PREFACTOR * iz * h * h);
        println!(
            "tail band: f_y {:.6e} vs {:.6e}, f_z {:.6e} vs {:.6e}",
            ty8 - ty16,
            iy,
            tz8 - tz16,
            iz
        );
        assert!(
            ((ty8 - ty16) - iy).abs() < 1e-3 * iy,
            "{} vs {iy}",
            ty8 - ty16
        );
        assert!(
            ((tz8 - tz16) - iz).abs() < 2e-3 * iz,
            "{} vs {iz}",
            tz8 - tz16
        );
        // O(1/L): doubling the side halves the f_y tail
        assert!((ty8 / ty16 - 2.0).abs() < 1e-9);
    }
}
