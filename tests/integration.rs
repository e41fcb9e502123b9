//! Integration tests: one binary, one module per concept.
mod common;
mod stokes_sphere;
