//! The matrix-free single-layer operator over all membranes of a scene: its set-up (self
//! corrections, near-singular corrections and coupling sources between membranes), the
//! point sum, directly or through the far coupling, and its application (forces κ/a,
//! velocities κ/(η a²)).

use super::blake::add_image_sum;
use super::blocks::{stokeslet, Block, Blocks};
#[cfg(doc)]
use super::far;
use super::far::Hierarchy;
use super::kernel::{stokeslet_sum, Soa};
use super::mixed::stokeslet_sum_mixed;
use super::near_singular::{near_blocks, Cut, FaceBounds, Subdivision};
use super::surface::coupling_source_of;
use super::{CouplingPoints, QuadratureOptions, SelfQuadrature, SumPrecision, SurfaceRef};
use crate::mesh::geometry::hat_centroids;
use crate::mesh::Vec3;
use crate::wall::Wall;
use rayon::prelude::*;
use std::borrow::Cow;

/// Matrix-free single-layer operator over all membranes of a scene (global vertex
/// numbering: surface `s` occupies `offsets[s]..offsets[s + 1]`).
pub struct SingleLayer<'q> {
    pub(super) offsets: Vec<usize>,
    pub(super) points: Soa,
    pub(super) normals: Vec<Vec3>,
    pub(super) areas: Vec<f64>,
    /// Each surface's self corrections (local indices), borrowed from the caller's cache
    /// when reused from step to step.
    pub(super) own: Vec<Cow<'q, SelfQuadrature>>,
    /// Near-singular corrections from other surfaces (global indices).
    pub(super) cross_blocks: Blocks,
    /// Per target near another membrane: that membrane's vertex nearest to it (global)
    /// and `S_h^{other}[n A]` there, for the cross subtraction (empty when it is off).
    cross_normal: Vec<Vec<(usize, Vec3)>>,
    /// `S_h[n A]_i` over the own surface; zero if the subtraction is off.
    pub(super) normal_residual: Vec<Vec3>,
    pub(super) subtract: bool,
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
    /// Set by [`SingleLayer::use_wall`]: the no-slip wall whose images every nodal force
    /// has, and the level they are summed on.
    pub(super) wall: Option<WallImages<'q>>,
}

/// The wall and how its images are summed: over every vertex pair (`coarse` is `None`),
/// or between the vertices `d` levels down of each membrane's hierarchy, with the forces
/// restricted there and the velocities interpolated back.
pub(super) struct WallImages<'q> {
    pub(super) wall: Wall,
    coarse: Option<(&'q [Hierarchy], usize)>,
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
        if surfaces.len() > 1 {
            for (s, surf) in surfaces.iter().enumerate() {
                for (t, other) in surfaces.iter().enumerate() {
                    if s == t {
                        continue;
                    }
                    let edge = other.geometry.mean_edge.max(surf.geometry.mean_edge);
                    let Some(cut) = Cut::between_membranes(options, edge) else {
                        continue;
                    };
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
                                cut,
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
        let cross_normal = if options.subtract_cross_normal {
            let sources: Vec<&[Vec3]> = (0..surfaces.len()).map(source_of).collect();
            cross_normal_residuals(surfaces, &offsets, &cross_blocks, &sources)
        } else {
            Vec::new()
        };
        Self {
            cross_normal,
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
            wall: None,
        }
    }

    /// Where membrane `t`'s nodal forces act on the other membranes ([`CouplingPoints`]).
    pub(super) fn coupling_source(&self, t: usize) -> &[Vec3] {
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

    /// From now on every nodal force also has its image in the no-slip `wall` (Blake's
    /// system, [`super::blake`]), summed by the point rule: over all vertex pairs, or with
    /// `coarse = Some((hierarchies, d))` between the vertices `d ≥ 1` levels down (a
    /// sixteenth of the pairs per level; the image field is smooth on the scale of the
    /// membranes' heights above the wall, see [`super::blake::image_level`]).
    pub fn use_wall(&mut self, wall: Wall, coarse: Option<(&'q [Hierarchy], usize)>) {
        if let Some((hierarchies, d)) = coarse {
            assert_eq!(hierarchies.len(), self.offsets.len() - 1);
            assert!(d >= 1 && hierarchies.iter().all(|h| h.depth() >= d));
        }
        self.wall = Some(WallImages { wall, coarse });
    }

    /// Adds the wall's images of `forces` to `out`.
    fn add_wall_images(&self, images: &WallImages, forces: &[Vec3], out: &mut [Vec3]) {
        let Some((hierarchies, d)) = images.coarse else {
            let points: Vec<Vec3> = self.surface_points.iter().flatten().copied().collect();
            add_image_sum(&images.wall, &points, &points, forces, out);
            return;
        };
        let (mut sources, mut coarse_forces) = (Vec::new(), Vec::new());
        for (s, h) in hierarchies.iter().enumerate() {
            let (p, f) = h.restricted(d, &self.surface_points[s], &forces[self.range(s)]);
            sources.extend(p);
            coarse_forces.extend(f);
        }
        for (s, h) in hierarchies.iter().enumerate() {
            let targets = &self.surface_points[s][..h.vertices(d)];
            let mut u = vec![Vec3::zeros(); targets.len()];
            add_image_sum(&images.wall, targets, &sources, &coarse_forces, &mut u);
            let fine = h.prolong(d, &u);
            out[self.range(s)]
                .iter_mut()
                .zip(&fine)
                .for_each(|(o, v)| *o += v);
        }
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
    /// sparse corrections, and the wall's images if there is one).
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
        self.subtract_cross_normal(forces, out);
        if let Some(images) = &self.wall {
            self.add_wall_images(images, forces, out);
        }
    }

    /// `u_i −= S_h^{other}[n A]_i (f_j·n_j / A_j)`, `j` the other membrane's vertex
    /// nearest to target `i`: the cross-membrane form of [`Self::subtract_normal`].
    fn subtract_cross_normal(&self, forces: &[Vec3], out: &mut [Vec3]) {
        for (o, entries) in out.iter_mut().zip(&self.cross_normal) {
            for (j, residual) in entries {
                *o -= residual * (forces[*j].dot(&self.normals[*j]) / self.areas[*j]);
            }
        }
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

/// For every target with near-singular corrections from another membrane `t`: `t`'s
/// vertex nearest to it (global index) and `S_h^t[n A]` at it, by the rule the operator
/// applies (the point sum over `t`'s coupling sources plus the corrections), which the
/// exact `∫ G·n dA = 0` makes a pure error.
fn cross_normal_residuals(
    surfaces: &[SurfaceRef],
    offsets: &[usize],
    cross_blocks: &Blocks,
    sources: &[&[Vec3]],
) -> Vec<Vec<(usize, Vec3)>> {
    let total = offsets.last().copied().unwrap_or(0);
    let surface_of = |j: usize| offsets.partition_point(|&o| o <= j) - 1;
    let normal_force = |t: usize, k: usize| {
        surfaces[t].geometry.vertex_normals[k] * surfaces[t].geometry.vertex_areas[k]
    };
    let positions: Vec<Vec3> = surfaces
        .iter()
        .flat_map(|s| s.positions.iter().copied())
        .collect();
    (0..total)
        .into_par_iter()
        .map(|i| {
            let mut near: Vec<usize> = cross_blocks[i]
                .iter()
                .map(|(j, _)| surface_of(*j))
                .collect();
            near.sort_unstable();
            near.dedup();
            near.into_iter()
                .map(|t| {
                    let x = positions[i];
                    let points = sources[t];
                    let mut residual: Vec3 = points
                        .iter()
                        .enumerate()
                        .map(|(k, y)| stokeslet(x - y) * normal_force(t, k))
                        .sum();
                    let mut nearest = (f64::INFINITY, offsets[t]);
                    for (j, b) in cross_blocks[i].iter().filter(|(j, _)| surface_of(*j) == t) {
                        residual += b * normal_force(t, j - offsets[t]);
                        let d = (positions[*j] - x).norm();
                        if d < nearest.0 {
                            nearest = (d, *j);
                        }
                    }
                    (nearest.1, residual)
                })
                .collect()
        })
        .collect()
}
