//! Triangulated closed membranes: icosphere construction, connectivity and initial shapes.
//!
//! A mesh is a [`Topology`] (shared, immutable connectivity) plus vertex positions in
//! units of `a`, the volume-equivalent radius. Faces are oriented counter-clockwise seen
//! from outside, so `(x1 − x0) × (x2 − x0)` points along the outward normal.

use crate::geometry::Geometry;
use nalgebra::Vector3;
use std::collections::HashMap;
use std::sync::Arc;

/// 3-vector of `f64` used throughout (positions in `a`, velocities in `κ/(η a²)`).
pub type Vec3 = Vector3<f64>;

/// Smallest and largest supported icosphere subdivision level.
pub const MIN_LEVEL: u32 = 1;
/// Level 5 has 10242 vertices; beyond that the O(N²) Stokes sums are impractical.
pub const MAX_LEVEL: u32 = 5;

/// Connectivity of a closed, oriented, genus-0 triangle mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    /// Faces as vertex indices, counter-clockwise seen from outside.
    pub faces: Vec<[usize; 3]>,
    /// Number of vertices.
    pub n_vertices: usize,
    /// Unique undirected edges `[i, j]` with `i < j`.
    pub edges: Vec<[usize; 2]>,
    /// For each edge, the two faces sharing it: the first contains the edge as `i → j`.
    pub edge_faces: Vec<[usize; 2]>,
    /// CSR offsets into [`Topology::vertex_face_list`].
    vertex_face_offsets: Vec<usize>,
    vertex_face_list: Vec<usize>,
    /// CSR offsets into [`Topology::neighbor_list`].
    neighbor_offsets: Vec<usize>,
    neighbor_list: Vec<usize>,
    /// Subdivision level the mesh was built with, if it is an icosphere.
    pub level: Option<u32>,
}

/// Errors building a topology from a face list.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum MeshError {
    #[error("mesh level {level} is out of range: allowed {MIN_LEVEL}..={MAX_LEVEL}")]
    LevelOutOfRange { level: u32 },
    #[error("edge ({0}, {1}) is not shared by exactly two consistently oriented faces")]
    NotManifold(usize, usize),
    #[error("face {face} refers to vertex {vertex} but the mesh has {n_vertices} vertices")]
    BadIndex {
        face: usize,
        vertex: usize,
        n_vertices: usize,
    },
    #[error("face {face} repeats a vertex: {vertices:?}")]
    DegenerateFace { face: usize, vertices: [usize; 3] },
}

impl Topology {
    /// Builds connectivity from oriented faces; fails unless every edge has exactly two
    /// faces traversing it in opposite directions (closed, oriented manifold).
    pub fn from_faces(faces: Vec<[usize; 3]>, n_vertices: usize) -> Result<Self, MeshError> {
        for (f, face) in faces.iter().enumerate() {
            for &v in face {
                if v >= n_vertices {
                    return Err(MeshError::BadIndex {
                        face: f,
                        vertex: v,
                        n_vertices,
                    });
                }
            }
            if face[0] == face[1] || face[1] == face[2] || face[0] == face[2] {
                return Err(MeshError::DegenerateFace {
                    face: f,
                    vertices: *face,
                });
            }
        }
        // directed half-edge -> face
        let mut half: HashMap<(usize, usize), usize> = HashMap::with_capacity(faces.len() * 3);
        for (f, face) in faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (face[k], face[(k + 1) % 3]);
                if half.insert((a, b), f).is_some() {
                    return Err(MeshError::NotManifold(a.min(b), a.max(b)));
                }
            }
        }
        let mut edges = Vec::with_capacity(faces.len() * 3 / 2);
        let mut edge_faces = Vec::with_capacity(faces.len() * 3 / 2);
        for (f, face) in faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (face[k], face[(k + 1) % 3]);
                if a < b {
                    let g = *half.get(&(b, a)).ok_or(MeshError::NotManifold(a, b))?;
                    edges.push([a, b]);
                    edge_faces.push([f, g]);
                } else if !half.contains_key(&(b, a)) {
                    return Err(MeshError::NotManifold(b, a));
                }
            }
        }
        let mut vf: Vec<Vec<usize>> = vec![Vec::new(); n_vertices];
        for (f, face) in faces.iter().enumerate() {
            for &v in face {
                vf[v].push(f);
            }
        }
        let mut nb: Vec<Vec<usize>> = vec![Vec::new(); n_vertices];
        for e in &edges {
            nb[e[0]].push(e[1]);
            nb[e[1]].push(e[0]);
        }
        let (vertex_face_offsets, vertex_face_list) = csr(vf);
        let (neighbor_offsets, neighbor_list) = csr(nb
            .into_iter()
            .map(|mut v| {
                v.sort_unstable();
                v
            })
            .collect());
        Ok(Self {
            faces,
            n_vertices,
            edges,
            edge_faces,
            vertex_face_offsets,
            vertex_face_list,
            neighbor_offsets,
            neighbor_list,
            level: None,
        })
    }

    /// Faces incident to vertex `v`.
    pub fn vertex_faces(&self, v: usize) -> &[usize] {
        &self.vertex_face_list[self.vertex_face_offsets[v]..self.vertex_face_offsets[v + 1]]
    }

    /// Vertices joined to `v` by an edge, sorted.
    pub fn neighbors(&self, v: usize) -> &[usize] {
        &self.neighbor_list[self.neighbor_offsets[v]..self.neighbor_offsets[v + 1]]
    }

    /// Number of faces.
    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }
}

fn csr(lists: Vec<Vec<usize>>) -> (Vec<usize>, Vec<usize>) {
    let mut offsets = Vec::with_capacity(lists.len() + 1);
    let mut flat = Vec::new();
    offsets.push(0);
    for l in lists {
        flat.extend(l);
        offsets.push(flat.len());
    }
    (offsets, flat)
}

/// A closed triangulated surface: shared topology plus vertex positions (units of `a`).
#[derive(Debug, Clone)]
pub struct Mesh {
    pub topology: Arc<Topology>,
    pub positions: Vec<Vec3>,
}

impl Mesh {
    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }
}

/// Unit icosphere: the icosahedron subdivided `level` times, vertices projected onto the
/// unit sphere. Level L has `10·4^L + 2` vertices (L3: 642, L4: 2562).
pub fn icosphere(level: u32) -> Result<Mesh, MeshError> {
    if !(MIN_LEVEL..=MAX_LEVEL).contains(&level) {
        return Err(MeshError::LevelOutOfRange { level });
    }
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pos: Vec<Vec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| Vec3::new(p[0], p[1], p[2]).normalize())
    .collect();
    let mut faces: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut midpoint: HashMap<(usize, usize), usize> = HashMap::new();
        let mut mid = |a: usize, b: usize, pos: &mut Vec<Vec3>| -> usize {
            let key = (a.min(b), a.max(b));
            *midpoint.entry(key).or_insert_with(|| {
                pos.push(((pos[a] + pos[b]) * 0.5).normalize());
                pos.len() - 1
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for &[a, b, c] in &faces {
            let ab = mid(a, b, &mut pos);
            let bc = mid(b, c, &mut pos);
            let ca = mid(c, a, &mut pos);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    let n = pos.len();
    let mut topology = Topology::from_faces(faces, n)?;
    topology.level = Some(level);
    Ok(Mesh {
        topology: Arc::new(topology),
        positions: pos,
    })
}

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
/// O(h²). If `nu` is at or above the icosphere's own `ν_h` (about 1 − 3e-3 at level 3),
/// the result is the scaled icosphere.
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
    let ratio = if nu >= discrete_nu(1.0) {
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
    fn icosphere_counts_and_euler() {
        for level in 1..=4 {
            let m = icosphere(level).unwrap();
            let t = &m.topology;
            assert_eq!(m.n_vertices(), 10 * 4usize.pow(level) + 2);
            assert_eq!(t.n_vertices + t.n_faces(), t.edges.len() + 2);
            assert!(m.positions.iter().all(|p| (p.norm() - 1.0).abs() < 1e-14));
        }
    }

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
        // At ν = 1 (and above the icosphere's own ν_h) the result is the scaled icosphere.
        let m = prolate_vesicle(3, 1.0, 2.0, 0.4).unwrap();
        let g = Geometry::new(&m.topology, &m.positions);
        let r: Vec<f64> = m.positions.iter().map(|p| p.norm()).collect();
        let spread =
            r.iter().fold(0.0_f64, |a, &x| a.max(x)) - r.iter().fold(9.0_f64, |a, &x| a.min(x));
        assert!(spread < 1e-12 && (g.equivalent_radius() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_degenerate_faces() {
        let err = Topology::from_faces(vec![[0, 0, 1]], 2).unwrap_err();
        assert_eq!(
            err,
            MeshError::DegenerateFace {
                face: 0,
                vertices: [0, 0, 1]
            }
        );
    }

    #[test]
    fn rejects_out_of_range_level() {
        assert_eq!(
            icosphere(9).unwrap_err(),
            MeshError::LevelOutOfRange { level: 9 }
        );
    }
}
