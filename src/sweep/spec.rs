//! The lattice of initial offsets (y0, z0) a sweep covers (lengths in a): its spec, its
//! nodes over the regions' rectangles and their trapezoid weights (a²).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use super::{Region, SweepError};
use crate::config::Scene;

/// Coordinates are compared after rounding to this many units per a (1e-9 a).
pub(super) const COORD_SCALE: f64 = 1e9;

/// Everything that defines a sweep's lattice (lengths in a).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatticeSpec {
    /// Regions covered, sorted.
    pub regions: Vec<Region>,
    /// Lattice spacing per region (a); must divide the region's rectangle sides (2 for
    /// A and B, 4 for C).
    pub spacing: BTreeMap<Region, f64>,
    /// Extra y0 nodes (a) inserted in every rectangle whose y0 range holds them strictly.
    pub refine_y: Vec<f64>,
    /// |x0| = |x_end| (a) of a point.
    pub extent: f64,
    /// |x0| = |x_end| (a) of points with y0 ≤ `near_y`.
    pub extent_near: f64,
    /// Offset (a) at or below which `extent_near` applies.
    pub near_y: f64,
    /// Capillary numbers Ca (dimensionless) crossed with the lattice.
    pub capillaries: Vec<f64>,
    /// Reduced volumes ν crossed with the lattice (sets `vesicle.reduced_volume`).
    pub reduced_volumes: Vec<f64>,
}

impl LatticeSpec {
    /// The paper's set-up for the given regions, with Ca and ν of `scene`.
    pub fn paper(regions: Vec<Region>, scene: &Scene) -> LatticeSpec {
        LatticeSpec {
            spacing: regions.iter().map(|&r| (r, r.default_spacing())).collect(),
            regions,
            refine_y: vec![0.1],
            extent: 40.0,
            extent_near: 80.0,
            near_y: 0.1,
            capillaries: vec![scene.flow.capillary],
            reduced_volumes: vec![scene.vesicle.reduced_volume],
        }
    }

    /// Checks ranges: positive finite spacings dividing the rectangles, extents > 0,
    /// refinement nodes inside (0, 8), Ca > 0, ν in (0, 1], lists not empty.
    pub fn validate(&self) -> Result<(), SweepError> {
        let invalid = |field: &str, value: String, allowed: &str| SweepError::Invalid {
            field: field.to_string(),
            value,
            allowed: allowed.to_string(),
        };
        if self.regions.is_empty() {
            return Err(invalid(
                "regions",
                "(none)".into(),
                "one or more of A, B, C",
            ));
        }
        for r in &self.regions {
            let h = self.spacing_of(*r);
            if !(h.is_finite() && h > 0.0) {
                return Err(invalid(&format!("spacing {r}"), h.to_string(), "> 0 (a)"));
            }
            for rect in r.rects() {
                for side in [rect.y.1 - rect.y.0, rect.z.1 - rect.z.0] {
                    let n = side / h;
                    if (n - n.round()).abs() > 1e-9 || n.round() < 1.0 {
                        return Err(invalid(
                            &format!("spacing {r}"),
                            h.to_string(),
                            &format!(
                                "a divisor of {side} a (e.g. {}, {}, {})",
                                side / 2.0,
                                side / 4.0,
                                side / 8.0
                            ),
                        ));
                    }
                }
            }
        }
        for &y in &self.refine_y {
            if !(y > 0.0 && y < 8.0) {
                return Err(invalid("refine_y", y.to_string(), "in (0, 8) a"));
            }
        }
        for (field, v) in [("extent", self.extent), ("extent_near", self.extent_near)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, v.to_string(), "> 0 (a)"));
            }
        }
        if !(self.near_y.is_finite() && self.near_y >= 0.0) {
            return Err(invalid("near_y", self.near_y.to_string(), "≥ 0 (a)"));
        }
        if self.capillaries.is_empty()
            || self
                .capillaries
                .iter()
                .any(|c| !(c.is_finite() && *c > 0.0))
        {
            return Err(invalid(
                "capillary",
                format!("{:?}", self.capillaries),
                "one or more finite Ca > 0",
            ));
        }
        if self.reduced_volumes.is_empty()
            || self
                .reduced_volumes
                .iter()
                .any(|v| !(*v > 0.0 && *v <= 1.0))
        {
            return Err(invalid(
                "reduced_volume",
                format!("{:?}", self.reduced_volumes),
                "one or more ν in (0, 1]",
            ));
        }
        Ok(())
    }

    /// The spacing of `region` (a): the given one, else the default.
    pub fn spacing_of(&self, region: Region) -> f64 {
        self.spacing
            .get(&region)
            .copied()
            .unwrap_or_else(|| region.default_spacing())
    }

    /// The lattice nodes with y0 > 0 and their trapezoid weights per region (a²), sorted
    /// by (y0, z0). Nodes at y0 = 0 are left out (their integrand is zero).
    pub fn nodes(&self) -> Vec<Node> {
        let key = |v: f64| (v * COORD_SCALE).round() as i64;
        let mut map: BTreeMap<(i64, i64), Node> = BTreeMap::new();
        for &region in &self.regions {
            let h = self.spacing_of(region);
            for rect in region.rects() {
                let mut ys = uniform(rect.y, h);
                ys.extend(
                    self.refine_y
                        .iter()
                        .copied()
                        .filter(|&y| y > rect.y.0 && y < rect.y.1),
                );
                let ys = sorted_unique(ys);
                let zs = sorted_unique(uniform(rect.z, h));
                let wy = trapezoid_weights(&ys);
                let wz = trapezoid_weights(&zs);
                for (y, wy) in ys.iter().zip(&wy) {
                    if key(*y) == 0 {
                        continue;
                    }
                    for (z, wz) in zs.iter().zip(&wz) {
                        let node = map.entry((key(*y), key(*z))).or_insert_with(|| Node {
                            y0: *y,
                            z0: *z,
                            weights: BTreeMap::new(),
                        });
                        *node.weights.entry(region).or_insert(0.0) += wy * wz;
                    }
                }
            }
        }
        map.into_values().collect()
    }
}

/// A lattice node: an initial offset and its trapezoid weight (a²) in each region whose
/// rule uses it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    pub y0: f64,
    pub z0: f64,
    pub weights: BTreeMap<Region, f64>,
}

/// `lo, lo + h, …, hi` (h divides hi − lo).
fn uniform((lo, hi): (f64, f64), h: f64) -> Vec<f64> {
    let n = ((hi - lo) / h).round() as usize;
    (0..=n)
        .map(|k| lo + (hi - lo) * k as f64 / n as f64)
        .collect()
}

fn sorted_unique(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1.0 / COORD_SCALE);
    v
}

/// Weights of the composite trapezoid rule on sorted nodes `t`:
/// `w_k = (t_{k+1} − t_{k−1})/2`, `w_0 = (t_1 − t_0)/2`, `w_n = (t_n − t_{n−1})/2`.
pub fn trapezoid_weights(t: &[f64]) -> Vec<f64> {
    let n = t.len();
    (0..n)
        .map(|k| {
            let left = if k > 0 { t[k] - t[k - 1] } else { 0.0 };
            let right = if k + 1 < n { t[k + 1] - t[k] } else { 0.0 };
            0.5 * (left + right)
        })
        .collect()
}
