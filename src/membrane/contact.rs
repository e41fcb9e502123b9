//! Contact between membranes: the short-range repulsion's vertex–triangle pairs and
//! forces, the last-resort non-penetration step, the smallest gap and the overlap test
//! (lengths in a, forces in κ/a).

use super::Vesicle;
use crate::mesh::geometry::{
    closest_point_barycentric, point_triangle_distance, winding_number, Geometry,
};
use crate::mesh::patch::Patch;
use crate::mesh::{Topology, Vec3};

/// Adds each pair's force to its vertex and the opposite to the triangle's corners.
pub fn add_contact_forces(pairs: &[ContactPair], forces: &mut [Vec3]) {
    for c in pairs {
        let force = c.force();
        forces[c.vertex] += force;
        for k in 0..3 {
            forces[c.corners[k]] -= force * c.weights[k];
        }
    }
}

/// One vertex–triangle pair of [`contact_pairs`] (global vertex numbering).
#[derive(Debug, Clone, Copy)]
pub struct ContactPair {
    pub vertex: usize,
    pub corners: [usize; 3],
    pub weights: [f64; 3],
    /// Outward normal of the other membrane's triangle.
    pub normal: Vec3,
    pub distance: f64,
    pub range: f64,
    /// Force density scale (κ/a³) and the vertex's dual area (a²).
    pub strength: f64,
    pub area: f64,
}

impl ContactPair {
    /// `φ(d) = (d₀/max(d, 10⁻³ d₀) − 1)²`.
    fn profile(&self) -> f64 {
        (self.range / self.distance.max(1e-3 * self.range) - 1.0).powi(2)
    }

    /// Force on the vertex (its opposite goes to the corners), κ/a.
    pub fn force(&self) -> Vec3 {
        self.normal * (self.strength * self.profile() * self.area)
    }

    /// Rate of work of the pair's forces on membranes moving with `w` (κ²/(η a³); global
    /// vertex numbering): the vertex's force times its velocity relative to the
    /// triangle's point, `F · (w_p − Σ_k w_k w_{c_k})`. Negative while the repulsion
    /// holds the membranes apart against their approach.
    pub fn power(&self, w: &[Vec3]) -> f64 {
        let point: Vec3 = (0..3).map(|k| w[self.corners[k]] * self.weights[k]).sum();
        self.force().dot(&(w[self.vertex] - point))
    }

    /// Linearised change of [`ContactPair::force`] for vertex displacements `e`, at
    /// frozen triangle, weights and normal: `δd = n · (e_p − Σ w_k e_k)`,
    /// `δF = n w φ'(d) δd`.
    pub fn force_change(&self, e: &[Vec3]) -> Vec3 {
        if self.distance < 1e-3 * self.range {
            return Vec3::zeros();
        }
        let corner: Vec3 = (0..3).map(|k| e[self.corners[k]] * self.weights[k]).sum();
        let dd = self.normal.dot(&(e[self.vertex] - corner));
        let q = self.range / self.distance;
        let slope = -2.0 * (q - 1.0) * q / self.distance;
        self.normal * (self.strength * slope * self.area * dd)
    }
}

/// The contact repulsion's range `d₀` and the surface its gaps are measured to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactRange {
    /// `d₀` in mean edge lengths (the larger of the two membranes'), gaps to the other
    /// membrane's flat triangles: a regularisation that shrinks with the mesh.
    Edges(f64),
    /// `d₀` in a, fixed whatever the mesh, gaps to the other membrane's curved patches
    /// ([`Patch::curved`]), which a flat triangle's sag would widen by O(h²).
    Distance(f64),
}

impl ContactRange {
    /// `d₀` (a) between membranes whose larger mean edge is `h` (a).
    pub fn at(self, h: f64) -> f64 {
        match self {
            ContactRange::Edges(edges) => edges * h,
            ContactRange::Distance(d) => d,
        }
    }
}

/// The vertex–triangle pairs of the short-range repulsion between membranes. A vertex
/// `p` of one membrane at distance `d < d₀` (see [`ContactRange`]) from the closest
/// point `c` of the other membrane feels the force density `strength · (d₀/d − 1)²`
/// (κ/a³) along the other membrane's outward normal at `c` (so a vertex that has crossed
/// is pushed back out), applied with its dual area; the opposite force goes to the
/// triangle's corners by the barycentric weights of `c` (no net force). It keeps
/// membranes from crossing where the mesh cannot resolve the gap.
pub fn contact_pairs(
    vesicles: &[Vesicle],
    geoms: &[Geometry],
    range: ContactRange,
    strength: f64,
) -> Vec<ContactPair> {
    let mut offsets = vec![0];
    for v in vesicles {
        offsets.push(offsets.last().copied().unwrap_or(0) + v.mesh.n_vertices());
    }
    let mut pairs = Vec::new();
    for a in 0..vesicles.len() {
        for b in 0..vesicles.len() {
            if a == b {
                continue;
            }
            let d0 = range.at(geoms[a].fine_edge.max(geoms[b].fine_edge));
            if bounding_gap(&vesicles[a], &geoms[a], &vesicles[b], &geoms[b]) > d0 {
                continue;
            }
            let (topo_b, pos_b) = (&vesicles[b].mesh.topology, &vesicles[b].mesh.positions);
            let search = (d0 + 2.0 * geoms[b].mean_edge).powi(2);
            for (i, p) in vesicles[a].mesh.positions.iter().enumerate() {
                let Some((flat, f, w)) = closest_point_on(pos_b, topo_b, *p, search) else {
                    continue;
                };
                let normal = geoms[b].face_normals[f];
                let d = match range {
                    ContactRange::Edges(_) => flat,
                    ContactRange::Distance(_) => {
                        let face = topo_b.faces[f];
                        let patch = Patch::curved(
                            face.map(|v| pos_b[v]),
                            face.map(|v| geoms[b].vertex_normals[v]),
                        );
                        flat - patch.bulge(&w, &normal)
                    }
                };
                if d >= d0 {
                    continue;
                }
                pairs.push(ContactPair {
                    vertex: offsets[a] + i,
                    corners: topo_b.faces[f].map(|k| offsets[b] + k),
                    weights: w,
                    normal,
                    distance: d,
                    range: d0,
                    strength,
                    area: geoms[a].vertex_areas[i],
                });
            }
        }
    }
    pairs
}

/// Lower bound of the gap between two membranes from their bounding spheres about the
/// centroids (a); negative when the spheres intersect.
pub fn bounding_gap(a: &Vesicle, ga: &Geometry, b: &Vesicle, gb: &Geometry) -> f64 {
    bounding_gap_about(a, ga.centroid, b, gb.centroid)
}

/// [`bounding_gap`] with the spheres about given centres.
pub fn bounding_gap_about(a: &Vesicle, ca: Vec3, b: &Vesicle, cb: Vec3) -> f64 {
    let radius = |v: &Vesicle, c: Vec3| {
        v.mesh
            .positions
            .iter()
            .map(|p| (p - c).norm())
            .fold(0.0, f64::max)
    };
    (ca - cb).norm() - radius(a, ca) - radius(b, cb)
}

/// Closest point of the membrane `(positions, topology)` to `p`, searched over the
/// triangles around the nearest vertex and its neighbours, if that vertex is within
/// `sqrt(search_sq)`: `(distance, triangle, barycentric weights)`.
pub fn closest_point_on(
    positions: &[Vec3],
    topology: &Topology,
    p: Vec3,
    search_sq: f64,
) -> Option<(f64, usize, [f64; 3])> {
    let (j, dsq) = positions
        .iter()
        .enumerate()
        .map(|(j, q)| (j, (p - q).norm_squared()))
        .fold((0, f64::INFINITY), |m, x| if x.1 < m.1 { x } else { m });
    if dsq > search_sq {
        return None;
    }
    let mut best: Option<(f64, usize, [f64; 3])> = None;
    for &nb in std::iter::once(&j).chain(topology.neighbors(j)) {
        for &f in topology.vertex_faces(nb) {
            let c = topology.faces[f].map(|v| positions[v]);
            let w = closest_point_barycentric(p, c[0], c[1], c[2]);
            let d = (p - (c[0] * w[0] + c[1] * w[1] + c[2] * w[2])).norm();
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, f, w));
            }
        }
    }
    best
}

/// Last-resort non-penetration: every vertex of one membrane closer than `min_distance`
/// to the other membrane's surface, or behind it, is moved out along that surface's
/// normal to `min_distance`, the nearby triangle moving back by the same amount (split
/// evenly; the triangle's share by barycentric weights). Returns the number of vertices
/// moved. The contact force should make this rare; the run summary counts it.
pub fn separate_membranes(vesicles: &mut [Vesicle], min_distance: f64) -> usize {
    let mut moved = 0;
    for a in 0..vesicles.len() {
        for b in 0..vesicles.len() {
            if a == b {
                continue;
            }
            let (ca, cb) = (
                vesicles[a].moments().centroid,
                vesicles[b].moments().centroid,
            );
            if bounding_gap_about(&vesicles[a], ca, &vesicles[b], cb) > min_distance {
                // no vertex of a is near b's surface, nor inside it
                continue;
            }
            let gb = vesicles[b].geometry();
            let search = (min_distance + 2.0 * gb.mean_edge).powi(2);
            for i in 0..vesicles[a].mesh.n_vertices() {
                let p = vesicles[a].mesh.positions[i];
                let Some((_, f, w)) = closest_point_on(
                    &vesicles[b].mesh.positions,
                    &vesicles[b].mesh.topology,
                    p,
                    search,
                ) else {
                    continue;
                };
                let face = vesicles[b].mesh.topology.faces[f];
                let c = face.map(|v| vesicles[b].mesh.positions[v]);
                let q = c[0] * w[0] + c[1] * w[1] + c[2] * w[2];
                let n = (c[1] - c[0]).cross(&(c[2] - c[0])).normalize();
                let signed = (p - q).dot(&n);
                if signed >= min_distance {
                    continue;
                }
                let push = 0.5 * (min_distance - signed);
                vesicles[a].mesh.positions[i] += n * push;
                for k in 0..3 {
                    vesicles[b].mesh.positions[face[k]] -= n * (push * w[k]);
                }
                moved += 1;
            }
        }
    }
    moved
}

/// Smallest vertex–vertex distance between different vesicles (a); infinite for one. While the
/// bounding spheres about the centroids are more than 1 a apart, their separation (a lower
/// bound of the gap) is returned instead of the O(N²) search.
pub fn min_gap(vesicles: &[Vesicle]) -> f64 {
    let mut gap = f64::INFINITY;
    for a in 0..vesicles.len() {
        for b in a + 1..vesicles.len() {
            let (ca, cb) = (
                vesicles[a].moments().centroid,
                vesicles[b].moments().centroid,
            );
            let bound = bounding_gap_about(&vesicles[a], ca, &vesicles[b], cb);
            if bound > 1.0 {
                // far apart: the bounding spheres are more than 1 a apart, so is the
                // gap; report that lower bound and skip the O(N²) search
                gap = gap.min(bound * bound);
                continue;
            }
            for p in &vesicles[a].mesh.positions {
                for q in &vesicles[b].mesh.positions {
                    gap = gap.min((p - q).norm_squared());
                }
            }
        }
    }
    gap.sqrt()
}

/// A vertex of one vesicle inside another: `(vertex, vesicle, other vesicle, depth in a)`.
/// Only vertices within two mean edge lengths of the other membrane are checked, and of
/// those only the ones not clearly outside it by the closest triangle's normal (more than
/// a quarter edge on its outer side) get the exact but O(N) winding-number test.
pub fn overlap(vesicles: &[Vesicle]) -> Option<(usize, usize, usize, f64)> {
    for a in 0..vesicles.len() {
        for b in 0..vesicles.len() {
            if a == b {
                continue;
            }
            let (tb, pb) = (&vesicles[b].mesh.topology, &vesicles[b].mesh.positions);
            let h = vesicles[b].geometry().mean_edge;
            let reach = 2.0 * h;
            for (i, p) in vesicles[a].mesh.positions.iter().enumerate() {
                let Some((_, f, w)) = closest_point_on(pb, tb, *p, reach * reach) else {
                    continue;
                };
                let c = tb.faces[f].map(|v| pb[v]);
                let q = c[0] * w[0] + c[1] * w[1] + c[2] * w[2];
                let outward = (c[1] - c[0]).cross(&(c[2] - c[0])).normalize();
                let clearly_outside = (p - q).dot(&outward) > 0.25 * h;
                if !clearly_outside && winding_number(tb, pb, *p) > 0.5 {
                    let depth = tb
                        .faces
                        .iter()
                        .map(|f| point_triangle_distance(*p, pb[f[0]], pb[f[1]], pb[f[2]]))
                        .fold(f64::INFINITY, f64::min);
                    return Some((i, a, b, depth));
                }
            }
        }
    }
    None
}

/// True if a vertex of one vesicle lies inside another (see [`overlap`]).
pub fn overlapping(vesicles: &[Vesicle]) -> bool {
    overlap(vesicles).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::icosphere;

    /// Two unit spheres (level 2) whose centres are `distance` apart along x.
    fn pair(distance: f64) -> Vec<Vesicle> {
        let a = Vesicle::new(icosphere(2).unwrap());
        let mut b = a.clone();
        b.translate(Vec3::new(distance, 0.0, 0.0));
        vec![a, b]
    }

    /// The contact power is zero for a common translation (the pairs' forces cancel)
    /// and negative for an approach, the work being that of −F·(relative approach).
    #[test]
    fn the_contact_power_vanishes_for_a_translation_and_opposes_an_approach() {
        let h = pair(3.0)[0].geometry().mean_edge;
        let ves = pair(2.0 + 0.5 * h);
        let geoms: Vec<Geometry> = ves.iter().map(|v| v.geometry()).collect();
        let pairs = contact_pairs(&ves, &geoms, ContactRange::Edges(1.0), 1.0);
        let n = ves[0].mesh.n_vertices();
        let power = |w: &[Vec3]| pairs.iter().map(|c| c.power(w)).sum::<f64>();
        let translation = vec![Vec3::new(0.3, -0.2, 0.1); 2 * n];
        let approach: Vec<Vec3> = (0..2 * n)
            .map(|i| Vec3::new(if i < n { 0.5 } else { -0.5 }, 0.0, 0.0))
            .collect();
        let force: f64 = pairs.iter().map(|c| c.force().norm()).sum();
        println!(
            "power: translation {:.1e}, approach {:.3e} (Σ|F| {force:.3e})",
            power(&translation),
            power(&approach)
        );
        assert!(power(&translation).abs() < 1e-12 * force);
        assert!(power(&approach) < -0.5 * force);
    }

    #[test]
    fn the_repulsion_pushes_apart_and_exerts_no_net_force() {
        let h = pair(3.0)[0].geometry().mean_edge;
        let ves = pair(2.0 + 0.5 * h);
        let geoms: Vec<Geometry> = ves.iter().map(|v| v.geometry()).collect();
        let pairs = contact_pairs(&ves, &geoms, ContactRange::Edges(1.0), 1.0);
        assert!(!pairs.is_empty());
        let n = 2 * ves[0].mesh.n_vertices();
        let mut forces = vec![Vec3::zeros(); n];
        add_contact_forces(&pairs, &mut forces);
        let total: Vec3 = forces.iter().sum();
        let on_first: Vec3 = forces[..n / 2].iter().sum();
        println!(
            "net contact force {:.1e}, on the first sphere {on_first:?}",
            total.norm()
        );
        assert!(total.norm() < 1e-12 * on_first.norm());
        // the first sphere, on the left, is pushed to the left
        assert!(on_first.x < 0.0 && on_first.x.abs() > 10.0 * on_first.yz().norm());
        // out of range: nothing
        let far = pair(2.0 + 1.5 * h);
        let geoms: Vec<Geometry> = far.iter().map(|v| v.geometry()).collect();
        assert!(contact_pairs(&far, &geoms, ContactRange::Edges(1.0), 1.0).is_empty());
    }

    /// With the range in a the gaps are measured to the curved patches: at level 2 the
    /// pairs' distances are the spheres' true gaps at the vertices 4 times more closely
    /// than to the flat triangles (1.2e-3 against 4.5e-3 a), the range is the one asked
    /// whatever the mesh, and the repulsion still has no net force.
    #[test]
    fn a_range_in_units_of_a_measures_the_gap_to_the_curved_surface() {
        let error = |range: ContactRange| {
            let ves = pair(2.05);
            let geoms: Vec<Geometry> = ves.iter().map(|v| v.geometry()).collect();
            let pairs = contact_pairs(&ves, &geoms, range, 1.0);
            assert!(!pairs.is_empty());
            let n = ves[0].mesh.n_vertices();
            let positions: Vec<Vec3> = ves.iter().flat_map(|v| v.mesh.positions.clone()).collect();
            let mut forces = vec![Vec3::zeros(); 2 * n];
            add_contact_forces(&pairs, &mut forces);
            let on_first: Vec3 = forces[..n].iter().sum();
            assert!(forces.iter().sum::<Vec3>().norm() < 1e-12 * on_first.norm());
            let centres = [Vec3::zeros(), Vec3::new(2.05, 0.0, 0.0)];
            let worst = pairs
                .iter()
                .map(|c| {
                    let other = usize::from(c.vertex < n);
                    let exact = (positions[c.vertex] - centres[other]).norm() - 1.0;
                    (c.distance - exact).abs()
                })
                .fold(0.0, f64::max);
            (worst, pairs[0].range)
        };
        let (flat, edges_range) = error(ContactRange::Edges(1.0));
        let (curved, range) = error(ContactRange::Distance(0.2));
        println!("largest gap error at the pairs: flat triangles {flat:.2e}, curved patches {curved:.2e}");
        assert!(curved < 0.35 * flat, "{curved:e} against {flat:e}");
        assert_eq!(range, 0.2);
        assert!(edges_range > 0.25, "{edges_range}");
    }

    #[test]
    fn the_gap_is_bounded_below_by_the_bounding_spheres_and_overlap_is_found() {
        for distance in [2.05, 2.5, 4.0] {
            let ves = pair(distance);
            let (ga, gb) = (ves[0].geometry(), ves[1].geometry());
            let gap = min_gap(&ves);
            let bound = bounding_gap(&ves[0], &ga, &ves[1], &gb);
            assert!(bound <= gap + 1e-12, "{bound} > {gap}");
            assert!(gap >= distance - 2.0 - 1e-12 && gap < distance, "{gap}");
            assert!(overlap(&ves).is_none() && !overlapping(&ves));
        }
        let overlapping_pair = pair(1.8);
        let (i, a, b, depth) = overlap(&overlapping_pair).expect("overlap found");
        assert!(
            a != b && depth > 0.0 && depth < 0.25,
            "vertex {i}: depth {depth}"
        );
    }

    #[test]
    fn separation_moves_vertices_out_to_the_distance() {
        let h = pair(3.0)[0].geometry().mean_edge;
        let mut ves = pair(1.95);
        let moved = separate_membranes(&mut ves, 0.2 * h);
        assert!(moved > 0);
        // again: what was moved now lies outside
        let again = separate_membranes(&mut ves.clone(), 0.1 * h);
        println!("moved {moved} vertices, then {again}");
        assert!(again < moved, "{again} of {moved}");
        assert_eq!(separate_membranes(&mut pair(2.5), 0.2 * h), 0);
    }
}
