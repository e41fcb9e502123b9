//! Geometry of a triangulated membrane: areas, normals, volume, centroid, the dual-cell
//! area operator, mesh quality, inclination and the xy cross-section.
//!
//! All lengths in units of `a`. Faces are counter-clockwise seen from outside.

use crate::mesh::{Topology, Vec3};

/// Per-step geometric quantities of one membrane.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// Face areas `A_f` (a²).
    pub face_areas: Vec<f64>,
    /// Unit outward face normals.
    pub face_normals: Vec<Vec3>,
    /// `∇_{x_k} A_f = ½ n_f × (x_{k+2} − x_{k+1})` for the three corners of each face (a).
    pub face_area_gradients: Vec<[Vec3; 3]>,
    /// Barycentric dual areas `A_i = Σ_{f∋i} A_f / 3` (a²): the quadrature weights.
    pub vertex_areas: Vec<f64>,
    /// Unit vertex normals (area-weighted mean of face normals).
    pub vertex_normals: Vec<Vec3>,
    /// Total area `A = Σ_f A_f` (a²).
    pub area: f64,
    /// Enclosed volume `V = Σ_f (x_0 · (x_1 × x_2)) / 6` (a³).
    pub volume: f64,
    /// Volume centroid (a).
    pub centroid: Vec3,
    /// Mean edge length (a).
    pub mean_edge: f64,
    /// Mean length of the edges between faces of the finest generation (a): the
    /// resolution of a locally refined mesh where it is finest; `mean_edge` on a mesh
    /// never refined.
    pub fine_edge: f64,
}

/// The mean length of the edges both of whose faces have the mesh's highest generation;
/// `None` on a mesh never refined.
fn finest_faces_edge(topology: &Topology, positions: &[Vec3]) -> Option<f64> {
    let finest = *topology.generation.iter().max()?;
    let (sum, count) = topology
        .edges
        .iter()
        .zip(&topology.edge_faces)
        .filter(|(_, f)| f.iter().all(|&f| topology.generation[f] == finest))
        .fold((0.0, 0usize), |(sum, count), (e, _)| {
            (sum + (positions[e[0]] - positions[e[1]]).norm(), count + 1)
        });
    (count > 0).then(|| sum / count as f64)
}

impl Geometry {
    /// Computes all quantities for `positions` on `topology`.
    pub fn new(topology: &Topology, positions: &[Vec3]) -> Self {
        let nf = topology.n_faces();
        let nv = topology.n_vertices;
        let mut face_areas = Vec::with_capacity(nf);
        let mut face_normals = Vec::with_capacity(nf);
        let mut face_area_gradients = Vec::with_capacity(nf);
        let mut vertex_areas = vec![0.0; nv];
        let mut vertex_normals = vec![Vec3::zeros(); nv];
        let mut volume = 0.0;
        let mut moment = Vec3::zeros();
        for face in &topology.faces {
            let [a, b, c] = face.map(|i| positions[i]);
            let cross = (b - a).cross(&(c - a));
            let twice = cross.norm();
            let n = cross / twice;
            let area = 0.5 * twice;
            face_areas.push(area);
            face_normals.push(n);
            face_area_gradients.push([
                0.5 * n.cross(&(c - b)),
                0.5 * n.cross(&(a - c)),
                0.5 * n.cross(&(b - a)),
            ]);
            for &v in face {
                vertex_areas[v] += area / 3.0;
                vertex_normals[v] += cross;
            }
            let (v, m) = tetrahedron_volume_and_moment(a, b, c);
            volume += v;
            moment += m;
        }
        for n in &mut vertex_normals {
            *n = n.normalize();
        }
        let mean_edge = topology
            .edges
            .iter()
            .map(|e| (positions[e[0]] - positions[e[1]]).norm())
            .sum::<f64>()
            / topology.edges.len() as f64;
        let fine_edge = finest_faces_edge(topology, positions).unwrap_or(mean_edge);
        Self {
            area: face_areas.iter().sum(),
            face_areas,
            face_normals,
            face_area_gradients,
            vertex_areas,
            vertex_normals,
            volume,
            centroid: moment / volume,
            mean_edge,
            fine_edge,
        }
    }

    /// The area-weighted mean of vertex values, `Σ_i v_i A_i / A` (the dual areas as
    /// weights): a membrane's mean velocity when `v` are its vertex velocities.
    pub fn area_mean(&self, v: &[Vec3]) -> Vec3 {
        v.iter()
            .zip(&self.vertex_areas)
            .map(|(v, a)| v * *a)
            .sum::<Vec3>()
            / self.area
    }

    /// Reduced volume `ν = 6√π V / A^{3/2}` (1 for a sphere).
    pub fn reduced_volume(&self) -> f64 {
        6.0 * std::f64::consts::PI.sqrt() * self.volume / self.area.powf(1.5)
    }

    /// Volume-equivalent radius `(3V/4π)^{1/3}` (a).
    pub fn equivalent_radius(&self) -> f64 {
        (3.0 * self.volume / (4.0 * std::f64::consts::PI)).cbrt()
    }

    /// Rate of change of every dual-cell area under the vertex velocities `u`:
    /// `dA_i/dt = ⅓ Σ_{f∋i} Σ_{k∈f} ∇_k A_f · u_k` (the discrete surface divergence
    /// times the cell area). Written into `out` (a²·time⁻¹).
    pub fn area_rates(&self, topology: &Topology, u: &[Vec3], out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        for (face, grads) in topology.faces.iter().zip(&self.face_area_gradients) {
            let rate = (0..3).map(|k| grads[k].dot(&u[face[k]])).sum::<f64>() / 3.0;
            for &v in face {
                out[v] += rate;
            }
        }
    }

    /// Transpose of [`Geometry::area_rates`]: `out_k = Σ_{f∋k} ∇_k A_f · ζ̄_f` with
    /// `ζ̄_f` the mean of `zeta` over the face, i.e. `∂(Σ_i ζ_i A_i)/∂x_k`. The tension
    /// force on the vertices is the negative of this (κ/a for ζ in κ/a²).
    pub fn area_rates_transpose(&self, topology: &Topology, zeta: &[f64], out: &mut [Vec3]) {
        out.iter_mut().for_each(|x| *x = Vec3::zeros());
        for (face, grads) in topology.faces.iter().zip(&self.face_area_gradients) {
            let mean = (zeta[face[0]] + zeta[face[1]] + zeta[face[2]]) / 3.0;
            for k in 0..3 {
                out[face[k]] += grads[k] * mean;
            }
        }
    }
}

/// `∂(Σ_i ζ_i A_i)/∂x_k` straight from the positions: [`Geometry::area_rates_transpose`]
/// without building the rest of a [`Geometry`] (the same face formula, `∇_a A_f =
/// ½ n_f × (x_c − x_b)` and cyclic).
pub fn weighted_area_gradient(
    topology: &Topology,
    positions: &[Vec3],
    zeta: &[f64],
    out: &mut [Vec3],
) {
    out.iter_mut().for_each(|x| *x = Vec3::zeros());
    for face in &topology.faces {
        let [a, b, c] = face.map(|i| positions[i]);
        let cross = (b - a).cross(&(c - a));
        let n = cross / cross.norm();
        let mean = (zeta[face[0]] + zeta[face[1]] + zeta[face[2]]) / 3.0;
        out[face[0]] += 0.5 * n.cross(&(c - b)) * mean;
        out[face[1]] += 0.5 * n.cross(&(a - c)) * mean;
        out[face[2]] += 0.5 * n.cross(&(b - a)) * mean;
    }
}

/// Signed volume of the tetrahedron `(0, a, b, c)`, `V = a · (b × c) / 6` (a³), and its
/// first moment `V (a + b + c)/4` (a⁴): summed over the faces they give the enclosed
/// volume and, divided by it, the volume centroid.
fn tetrahedron_volume_and_moment(a: Vec3, b: Vec3, c: Vec3) -> (f64, Vec3) {
    let v6 = a.dot(&b.cross(&c));
    (v6 / 6.0, (a + b + c) * (v6 / 24.0))
}

/// Area, enclosed volume and volume centroid of a membrane: the part of [`Geometry`]
/// that a recorder or a centroid needs, without its per-face and per-vertex arrays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moments {
    /// `A = Σ_f A_f` (a²).
    pub area: f64,
    /// `V = Σ_f (x_0 · (x_1 × x_2)) / 6` (a³).
    pub volume: f64,
    /// Volume centroid (a).
    pub centroid: Vec3,
}

impl Moments {
    /// The same sums, in the same order, as [`Geometry::new`]: the results are bitwise
    /// equal to its `area`, `volume` and `centroid`.
    pub fn new(topology: &Topology, positions: &[Vec3]) -> Self {
        let mut area = 0.0;
        let mut volume = 0.0;
        let mut moment = Vec3::zeros();
        for face in &topology.faces {
            let [a, b, c] = face.map(|i| positions[i]);
            area += 0.5 * (b - a).cross(&(c - a)).norm();
            let (v, m) = tetrahedron_volume_and_moment(a, b, c);
            volume += v;
            moment += m;
        }
        Moments {
            area,
            volume,
            centroid: moment / volume,
        }
    }
}

/// Where a point rule should place the nodal force of each vertex: the centroid of the
/// vertex's hat function `φ_j` on the smooth surface through the vertices, to O(h²),
///
/// ```text
/// x̃_j = x_j + (I − n_j n_jᵀ)(c_j − x_j) − K_j ⟨|y − x_j|²⟩_j / (4 A_j),
/// c_j − x_j       = Σ_{f∋j} A_f (e_a + e_b) / 12 / A_j          (flat one-ring, ∫φ_j y dA / A_j),
/// ⟨|y − x_j|²⟩_j  = Σ_{f∋j} A_f (|e_a|² + e_a·e_b + |e_b|²) / 30 / A_j,
/// K_j = ∂A/∂x_j ≈ 2 H_j A_j n_j                                  (mean-curvature vector),
/// ```
///
/// with `e_a`, `e_b` the edges from `x_j` to the other two corners of face `f` and `A_j`
/// the barycentric dual area. The tangential part is the flat one-ring's hat centroid;
/// the normal part replaces the chords' sagitta by the smooth patch's depth below its
/// tangent plane, `H |t|² / 2` for isotropic curvature. A nodal force `F_j ≈ ∫ f φ_j dA`
/// placed at `x̃_j` has the first moment of a force density constant over the hat's
/// support; placed at the vertex, that moment is off by `F_j (c_j − x_j)`. Both are
/// second order in the edge length (on the relaxed level-3 vesicle the tangential
/// offset is 0.04 edges on average), and which placement is the more accurate depends
/// on the forces (docs/solver-core.md). Lengths in `a`.
pub fn hat_centroids(topology: &Topology, positions: &[Vec3], geometry: &Geometry) -> Vec<Vec3> {
    let n = positions.len();
    let mut first = vec![Vec3::zeros(); n];
    let mut second = vec![0.0; n];
    let mut curvature = vec![Vec3::zeros(); n];
    weighted_area_gradient(topology, positions, &vec![1.0; n], &mut curvature);
    for (f, face) in topology.faces.iter().enumerate() {
        let area = geometry.face_areas[f];
        for k in 0..3 {
            let j = face[k];
            let ea = positions[face[(k + 1) % 3]] - positions[j];
            let eb = positions[face[(k + 2) % 3]] - positions[j];
            first[j] += (ea + eb) * (area / 12.0);
            second[j] += area * (ea.norm_squared() + ea.dot(&eb) + eb.norm_squared()) / 30.0;
        }
    }
    (0..n)
        .map(|j| {
            let a = geometry.vertex_areas[j];
            let normal = geometry.vertex_normals[j];
            let offset = first[j] / a;
            let tangential = offset - normal * normal.dot(&offset);
            positions[j] + tangential - curvature[j] * (second[j] / (4.0 * a * a))
        })
        .collect()
}

/// Smallest interior angle over all faces (radians): the mesh-quality guard.
pub fn min_angle(topology: &Topology, positions: &[Vec3]) -> f64 {
    // the smallest angle has the largest cosine: one acos instead of one per corner
    let mut max_cos = f64::NEG_INFINITY;
    for face in &topology.faces {
        for k in 0..3 {
            let p = positions[face[k]];
            let e1 = positions[face[(k + 1) % 3]] - p;
            let e2 = positions[face[(k + 2) % 3]] - p;
            let c = e1.dot(&e2) / (e1.norm() * e2.norm());
            if c.is_nan() {
                return f64::NAN;
            }
            max_cos = max_cos.max(c);
        }
    }
    if topology.faces.is_empty() {
        return f64::INFINITY;
    }
    max_cos.clamp(-1.0, 1.0).acos()
}

/// Second moment of the vertex cloud about the centroid, weighted by dual areas
/// (surface inertia, a⁴). Its eigenvalues characterise the shape.
pub fn surface_inertia(geometry: &Geometry, positions: &[Vec3]) -> nalgebra::Matrix3<f64> {
    let mut m = nalgebra::Matrix3::zeros();
    for (p, &w) in positions.iter().zip(&geometry.vertex_areas) {
        let d = p - geometry.centroid;
        m += d * d.transpose() * w;
    }
    m
}

/// Inclination ψ of the long axis in the xy (shear) plane, in radians from the flow
/// direction x, in (−π/2, π/2]; and the sorted eigenvalues of the surface inertia.
pub fn inclination_and_moments(geometry: &Geometry, positions: &[Vec3]) -> (f64, [f64; 3]) {
    let m = surface_inertia(geometry, positions);
    // long axis in the xy plane: principal direction of the 2x2 xy block
    let (mxx, myy, mxy) = (m[(0, 0)], m[(1, 1)], m[(0, 1)]);
    let psi = 0.5 * (2.0 * mxy).atan2(mxx - myy);
    let eig = m.symmetric_eigenvalues();
    let mut e = [eig[0], eig[1], eig[2]];
    e.sort_by(f64::total_cmp);
    (psi, e)
}

/// The closed curve where a membrane meets the plane `z = z_plane`.
#[derive(Debug, Clone, Default)]
pub struct CrossSection {
    /// Perimeter (a).
    pub perimeter: f64,
    /// Enclosed area (a²).
    pub area: f64,
    /// Segments as endpoint pairs with the velocity interpolated at each end.
    pub segments: Vec<([Vec3; 2], [Vec3; 2])>,
}

impl CrossSection {
    /// Radius the microscope sees, `R = perimeter / 2π` (a).
    pub fn radius(&self) -> f64 {
        self.perimeter / (2.0 * std::f64::consts::PI)
    }
    /// Reduced area `ν_a = area / (π R²)`.
    pub fn reduced_area(&self) -> f64 {
        self.area / (std::f64::consts::PI * self.radius().powi(2))
    }
    /// Time for membrane material to go once round the contour moving with the
    /// tangential velocity: `T = ∮ dl / |u·t|` (units η a³/κ). Infinite if it stalls.
    pub fn circulation_period(&self) -> f64 {
        self.segments
            .iter()
            .map(|([p, q], [up, uq])| {
                let d = q - p;
                let len = d.norm();
                let ut = ((up + uq) * 0.5).dot(&(d / len)).abs();
                len / ut
            })
            .sum()
    }
}

/// Slices the mesh by the plane `z = z_plane` (velocities optional, zeros if absent).
pub fn cross_section(
    topology: &Topology,
    positions: &[Vec3],
    velocities: Option<&[Vec3]>,
    z_plane: f64,
) -> CrossSection {
    let mut cs = CrossSection::default();
    let vel = |i: usize| velocities.map_or(Vec3::zeros(), |u| u[i]);
    for face in &topology.faces {
        let mut pts: Vec<(Vec3, Vec3)> = Vec::with_capacity(2);
        for k in 0..3 {
            let (i, j) = (face[k], face[(k + 1) % 3]);
            let (zi, zj) = (positions[i].z - z_plane, positions[j].z - z_plane);
            if (zi < 0.0) != (zj < 0.0) {
                let t = zi / (zi - zj);
                pts.push((
                    positions[i] + (positions[j] - positions[i]) * t,
                    vel(i) + (vel(j) - vel(i)) * t,
                ));
            }
        }
        if pts.len() == 2 {
            let (p, q) = (pts[0], pts[1]);
            cs.perimeter += (q.0 - p.0).norm();
            // orient by the face normal: the contour runs counter-clockwise seen from +z
            let cross = (positions[face[1]] - positions[face[0]])
                .cross(&(positions[face[2]] - positions[face[0]]));
            let (a, b) = if (q.0 - p.0).cross(&cross).z >= 0.0 {
                (p, q)
            } else {
                (q, p)
            };
            // shoelace about the origin, oriented so that the enclosed area is positive
            cs.area += 0.5 * (b.0.x * a.0.y - a.0.x * b.0.y);
            cs.segments.push(([a.0, b.0], [a.1, b.1]));
        }
    }
    cs.area = cs.area.abs();
    cs
}

/// Closest distance from point `p` to the triangle `(a, b, c)`.
pub fn point_triangle_distance(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let w = closest_point_barycentric(p, a, b, c);
    (p - (a * w[0] + b * w[1] + c * w[2])).norm()
}

/// Barycentric coordinates (of `a`, `b`, `c`) of the point of the triangle closest to
/// `p` (Ericson, Real-Time Collision Detection §5.1.5).
pub fn closest_point_barycentric(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f64; 3] {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    [1.0 - v - w, v, w]
}

/// Generalised winding number of the closed mesh around `p` (1 inside, 0 outside),
/// from the solid angles of the faces (Van Oosterom–Strackee).
pub fn winding_number(topology: &Topology, positions: &[Vec3], p: Vec3) -> f64 {
    let mut omega = 0.0;
    for face in &topology.faces {
        let [a, b, c] = face.map(|i| positions[i] - p);
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let num = a.dot(&b.cross(&c));
        let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
        omega += 2.0 * num.atan2(den);
    }
    omega / (4.0 * std::f64::consts::PI)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{ellipsoid, icosphere};

    #[test]
    fn moments_are_bitwise_those_of_the_full_geometry() {
        let mesh = icosphere(3).unwrap();
        let positions: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|p| Vec3::new(1.3 * p.x + 0.2, 0.8 * p.y - 0.1 * p.x * p.z, p.z + 0.05))
            .collect();
        let g = Geometry::new(&mesh.topology, &positions);
        let m = Moments::new(&mesh.topology, &positions);
        assert_eq!(m.area.to_bits(), g.area.to_bits());
        assert_eq!(m.volume.to_bits(), g.volume.to_bits());
        for k in 0..3 {
            assert_eq!(m.centroid[k].to_bits(), g.centroid[k].to_bits());
        }
    }

    #[test]
    fn level3_sphere_area_and_volume_deficits_match_reference() {
        let m = icosphere(3).unwrap();
        let g = Geometry::new(&m.topology, &m.positions);
        let pi = std::f64::consts::PI;
        let area_err = g.area / (4.0 * pi) - 1.0;
        let vol_err = g.volume / (4.0 * pi / 3.0) - 1.0;
        println!("L3 sphere: area {area_err:.4e}, volume {vol_err:.4e}");
        assert!((area_err + 0.0048).abs() < 3e-4);
        assert!((vol_err + 0.0086).abs() < 3e-4);
        assert!(g.centroid.norm() < 1e-14);
        assert!(
            (g.mean_edge - 0.151).abs() < 2e-3,
            "mean edge {}",
            g.mean_edge
        );
        let dual: f64 = g.vertex_areas.iter().sum();
        assert!((dual - g.area).abs() < 1e-12);
    }

    #[test]
    fn area_rates_is_the_derivative_of_dual_areas_and_transpose_is_adjoint() {
        let m = ellipsoid(2, [1.4, 1.0, 0.8]).unwrap();
        let t = &m.topology;
        let n = m.n_vertices();
        let u: Vec<Vec3> = (0..n)
            .map(|i| {
                Vec3::new(
                    (i as f64 * 0.7).sin(),
                    (i as f64 * 1.3).cos(),
                    (i as f64 * 0.3).sin(),
                )
            })
            .collect();
        let g = Geometry::new(t, &m.positions);
        let mut rates = vec![0.0; n];
        g.area_rates(t, &u, &mut rates);
        let h = 1e-6;
        let shifted = |s: f64| -> Vec<f64> {
            let p: Vec<Vec3> = m.positions.iter().zip(&u).map(|(x, v)| x + v * s).collect();
            Geometry::new(t, &p).vertex_areas
        };
        let (ap, am) = (shifted(h), shifted(-h));
        let err = (0..n)
            .map(|i| ((ap[i] - am[i]) / (2.0 * h) - rates[i]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-7, "finite-difference mismatch {err}");
        let zeta: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos()).collect();
        let mut dt = vec![Vec3::zeros(); n];
        g.area_rates_transpose(t, &zeta, &mut dt);
        let lhs: f64 = zeta.iter().zip(&rates).map(|(a, b)| a * b).sum();
        let rhs: f64 = dt.iter().zip(&u).map(|(a, b)| a.dot(b)).sum();
        assert!((lhs - rhs).abs() < 1e-12 * lhs.abs().max(1.0));
    }

    #[test]
    fn cross_section_of_sphere_and_winding_number() {
        let m = icosphere(4).unwrap();
        let cs = cross_section(&m.topology, &m.positions, None, 0.0);
        assert!((cs.radius() - 1.0).abs() < 2e-3, "R = {}", cs.radius());
        assert!((cs.reduced_area() - 1.0).abs() < 1e-3);
        assert!(
            (winding_number(&m.topology, &m.positions, Vec3::new(0.1, 0.2, 0.0)) - 1.0).abs()
                < 1e-9
        );
        assert!(winding_number(&m.topology, &m.positions, Vec3::new(2.0, 0.0, 0.0)).abs() < 1e-9);
    }

    #[test]
    fn inclination_of_rotated_ellipsoid() {
        let m = crate::mesh::prolate_vesicle(3, 0.95, 1.0, 0.3).unwrap();
        let g = Geometry::new(&m.topology, &m.positions);
        let (psi, _) = inclination_and_moments(&g, &m.positions);
        assert!((psi - 0.3).abs() < 1e-3, "psi = {psi}");
        assert!(
            (g.reduced_volume() - 0.95).abs() < 3e-3,
            "nu = {}",
            g.reduced_volume()
        );
    }

    /// The positions-only tension-force gradient is the same formula as the geometry's
    /// `Dᵀ ζ`: equal to rounding on a prolate mesh with a varying ζ.
    #[test]
    fn weighted_area_gradient_equals_the_area_rates_transpose() {
        let m = crate::mesh::prolate_vesicle(3, 0.9, 1.0, 0.4).unwrap();
        let g = Geometry::new(&m.topology, &m.positions);
        let zeta: Vec<f64> = m
            .positions
            .iter()
            .map(|p| 1.0 + p.x * p.y - 0.3 * p.z)
            .collect();
        let (mut a, mut b) = (
            vec![Vec3::zeros(); zeta.len()],
            vec![Vec3::zeros(); zeta.len()],
        );
        g.area_rates_transpose(&m.topology, &zeta, &mut a);
        weighted_area_gradient(&m.topology, &m.positions, &zeta, &mut b);
        let scale = a.iter().map(|x| x.norm()).fold(0.0, f64::max);
        let diff = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max);
        println!("weighted_area_gradient vs area_rates_transpose: max difference {diff:.2e} (scale {scale:.2e})");
        assert!(diff <= 1e-14 * scale, "difference {diff:.3e}");
    }

    #[test]
    fn point_triangle_distance_cases() {
        let (a, b, c) = (Vec3::zeros(), Vec3::x(), Vec3::y());
        assert!((point_triangle_distance(Vec3::new(0.2, 0.2, 0.5), a, b, c) - 0.5).abs() < 1e-15);
        assert!((point_triangle_distance(Vec3::new(-1.0, 0.0, 0.0), a, b, c) - 1.0).abs() < 1e-15);
        assert!(
            (point_triangle_distance(Vec3::new(1.0, 1.0, 0.0), a, b, c) - 0.5f64.sqrt()).abs()
                < 1e-15
        );
    }
}
