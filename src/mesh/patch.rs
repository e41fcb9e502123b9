//! A mesh triangle's smooth surface: the flat triangle, or the quadratic patch its
//! corners' normals imply ([`Patch`]). Lengths in a.

use super::Vec3;

/// A triangle's surface as a map from barycentric coordinates `b`:
/// `y(b) = Σ b_k c_k + 4 (b₀b₁ s₀₁ + b₁b₂ s₁₂ + b₂b₀ s₂₀)`, the corners `c_k` and each
/// edge's sag `s_ij` (zero for the flat triangle).
pub struct Patch {
    corners: [Vec3; 3],
    /// Sags of the edges 01, 12, 20 (a).
    sags: [Vec3; 3],
}

impl Patch {
    /// The flat triangle.
    pub fn flat(corners: [Vec3; 3]) -> Self {
        Self {
            corners,
            sags: [Vec3::zeros(); 3],
        }
    }

    /// The quadratic (six-node) patch through the corners whose edge midpoints sit on the
    /// circular arcs the corners' unit normals `n` imply: an edge of chord `e = c_j − c_i`
    /// bows out by `s_ij = (e · (n_j − n_i)/8) n̂_ij` (`n̂_ij` the normalised mean normal),
    /// `L²/8R` on a sphere of radius R; neighbouring patches share their edges. With
    /// exact normals the flat triangle's O(h²) sag below the surface becomes O(h⁴); with a
    /// mesh's vertex normals their own error limits it (on a level-3 icosphere, 10 times
    /// less than the flat sag).
    pub fn curved(corners: [Vec3; 3], normals: [Vec3; 3]) -> Self {
        let sag = |i: usize, j: usize| edge_sag([corners[i], corners[j]], [normals[i], normals[j]]);
        Self {
            corners,
            sags: [sag(0, 1), sag(1, 2), sag(2, 0)],
        }
    }

    /// The midpoint of the edge `ends` on the patch of either face it bounds: the chord's
    /// midpoint plus the edge's sag ([`Patch::curved`]), from the ends and their normals
    /// alone.
    pub fn edge_midpoint(ends: [Vec3; 2], normals: [Vec3; 2]) -> Vec3 {
        (ends[0] + ends[1]) * 0.5 + edge_sag(ends, normals)
    }

    /// How far the patch stands out of its flat triangle along `normal` at barycentric
    /// coordinates `b` (a): `4 (b₀b₁ s₀₁ + b₁b₂ s₁₂ + b₂b₀ s₂₀) · normal`.
    pub fn bulge(&self, b: &[f64; 3], normal: &Vec3) -> f64 {
        let s = &self.sags;
        4.0 * (s[0] * (b[0] * b[1]) + s[1] * (b[1] * b[2]) + s[2] * (b[2] * b[0])).dot(normal)
    }

    /// The point at barycentric coordinates `b`.
    pub fn point(&self, b: &[f64; 3]) -> Vec3 {
        let c = &self.corners;
        let s = &self.sags;
        c[0] * b[0]
            + c[1] * b[1]
            + c[2] * b[2]
            + (s[0] * (b[0] * b[1]) + s[1] * (b[1] * b[2]) + s[2] * (b[2] * b[0])) * 4.0
    }
}

/// The sag of the edge `ends` with unit normals `normals` at its ends:
/// `(e · (n₁ − n₀)/8) n̂` (a), `e` the chord and `n̂` the normalised mean normal.
fn edge_sag(ends: [Vec3; 2], normals: [Vec3; 2]) -> Vec3 {
    let mean = normals[0] + normals[1];
    let bow = (ends[1] - ends[0]).dot(&(normals[1] - normals[0])) / 8.0;
    mean.try_normalize(1e-12).map_or(Vec3::zeros(), |m| m * bow)
}

#[cfg(test)]
mod tests {
    use super::Patch;
    use crate::mesh::geometry::Geometry;
    use crate::mesh::icosphere;

    /// Largest distance from the unit sphere of the flat triangles and of the curved
    /// patches (from the mesh's vertex normals) at their edge midpoints and centroids.
    fn sag(level: u32) -> (f64, f64) {
        let mesh = icosphere(level).expect("icosphere");
        let g = Geometry::new(&mesh.topology, &mesh.positions);
        let (mut flat, mut curved) = (0.0f64, 0.0f64);
        let probes = [[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [1.0 / 3.0; 3]];
        for face in &mesh.topology.faces {
            let c = face.map(|v| mesh.positions[v]);
            let n = face.map(|v| g.vertex_normals[v]);
            for b in &probes {
                flat = flat.max((Patch::flat(c).point(b).norm() - 1.0).abs());
                curved = curved.max((Patch::curved(c, n).point(b).norm() - 1.0).abs());
            }
        }
        (flat, curved)
    }

    #[test]
    fn curved_patches_follow_the_sphere_where_flat_triangles_sag() {
        let (f2, c2) = sag(2);
        let (f3, c3) = sag(3);
        let (flat_order, curved_order) = ((f2 / f3).log2(), (c2 / c3).log2());
        println!(
            "largest distance from the sphere: flat {f2:.2e}, {f3:.2e} (order {flat_order:.2}); curved {c2:.2e}, {c3:.2e} (order {curved_order:.2})"
        );
        // the mesh's vertex normals, not the patch, limit it (with the sphere's own
        // normals the order is 4)
        assert!((flat_order - 2.0).abs() < 0.3, "{flat_order}");
        assert!(
            curved_order > flat_order && c3 < 0.15 * f3,
            "{curved_order} {c3:e}"
        );
    }
}
