//! Discrete Helfrich bending energy `E = (κ/2) ∫ (2H)² dA` and its exact nodal gradient.
//!
//! Units: lengths in `a`, energies in `κ`, nodal forces in `κ/a`. Convention: `H = +1` on
//! the unit sphere (outward normal), so `E_sphere = 8πκ`.
//!
//! Two schemes are provided (see `docs/bending.md` for formulas and measured accuracy):
//!
//! * [`BendingScheme::Cotangent`] (Willmore / "cotangent" scheme): per vertex the area
//!   gradient `K_i = ∂A/∂x_i = Σ_{f∋i} ½ n_f × e_opp(i)` (`|K_i| ≈ 2H A_i`) and
//!   `E = ½ Σ_i |K_i|² / A_i` with barycentric dual areas `A_i = Σ_{f∋i} A_f / 3`.
//! * [`BendingScheme::Julicher`] (edge-based): per edge the length `l_e` and signed dihedral
//!   angle `θ_e` (positive when convex), `M_i = ¼ Σ_{e∋i} l_e θ_e` (`≈ H A_i`) and
//!   `E = 2 Σ_i M_i² / A_i`.
//! * [`BendingScheme::VoronoiCotangent`]: the cotangent scheme with the mixed Voronoi
//!   areas `A_i^V` (per non-obtuse triangle `(|e_ij|² cot θ_k + |e_ik|² cot θ_j)/8`, else
//!   half the triangle to its obtuse corner and a quarter to the others).
//!
//! Both [`Bending::energy_and_forces`] implementations return the exact gradient of the
//! corresponding discrete energy (checked against central finite differences in the tests).

use crate::mesh::{Topology, Vec3};

/// Choice of discretisation of the bending energy.
///
/// The default is [`BendingScheme::Julicher`]: on icospheres its energy is 2–11× more
/// accurate and its low-mode force response converges faster (see `docs/bending.md`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BendingScheme {
    /// Willmore energy from the cotangent mean-curvature vector (area gradient).
    Cotangent,
    /// Jülicher's edge-based scheme built from dihedral angles.
    #[default]
    Julicher,
    /// The cotangent scheme with mixed Voronoi dual areas (Meyer et al. 2003) in place of
    /// the barycentric ones: `E = ½ Σ_i |K_i|² / A_i^V`. Its `|K_i|/2A_i^V` is the mean
    /// curvature to O(h²) on meshes whose triangles differ in size (a locally refined
    /// one), where the barycentric areas are O(1) off.
    VoronoiCotangent,
}

/// Precomputed per-topology data for one scheme.
#[derive(Debug, Clone)]
pub struct Bending {
    scheme: BendingScheme,
    n_vertices: usize,
    faces: Vec<[usize; 3]>,
    /// Per edge `[i, j, k, l]`: edge `i → j` lies in face `f1 = (i, j, k)`, and `l` is the
    /// vertex of the other face `f2 = (j, i, l)` opposite the edge.
    hinges: Vec<[usize; 4]>,
    /// Per edge the faces `[f1, f2]` of [`Bending::hinges`].
    hinge_faces: Vec<[usize; 2]>,
}

/// Unit normal, area and the three area gradients `½ n × e_opp` of triangle `(a, b, c)`.
#[inline(always)]
fn triangle(xa: &Vec3, xb: &Vec3, xc: &Vec3) -> (Vec3, f64, f64) {
    let nn = (xb - xa).cross(&(xc - xa));
    let len = nn.norm();
    (nn / len, 0.5 * len, len)
}

impl Bending {
    /// Precomputes the connectivity needed by `scheme` for meshes with `topology`.
    pub fn new(scheme: BendingScheme, topology: &Topology) -> Self {
        let faces = topology.faces.clone();
        let (hinges, hinge_faces) = match scheme {
            BendingScheme::Cotangent | BendingScheme::VoronoiCotangent => (Vec::new(), Vec::new()),
            BendingScheme::Julicher => {
                let third = |f: &[usize; 3], i: usize, j: usize| -> usize {
                    *f.iter()
                        .find(|&&v| v != i && v != j)
                        .expect("Topology::from_faces rejects faces with a repeated vertex")
                };
                let mut hinges = Vec::with_capacity(topology.edges.len());
                for (e, &[i, j]) in topology.edges.iter().enumerate() {
                    let [f1, f2] = topology.edge_faces[e];
                    hinges.push([i, j, third(&faces[f1], i, j), third(&faces[f2], i, j)]);
                }
                (hinges, topology.edge_faces.clone())
            }
        };
        Self {
            scheme,
            n_vertices: topology.n_vertices,
            faces,
            hinges,
            hinge_faces,
        }
    }

    /// The scheme this instance evaluates.
    pub fn scheme(&self) -> BendingScheme {
        self.scheme
    }

    /// Discrete energy in units of κ (i.e. with κ = 1).
    pub fn energy(&self, positions: &[Vec3]) -> f64 {
        assert_eq!(
            positions.len(),
            self.n_vertices,
            "positions do not match the topology"
        );
        match self.scheme {
            BendingScheme::Cotangent | BendingScheme::VoronoiCotangent => {
                let mut k = vec![Vec3::zeros(); self.n_vertices];
                let mut area = vec![0.0; self.n_vertices];
                self.cotangent_vectors(positions, &mut k, &mut area);
                k.iter()
                    .zip(&area)
                    .map(|(k, a)| 0.5 * k.norm_squared() / a)
                    .sum()
            }
            BendingScheme::Julicher => {
                let mut m = vec![0.0; self.n_vertices];
                let mut area = vec![0.0; self.n_vertices];
                let (mut fdat, mut edat) = (Vec::new(), Vec::new());
                self.julicher_sums(positions, &mut fdat, &mut edat, &mut m, &mut area);
                m.iter().zip(&area).map(|(m, a)| 2.0 * m * m / a).sum()
            }
        }
    }

    /// Writes `F_i = −κ ∂E/∂x_i` into `forces` (overwritten), returns the energy `κ·E`.
    pub fn energy_and_forces(&self, positions: &[Vec3], kappa: f64, forces: &mut [Vec3]) -> f64 {
        assert_eq!(
            positions.len(),
            self.n_vertices,
            "positions do not match the topology"
        );
        assert_eq!(
            forces.len(),
            self.n_vertices,
            "forces do not match the topology"
        );
        match self.scheme {
            BendingScheme::Cotangent | BendingScheme::VoronoiCotangent => {
                kappa * self.cotangent_forces(positions, kappa, forces)
            }
            BendingScheme::Julicher => kappa * self.julicher_forces(positions, kappa, forces),
        }
    }

    /// Accumulates `K_i = ∂A/∂x_i` and the dual areas, barycentric or (for
    /// [`BendingScheme::VoronoiCotangent`]) mixed Voronoi (buffers must be zeroed).
    fn cotangent_vectors(&self, x: &[Vec3], k: &mut [Vec3], area: &mut [f64]) {
        let voronoi = self.scheme == BendingScheme::VoronoiCotangent;
        for &[a, b, c] in &self.faces {
            let (xa, xb, xc) = (&x[a], &x[b], &x[c]);
            let (n, af, _) = triangle(xa, xb, xc);
            k[a] += 0.5 * n.cross(&(xc - xb));
            k[b] += 0.5 * n.cross(&(xa - xc));
            k[c] += 0.5 * n.cross(&(xb - xa));
            if voronoi {
                let (parts, _) = voronoi_parts([xa, xb, xc], false);
                for (v, part) in [a, b, c].into_iter().zip(parts) {
                    area[v] += part;
                }
            } else {
                let a3 = af / 3.0;
                area[a] += a3;
                area[b] += a3;
                area[c] += a3;
            }
        }
    }

    /// Cotangent scheme: energy (κ = 1) and forces `−κ ∇E` by reverse-mode chain rule.
    fn cotangent_forces(&self, x: &[Vec3], kappa: f64, forces: &mut [Vec3]) -> f64 {
        let n = self.n_vertices;
        // w holds K_i, then w_i = K_i / A_i; s holds A_i, then s_i = −½|K_i|²/A_i².
        let mut w = vec![Vec3::zeros(); n];
        let mut s = vec![0.0; n];
        self.cotangent_vectors(x, &mut w, &mut s);
        let mut energy = 0.0;
        for (wi, si) in w.iter_mut().zip(s.iter_mut()) {
            let k2 = wi.norm_squared();
            energy += 0.5 * k2 / *si;
            *wi /= *si;
            *si = -0.5 * k2 / (*si * *si);
        }
        forces.fill(Vec3::zeros());
        let voronoi = self.scheme == BendingScheme::VoronoiCotangent;
        for &[a, b, c] in &self.faces {
            let (xa, xb, xc) = (&x[a], &x[b], &x[c]);
            let (wa, wb, wc) = (&w[a], &w[b], &w[c]);
            let (nrm, _, len) = triangle(xa, xb, xc);
            // Directional derivative of the unit normal along w (Hessian-vector product).
            let dnn = (wb - wa).cross(&(xc - xa)) + (xb - xa).cross(&(wc - wa));
            let dn = (dnn - nrm * nrm.dot(&dnn)) / len;
            // The barycentric dual-area term ∂E/∂A_f ∇A_f folds into the same cross
            // products; the Voronoi one has gradients of its own.
            let sf = if voronoi {
                let (_, grads) = voronoi_parts([xa, xb, xc], true);
                for (corner, g) in [a, b, c].into_iter().zip(&grads) {
                    for (v, gv) in [a, b, c].into_iter().zip(g) {
                        forces[v] -= kappa * s[corner] * gv;
                    }
                }
                0.0
            } else {
                (s[a] + s[b] + s[c]) / 3.0
            };
            let m = dn + sf * nrm;
            let h = -0.5 * kappa;
            forces[a] += h * (m.cross(&(xc - xb)) + nrm.cross(&(wc - wb)));
            forces[b] += h * (m.cross(&(xa - xc)) + nrm.cross(&(wa - wc)));
            forces[c] += h * (m.cross(&(xb - xa)) + nrm.cross(&(wb - wa)));
        }
        energy
    }

    /// Jülicher scheme: fills per-face `(n_f, A_f)`, per-edge `(l_e, θ_e)` and accumulates
    /// `M_i` and the dual areas (`m`, `area` must be zeroed).
    fn julicher_sums(
        &self,
        x: &[Vec3],
        fdat: &mut Vec<(Vec3, f64)>,
        edat: &mut Vec<(f64, f64)>,
        m: &mut [f64],
        area: &mut [f64],
    ) {
        fdat.clear();
        fdat.extend(self.faces.iter().map(|&[a, b, c]| {
            let (n, af, _) = triangle(&x[a], &x[b], &x[c]);
            let a3 = af / 3.0;
            area[a] += a3;
            area[b] += a3;
            area[c] += a3;
            (n, af)
        }));
        edat.clear();
        edat.extend(
            self.hinges
                .iter()
                .zip(&self.hinge_faces)
                .map(|(&[i, j, _, _], &[f1, f2])| {
                    let e = x[j] - x[i];
                    let l = e.norm();
                    let (n1, n2) = (&fdat[f1].0, &fdat[f2].0);
                    let theta = n1.cross(n2).dot(&e).atan2(l * n1.dot(n2));
                    let q = 0.25 * l * theta;
                    m[i] += q;
                    m[j] += q;
                    (l, theta)
                }),
        );
    }

    fn julicher_forces(&self, x: &[Vec3], kappa: f64, forces: &mut [Vec3]) -> f64 {
        let nv = self.n_vertices;
        let mut fdat = Vec::with_capacity(self.faces.len());
        let mut edat = Vec::with_capacity(self.hinges.len());
        // u holds M_i, then ∂E/∂M_i = 4 M_i / A_i; s holds A_i, then ∂E/∂A_i = −2 M_i²/A_i².
        let mut u = vec![0.0; nv];
        let mut s = vec![0.0; nv];
        self.julicher_sums(x, &mut fdat, &mut edat, &mut u, &mut s);
        let mut energy = 0.0;
        for (ui, si) in u.iter_mut().zip(s.iter_mut()) {
            let mi = *ui;
            energy += 2.0 * mi * mi / *si;
            *ui = 4.0 * mi / *si;
            *si = -2.0 * mi * mi / (*si * *si);
        }
        forces.fill(Vec3::zeros());
        for ((&[i, j, k, l], &[f1, f2]), &(len, theta)) in
            self.hinges.iter().zip(&self.hinge_faces).zip(&edat)
        {
            // ∂E/∂(l_e θ_e) = ¼ (∂E/∂M_i + ∂E/∂M_j).
            let ce = -kappa * 0.25 * (u[i] + u[j]);
            let e = x[j] - x[i];
            let ehat = e / len;
            let (n1, a1) = fdat[f1];
            let (n2, a2) = fdat[f2];
            // Dihedral-angle gradients: opposite vertices move the faces normally.
            let gk = n1 * (-len / (2.0 * a1));
            let gl = n2 * (-len / (2.0 * a2));
            let tk = (x[k] - x[i]).dot(&e) / (len * len);
            let tl = (x[l] - x[i]).dot(&e) / (len * len);
            let gi = -(1.0 - tk) * gk - (1.0 - tl) * gl;
            let gj = -tk * gk - tl * gl;
            forces[i] += ce * (len * gi - theta * ehat);
            forces[j] += ce * (len * gj + theta * ehat);
            forces[k] += ce * len * gk;
            forces[l] += ce * len * gl;
        }
        for (&[a, b, c], &(n, _)) in self.faces.iter().zip(&fdat) {
            let h = -kappa * 0.5 * (s[a] + s[b] + s[c]) / 3.0;
            let (xa, xb, xc) = (&x[a], &x[b], &x[c]);
            forces[a] += h * n.cross(&(xc - xb));
            forces[b] += h * n.cross(&(xa - xc));
            forces[c] += h * n.cross(&(xb - xa));
        }
        energy
    }
}

/// The mixed Voronoi areas of a triangle's corners (Meyer et al. 2003) and, if asked,
/// their gradients `grads[c][v] = ∂A_c/∂x_v` (a): for a non-obtuse triangle
/// `A_c = (|x_c − x_i|² cot θ_j + |x_c − x_j|² cot θ_i)/8` (`i, j` the other corners,
/// `θ` the angles), else half the area to the obtuse corner and a quarter to each other.
/// Continuous at a right angle; its gradient jumps there.
fn voronoi_parts(x: [&Vec3; 3], with_gradients: bool) -> ([f64; 3], [[Vec3; 3]; 3]) {
    let cross = (x[1] - x[0]).cross(&(x[2] - x[0]));
    let twice = cross.norm();
    let n = cross / twice;
    // ∇_v A = ½ n × (x_{v+2} − x_{v+1})
    let grad_area: [Vec3; 3] = [0, 1, 2].map(|v| 0.5 * n.cross(&(x[(v + 2) % 3] - x[(v + 1) % 3])));
    let dots: [f64; 3] = [0, 1, 2].map(|k| (x[(k + 1) % 3] - x[k]).dot(&(x[(k + 2) % 3] - x[k])));
    let mut parts = [0.0; 3];
    let mut grads = [[Vec3::zeros(); 3]; 3];
    if let Some(obtuse) = (0..3).find(|&k| dots[k] < 0.0) {
        for c in 0..3 {
            let share = if c == obtuse { 0.5 } else { 0.25 };
            parts[c] = share * 0.5 * twice;
            if with_gradients {
                grads[c] = grad_area.map(|g| g * share);
            }
        }
        return (parts, grads);
    }
    // cot θ_k = (u·w)/|u × w| with u, w the edges from corner k
    let cot: [f64; 3] = dots.map(|d| d / twice);
    for c in 0..3 {
        let (i, j) = ((c + 1) % 3, (c + 2) % 3);
        let (to_i, to_j) = (x[c] - x[i], x[c] - x[j]);
        parts[c] = (to_i.norm_squared() * cot[j] + to_j.norm_squared() * cot[i]) / 8.0;
    }
    if !with_gradients {
        return (parts, grads);
    }
    let mut dcot = [[Vec3::zeros(); 3]; 3];
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let (u, w) = (x[i] - x[k], x[j] - x[k]);
        let mut ddot = [Vec3::zeros(); 3];
        ddot[i] = w;
        ddot[j] = u;
        ddot[k] = -(u + w);
        for v in 0..3 {
            dcot[k][v] = (ddot[v] * twice - grad_area[v] * (2.0 * dots[k])) / (twice * twice);
        }
    }
    for c in 0..3 {
        let (i, j) = ((c + 1) % 3, (c + 2) % 3);
        let (to_i, to_j) = (x[c] - x[i], x[c] - x[j]);
        let (li, lj) = (to_i.norm_squared(), to_j.norm_squared());
        for v in 0..3 {
            let mut g = dcot[j][v] * li + dcot[i][v] * lj;
            if v == c {
                g += (to_i * cot[j] + to_j * cot[i]) * 2.0;
            } else if v == i {
                g -= to_i * (cot[j] * 2.0);
            } else {
                g -= to_j * (cot[i] * 2.0);
            }
            grads[c][v] = g / 8.0;
        }
    }
    (parts, grads)
}

#[cfg(test)]
mod tests;
