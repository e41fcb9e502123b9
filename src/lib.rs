//! vesipair: boundary-integral simulation of two lipid vesicles in shear flow.
pub mod mesh;
