//! The short-range part of each membrane's self block ([`SingleLayer::local_part`]): a
//! sparse approximation of the single layer for the semi-implicit time step (radius in a).

use super::blocks::Block;
use super::{stokeslet, SingleLayer};
use crate::mesh::Vec3;
use rayon::prelude::*;

impl SingleLayer<'_> {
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
                // the tapered entries are in increasing source order and the own blocks'
                // sources distinct, so each block is looked up in that sorted prefix
                let tapered = row.len();
                for (j, b) in &self.own[s].blocks[i - off] {
                    match row[..tapered].binary_search_by_key(&(off + j), |e| e.0) {
                        Ok(k) => row[k].1 += b,
                        Err(_) => row.push((off + j, *b)),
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
