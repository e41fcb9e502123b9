//! Where should the point rule place a nodal force when one membrane drives another: at
//! the vertex or at the vertex's hat centroid? Measured on the relaxed vesicle itself.
//!
//! ```text
//! cargo run --release --example coupling_points      (seconds with the relaxations cached;
//!                                                     the level-4 one takes 3 min once)
//! ```
//!
//! For the steady tank-treading vesicle at levels 2, 3 and 4 (ν = 0.95, Ca = 50; AB2, the
//! default dt at levels 2 and 3, dt = 3e-5 at level 4 with f64 sums: the relaxations of the
//! level comparison in docs/solver-core.md), the membrane forces (bending and tension) as
//! a step forms them, and from them, for each placement ([`CouplingPoints`]): the first
//! moment `S = Σ F_j (y_j − c)ᵀ` (its xy part sets the stresslet seen far away) and the
//! velocity `Σ G(x − y_j) F_j` at probes where the other vesicle passes. The continuum
//! limit of each column is estimated by Richardson extrapolation from levels 3 and 4
//! (second order).
use anyhow::Result;
use nalgebra::Matrix3;
use vesipair::config::step_params;
use vesipair::config::Scene;
use vesipair::membrane::forces::membrane_forces;
use vesipair::mesh::geometry::hat_centroids;
use vesipair::mesh::Vec3;
use vesipair::protocol::cache::{default_dir, load_or_relax};
use vesipair::sim::Silent;
use vesipair::stokes::stokeslet;

fn main() -> Result<()> {
    let levels: [&[&str]; 3] = [
        &["vesicle.mesh_level=2"],
        &["vesicle.mesh_level=3"],
        &[
            "vesicle.mesh_level=4",
            "time.dt=3e-5",
            "solver.kernel_precision=f64",
        ],
    ];
    let probes = [Vec3::new(0.0, 2.0, 0.0), Vec3::new(2.0, 1.5, 0.0)];
    // rows: level; columns: (S_xy, u_y at each probe) for vertex, hat centroid
    let mut table: Vec<[Vec<f64>; 2]> = Vec::new();
    for sets in levels {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let scene = Scene::from_toml_str("", &sets)?;
        let (relaxed, _) = load_or_relax(&default_dir(), &scene, 0, false, &mut Silent)?;
        let v = &relaxed.vesicle;
        let forces = membrane_forces(
            &v.mesh.topology,
            &v.mesh.positions,
            &v.tension,
            step_params(&scene).bending,
        );
        let g = v.geometry();
        let centroids = hat_centroids(&v.mesh.topology, &v.mesh.positions, &g);
        let row = [&v.mesh.positions, &centroids].map(|points| {
            let moment: Matrix3<f64> = points
                .iter()
                .zip(&forces)
                .map(|(y, f)| f * (y - g.centroid).transpose())
                .sum();
            let mut out = vec![0.5 * (moment[(0, 1)] + moment[(1, 0)])];
            for p in &probes {
                let x = g.centroid + p;
                let u: Vec3 = points
                    .iter()
                    .zip(&forces)
                    .map(|(y, f)| stokeslet(x - y) * f)
                    .sum();
                out.push(u.y);
            }
            out
        });
        table.push(row);
    }
    let names = ["S_xy (κ)", "u_y at (0, 2) a", "u_y at (2, 1.5) a"];
    for (k, name) in names.iter().enumerate() {
        println!("{name}:");
        for (p, label) in ["vertex", "hat centroid"].iter().enumerate() {
            let values: Vec<f64> = table.iter().map(|row| row[p][k]).collect();
            let limit = values[2] + (values[2] - values[1]) / 3.0;
            let rel = |x: f64| (x / limit - 1.0) * 100.0;
            println!(
                "  {label:>12}: L2 {:.4} L3 {:.4} L4 {:.4}; L3/L4 extrapolation {limit:.4}; \
                 L3 off it by {:+.2} %, L4 by {:+.2} %",
                values[0],
                values[1],
                values[2],
                rel(values[1]),
                rel(values[2])
            );
        }
    }
    Ok(())
}
