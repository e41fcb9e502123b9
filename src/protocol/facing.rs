//! Local refinement of each membrane where it faces the other during a passage
//! (`pair.refine_levels`, `pair.refine_width`): the close passage's film is resolved by
//! the facing patches' mesh, the rest of each membrane keeps its level.
//!
//! The mesh moves with the membrane's mean velocity and its normal velocity only (plus a
//! weak tangential smoothing), not with the tank-treading material, so a band fixed on
//! the mesh stays where the other membrane passes.

use crate::config::Scene;
use crate::membrane::contact::closest_point_on;
use crate::membrane::Vesicle;
use crate::mesh::patch::Patch;
use crate::mesh::refine::refine_marked;
use crate::mesh::{MeshError, Vec3};

/// The directions in which membrane `index` sees the other during a passage that starts
/// at `R12 = r12` with `r12.x < 0` and ends at `R12.x > 0`: the half great circle from
/// −x̂ through the transverse offset `ê⊥ = (0, y, z)/|(0, y, z)|` to +x̂ for membrane 1
/// (C1 sees C2 along R12), through −ê⊥ for membrane 2.
#[derive(Debug, Clone, Copy)]
pub struct FacingPath {
    transverse: Vec3,
}

impl FacingPath {
    /// The path of membrane `index` (0 or 1); `None` if `r12` has no transverse part.
    pub fn new(r12: Vec3, index: usize) -> Option<Self> {
        let across = Vec3::new(0.0, r12.y, r12.z).try_normalize(1e-12)?;
        let sign = if index == 0 { 1.0 } else { -1.0 };
        Some(Self {
            transverse: across * sign,
        })
    }

    /// The angle (rad) between the unit direction `d` and the nearest point of the path.
    pub fn angle(&self, d: &Vec3) -> f64 {
        let normal = Vec3::x().cross(&self.transverse);
        let off_plane = d.dot(&normal);
        let in_plane = d - normal * off_plane;
        if in_plane.dot(&self.transverse) >= 0.0 {
            off_plane.abs().min(1.0).asin()
        } else {
            d.x.abs().min(1.0).acos()
        }
    }
}

/// `vesicle` with `levels` passes of red–green refinement of its faces whose centroid,
/// seen from the vesicle's centroid, lies within `width` degrees of `path`; each pass
/// after the first narrows the band by two of the edges it splits, so that its closure
/// stays inside the band the pass before refined. New vertices sit on the curved patches
/// of the vertex normals and take the mean tension of their edge's ends. Then the new
/// vertices and their old neighbours are smoothed on the coarse mesh's curved patches
/// ([`smooth_on_surface`], [`SMOOTHING_SWEEPS`] sweeps), which removes the split
/// triangles' obtuse angles; the
/// reference area and volume become the refined mesh's.
pub fn refine_facing(
    vesicle: &Vesicle,
    path: FacingPath,
    levels: u32,
    width: f64,
) -> Result<Vesicle, MeshError> {
    let mut v = vesicle.clone();
    let old = v.mesh.n_vertices();
    let mut half_width = width.to_radians();
    for pass in 0..levels {
        let g = v.geometry();
        if pass > 0 {
            half_width -= 2.0 * g.fine_edge / g.equivalent_radius();
        }
        let positions = &v.mesh.positions;
        let marked: Vec<bool> = v
            .mesh
            .topology
            .faces
            .iter()
            .map(|f| {
                let centre = (positions[f[0]] + positions[f[1]] + positions[f[2]]) / 3.0;
                (centre - g.centroid)
                    .try_normalize(1e-12)
                    .is_some_and(|d| path.angle(&d) < half_width)
            })
            .collect();
        let refined = refine_marked(&v.mesh, &g.vertex_normals, &marked)?;
        let tension = refined.interpolate(&v.tension);
        v = Vesicle::new(refined.mesh);
        v.tension = tension;
    }
    if v.mesh.n_vertices() > old {
        let topology = v.mesh.topology.clone();
        let moved: Vec<bool> = (0..v.mesh.n_vertices())
            .map(|i| i >= old || topology.neighbors(i).iter().any(|&j| j >= old))
            .collect();
        let surface = CurvedSurface::of(vesicle);
        smooth_on_surface(&mut v.mesh, &moved, &surface, SMOOTHING_SWEEPS);
        let tension = std::mem::take(&mut v.tension);
        v = Vesicle::new(v.mesh);
        v.tension = tension;
    }
    Ok(v)
}

/// Sweeps of [`smooth_on_surface`] after a refinement: on a level-3 sphere refined once,
/// with `bending_scheme = "voronoi_cotangent"`, five took the spurious swimming speed
/// the split triangles give the bending force at rest from 0.13 to 0.075 κ/(η a²); the
/// rest is the patches' own 1e-4 a error (on the sphere itself: 2.8e-3;
/// docs/near-contact.md).
pub const SMOOTHING_SWEEPS: usize = 5;

/// The curved patches ([`Patch::curved`]) of a mesh's faces with its vertex normals: the
/// smooth surface a refinement's new vertices are placed on, and smoothed back onto.
pub struct CurvedSurface {
    mesh: crate::mesh::Mesh,
    normals: Vec<Vec3>,
}

impl CurvedSurface {
    /// The surface of `vesicle`'s mesh.
    pub fn of(vesicle: &Vesicle) -> Self {
        Self {
            mesh: vesicle.mesh.clone(),
            normals: vesicle.geometry().vertex_normals,
        }
    }

    /// The point of the surface nearest `x`, near enough: on the patch of the flat
    /// triangle closest to `x`, at that closest point's barycentric coordinates; `x`
    /// itself if no vertex lies within a unit length.
    pub fn project(&self, x: Vec3) -> Vec3 {
        let (p, t) = (&self.mesh.positions, &self.mesh.topology);
        closest_point_on(p, t, x, 1.0).map_or(x, |(_, f, b)| {
            let face = t.faces[f];
            Patch::curved(face.map(|i| p[i]), face.map(|i| self.normals[i])).point(&b)
        })
    }
}

/// `sweeps` Jacobi sweeps of half the umbrella step over the vertices with `moved[i]`,
/// each put back on `surface`: `x_i ← proj(x_i + ½ (x̄_i − x_i))`, `x̄_i` the mean of its
/// neighbours. Moving off the surface, even at second order in the step, is what a
/// bending force on an edge a quarter the size resolves: tangential steps alone leave a
/// refined sphere swimming at 0.16 κ/(η a²).
pub fn smooth_on_surface(
    mesh: &mut crate::mesh::Mesh,
    moved: &[bool],
    surface: &CurvedSurface,
    sweeps: usize,
) {
    let topology = mesh.topology.clone();
    for _ in 0..sweeps {
        let p = mesh.positions.clone();
        for (i, x) in mesh.positions.iter_mut().enumerate() {
            if !moved[i] {
                continue;
            }
            let nb = topology.neighbors(i);
            let mean = nb.iter().map(|&j| p[j]).sum::<Vec3>() / nb.len() as f64;
            *x = surface.project(p[i] + (mean - p[i]) * 0.5);
        }
    }
}

/// The warning a run with `pair.refine_levels > 0` prints and logs: the refinement does
/// not yet converge the passage (docs/near-contact.md, "Local refinement of the facing
/// patches").
pub fn refinement_warning(scene: &Scene) -> Option<String> {
    let levels = scene.pair.refine_levels;
    (levels > 0).then(|| format!("pair.refine_levels = {levels} is experimental: alone in shear, a vesicle refined on one side drifts across the flow at a rate that falls as the square of its coarse edge (0.11 κ/(η a²) at level 3 refined once, Ca = 50), and that moved Δy of the typical pair by +6 %; see docs/near-contact.md, \"Local refinement of the facing patches\""))
}

#[cfg(test)]
mod tests {
    use super::{refine_facing, FacingPath};
    use crate::membrane::Vesicle;
    use crate::mesh::{icosphere, Vec3};

    #[test]
    fn the_path_runs_from_behind_through_the_offset_to_ahead() {
        let path = FacingPath::new(Vec3::new(-10.0, 0.5, 0.0), 0).expect("offset");
        for (d, angle) in [
            (Vec3::x(), 0.0),
            (-Vec3::x(), 0.0),
            (Vec3::y(), 0.0),
            (-Vec3::y(), std::f64::consts::FRAC_PI_2),
            (Vec3::z(), std::f64::consts::FRAC_PI_2),
        ] {
            assert!((path.angle(&d) - angle).abs() < 1e-12, "{d:?}");
        }
        let other = FacingPath::new(Vec3::new(-10.0, 0.5, 0.0), 1).expect("offset");
        assert!(other.angle(&-Vec3::y()).abs() < 1e-12);
        assert!(FacingPath::new(Vec3::new(-10.0, 0.0, 0.0), 0).is_none());
    }

    /// Two levels on a level-2 sphere: more vertices, all of them in the band, the
    /// finest edge a quarter of the coarse one, the tension carried over and the area
    /// closer to the sphere's 4π than the coarse mesh's.
    #[test]
    fn refining_the_facing_band_keeps_the_vesicle_and_its_tension() {
        let mut v = Vesicle::new(icosphere(2).expect("icosphere"));
        v.tension = vec![0.25; v.mesh.n_vertices()];
        let path = FacingPath::new(Vec3::new(-10.0, 0.5, 0.0), 0).expect("offset");
        let refined = refine_facing(&v, path, 2, 40.0).expect("refined");
        let (g0, g) = (v.geometry(), refined.geometry());
        let n0 = v.mesh.n_vertices();
        assert!(refined.mesh.n_vertices() > n0);
        for p in &refined.mesh.positions[n0..] {
            assert!(path.angle(&p.normalize()) < 50f64.to_radians());
        }
        assert!(refined.tension.iter().all(|t| (t - 0.25).abs() < 1e-15));
        assert!((g.fine_edge / g0.mean_edge - 0.25).abs() < 0.03);
        let sphere = 4.0 * std::f64::consts::PI;
        assert!((g.area - sphere).abs() < (g0.area - sphere).abs());
        assert_eq!(refined.reference_area, g.area);
    }
}
