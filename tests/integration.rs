//! Integration tests: one binary, one module per concept.
mod common;
mod decay;
mod recording;
mod runs;
mod stokes_sphere;
mod sweep;
