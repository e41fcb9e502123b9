//! Which rule is more accurate for the velocity one membrane induces on another at a
//! distance: the vertex rule (nodal forces at the vertices) or the adaptive near-singular
//! rule (linear force densities on the flat triangles)?
//!
//! ```text
//! cargo run --release --example coupling_rules      (20 s)
//! ```
//!
//! A unit sphere carries the continuum traction `E·n` (E a simple shear strain, n the
//! exact normal), discretised at levels 3–5; the targets are the vertices of a level-3
//! sphere a gap away. The reference is the vertex rule's Richardson extrapolation from
//! levels 4 and 5 (it converges at second order). `near_field_edges` = 0 is the vertex
//! rule everywhere, 3 the solver's default, 1000 the adaptive rule on every triangle.
use anyhow::Result;
use nalgebra::Matrix3;
use vesipair::mesh::geometry::Geometry;
use vesipair::mesh::{icosphere, Vec3};
use vesipair::stokes::{QuadratureOptions, SingleLayer, SurfaceRef};

fn main() -> Result<()> {
    let target = icosphere(3)?;
    let strain = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for gap in [1.0, 0.3] {
        let shift = Vec3::new(2.0 + gap, 0.3, 0.0);
        let target_positions: Vec<Vec3> = target.positions.iter().map(|p| p + shift).collect();
        let target_geometry = Geometry::new(&target.topology, &target_positions);
        let velocity = |level: u32, reach: f64| -> Result<Vec<Vec3>> {
            let source = icosphere(level)?;
            let source_geometry = Geometry::new(&source.topology, &source.positions);
            let surfaces = [
                SurfaceRef {
                    topology: &target.topology,
                    positions: &target_positions,
                    geometry: &target_geometry,
                },
                SurfaceRef {
                    topology: &source.topology,
                    positions: &source.positions,
                    geometry: &source_geometry,
                },
            ];
            let options = QuadratureOptions {
                near_field_edges: reach,
                ..Default::default()
            };
            let op = SingleLayer::new(&surfaces, &options);
            let n = target_positions.len();
            let mut forces = vec![Vec3::zeros(); n + source.positions.len()];
            for (j, p) in source.positions.iter().enumerate() {
                forces[n + j] = (strain * p.normalize()) * source_geometry.vertex_areas[j];
            }
            let mut u = vec![Vec3::zeros(); forces.len()];
            op.apply(&forces, &mut u);
            u.truncate(n);
            Ok(u)
        };
        let (u4, u5) = (velocity(4, 0.0)?, velocity(5, 0.0)?);
        let reference: Vec<Vec3> = u5.iter().zip(&u4).map(|(a, b)| a + (a - b) / 3.0).collect();
        let scale = reference.iter().map(|v| v.norm()).fold(0.0, f64::max);
        println!("gap {gap} a (centre distance {:.2} a):", shift.norm());
        for (level, reach) in [
            (3, 0.0),
            (3, 3.0),
            (3, 10.0),
            (3, 1000.0),
            (4, 0.0),
            (4, 3.0),
            (4, 1000.0),
            (5, 0.0),
        ] {
            // the reference's own ingredients are not computed twice (level 5 is most
            // of the example's time)
            let u = match (level, reach) {
                (4, 0.0) => u4.clone(),
                (5, 0.0) => u5.clone(),
                _ => velocity(level, reach)?,
            };
            let error = u
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max)
                / scale;
            println!(
                "  source level {level}, adaptive rule within {reach:>6} edges: largest error {error:.2e} of the largest velocity"
            );
        }
    }
    Ok(())
}
