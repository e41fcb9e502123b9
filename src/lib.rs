//! vesipair: boundary-integral simulation of two lipid vesicles in shear flow.
//!
//! The model (physics.md of the project, after Gires et al., Phys. Fluids 26, 013304,
//! 2014): creeping flow with equal inner and outer viscosities, so the velocity of every
//! membrane point is the imposed shear plus the single-layer potential of the membrane
//! forces; Helfrich bending; local area incompressibility through a tension field.
//!
//! Units: length `a` (volume-equivalent radius), viscosity `η`, bending rigidity `κ`,
//! time `η a³/κ`; the capillary number `Ca = η γ̇ a³/κ` is the shear rate. The imposed
//! flow is `v∞ = Ca · y e_x` (flow x, gradient y, vorticity z), or with a no-slip wall
//! its wall-bounded shear or channel profile ([`flow`]).
//!
//! Layers, lowest first; each imports only the layers below it (docs/ARCHITECTURE.md,
//! checked by `tests/layers.rs`):
//! [`mesh`], [`krylov`], [`lattice`], [`plot`], [`wall`] → [`flow`], [`stokes`] →
//! [`membrane`] → [`sim`], [`analysis`] → [`config`] → [`protocol`] → [`log`] → [`sweep`] →
//! [`cli`] (what the command-line programs share).
// Index loops over the three corners of a triangle read better than iterator chains.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod cli;
pub mod config;
pub mod flow;
pub mod krylov;
pub mod lattice;
pub mod log;
pub mod membrane;
pub mod mesh;
pub mod plot;
pub mod protocol;
pub mod sim;
pub mod stokes;
pub mod sweep;
pub mod wall;
