//! Sweeps over the initial offset (y0, z0) of a vesicle pair, for the self-diffusion
//! integral of physics.md §4 (the paper's Table 1):
//!
//! ```text
//! f_α = (3/2π) ∫∫_{[0,∞)²} Δ_l,α² y0 dy0 dz0,   Δ_l = Δ/2,   α = y, z   (lengths in a)
//! ```
//!
//! This module does no simulation and reads no log; its only files are the manifest and
//! the base scene. It holds the lattice of initial offsets over the paper's regions
//! A = [0,2]², B = [0,4]² \ A, C = [0,8]² \ [0,4]², the trapezoid weights of each lattice
//! node, the manifest that describes a sweep (serde), shards, and what to do with a point
//! given the state of its log, and the sweep's progress and ETA from the points' step
//! counts. The `vesipair sweep` command runs the points as child
//! processes, and `vesipair-diffusion`
//! integrates the recorded displacements (`analysis::diffusion`).
//!
//! ## Lattice
//!
//! Each region is a union of axis-aligned rectangles (y0 range × z0 range):
//! A = [0,2]×[0,2]; B = [2,4]×[0,4] ∪ [0,2]×[2,4]; C = [4,8]×[0,8] ∪ [0,4]×[4,8].
//! Each rectangle carries a tensor lattice of spacing h (the region's spacing, which must
//! divide the rectangle's sides), plus the extra y0 nodes `refine_y` (default 0.1, the
//! paper's smallest offset) in every rectangle whose y0 range contains them strictly.
//! The trapezoid rule on a rectangle with sorted 1D nodes t_0 < … < t_n gives node k the
//! weight `w_k = (t_{k+1} − t_{k−1})/2` (one-sided at the ends), and the 2D weight of a
//! node is `w_y · w_z` (a²). Nodes shared by two rectangles (on their common edge) are one
//! point with one weight per region. Nodes with y0 = 0 are not run: the integrand
//! `Δ² y0` vanishes there whatever Δ is (and at y0 = 0 the vesicles do not pass each
//! other), so they contribute exactly zero.
//!
//! Each point runs from x0 = −X to x_end = +X with X = `extent` (40a), or
//! `extent_near` (80a) for y0 ≤ `near_y` (0.1a) where the interaction lasts longer: the
//! paper's choices.

mod error;
mod manifest;
mod point_action;
mod progress;
mod request;
mod shard;
mod spec;

pub use crate::lattice::{Rect, Region};
pub use error::SweepError;
pub use manifest::{Manifest, SweepPoint, MANIFEST_FILE, MANIFEST_FORMAT, POINTS_DIR, SCENE_FILE};
pub use point_action::{action, Action, PointState};
pub use progress::{format_duration, PointProgress, SweepProgress};
pub use request::{
    base_scene, open_or_create, parse_list, parse_regions, parse_spacing, thin_recording,
    SpecRequest, THINNED_RECORDING_KEYS,
};
pub use shard::Shard;
pub use spec::{trapezoid_weights, LatticeSpec, Node};

#[cfg(test)]
mod tests;
