//! Triangulated closed membranes: connectivity and icosphere construction ([`Topology`],
//! [`Mesh`]), their geometry ([`geometry`]), their triangles' smooth surfaces ([`patch`]),
//! local refinement ([`refine`]) and the initial vesicle shapes ([`shapes`]).
//!
//! A mesh is a [`Topology`] (shared, immutable connectivity) plus vertex positions in
//! units of `a`, the volume-equivalent radius. Faces are oriented counter-clockwise seen
//! from outside, so `(x1 − x0) × (x2 − x0)` points along the outward normal.

pub mod geometry;
pub mod patch;
pub mod refine;
pub mod shapes;

pub use shapes::{
    ellipsoid, icosphere_reduced_volume, prolate_semi_axes, prolate_vesicle, spheroid_area,
};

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
    /// Per face, how many times local refinement split its ancestor into four
    /// ([`refine`]); empty for a mesh never refined (every face generation 0).
    pub generation: Vec<u32>,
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
    #[error("a level-{level} mesh cannot have the reduced volume {nu}: its flat triangles reach at most {largest:.5}, the icosphere's own")]
    ReducedVolumeOutOfReach { nu: f64, level: u32, largest: f64 },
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
            generation: Vec::new(),
        })
    }

    /// The refinement generation of face `f` (0 unless locally refined).
    pub fn face_generation(&self, f: usize) -> u32 {
        self.generation.get(f).copied().unwrap_or(0)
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
