//! The Stokes single-layer operator on one or more membranes in free space.
//!
//! For nodal forces `F_j` (κ/a; the force density is `f_j = F_j / A_j` with `A_j` the
//! dual area) the velocity at vertex `i` is
//!
//! ```text
//! u_i = Σ_{j≠i} G(x_i − x_j) F_j  +  Σ_v B_iv F_v  −  (f_i·n_i) S_h[n]_i,
//! G(r) = (1/8πη)(I/|r| + r rᵀ/|r|³)
//! ```
//!
//! The first term is the vertex (trapezoid-like) rule, evaluated by the direct kernel of
//! [`kernel`]. `B` holds sparse 3×3 corrections: on the triangles around the target the
//! point rule is replaced by a Duffy-transformed Gauss rule on the linearly interpolated
//! density (the 1/r singularity is integrated exactly); for sources on *another* membrane
//! closer than `near_field_edges` mean edge lengths, by an adaptively subdivided rule.
//! The last term subtracts the singularity with `∫ G·n dA = 0` on the target's own closed
//! surface: `S_h[n]_i` is the discrete operator applied to the normal field, which would
//! vanish for exact quadrature. Between membranes the point rule can place each nodal
//! force at its vertex's hat centroid `x̃_j` instead of `x_j` ([`CouplingPoints`]).
//! Velocities in κ/(η a²), η = 1.

pub mod far;
pub mod kernel;
pub mod mixed;
pub mod quadrature;

use crate::mesh::geometry::{hat_centroids, point_triangle_distance, Geometry};
use crate::mesh::{Topology, Vec3};
use far::Hierarchy;
use kernel::{stokeslet_sum, Soa};
use mixed::stokeslet_sum_mixed;
use nalgebra::Matrix3;
use quadrature::{duffy_rule, map_point, TrianglePoint};
use rayon::prelude::*;
use std::borrow::Cow;

/// The free-space Stokeslet tensor `G(r) = (1/8π)(I/|r| + r rᵀ/|r|³)` (η = 1).
pub fn stokeslet(r: Vec3) -> Matrix3<f64> {
    let d = r.norm();
    let c = 1.0 / (8.0 * std::f64::consts::PI * d);
    Matrix3::identity() * c + r * r.transpose() * (c / (d * d))
}

/// One membrane as the operator sees it.
#[derive(Clone, Copy)]
pub struct SurfaceRef<'a> {
    pub topology: &'a Topology,
    pub positions: &'a [Vec3],
    pub geometry: &'a Geometry,
}

/// Quadrature settings of the single layer.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadratureOptions {
    /// Gauss points per direction of the Duffy rule on the target's own triangles.
    pub duffy_order: usize,
    /// A source triangle on another membrane closer than this many mean edge lengths to
    /// a target gets the subdivided rule (0 disables the near-singular treatment).
    pub near_field_edges: f64,
    /// Triangles of the target's own membrane closer than this many mean edge lengths
    /// (beyond the target's own one-ring, which gets the Duffy rule) also get the
    /// subdivided rule: the point rule's O(h) error comes mostly from them.
    pub own_near_edges: f64,
    /// Most halvings of a near-singular triangle's adaptive subdivision (sub-triangles
    /// down to 2^-level of its size where the target is closest).
    pub max_subdivision: u32,
    /// A sub-triangle of the adaptive subdivision is split until its distance from the
    /// target is at least this many times its size (centroid to farthest corner), ≥ 1:
    /// the rule's error falls with it at an observed order of 2 to 5 (docs/near-contact.md).
    pub subdivision_ratio: f64,
    /// Subtract `(f_i·n_i) S_h[n]_i` (the `∫ G·n = 0` identity).
    pub subtract_normal: bool,
    /// Arithmetic of the vertex-rule point sum in [`SingleLayer::apply`] (the sparse
    /// corrections are always `f64`).
    pub precision: SumPrecision,
    /// Where the point rule between different membranes places the nodal forces.
    pub coupling_points: CouplingPoints,
}

/// Source points of the point rule between different membranes (a membrane's own sum
/// always uses its vertices, which its singular corrections are built around). Measured
/// in docs/solver-core.md: on smooth tractions and uniform tension of fresh meshes the
/// vertices are 1.3–2× more accurate; on the relaxed vesicle's own forces neither
/// placement is better at every probe (examples/coupling_points); Δy at y0 = 1.5 a has
/// level 3 within 0.3 % of level 4 with the hat centroids, 2.8 % with the vertices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CouplingPoints {
    /// Each nodal force at its vertex.
    #[default]
    Vertex,
    /// Each nodal force at its vertex's hat centroid ([`crate::mesh::geometry::hat_centroids`]):
    /// the far field then has the first moment of a force density `F_j φ_j / A_j`.
    HatCentroid,
}

/// Arithmetic of the direct point sum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SumPrecision {
    /// Every pair in `f64` ([`kernel::stokeslet_sum`]).
    #[default]
    F64,
    /// Pairs in `f32` about per-membrane origins, sums in `f64`
    /// ([`mixed::stokeslet_sum_mixed`]): about 1.8× faster, ≈ 1e-7 relative error.
    Mixed,
}

impl Default for QuadratureOptions {
    fn default() -> Self {
        Self {
            duffy_order: 4,
            near_field_edges: 3.0,
            own_near_edges: 2.0,
            max_subdivision: 5,
            subdivision_ratio: 2.0,
            subtract_normal: true,
            precision: SumPrecision::F64,
            coupling_points: CouplingPoints::Vertex,
        }
    }
}

type Block = (usize, Matrix3<f64>);
type Blocks = Vec<Vec<Block>>;

/// The part of the operator that depends only on one membrane's own shape: the singular
/// and two-ring corrections and `S_h[n]`. Invariant under translation, so it can be
/// reused while the shape is steady (see [`SelfQuadrature::drift`]).
#[derive(Debug, Clone)]
pub struct SelfQuadrature {
    /// Corrections, local source indices.
    blocks: Blocks,
    /// `S_h[n A]` over the own surface (zero if the subtraction is off).
    normal_residual: Vec<Vec3>,
    /// Vertex positions relative to the centroid when built.
    body_positions: Vec<Vec3>,
    mean_edge: f64,
}

impl SelfQuadrature {
    /// Builds the self corrections of one membrane (about half a kernel sum of work).
    pub fn new(surf: &SurfaceRef, options: &QuadratureOptions) -> Self {
        let duffy = duffy_rule(options.duffy_order);
        let blocks: Blocks = (0..surf.positions.len())
            .into_par_iter()
            .map(|i| self_row(surf, i, &duffy, options))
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

/// The self corrections of target `i`: singular (Duffy) on its own triangles, plus the
/// near-singular rule on its two-ring within `own_near_edges` mean edges.
fn self_row(
    surf: &SurfaceRef,
    i: usize,
    duffy: &[TrianglePoint],
    options: &QuadratureOptions,
) -> Vec<Block> {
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

/// Where membrane `t`'s nodal forces act on the other membranes: its hat centroids when
/// they were computed (`hat_centroids[t]`, [`CouplingPoints::HatCentroid`]), else its
/// `vertices`.
fn coupling_source_of<'a>(
    hat_centroids: &'a [Vec<Vec3>],
    t: usize,
    vertices: &'a [Vec3],
) -> &'a [Vec3] {
    hat_centroids.get(t).map_or(vertices, Vec::as_slice)
}

/// Matrix-free single-layer operator over all membranes of a scene (global vertex
/// numbering: surface `s` occupies `offsets[s]..offsets[s + 1]`).
pub struct SingleLayer<'q> {
    offsets: Vec<usize>,
    points: Soa,
    normals: Vec<Vec3>,
    areas: Vec<f64>,
    /// Each surface's self corrections (local indices), borrowed from the caller's cache
    /// when reused from step to step.
    own: Vec<Cow<'q, SelfQuadrature>>,
    /// Near-singular corrections from other surfaces (global indices).
    cross_blocks: Blocks,
    /// `S_h[n A]_i` over the own surface; zero if the subtraction is off.
    normal_residual: Vec<Vec3>,
    subtract: bool,
    precision: SumPrecision,
    /// Number of (target, source triangle) pairs given the near-singular rule.
    pub near_pairs: usize,
    /// Each membrane's vertices, for the per-membrane sums of the far coupling.
    surface_points: Vec<Vec<Vec3>>,
    /// With hat-centroid coupling, each membrane's source points as other membranes see
    /// it; empty with the vertices (then [`SingleLayer::coupling_source`] gives them).
    coupling_sources: Vec<Vec<Vec3>>,
    /// With hat-centroid coupling and more than one membrane: per target membrane `s`,
    /// the sources of its point sum (its own vertices, the other membranes' coupling
    /// sources), in global order; empty otherwise.
    sources_seen_by: Vec<Soa>,
    /// Set by [`SingleLayer::use_far_coupling`]: the membranes' coarser levels, through
    /// which different membranes then interact.
    far: Option<&'q [Hierarchy]>,
}

impl SingleLayer<'static> {
    /// Builds the operator for the current geometry, self corrections included.
    pub fn new(surfaces: &[SurfaceRef], options: &QuadratureOptions) -> Self {
        let own: Vec<Cow<'static, SelfQuadrature>> = surfaces
            .iter()
            .map(|s| Cow::Owned(SelfQuadrature::new(s, options)))
            .collect();
        SingleLayer::build(surfaces, own, options)
    }
}

impl<'q> SingleLayer<'q> {
    /// Builds the operator from (possibly reused) self corrections, borrowed for the
    /// operator's lifetime; the near-singular corrections between membranes are always
    /// recomputed.
    pub fn with_self_quadrature(
        surfaces: &[SurfaceRef],
        own: &[&'q SelfQuadrature],
        options: &QuadratureOptions,
    ) -> Self {
        SingleLayer::build(
            surfaces,
            own.iter().map(|q| Cow::Borrowed(*q)).collect(),
            options,
        )
    }

    fn build(
        surfaces: &[SurfaceRef],
        own: Vec<Cow<'q, SelfQuadrature>>,
        options: &QuadratureOptions,
    ) -> Self {
        assert_eq!(surfaces.len(), own.len());
        let mut offsets = vec![0];
        for s in surfaces {
            offsets.push(offsets.last().copied().unwrap_or(0) + s.positions.len());
        }
        let all_pos: Vec<Vec3> = surfaces
            .iter()
            .flat_map(|s| s.positions.iter().copied())
            .collect();
        let normals: Vec<Vec3> = surfaces
            .iter()
            .flat_map(|s| s.geometry.vertex_normals.iter().copied())
            .collect();
        let areas: Vec<f64> = surfaces
            .iter()
            .flat_map(|s| s.geometry.vertex_areas.iter().copied())
            .collect();
        let mut normal_residual = Vec::with_capacity(all_pos.len());
        for (s, q) in own.iter().enumerate() {
            assert_eq!(q.blocks.len(), surfaces[s].positions.len());
            normal_residual.extend(q.normal_residual.iter().copied());
        }
        // with the vertices everywhere one sum over all pairs serves every membrane
        let shifted = options.coupling_points == CouplingPoints::HatCentroid && surfaces.len() > 1;
        let coupling_sources: Vec<Vec<Vec3>> = if shifted {
            surfaces
                .iter()
                .map(|s| hat_centroids(s.topology, s.positions, s.geometry))
                .collect()
        } else {
            Vec::new()
        };
        let source_of = |t: usize| coupling_source_of(&coupling_sources, t, surfaces[t].positions);
        let sources_seen_by: Vec<Soa> = if shifted {
            (0..surfaces.len())
                .map(|s| {
                    let seen: Vec<Vec3> = (0..surfaces.len())
                        .flat_map(|t| {
                            if t == s {
                                surfaces[t].positions.iter()
                            } else {
                                source_of(t).iter()
                            }
                        })
                        .copied()
                        .collect();
                    Soa::from_vec3(&seen)
                })
                .collect()
        } else {
            Vec::new()
        };
        let refine = Subdivision::of(options);
        let mut cross_blocks: Blocks = vec![Vec::new(); all_pos.len()];
        let mut near_pairs = 0;
        if options.near_field_edges > 0.0 && surfaces.len() > 1 {
            for (s, surf) in surfaces.iter().enumerate() {
                for (t, other) in surfaces.iter().enumerate() {
                    if s == t {
                        continue;
                    }
                    let reach = options.near_field_edges
                        * other.geometry.mean_edge.max(surf.geometry.mean_edge);
                    let bounds = FaceBounds::new(other);
                    let point_sources = source_of(t);
                    let results: Vec<(Vec<Block>, usize)> = (0..surf.positions.len())
                        .into_par_iter()
                        .map(|i| {
                            near_blocks(
                                surf.positions[i],
                                other,
                                point_sources,
                                &bounds,
                                reach,
                                refine,
                            )
                        })
                        .collect();
                    for (i, (list, count)) in results.into_iter().enumerate() {
                        near_pairs += count;
                        cross_blocks[offsets[s] + i]
                            .extend(list.into_iter().map(|(v, m)| (v + offsets[t], m)));
                    }
                }
            }
        }
        Self {
            offsets,
            points: Soa::from_vec3(&all_pos),
            normals,
            areas,
            own,
            cross_blocks,
            normal_residual,
            subtract: options.subtract_normal,
            precision: options.precision,
            near_pairs,
            surface_points: surfaces.iter().map(|s| s.positions.to_vec()).collect(),
            coupling_sources,
            sources_seen_by,
            far: None,
        }
    }

    /// Where membrane `t`'s nodal forces act on the other membranes ([`CouplingPoints`]).
    fn coupling_source(&self, t: usize) -> &[Vec3] {
        coupling_source_of(&self.coupling_sources, t, &self.surface_points[t])
    }

    /// Total number of vertices over all surfaces.
    pub fn len(&self) -> usize {
        self.areas.len()
    }

    /// True if there are no surfaces.
    pub fn is_empty(&self) -> bool {
        self.areas.is_empty()
    }

    /// Vertex range of surface `s` in the global numbering.
    pub fn range(&self, s: usize) -> std::ops::Range<usize> {
        self.offsets[s]..self.offsets[s + 1]
    }

    /// `S_h[n]` residual (velocity the discrete operator gives a unit normal force
    /// density, which should be zero): a measure of quadrature error.
    pub fn normal_residual(&self) -> &[Vec3] {
        &self.normal_residual
    }

    /// From now on, different membranes interact through the forces gathered onto their
    /// next coarser levels ([`far`]: a quarter of the cross sums) instead of the vertex rule;
    /// the self terms are unchanged. For membranes far apart only: there must be no
    /// near-singular corrections between them (a broken invariant otherwise).
    pub fn use_far_coupling(&mut self, hierarchies: &'q [Hierarchy]) {
        assert_eq!(hierarchies.len(), self.offsets.len() - 1);
        assert_eq!(self.near_pairs, 0, "far coupling with near-singular pairs");
        assert!(hierarchies.iter().all(|h| h.depth() >= 1));
        self.far = Some(hierarchies);
    }

    /// Whether [`SingleLayer::use_far_coupling`] is in effect.
    pub fn far_coupling(&self) -> bool {
        self.far.is_some()
    }

    /// Estimated largest velocity error (κ/(η a²)) of the far coupling for the nodal
    /// forces `forces`, over all ordered pairs of membranes
    /// ([`Hierarchy::coupling_error`]); `None` unless every membrane has two coarser levels.
    pub fn far_coupling_error(&self, hierarchies: &[Hierarchy], forces: &[Vec3]) -> Option<f64> {
        if hierarchies.len() != self.offsets.len() - 1 || hierarchies.iter().any(|h| h.depth() < 2)
        {
            return None;
        }
        let mut worst: f64 = 0.0;
        for s in 0..hierarchies.len() {
            for (t, ht) in hierarchies.iter().enumerate() {
                if s != t {
                    worst = worst.max(ht.coupling_error(
                        self.coupling_source(t),
                        &forces[self.range(t)],
                        &self.surface_points[s],
                    ));
                }
            }
        }
        Some(worst)
    }

    /// The point-rule part `Σ_{j≠i} G(x_i − y_j) F_j` at every vertex (`y_j` the vertex on
    /// the target's own membrane, the coupling source on another): one sum over all pairs
    /// (per target membrane when there are several), or with the far coupling
    /// per-membrane sums plus the coarse cross terms.
    fn point_sum(&self, forces: &[Vec3]) -> Vec<Vec3> {
        let groups: Vec<_> = (0..self.offsets.len() - 1).map(|s| self.range(s)).collect();
        let Some(hierarchies) = self.far else {
            let f = Soa::from_vec3(forces);
            let sum = |targets: &Soa, sources: &Soa| {
                let mut u = Soa::zeros(targets.len());
                match self.precision {
                    SumPrecision::F64 => stokeslet_sum(targets, sources, &f, &mut u),
                    SumPrecision::Mixed => {
                        stokeslet_sum_mixed(targets, sources, &f, &groups, &mut u)
                    }
                }
                u.to_vec3()
            };
            if self.sources_seen_by.is_empty() {
                return sum(&self.points, &self.points);
            }
            return self
                .sources_seen_by
                .iter()
                .enumerate()
                .flat_map(|(s, sources)| sum(&Soa::from_vec3(&self.surface_points[s]), sources))
                .collect();
        };
        let mut out = Vec::with_capacity(self.len());
        for (s, range) in groups.iter().enumerate() {
            let p = Soa::from_vec3(&self.surface_points[s]);
            let f = Soa::from_vec3(&forces[range.clone()]);
            let mut u = Soa::zeros(range.len());
            match self.precision {
                SumPrecision::F64 => stokeslet_sum(&p, &p, &f, &mut u),
                SumPrecision::Mixed => {
                    stokeslet_sum_mixed(&p, &p, &f, std::slice::from_ref(&(0..range.len())), &mut u)
                }
            }
            let mut u = u.to_vec3();
            for (t, other) in groups.iter().enumerate() {
                if t != s {
                    let cross = hierarchies[t].coupling(
                        self.coupling_source(t),
                        &forces[other.clone()],
                        &self.surface_points[s],
                        1,
                    );
                    u.iter_mut().zip(&cross).for_each(|(a, b)| *a += b);
                }
            }
            out.extend(u);
        }
        out
    }

    /// Velocity `u = S_h F` at every vertex for global nodal forces `forces` (one full
    /// kernel sum over all vertex pairs, or the far coupling's cheaper sums, plus the
    /// sparse corrections).
    pub fn apply(&self, forces: &[Vec3], out: &mut [Vec3]) {
        assert_eq!(forces.len(), self.len());
        let u = self.point_sum(forces);
        for (s, q) in self.own.iter().enumerate() {
            let off = self.offsets[s];
            let range = self.range(s);
            out[range.clone()]
                .par_iter_mut()
                .zip(&q.blocks)
                .enumerate()
                .for_each(|(k, (o, own))| {
                    let i = off + k;
                    let mut v = u[i];
                    for (j, b) in own {
                        v += b * forces[off + j];
                    }
                    for (j, b) in &self.cross_blocks[i] {
                        v += b * forces[*j];
                    }
                    *o = v;
                });
        }
        self.subtract_normal(forces, out);
    }

    /// Column access to surface `s`'s self block, for assembling matrices from it column
    /// by column (see [`SelfColumns`]).
    pub fn self_columns(&self, s: usize) -> SelfColumns<'_> {
        let n = self.offsets[s + 1] - self.offsets[s];
        let mut by_source: Blocks = vec![Vec::new(); n];
        for (i, row) in self.own[s].blocks.iter().enumerate() {
            for (j, b) in row {
                by_source[*j].push((i, *b));
            }
        }
        let off = self.offsets[s];
        SelfColumns {
            positions: (off..off + n).map(|i| self.points.get(i)).collect(),
            op: self,
            s,
            by_source,
        }
    }

    /// The short-range part of each membrane's self block: for every target, the point
    /// rule over its own membrane's vertices closer than `radius` (a), tapered by
    /// `(1 − r²/radius²)²`, plus its singular corrections and the `S_h[n]` subtraction;
    /// no coupling between membranes. On forces that vary on the scale of a few edges (the
    /// stiff modes of bending) it approximates the operator to 30–50 % rms (level-3 sphere,
    /// radius 3 edges; 240 % on a smooth force) at a small fraction of a full sum's cost:
    /// enough for the approximate operator of the semi-implicit time step.
    pub fn local_part(&self, radius: f64) -> LocalSingleLayer {
        let r2 = radius * radius;
        let rows: Vec<Vec<Block>> = (0..self.len())
            .into_par_iter()
            .map(|i| {
                let s = self.offsets.partition_point(|&o| o <= i) - 1;
                let off = self.offsets[s];
                let xi = self.points.get(i);
                let mut row: Vec<Block> = Vec::new();
                for j in self.range(s) {
                    if j == i {
                        continue;
                    }
                    let d = xi - self.points.get(j);
                    let q = d.norm_squared() / r2;
                    if q < 1.0 {
                        let taper = (1.0 - q) * (1.0 - q);
                        row.push((j, stokeslet(d) * taper));
                    }
                }
                for (j, b) in &self.own[s].blocks[i - off] {
                    match row.iter_mut().find(|e| e.0 == off + j) {
                        Some(e) => e.1 += b,
                        None => row.push((off + j, *b)),
                    }
                }
                if self.subtract {
                    let n = self.normals[i];
                    let m = self.normal_residual[i] * n.transpose() / self.areas[i];
                    match row.iter_mut().find(|e| e.0 == i) {
                        Some(e) => e.1 -= m,
                        None => row.push((i, -m)),
                    }
                }
                row
            })
            .collect();
        LocalSingleLayer { rows }
    }

    fn subtract_normal(&self, forces: &[Vec3], out: &mut [Vec3]) {
        if !self.subtract {
            return;
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o -= self.normal_residual[i] * (forces[i].dot(&self.normals[i]) / self.areas[i]);
        }
    }
}

/// A sparse short-range approximation of [`SingleLayer`]: see [`SingleLayer::local_part`].
pub struct LocalSingleLayer {
    rows: Vec<Vec<Block>>,
}

impl LocalSingleLayer {
    /// `out_i = Σ_j B_ij F_j` over the stored blocks (global numbering).
    pub fn apply(&self, forces: &[Vec3], out: &mut [Vec3]) {
        out.par_iter_mut().zip(&self.rows).for_each(|(o, row)| {
            *o = row.iter().map(|(j, b)| b * forces[*j]).sum();
        });
    }

    /// Stored 3×3 blocks.
    pub fn blocks(&self) -> usize {
        self.rows.iter().map(Vec::len).sum()
    }
}

/// One membrane's self block of [`SingleLayer`] applied to forces supported on a few
/// vertices: the sparse corrections are stored by source vertex, so a product costs
/// O(N · |support|) rather than O(N · corrections per target). Built by
/// [`SingleLayer::self_columns`].
pub struct SelfColumns<'a> {
    op: &'a SingleLayer<'a>,
    s: usize,
    positions: Vec<Vec3>,
    /// `by_source[j]`: every `(target i, B_ij)` of the self corrections (local indices).
    by_source: Blocks,
}

impl SelfColumns<'_> {
    /// `out = S_ss F` for forces `F` nonzero only on the distinct vertices of `support`
    /// (local index, force; κ/a), at every vertex of the membrane (κ/(η a²)).
    pub fn apply_sparse(&self, support: &[(usize, Vec3)], out: &mut [Vec3]) {
        assert_eq!(out.len(), self.positions.len());
        for (o, xi) in out.iter_mut().zip(&self.positions) {
            let mut v = Vec3::zeros();
            for &(j, f) in support {
                let r = xi - self.positions[j];
                let r2 = r.norm_squared();
                if r2 > 0.0 {
                    let inv = 1.0 / r2.sqrt();
                    v += (f + r * (r.dot(&f) * inv * inv)) * inv;
                }
            }
            *o = v * kernel::PREFACTOR;
        }
        let off = self.op.offsets[self.s];
        for &(j, f) in support {
            for (i, b) in &self.by_source[j] {
                out[*i] += b * f;
            }
            if self.op.subtract {
                let g = off + j;
                out[j] -=
                    self.op.normal_residual[g] * (f.dot(&self.op.normals[g]) / self.op.areas[g]);
            }
        }
    }
}

/// Corrections for target `i` from its own triangles: Duffy rule on the linear density
/// minus what the point rule assigns to those triangles. Keys are local vertex indices.
fn singular_blocks(
    surf: &SurfaceRef,
    i: usize,
    duffy: &[TrianglePoint],
) -> Vec<(usize, Matrix3<f64>)> {
    let topo = surf.topology;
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
    for &f in topo.vertex_faces(i) {
        let face = topo.faces[f];
        let k = face.iter().position(|&v| v == i).unwrap_or(0);
        let verts = [face[k], face[(k + 1) % 3], face[(k + 2) % 3]];
        let x = verts.map(|v| pos[v]);
        let af = surf.geometry.face_areas[f];
        let mut w = [Matrix3::zeros(); 3];
        for p in duffy {
            let g = stokeslet(xi - map_point(p, &x)) * (af * p.weight);
            for c in 0..3 {
                w[c] += g * p.bary[c];
            }
        }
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

fn merge_blocks(into: &mut Vec<(usize, Matrix3<f64>)>, from: Vec<(usize, Matrix3<f64>)>) {
    for (v, m) in from {
        match into.iter_mut().find(|e| e.0 == v) {
            Some(e) => e.1 += m,
            None => into.push((v, m)),
        }
    }
}

/// Near-singular corrections for a target at `x` from the triangles of `other` closer
/// than `reach` (`point_sources`: where the point rule puts `other`'s nodal forces);
/// returns local source indices and the number of triangles treated.
fn near_blocks(
    x: Vec3,
    other: &SurfaceRef,
    point_sources: &[Vec3],
    bounds: &FaceBounds,
    reach: f64,
    refine: Subdivision,
) -> (Vec<(usize, Matrix3<f64>)>, usize) {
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
        if face_block(x, other, point_sources, f, reach, refine, &mut out) {
            count += 1;
        }
    }
    (out, count)
}

/// Bounding spheres of a surface and of each of its faces (centroid, circumradius about
/// the centroid), for quick rejection in the near-field search.
struct FaceBounds {
    centre: Vec3,
    radius: f64,
    faces: Vec<(Vec3, f64)>,
}

impl FaceBounds {
    fn new(surf: &SurfaceRef) -> Self {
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
fn own_near_blocks(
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
            reach,
            refine,
            &mut out,
        );
    }
    out
}

/// How far [`adaptive_face`] refines: at most `depth` halvings, until a sub-triangle is
/// `ratio` times its size away from the target.
#[derive(Debug, Clone, Copy)]
struct Subdivision {
    depth: u32,
    ratio: f64,
}

impl Subdivision {
    fn of(options: &QuadratureOptions) -> Self {
        Self {
            depth: options.max_subdivision,
            ratio: options.subdivision_ratio,
        }
    }
}

/// Adds to `out` the near-singular correction of triangle `f` of `surf` for a target at
/// `x`, if the triangle is within `reach`; returns whether it was. The triangle is
/// integrated by [`adaptive_face`] (refined as `refine` says), the point rule's share of
/// it (a third of its area at each corner's `point_sources` entry) subtracted.
fn face_block(
    x: Vec3,
    surf: &SurfaceRef,
    point_sources: &[Vec3],
    f: usize,
    reach: f64,
    refine: Subdivision,
    out: &mut Vec<(usize, Matrix3<f64>)>,
) -> bool {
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
    let af = surf.geometry.face_areas[f];
    let mut w = [Matrix3::zeros(); 3];
    let corners = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    adaptive_face(x, &c, corners, 1.0, refine.depth, refine.ratio, &mut w);
    let mut blocks = Vec::with_capacity(3);
    for v in 0..3 {
        blocks.push((
            face[v],
            (w[v] * af - stokeslet(x - point_sources[face[v]]) * (af / 3.0))
                / surf.geometry.vertex_areas[face[v]],
        ));
    }
    merge_blocks(out, blocks);
    true
}

/// `w_v += ∫_T G(x − y) φ_v(y) dA / A_face` over the sub-triangle `T` of the face with
/// corners `c`, given by the barycentric coordinates of its corners (`fraction` of the
/// face's area; `φ_v` the face's linear hat functions). A sub-triangle is split in four
/// until its distance from `x` is at least `ratio` times its size (centroid to farthest
/// corner) or `depth` halvings are used up, and is then integrated by the degree-2
/// three-point rule: the refinement concentrates where the target is, O(log(size/d))
/// levels of a few sub-triangles each instead of a uniform `4^level` grid.
fn adaptive_face(
    x: Vec3,
    c: &[Vec3; 3],
    corners: [[f64; 3]; 3],
    fraction: f64,
    depth: u32,
    ratio: f64,
    w: &mut [Matrix3<f64>; 3],
) {
    let point = |b: &[f64; 3]| c[0] * b[0] + c[1] * b[1] + c[2] * b[2];
    let p = corners.map(|b| point(&b));
    let m = (p[0] + p[1] + p[2]) / 3.0;
    let size = (p[0] - m)
        .norm()
        .max((p[1] - m).norm())
        .max((p[2] - m).norm());
    // |x − m| ± size bracket the distance: the exact one only when they straddle ratio·size
    let centre_distance = (x - m).norm();
    let needed = ratio * size;
    let far = centre_distance - size >= needed
        || (centre_distance >= needed && point_triangle_distance(x, p[0], p[1], p[2]) >= needed);
    if depth == 0 || far {
        let mix = |a: f64, b: f64, e: f64| -> [f64; 3] {
            [0, 1, 2].map(|k| a * corners[0][k] + b * corners[1][k] + e * corners[2][k])
        };
        let (hi, lo) = (2.0 / 3.0, 1.0 / 6.0);
        for bary in [mix(hi, lo, lo), mix(lo, hi, lo), mix(lo, lo, hi)] {
            let k = stokeslet(x - point(&bary)) * (fraction / 3.0);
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
        adaptive_face(x, c, sub, quarter, depth - 1, ratio, w);
    }
}
