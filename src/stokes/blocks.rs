//! The free-space Stokeslet tensor (η = 1) and the sparse lists of 3×3 blocks (source
//! vertex, matrix) in which the operator stores its corrections to the point rule.

use crate::mesh::Vec3;
use nalgebra::Matrix3;

/// The free-space Stokeslet tensor `G(r) = (1/8π)(I/|r| + r rᵀ/|r|³)` (η = 1).
pub fn stokeslet(r: Vec3) -> Matrix3<f64> {
    let d = r.norm();
    let c = 1.0 / (8.0 * std::f64::consts::PI * d);
    Matrix3::identity() * c + r * r.transpose() * (c / (d * d))
}

pub(super) type Block = (usize, Matrix3<f64>);
pub(super) type Blocks = Vec<Vec<Block>>;

pub(super) fn merge_blocks(
    into: &mut Vec<(usize, Matrix3<f64>)>,
    from: Vec<(usize, Matrix3<f64>)>,
) {
    for (v, m) in from {
        match into.iter_mut().find(|e| e.0 == v) {
            Some(e) => e.1 += m,
            None => into.push((v, m)),
        }
    }
}
