//! The part of the operator that depends only on one membrane's own shape: the singular
//! (Duffy) corrections on each target's own triangles, the near-singular rule on its
//! two-ring and the `S_h[n]` residual, reusable while the shape is steady.

use super::blocks::{merge_blocks, stokeslet, Block, Blocks};
use super::kernel::{stokeslet_sum, Soa};
use super::near_singular::{integrate_face, own_near_blocks, window, Subdivision};
use super::quadrature::{duffy_rule, map_point, TrianglePoint};
use super::{QuadratureOptions, SurfaceRef};
use crate::mesh::geometry::point_triangle_distance;
use crate::mesh::Vec3;
use nalgebra::Matrix3;
use rayon::prelude::*;

/// The part of the operator that depends only on one membrane's own shape: the singular
/// and two-ring corrections and `S_h[n]`. Invariant under translation, so it can be
/// reused while the shape is steady (see [`SelfQuadrature::drift`]).
#[derive(Debug, Clone)]
pub struct SelfQuadrature {
    /// Corrections, local source indices.
    pub(super) blocks: Blocks,
    /// `S_h[n A]` over the own surface (zero if the subtraction is off).
    pub(super) normal_residual: Vec<Vec3>,
    /// Vertex positions relative to the centroid when built.
    body_positions: Vec<Vec3>,
    mean_edge: f64,
}

impl SelfQuadrature {
    /// Builds the self corrections of one membrane (about half a kernel sum of work).
    pub fn new(surf: &SurfaceRef, options: &QuadratureOptions) -> Self {
        let duffy = duffy_rule(options.duffy_order);
        let longest = longest_edge(surf);
        let blocks: Blocks = (0..surf.positions.len())
            .into_par_iter()
            .map(|i| self_row(surf, i, &duffy, options, longest))
            .collect();
        let c = surf.geometry.centroid;
        let mut q = Self {
            blocks,
            normal_residual: Vec::new(),
            body_positions: surf.positions.iter().map(|p| p - c).collect(),
            mean_edge: surf.geometry.mean_edge,
        };
        q.normal_residual = q.normal_residual_of(surf, options);
        q
    }

    /// `S_h[n A]` at every vertex with the current corrections (zero without the
    /// subtraction): one self kernel sum.
    fn normal_residual_of(&self, surf: &SurfaceRef, options: &QuadratureOptions) -> Vec<Vec3> {
        let n = surf.positions.len();
        if !options.subtract_normal {
            return vec![Vec3::zeros(); n];
        }
        let na: Vec<Vec3> = surf
            .geometry
            .vertex_normals
            .iter()
            .zip(&surf.geometry.vertex_areas)
            .map(|(n, a)| n * *a)
            .collect();
        let p = Soa::from_vec3(surf.positions);
        let f = Soa::from_vec3(&na);
        let mut u = Soa::zeros(n);
        stokeslet_sum(&p, &p, &f, &mut u);
        (0..n)
            .map(|i| u.get(i) + self.blocks[i].iter().map(|(j, b)| b * na[*j]).sum::<Vec3>())
            .collect()
    }

    /// Largest displacement of a vertex relative to the centroid since this was built,
    /// in mean edge lengths: the error budget for reusing it.
    pub fn drift(&self, surf: &SurfaceRef) -> f64 {
        let c = surf.geometry.centroid;
        let d = surf
            .positions
            .iter()
            .zip(&self.body_positions)
            .map(|(p, q)| (p - c - q).norm_squared())
            .fold(0.0, f64::max);
        d.sqrt() / self.mean_edge
    }
}

/// The self corrections of target `i`: with a window, [`partition_blocks`]; else singular
/// (Duffy) on its own triangles, plus the near-singular rule on its two-ring within
/// `own_near_edges` mean edges (`longest`: the mesh's longest edge, a).
fn self_row(
    surf: &SurfaceRef,
    i: usize,
    duffy: &[TrianglePoint],
    options: &QuadratureOptions,
    longest: f64,
) -> Vec<Block> {
    if options.window_edges > 0.0 {
        let radius = options.window_edges * surf.geometry.mean_edge;
        let inside = window_vertices(surf, i, radius + longest);
        return partition_blocks(surf, i, radius, &inside, duffy, Subdivision::of(options));
    }
    let reach = options.own_near_edges * surf.geometry.mean_edge;
    let mut b = singular_blocks(surf, i, duffy);
    if reach > 0.0 {
        merge_blocks(
            &mut b,
            own_near_blocks(surf, i, reach, Subdivision::of(options)),
        );
    }
    b
}

/// Corrections for target `i` from its own triangles: Duffy rule on the linear density
/// minus what the point rule assigns to those triangles. Keys are local vertex indices.
fn singular_blocks(
    surf: &SurfaceRef,
    i: usize,
    duffy: &[TrianglePoint],
) -> Vec<(usize, Matrix3<f64>)> {
    let pos = surf.positions;
    let areas = &surf.geometry.vertex_areas;
    let xi = pos[i];
    let mut out: Vec<(usize, Matrix3<f64>)> = Vec::with_capacity(8);
    let mut add = |v: usize, m: Matrix3<f64>| {
        if let Some(e) = out.iter_mut().find(|e| e.0 == v) {
            e.1 += m;
        } else {
            out.push((v, m));
        }
    };
    for &f in surf.topology.vertex_faces(i) {
        let af = surf.geometry.face_areas[f];
        let (verts, w) = duffy_face(surf, i, f, duffy, |_| af);
        for c in 0..3 {
            let v = verts[c];
            let mut m = w[c];
            if c != 0 {
                m -= stokeslet(xi - pos[v]) * (af / 3.0);
            }
            add(v, m / areas[v]);
        }
    }
    out
}

/// The Duffy rule on face `f` of target `i`'s one-ring, `i` its singular corner 0: the
/// face's corners in that order, and per corner `c` the sum over the rule's points `y` of
/// `G(x_i − y) φ_c(y) scale(y) w_y` (`w_y` the points' weights, fractions of the area).
fn duffy_face(
    surf: &SurfaceRef,
    i: usize,
    f: usize,
    duffy: &[TrianglePoint],
    scale: impl Fn(Vec3) -> f64,
) -> ([usize; 3], [Matrix3<f64>; 3]) {
    let face = surf.topology.faces[f];
    let k = face.iter().position(|&v| v == i).unwrap_or(0);
    let verts = [face[k], face[(k + 1) % 3], face[(k + 2) % 3]];
    let x = verts.map(|v| surf.positions[v]);
    let xi = surf.positions[i];
    let mut w = [Matrix3::zeros(); 3];
    for p in duffy {
        let y = map_point(p, &x);
        let g = stokeslet(xi - y) * (scale(y) * p.weight);
        for c in 0..3 {
            w[c] += g * p.bary[c];
        }
    }
    (verts, w)
}

/// The self corrections of target `i` under the smooth partition of radius `radius` (a),
/// `inside` the vertices that can carry them ([`window_vertices`]):
/// `∫ χ(r/R) G φ_j` over every triangle within `radius` (Duffy on `i`'s own triangles,
/// adaptive subdivision on the rest) minus the point rule's share of that near part,
/// `χ(r_ij/R) G(x_i − x_j)` for each vertex `j ≠ i` inside the window. Keys are local
/// vertex indices, blocks act on nodal forces.
fn partition_blocks(
    surf: &SurfaceRef,
    i: usize,
    radius: f64,
    inside: &[usize],
    duffy: &[TrianglePoint],
    refine: Subdivision,
) -> Vec<Block> {
    let topo = surf.topology;
    let pos = surf.positions;
    let xi = pos[i];
    let slot = |v: usize| {
        inside
            .binary_search(&v)
            .unwrap_or_else(|_| unreachable!("{v}"))
    };
    let mut sums = vec![Matrix3::zeros(); inside.len()];
    let mut faces: Vec<usize> = inside
        .iter()
        .flat_map(|&j| topo.vertex_faces(j).iter().copied())
        .collect();
    faces.sort_unstable();
    faces.dedup();
    for f in faces {
        let face = topo.faces[f];
        let c = face.map(|v| pos[v]);
        if point_triangle_distance(xi, c[0], c[1], c[2]) >= radius {
            continue;
        }
        let af = surf.geometry.face_areas[f];
        let (verts, w) = if face.contains(&i) {
            duffy_face(surf, i, f, duffy, |y| window((xi - y).norm() / radius))
        } else {
            let mut w = [Matrix3::zeros(); 3];
            integrate_face(xi, surf, f, Some(radius), refine, &mut w);
            (face, w)
        };
        for (v, wv) in verts.iter().zip(&w) {
            sums[slot(*v)] += wv * (af / surf.geometry.vertex_areas[*v]);
        }
    }
    for (&j, sum) in inside.iter().zip(sums.iter_mut()) {
        let r = xi - pos[j];
        if j != i && r.norm() < radius {
            *sum -= stokeslet(r) * window(r.norm() / radius);
        }
    }
    inside
        .iter()
        .copied()
        .zip(sums)
        .filter(|(_, m)| *m != Matrix3::zeros())
        .collect()
}

/// The vertices within `reach` of vertex `i` connected to it through such vertices, in
/// increasing order. With `reach` the window's radius plus the longest edge, every
/// corner of a triangle the window touches is among them (each corner is a neighbour of
/// another within that reach), so [`partition_blocks`] finds a slot for each.
fn window_vertices(surf: &SurfaceRef, i: usize, reach: f64) -> Vec<usize> {
    let xi = surf.positions[i];
    let mut sorted = vec![i];
    let mut queue = vec![i];
    while let Some(v) = queue.pop() {
        for &j in surf.topology.neighbors(v) {
            if let Err(k) = sorted.binary_search(&j) {
                if (surf.positions[j] - xi).norm() < reach {
                    sorted.insert(k, j);
                    queue.push(j);
                }
            }
        }
    }
    sorted
}

/// The longest edge of a membrane's mesh (a).
fn longest_edge(surf: &SurfaceRef) -> f64 {
    surf.topology
        .faces
        .iter()
        .map(|f| {
            let p = f.map(|v| surf.positions[v]);
            (p[0] - p[1])
                .norm()
                .max((p[1] - p[2]).norm())
                .max((p[2] - p[0]).norm())
        })
        .fold(0.0, f64::max)
}
