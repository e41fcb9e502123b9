//! Column access to one membrane's self block of the single layer, for products with
//! forces supported on a few vertices (forces κ/a, velocities κ/(η a²)).

use super::blake::image_velocity;
use super::blocks::Blocks;
use super::kernel;
use super::SingleLayer;
use crate::mesh::Vec3;

impl SingleLayer<'_> {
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
    /// (local index, force; κ/a), at every vertex of the membrane (κ/(η a²)), with the
    /// wall's images of the membrane on itself if the operator has a wall.
    pub fn apply_sparse(&self, support: &[(usize, Vec3)], out: &mut [Vec3]) {
        assert_eq!(out.len(), self.positions.len());
        for (o, xi) in out.iter_mut().zip(&self.positions) {
            *o = kernel::stokeslet_sum_sparse(*xi, &self.positions, support);
            // the membrane's own images in the wall, every pair (a column is cheap)
            if let Some(images) = &self.op.wall {
                for &(j, f) in support {
                    *o += image_velocity(&images.wall, xi, &self.positions[j], &f);
                }
            }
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
