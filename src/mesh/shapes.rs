//! Initial membrane shapes: ellipsoids and the prolate vesicle of a prescribed reduced
//! volume, built on the icosphere (lengths in a).

use super::geometry::Geometry;
use super::{icosphere, Mesh, MeshError};

/// Semi-axes `(long, short)` of the prolate spheroid with volume-equivalent radius
/// `radius` and reduced volume `nu` (long axis along x, equal short axes along y and z).
///
/// Solves `ν = 6√π V / A^{3/2}` for the aspect ratio by bisection; `ν = 1` is the sphere.
pub fn prolate_semi_axes(nu: f64, radius: f64) -> (f64, f64) {
    let reduced = |ratio: f64| {
        let c = ratio.cbrt(); // long = c^2 * r? volume: long*short^2 = 1 with long = ratio*short
        let short = 1.0 / c;
        let long = ratio * short;
        let v = 4.0 / 3.0 * std::f64::consts::PI;
        let a = spheroid_area(long, short);
        6.0 * std::f64::consts::PI.sqrt() * v / a.powf(1.5)
    };
    if nu >= 1.0 {
        return (radius, radius);
    }
    let ratio = aspect_ratio_for(nu, reduced);
    let short = 1.0 / ratio.cbrt();
    (ratio * short * radius, short * radius)
}

/// The aspect ratio in [1, 50] at which `reduced_volume(ratio)`, which falls with the
/// ratio, equals `nu` (bisection to rounding).
fn aspect_ratio_for(nu: f64, reduced_volume: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (1.0_f64, 50.0_f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if reduced_volume(mid) > nu {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Surface area of the prolate spheroid with semi-axes `long ≥ short`.
pub fn spheroid_area(long: f64, short: f64) -> f64 {
    if (long - short).abs() < 1e-14 * long {
        return 4.0 * std::f64::consts::PI * long * long;
    }
    let e = (1.0 - short * short / (long * long)).sqrt();
    2.0 * std::f64::consts::PI * short * short * (1.0 + long / (short * e) * e.asin())
}

/// Maps the unit icosphere onto the ellipsoid `(x/ax)² + (y/ay)² + (z/az)² = 1` by
/// scaling each vertex (positions in `a`).
pub fn ellipsoid(level: u32, axes: [f64; 3]) -> Result<Mesh, MeshError> {
    let mut m = icosphere(level)?;
    for p in &mut m.positions {
        p.x *= axes[0];
        p.y *= axes[1];
        p.z *= axes[2];
    }
    Ok(m)
}

/// Relative slack of the comparison of a requested ν with the icosphere's: a request of
/// exactly the icosphere's value, computed elsewhere, may differ from it in the last bits.
const ROUND_SLACK: f64 = 1e-12;

/// The reduced volume `ν_h = 6√π V_h / A_h^{3/2}` of the level-`level` icosphere, the
/// round shape every mesh starts from: 0.99409, 0.99852, 0.99963 and 0.99991 at levels 2
/// to 5 (its flat triangles lose area and volume at O(h²); moving its vertices to the
/// least area at its volume raises it by only 4e-5 at level 3).
pub fn icosphere_reduced_volume(level: u32) -> Result<f64, MeshError> {
    let sphere = icosphere(level)?;
    Ok(Geometry::new(&sphere.topology, &sphere.positions).reduced_volume())
}

/// Prolate vesicle of reduced volume `nu` and volume-equivalent radius `radius` *as
/// triangulated*, long axis in the xy plane at angle `inclination` (radians) from x.
///
/// The icosphere is stretched to the spheroid `(x/l)² + (y/s)² + (z/s)² = 1`, with the
/// aspect ratio `l/s` chosen (by bisection) so that the polyhedron's own
/// `ν_h = 6√π V_h / A_h^{3/2}` equals `nu`, then scaled so that `V_h = (4π/3) radius³`.
/// Vertices on the continuum spheroid of [`prolate_semi_axes`] would give a polyhedron
/// with a smaller volume and reduced volume (ν_h = 0.9486 at level 3 and 0.9496 at level 4
/// for ν = 0.95), and since the run keeps the discrete area and volume, each level would
/// simulate a different vesicle. The aspect ratio converges to the continuum one at
/// O(h²). A `nu` above the icosphere's own `ν_h` ([`icosphere_reduced_volume`]: 0.99852
/// at level 3) is out of the level's reach: [`MeshError::ReducedVolumeOutOfReach`].
pub fn prolate_vesicle(
    level: u32,
    nu: f64,
    radius: f64,
    inclination: f64,
) -> Result<Mesh, MeshError> {
    let sphere = icosphere(level)?;
    let stretched = |ratio: f64| {
        let short = 1.0 / ratio.cbrt();
        let axes = [ratio * short, short, short];
        let mut positions = sphere.positions.clone();
        for p in &mut positions {
            p.x *= axes[0];
            p.y *= axes[1];
            p.z *= axes[2];
        }
        let g = Geometry::new(&sphere.topology, &positions);
        (positions, g)
    };
    let discrete_nu = |ratio: f64| stretched(ratio).1.reduced_volume();
    let round = discrete_nu(1.0);
    if nu > round * (1.0 + ROUND_SLACK) {
        return Err(MeshError::ReducedVolumeOutOfReach {
            nu,
            level,
            largest: round,
        });
    }
    let ratio = if nu >= round {
        1.0
    } else {
        aspect_ratio_for(nu, discrete_nu)
    };
    let (mut positions, g) = stretched(ratio);
    let scale = radius / g.equivalent_radius();
    let (s, c) = inclination.sin_cos();
    for p in &mut positions {
        let (x, y) = (p.x * scale, p.y * scale);
        p.x = c * x - s * y;
        p.y = s * x + c * y;
        p.z *= scale;
    }
    Ok(Mesh {
        topology: sphere.topology,
        positions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prolate_axis_ratios_match_physics_reference() {
        for (nu, ratio) in [(0.99, 1.218), (0.95, 1.582), (0.90, 1.962)] {
            let (l, s) = prolate_semi_axes(nu, 1.0);
            assert!((l / s - ratio).abs() < 2e-3, "nu {nu}: ratio {}", l / s);
            assert!((l * s * s - 1.0).abs() < 1e-12);
        }
        let (l, s) = prolate_semi_axes(0.95, 1.0);
        assert!((l - 1.3575).abs() < 1e-3 && (s - 0.8583).abs() < 1e-3);
    }

    /// The triangulated vesicle has the prescribed ν and volume to rounding at every
    /// level, and its axis ratio tends to the continuum spheroid's at second order.
    #[test]
    fn prolate_vesicle_has_the_prescribed_discrete_reduced_volume_and_volume() {
        for nu in [0.9, 0.95, 0.99] {
            let continuum = {
                let (l, s) = prolate_semi_axes(nu, 1.0);
                l / s
            };
            let mut errors = Vec::new();
            for level in 2..=5 {
                let radius = 1.3;
                let m = prolate_vesicle(level, nu, radius, 0.0).unwrap();
                let g = Geometry::new(&m.topology, &m.positions);
                let volume = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
                assert!(
                    (g.reduced_volume() - nu).abs() < 1e-12,
                    "level {level} nu {nu}"
                );
                assert!(
                    (g.volume / volume - 1.0).abs() < 1e-12,
                    "level {level} nu {nu}"
                );
                let extent = |axis: usize| m.positions.iter().map(|p| p[axis]).fold(0.0, f64::max);
                errors.push((extent(0) / extent(1) / continuum - 1.0).abs());
            }
            let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
            let errors: Vec<String> = errors.iter().map(|e| format!("{e:.2e}")).collect();
            println!(
                "nu {nu}: axis ratio against the continuum {continuum:.4}, levels 2-5: \
                 {errors:?}, observed order {orders:.2?}"
            );
            assert!(orders.iter().all(|&p| p > 1.8), "orders {orders:?}");
        }
        // At the icosphere's own ν_h the result is the scaled icosphere; above it, an error.
        let round = icosphere_reduced_volume(3).unwrap();
        println!(
            "icosphere ν_h, levels 2-5: {:?}",
            (2..=5)
                .map(|l| icosphere_reduced_volume(l).unwrap())
                .collect::<Vec<_>>()
        );
        assert!((round - 0.998522).abs() < 1e-6, "level 3: {round}");
        assert!(matches!(
            prolate_vesicle(3, 1.0, 2.0, 0.4),
            Err(MeshError::ReducedVolumeOutOfReach { level: 3, .. })
        ));
        let m = prolate_vesicle(3, round, 2.0, 0.4).unwrap();
        let g = Geometry::new(&m.topology, &m.positions);
        let r: Vec<f64> = m.positions.iter().map(|p| p.norm()).collect();
        let spread =
            r.iter().fold(0.0_f64, |a, &x| a.max(x)) - r.iter().fold(9.0_f64, |a, &x| a.min(x));
        assert!(spread < 1e-12 && (g.equivalent_radius() - 2.0).abs() < 1e-12);
    }
}
