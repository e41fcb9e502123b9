//! Post-processing of recorded runs: pure functions over plain data (no I/O), the
//! formulas of physics.md §7–8 and the paper's appendix. The `tools/` binaries feed them
//! from logs through [`crate::log::reader`].

pub mod area;
pub mod diffusion;
pub mod displacement;
pub mod farfield;
