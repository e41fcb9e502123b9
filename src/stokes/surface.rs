//! One membrane as the operator sees it ([`SurfaceRef`]), and where its nodal forces act
//! on the other membranes.

#[cfg(doc)]
use super::CouplingPoints;
use crate::mesh::geometry::Geometry;
use crate::mesh::{Topology, Vec3};

/// One membrane as the operator sees it.
#[derive(Clone, Copy)]
pub struct SurfaceRef<'a> {
    pub topology: &'a Topology,
    pub positions: &'a [Vec3],
    pub geometry: &'a Geometry,
}

/// Where membrane `t`'s nodal forces act on the other membranes: its hat centroids when
/// they were computed (`hat_centroids[t]`, [`CouplingPoints::HatCentroid`]), else its
/// `vertices`.
pub(super) fn coupling_source_of<'a>(
    hat_centroids: &'a [Vec<Vec3>],
    t: usize,
    vertices: &'a [Vec3],
) -> &'a [Vec3] {
    hat_centroids.get(t).map_or(vertices, Vec::as_slice)
}
