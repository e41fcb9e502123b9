//! A membrane and its physics: Helfrich bending ([`bending`]), the tension field of local
//! area incompressibility ([`tension`]), the force a membrane exerts on the fluid
//! ([`forces`]), contact between membranes ([`contact`]) and the global area and volume
//! constraints ([`constraints`]). Lengths in a, forces in κ/a, tensions in κ/a².

pub mod bending;
pub mod constraints;
pub mod contact;
pub mod forces;
pub mod preconditioner;
pub mod tension;

use crate::mesh::geometry::{Geometry, Moments};
use crate::mesh::{Mesh, Vec3};

/// One membrane: its mesh, tension field and the reference area and volume it must keep.
#[derive(Debug, Clone)]
pub struct Vesicle {
    pub mesh: Mesh,
    /// Tension ζ at each vertex (κ/a²).
    pub tension: Vec<f64>,
    /// Area the membrane keeps (a²), set at creation.
    pub reference_area: f64,
    /// Volume the membrane keeps (a³), set at creation.
    pub reference_volume: f64,
}

impl Vesicle {
    /// A vesicle whose reference area and volume are those of `mesh`, with zero tension.
    pub fn new(mesh: Mesh) -> Self {
        let g = Geometry::new(&mesh.topology, &mesh.positions);
        let n = mesh.n_vertices();
        Self {
            mesh,
            tension: vec![0.0; n],
            reference_area: g.area,
            reference_volume: g.volume,
        }
    }

    /// Current geometry.
    pub fn geometry(&self) -> Geometry {
        Geometry::new(&self.mesh.topology, &self.mesh.positions)
    }

    /// Area, volume and centroid only (bitwise those of [`Vesicle::geometry`]).
    pub fn moments(&self) -> Moments {
        Moments::new(&self.mesh.topology, &self.mesh.positions)
    }

    /// Moves every vertex by `shift` (a).
    pub fn translate(&mut self, shift: Vec3) {
        self.mesh.positions.iter_mut().for_each(|p| *p += shift);
    }
}
