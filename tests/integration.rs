//! Integration tests: one binary, one module per concept.
mod common;
mod decay;
mod runs;
mod stokes_sphere;
