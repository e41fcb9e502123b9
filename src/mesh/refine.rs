//! Local refinement: a mesh whose marked triangles are split into four, with the
//! triangles around them split into two so that the mesh stays conforming (red–green
//! refinement). Each face records its *generation*, the number of times its ancestor was
//! split into four, so that the finest faces' edge length — the resolution where two
//! membranes meet — can be told from the mean over the whole mesh.

use super::patch::Patch;
use super::{Mesh, MeshError, Topology, Vec3};
use std::collections::HashMap;
use std::sync::Arc;

/// Splits the faces of `mesh` with `marked[f]` into four at their edge midpoints (red),
/// and, until no face has two or three split edges, those too. A face left with one split
/// edge is halved across it (green). A new vertex sits at its edge's midpoint on the
/// curved patch the corners' `normals` imply ([`Patch::curved`]), which neighbouring
/// faces share, so it does not depend on the face it is computed from.
///
/// The new vertices follow the old ones, numbered in the order their edges are first
/// met; red children have their parent's generation plus one, green ones keep it.
pub fn refine_marked(mesh: &Mesh, normals: &[Vec3], marked: &[bool]) -> Result<Refined, MeshError> {
    let topology = &mesh.topology;
    let faces = &topology.faces;
    let mut red = marked.to_vec();
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let mut split: HashMap<(usize, usize), usize> = HashMap::new();
    loop {
        split.clear();
        for (f, face) in faces.iter().enumerate() {
            if red[f] {
                for k in 0..3 {
                    split.insert(key(face[k], face[(k + 1) % 3]), 0);
                }
            }
        }
        let mut changed = false;
        for (f, face) in faces.iter().enumerate() {
            let count = (0..3)
                .filter(|&k| split.contains_key(&key(face[k], face[(k + 1) % 3])))
                .count();
            if !red[f] && count >= 2 {
                red[f] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    // per face, which of its edges k → k+1 is split
    let edge_split: Vec<[bool; 3]> = faces
        .iter()
        .map(|face| [0, 1, 2].map(|k| split.contains_key(&key(face[k], face[(k + 1) % 3]))))
        .collect();
    let mut positions = mesh.positions.clone();
    let mut parents = Vec::with_capacity(split.len());
    let mut midpoint = |a: usize, b: usize, positions: &mut Vec<Vec3>| -> usize {
        let index = positions.len();
        let slot = split.get_mut(&key(a, b)).expect("a split edge");
        if *slot == 0 {
            let m = Patch::edge_midpoint([positions[a], positions[b]], [normals[a], normals[b]]);
            positions.push(m);
            parents.push([a, b]);
            *slot = index;
        }
        *slot
    };
    let mut next = Vec::with_capacity(faces.len() * 2);
    let mut generation = Vec::with_capacity(faces.len() * 2);
    for (f, &[a, b, c]) in faces.iter().enumerate() {
        let g = topology.face_generation(f);
        if red[f] {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            generation.extend([g + 1; 4]);
            continue;
        }
        let rotations = [[a, b, c], [b, c, a], [c, a, b]];
        match (0..3).find(|&k| edge_split[f][k]).map(|k| rotations[k]) {
            Some([p, q, r]) => {
                let m = midpoint(p, q, &mut positions);
                next.extend([[p, m, r], [m, q, r]]);
                generation.extend([g; 2]);
            }
            None => {
                next.push([a, b, c]);
                generation.push(g);
            }
        }
    }
    let mut refined = Topology::from_faces(next, positions.len())?;
    refined.generation = generation;
    Ok(Refined {
        mesh: Mesh {
            topology: Arc::new(refined),
            positions,
        },
        parents,
    })
}

/// A locally refined mesh and where its new vertices came from.
#[derive(Debug, Clone)]
pub struct Refined {
    pub mesh: Mesh,
    /// For new vertex `n + k` (`n` the old vertex count), the ends of the edge it splits.
    pub parents: Vec<[usize; 2]>,
}

impl Refined {
    /// Values at the old vertices carried to the new mesh: each new vertex takes the mean
    /// of its edge's ends.
    pub fn interpolate(&self, old: &[f64]) -> Vec<f64> {
        let mut out = old.to_vec();
        out.extend(self.parents.iter().map(|[a, b]| 0.5 * (old[*a] + old[*b])));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::refine_marked;
    use crate::mesh::geometry::{min_angle, Geometry};
    use crate::mesh::{icosphere, Vec3};

    /// Refining the faces of a level-2 icosphere within 40° of the +y axis, then those
    /// within 25° once more: the result is a closed manifold whose new vertices lie on
    /// the sphere to the curved patch's accuracy, whose finest faces have half and a
    /// quarter of the coarse edge, and whose smallest angle stays that of a green split.
    #[test]
    fn a_refined_band_is_conforming_and_graded() {
        let coarse = icosphere(2).expect("icosphere");
        let h0 = Geometry::new(&coarse.topology, &coarse.positions).mean_edge;
        let mut mesh = coarse.clone();
        for (pass, degrees) in [40.0f64, 25.0].into_iter().enumerate() {
            let t = mesh.topology.clone();
            let marked: Vec<bool> = t
                .faces
                .iter()
                .map(|f| {
                    let c = (mesh.positions[f[0]] + mesh.positions[f[1]] + mesh.positions[f[2]])
                        .normalize();
                    c.y > degrees.to_radians().cos()
                })
                .collect();
            let normals: Vec<Vec3> = mesh.positions.iter().map(|p| p.normalize()).collect();
            mesh = refine_marked(&mesh, &normals, &marked)
                .expect("refined")
                .mesh;
            let g = Geometry::new(&mesh.topology, &mesh.positions);
            let fine = g.fine_edge;
            let expected = h0 / 2f64.powi(pass as i32 + 1);
            println!(
                "pass {pass}: {} vertices, fine edge {fine:.4} (expected about {expected:.4}), mean {:.4}, smallest angle {:.1}°",
                mesh.n_vertices(),
                g.mean_edge,
                min_angle(&mesh.topology, &mesh.positions).to_degrees()
            );
            assert!((fine / expected - 1.0).abs() < 0.1, "fine edge {fine}");
            assert!(g.mean_edge > fine);
        }
        let radius_error = mesh
            .positions
            .iter()
            .map(|p| (p.norm() - 1.0).abs())
            .fold(0.0, f64::max);
        println!("largest |r − 1| of the vertices: {radius_error:.2e}");
        assert!(
            radius_error < 1e-3,
            "new vertices off the sphere by {radius_error}"
        );
        assert!(min_angle(&mesh.topology, &mesh.positions).to_degrees() > 20.0);
        assert_eq!(
            mesh.topology.faces.len(),
            2 * mesh.n_vertices() - 4,
            "Euler characteristic of a sphere"
        );
    }
}
