//! Column access to the block of the single layer between two membranes, for products
//! with forces supported on a few vertices at a few targets (forces κ/a, velocities
//! κ/(η a²)).

use super::kernel;
use super::SingleLayer;
use crate::mesh::Vec3;
use nalgebra::Matrix3;

impl SingleLayer<'_> {
    /// Column access to the block `S_st` (targets on surface `s`, sources on `t ≠ s`),
    /// by the point rule over `t`'s coupling sources and the near-singular corrections
    /// (see [`CrossColumns`]).
    pub fn cross_columns(&self, s: usize, t: usize) -> CrossColumns<'_> {
        assert_ne!(s, t, "a cross block joins two different surfaces");
        let (targets, sources) = (self.range(s), self.range(t));
        let near: Vec<Vec<(usize, Matrix3<f64>)>> = targets
            .clone()
            .map(|i| {
                self.cross_blocks[i]
                    .iter()
                    .filter(|(j, _)| sources.contains(j))
                    .map(|(j, b)| (j - sources.start, *b))
                    .collect()
            })
            .collect();
        CrossColumns {
            targets: targets.map(|i| self.points.get(i)).collect(),
            sources: self.coupling_source(t),
            near,
        }
    }
}

/// The block of [`SingleLayer`] between two membranes applied to forces on a few source
/// vertices, at chosen targets, built by [`SingleLayer::cross_columns`]. It leaves out
/// the cross-membrane `S[n]` subtraction and the wall's images, which matter little for
/// what it serves: the near-field coupling blocks of a preconditioner.
pub struct CrossColumns<'a> {
    targets: Vec<Vec3>,
    sources: &'a [Vec3],
    /// Per target (local index): its near-singular corrections from the source surface
    /// (local source index, block).
    near: Vec<Vec<(usize, Matrix3<f64>)>>,
}

impl CrossColumns<'_> {
    /// Local indices of the targets that have near-singular corrections from the source
    /// surface (within its near-singular reach).
    pub fn near_targets(&self) -> Vec<usize> {
        (0..self.near.len())
            .filter(|&i| !self.near[i].is_empty())
            .collect()
    }

    /// `(S_st F)_i` at target `i` (local index) for forces `F` nonzero only on the
    /// distinct source vertices of `support` (local index, force).
    pub fn velocity_at(&self, support: &[(usize, Vec3)], i: usize) -> Vec3 {
        let mut u = kernel::stokeslet_sum_sparse(self.targets[i], self.sources, support);
        for (j, b) in &self.near[i] {
            if let Some((_, f)) = support.iter().find(|(k, _)| k == j) {
                u += b * f;
            }
        }
        u
    }
}
