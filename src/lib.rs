//! vesipair: boundary-integral simulation of two lipid vesicles in shear flow.
pub mod geometry;
pub mod mesh;
pub mod stokes;
pub mod tension;
