//! Integration tests: one binary, one module per concept.
mod common;
mod decay;
mod stokes_sphere;
