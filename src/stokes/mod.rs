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
//! With a quadrature window of radius `R` ([`QuadratureOptions::window_edges`]) the
//! corrections replace only the windowed kernel `χ(r/R) G` within `R`, on the own
//! membrane and the others, so that the point rule sees a smooth kernel: second order in
//! h where the sharp cuts leave a first-order error.
//! The last term subtracts the singularity with `∫ G·n dA = 0` on the target's own closed
//! surface: `S_h[n]_i` is the discrete operator applied to the normal field, which would
//! vanish for exact quadrature. Between membranes the point rule can place each nodal
//! force at its vertex's hat centroid `x̃_j` instead of `x_j` ([`CouplingPoints`]).
//! Velocities in κ/(η a²), η = 1.

pub mod far;
pub mod kernel;
pub mod mixed;
pub mod quadrature;

pub mod blake;
mod blocks;
mod cross_columns;
pub mod exact;
mod local;
mod near_singular;
mod options;
mod self_columns;
mod self_quadrature;
mod single_layer;
mod surface;

pub use blocks::stokeslet;
pub use cross_columns::CrossColumns;
pub use local::LocalSingleLayer;
pub use options::{CouplingPoints, QuadratureOptions, SumPrecision};
pub use self_columns::SelfColumns;
pub use self_quadrature::SelfQuadrature;
pub use single_layer::SingleLayer;
pub use surface::SurfaceRef;
