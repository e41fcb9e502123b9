//! Integration tests: one binary, one module per concept.
mod common;
mod decay;
mod first_hour;
mod foxglove_layout;
mod layers;
mod near_sphere;
mod recording;
mod refinement;
mod runs;
mod stability;
mod stokes_sphere;
mod sweep;
mod tools_cli;
mod wall;
