//! The membrane force from a state: what a step integrates, and what offline tools may
//! recompute from a recorded state (κ/a per vertex).

use super::bending::{Bending, BendingScheme};
use crate::mesh::geometry::weighted_area_gradient;
use crate::mesh::{Topology, Vec3};

/// Force each vertex of one membrane exerts on the fluid (κ/a, nodal: integrated over its
/// dual cell), as a step integrates it: the bending force `−κ ∂E_b/∂x` of `scheme` (κ = 1)
/// plus the tension force `−∂(Σ_i ζ_i A_i)/∂x` of the vertex tensions `tension` (κ/a²).
/// The contact repulsion between membranes is not included.
pub fn membrane_forces(
    topology: &Topology,
    positions: &[Vec3],
    tension: &[f64],
    scheme: BendingScheme,
) -> Vec<Vec3> {
    membrane_forces_with(
        &Bending::new(scheme, topology),
        topology,
        positions,
        tension,
    )
}

/// [`membrane_forces`] with a bending operator already built for `topology` (what the
/// semi-implicit step evaluates at every GMRES iteration).
pub fn membrane_forces_with(
    bending: &Bending,
    topology: &Topology,
    positions: &[Vec3],
    tension: &[f64],
) -> Vec<Vec3> {
    let mut forces = vec![Vec3::zeros(); positions.len()];
    bending.energy_and_forces(positions, 1.0, &mut forces);
    let mut area_gradient = vec![Vec3::zeros(); positions.len()];
    weighted_area_gradient(topology, positions, tension, &mut area_gradient);
    forces
        .iter()
        .zip(&area_gradient)
        .map(|(b, g)| b - g)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::geometry::Geometry;

    /// Euler's theorem on homogeneous functions pins the forces' first moment exactly on
    /// any shape: the area is of degree 2 in the positions and the bending energy of
    /// degree 0, so a uniform tension ζ gives `Σ_i F_i · x_i = −2ζA` and bending adds
    /// nothing; and the forces of a closed membrane sum to zero.
    #[test]
    fn membrane_forces_have_the_exact_first_moment() {
        let mesh = crate::mesh::icosphere(3).unwrap();
        let positions: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|p| Vec3::new(1.4 * p.x, 0.9 * p.y + 0.1 * p.x * p.x, 0.8 * p.z))
            .collect();
        let n = positions.len();
        let area = Geometry::new(&mesh.topology, &positions).area;
        for scheme in [BendingScheme::Julicher, BendingScheme::Cotangent] {
            for zeta in [0.0, 0.8] {
                let f = membrane_forces(&mesh.topology, &positions, &vec![zeta; n], scheme);
                let moment: f64 = f.iter().zip(&positions).map(|(f, x)| f.dot(x)).sum();
                let total: Vec3 = f.iter().sum();
                let err = (moment + 2.0 * zeta * area).abs();
                println!(
                    "{scheme:?}, ζ = {zeta}: Σ F·x + 2ζA = {err:.1e}, |Σ F| = {:.1e}",
                    total.norm()
                );
                assert!(err < 1e-10 * area, "first moment off by {err}");
                assert!(total.norm() < 1e-10);
            }
        }
    }
}
