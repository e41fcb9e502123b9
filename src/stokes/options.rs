//! The quadrature settings of the single layer: the singular and near-singular rules
//! (reaches in mean edge lengths), the `S_h[n]` subtraction, the arithmetic of the point
//! sum and where nodal forces act between membranes.

#[cfg(doc)]
use super::{kernel, mixed, SingleLayer};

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
    /// Radius, in mean edge lengths, of the smooth partition of unity that splits the
    /// kernel near each target into a near part `χ(r/R) G`, integrated over the
    /// triangles by the singular and subdivided rules, and a smooth far part
    /// `(1 − χ) G` left to the point rule (`χ`: a C^∞ bump, 1 at r = 0, 0 from r = R), on
    /// the target's own membrane and on the others (then in place of `near_field_edges`
    /// and `own_near_edges`). 0 keeps those sharp cuts, beyond which the point rule's
    /// error is first order in h (docs/validation.md).
    pub window_edges: f64,
    /// Most halvings of a near-singular triangle's adaptive subdivision (sub-triangles
    /// down to 2^-level of its size where the target is closest).
    pub max_subdivision: u32,
    /// A sub-triangle of the adaptive subdivision is split until its distance from the
    /// target is at least this many times its size (centroid to farthest corner), ≥ 1:
    /// the rule's error falls with it at an observed order of 2 to 5 (docs/near-contact.md).
    pub subdivision_ratio: f64,
    /// Integrate the near-singular rule (between membranes and on the own two-ring) over
    /// each triangle's curved quadratic patch (edges bowed along the vertex normals)
    /// instead of the flat triangle, which sags O(h²) below the surface (on an icosphere
    /// the patches are 10× closer to the sphere). Off: measured, it leaves the two-sphere
    /// errors, the rigid spheres' drag across a gap and the tangential-traction floor as
    /// they are or slightly worse (docs/near-contact.md).
    pub curved_near_field: bool,
    /// Subtract `(f_i·n_i) S_h[n]_i` (the `∫ G·n = 0` identity).
    pub subtract_normal: bool,
    /// The same identity across membranes: at a target within the near-singular reach of
    /// another membrane, subtract `c S_h^{other}[n]_i`, with `c` the normal traction of
    /// that membrane's nearest vertex ([`SingleLayer::apply`]). Removes the flow that a
    /// uniform tension's exactly balanced normal force makes across a small gap through
    /// the near-field rule's error (docs/near-contact.md).
    pub subtract_cross_normal: bool,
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
            window_edges: 0.0,
            max_subdivision: 5,
            subdivision_ratio: 2.0,
            curved_near_field: false,
            subtract_normal: true,
            subtract_cross_normal: false,
            precision: SumPrecision::F64,
            coupling_points: CouplingPoints::Vertex,
        }
    }
}
