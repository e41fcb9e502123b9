//! The near-singular rule: a triangle close to a target (on another membrane, or on the
//! target's own two-ring) is integrated by adaptive subdivision and the point rule's share
//! of it subtracted. Distances in a.

use super::blocks::{merge_blocks, stokeslet};
use super::{QuadratureOptions, SurfaceRef};
use crate::mesh::geometry::point_triangle_distance;
use crate::mesh::patch::Patch;
use crate::mesh::Vec3;
use nalgebra::Matrix3;

/// Near-singular corrections for a target at `x` from the triangles of `other` closer
/// than the cut's reach (`point_sources`: where the point rule puts `other`'s nodal
/// forces); returns local source indices and the number of triangles treated.
pub(super) fn near_blocks(
    x: Vec3,
    other: &SurfaceRef,
    point_sources: &[Vec3],
    bounds: &FaceBounds,
    cut: Cut,
    refine: Subdivision,
) -> (Vec<(usize, Matrix3<f64>)>, usize) {
    let reach = cut.reach();
    let mut out: Vec<(usize, Matrix3<f64>)> = Vec::new();
    if (x - bounds.centre).norm() > bounds.radius + reach {
        return (out, 0);
    }
    let mut count = 0;
    for (f, (c, size)) in bounds.faces.iter().enumerate() {
        let lim = size + reach;
        if (x - c).norm_squared() > lim * lim {
            continue;
        }
        if face_block(x, other, point_sources, f, cut, refine, &mut out) {
            count += 1;
        }
    }
    (out, count)
}

/// Bounding spheres of a surface and of each of its faces (centroid, circumradius about
/// the centroid), for quick rejection in the near-field search.
pub(super) struct FaceBounds {
    centre: Vec3,
    radius: f64,
    faces: Vec<(Vec3, f64)>,
}

impl FaceBounds {
    pub(super) fn new(surf: &SurfaceRef) -> Self {
        let centre = surf.geometry.centroid;
        let radius = surf
            .positions
            .iter()
            .map(|p| (p - centre).norm())
            .fold(0.0, f64::max);
        let faces = surf
            .topology
            .faces
            .iter()
            .map(|face| {
                let c = face.map(|v| surf.positions[v]);
                let m = (c[0] + c[1] + c[2]) / 3.0;
                let size = c.iter().map(|p| (p - m).norm()).fold(0.0, f64::max);
                (m, size)
            })
            .collect();
        Self {
            centre,
            radius,
            faces,
        }
    }
}

/// Own-surface near-singular corrections for vertex `i` from the triangles touching its
/// one-ring neighbours but not `i` itself (its two-ring), when closer than `reach`.
pub(super) fn own_near_blocks(
    surf: &SurfaceRef,
    i: usize,
    reach: f64,
    refine: Subdivision,
) -> Vec<(usize, Matrix3<f64>)> {
    let topo = surf.topology;
    let mut faces: Vec<usize> = topo
        .neighbors(i)
        .iter()
        .flat_map(|&j| topo.vertex_faces(j).iter().copied())
        .filter(|&f| !topo.faces[f].contains(&i))
        .collect();
    faces.sort_unstable();
    faces.dedup();
    let mut out = Vec::new();
    for f in faces {
        face_block(
            surf.positions[i],
            surf,
            surf.positions,
            f,
            Cut::Sharp(reach),
            refine,
            &mut out,
        );
    }
    out
}

/// How [`adaptive_face`] refines: at most `depth` halvings, until a sub-triangle is
/// `ratio` times its size away from the target; over curved patches or flat triangles.
#[derive(Debug, Clone, Copy)]
pub(super) struct Subdivision {
    depth: u32,
    ratio: f64,
    curved: bool,
}

impl Subdivision {
    pub(super) fn of(options: &QuadratureOptions) -> Self {
        Self {
            depth: options.max_subdivision,
            ratio: options.subdivision_ratio,
            curved: options.curved_near_field,
        }
    }
}

/// Which part of the kernel a near-singular correction replaces: all of it on the
/// triangles within a distance (a), or its windowed part `χ(r/R) G` within radius `R`.
#[derive(Debug, Clone, Copy)]
pub(super) enum Cut {
    Sharp(f64),
    Window(f64),
}

impl Cut {
    /// The cut between two membranes whose larger mean edge is `edge` (a): the window's
    /// when `window_edges` is set, else `near_field_edges`; `None` when that is 0.
    pub(super) fn between_membranes(options: &QuadratureOptions, edge: f64) -> Option<Cut> {
        if options.window_edges > 0.0 {
            Some(Cut::Window(options.window_edges * edge))
        } else {
            (options.near_field_edges > 0.0).then_some(Cut::Sharp(options.near_field_edges * edge))
        }
    }

    /// The distance (a) beyond which a triangle gets no correction.
    fn reach(self) -> f64 {
        match self {
            Cut::Sharp(d) | Cut::Window(d) => d,
        }
    }

    /// The window's radius (a), if any.
    fn window_radius(self) -> Option<f64> {
        match self {
            Cut::Sharp(_) => None,
            Cut::Window(r) => Some(r),
        }
    }
}

/// Adds to `out` the near-singular correction of triangle `f` of `surf` for a target at
/// `x`, if the triangle is within the cut's distance; returns whether it was. The
/// triangle is integrated by [`adaptive_face`] (refined as `refine` says) over the flat
/// triangle or its [`Patch::curved`] surface, and the point rule's share of it (a third
/// of its area at each corner's `point_sources` entry) subtracted; under a window both
/// with the windowed kernel.
fn face_block(
    x: Vec3,
    surf: &SurfaceRef,
    point_sources: &[Vec3],
    f: usize,
    cut: Cut,
    refine: Subdivision,
    out: &mut Vec<(usize, Matrix3<f64>)>,
) -> bool {
    let reach = cut.reach();
    let radius = cut.window_radius();
    let face = surf.topology.faces[f];
    let c = face.map(|v| surf.positions[v]);
    let centroid = (c[0] + c[1] + c[2]) / 3.0;
    let size = (c[0] - centroid)
        .norm()
        .max((c[1] - centroid).norm())
        .max((c[2] - centroid).norm());
    if (x - centroid).norm() - size > reach {
        return false;
    }
    let d = point_triangle_distance(x, c[0], c[1], c[2]);
    if d > reach {
        return false;
    }
    let mut w = [Matrix3::zeros(); 3];
    integrate_face(x, surf, f, radius, refine, &mut w);
    let af = surf.geometry.face_areas[f];
    let mut blocks = Vec::with_capacity(3);
    for v in 0..3 {
        let r = x - point_sources[face[v]];
        let share = radius.map_or(1.0, |radius| window(r.norm() / radius));
        blocks.push((
            face[v],
            (w[v] * af - stokeslet(r) * (share * af / 3.0)) / surf.geometry.vertex_areas[face[v]],
        ));
    }
    merge_blocks(out, blocks);
    true
}

/// Where [`adaptive_face`] refines for a target at `x`: until a sub-triangle is `ratio`
/// times its size away from `x`.
struct AdaptiveRule {
    x: Vec3,
    ratio: f64,
}

/// `w_v += ∫_T K(y) φ_v(y) dA / A_face` over the sub-triangle `T` of the face's
/// `patch`, given by the barycentric coordinates of its corners (`fraction` of the
/// face's area; `φ_v` the face's linear hat functions; `K` the Stokeslet `G(x − y)`, or
/// its windowed part). A sub-triangle is split in four until its distance from `x` is
/// at least `ratio` times its size (centroid to farthest corner), or `depth` halvings
/// are used up, and is then integrated by the degree-2
/// three-point rule: the refinement concentrates where the target is, O(log(size/d))
/// levels of a few sub-triangles each instead of a uniform `4^level` grid. On a curved
/// patch the weights are the flat triangle's (its area element is the flat one to
/// O(h²)), so that the patch carries the same nodal forces as the point rule.
fn adaptive_face(
    rule: &AdaptiveRule,
    kernel: &impl Fn(Vec3) -> Matrix3<f64>,
    patch: &Patch,
    corners: [[f64; 3]; 3],
    fraction: f64,
    depth: u32,
    w: &mut [Matrix3<f64>; 3],
) {
    let x = rule.x;
    let point = |b: &[f64; 3]| patch.point(b);
    let p = corners.map(|b| point(&b));
    let m = (p[0] + p[1] + p[2]) / 3.0;
    let size = (p[0] - m)
        .norm()
        .max((p[1] - m).norm())
        .max((p[2] - m).norm());
    // |x − m| ± size bracket the distance: the exact one only when they straddle ratio·size
    let centre_distance = (x - m).norm();
    let needed = rule.ratio * size;
    let far = centre_distance - size >= needed
        || (centre_distance >= needed && point_triangle_distance(x, p[0], p[1], p[2]) >= needed);
    if depth == 0 || far {
        let mix = |a: f64, b: f64, e: f64| -> [f64; 3] {
            [0, 1, 2].map(|k| a * corners[0][k] + b * corners[1][k] + e * corners[2][k])
        };
        let (hi, lo) = (2.0 / 3.0, 1.0 / 6.0);
        for bary in [mix(hi, lo, lo), mix(lo, hi, lo), mix(lo, lo, hi)] {
            let k = kernel(point(&bary)) * (fraction / 3.0);
            for v in 0..3 {
                w[v] += k * bary[v];
            }
        }
        return;
    }
    let mid = |a: usize, b: usize| [0, 1, 2].map(|k| 0.5 * (corners[a][k] + corners[b][k]));
    let (m01, m12, m20) = (mid(0, 1), mid(1, 2), mid(2, 0));
    let quarter = 0.25 * fraction;
    for sub in [
        [corners[0], m01, m20],
        [m01, corners[1], m12],
        [m20, m12, corners[2]],
        [m01, m12, m20],
    ] {
        adaptive_face(rule, kernel, patch, sub, quarter, depth - 1, w);
    }
}

/// The smooth window of the partition of unity, `χ(s) = 1 − ψ(s)` with
/// `ψ(s) = 1 / (1 + exp(1/s − 1/(1 − s)))` on (0, 1), 1 below and 0 above: C^∞, so the
/// far part `(1 − χ(r/R)) G` of the Stokeslet is smooth everywhere and the point rule
/// integrates it to the mesh's own O(h²), with no first-order term from a sharp cut.
pub(super) fn window(s: f64) -> f64 {
    if s <= 0.0 {
        1.0
    } else if s >= 1.0 {
        0.0
    } else {
        1.0 - 1.0 / (1.0 + (1.0 / s - 1.0 / (1.0 - s)).exp())
    }
}

/// Adds to `w` (per corner of face `f`, weights over the face's area as in
/// [`adaptive_face`]) the integral of the Stokeslet `G(x − y)`, windowed by
/// `χ(|x − y|/radius)` when there is a `radius`, times each corner's hat function over
/// the face (flat, or its curved patch). The window needs no finer pieces: with pieces
/// of a window radius over 8 instead of the rule's own, the corrected velocity of a
/// level-3 or level-4 sphere moves by 3e-5 of itself, against the mesh's 1e-3.
pub(super) fn integrate_face(
    x: Vec3,
    surf: &SurfaceRef,
    f: usize,
    radius: Option<f64>,
    refine: Subdivision,
    w: &mut [Matrix3<f64>; 3],
) {
    let face = surf.topology.faces[f];
    let c = face.map(|v| surf.positions[v]);
    let patch = if refine.curved {
        Patch::curved(c, face.map(|v| surf.geometry.vertex_normals[v]))
    } else {
        Patch::flat(c)
    };
    let corners = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let rule = AdaptiveRule {
        x,
        ratio: refine.ratio,
    };
    match radius {
        Some(radius) => {
            let kernel = |y: Vec3| stokeslet(x - y) * window((x - y).norm() / radius);
            adaptive_face(&rule, &kernel, &patch, corners, 1.0, refine.depth, w);
        }
        None => {
            let kernel = |y: Vec3| stokeslet(x - y);
            adaptive_face(&rule, &kernel, &patch, corners, 1.0, refine.depth, w);
        }
    }
}
