//! Two spheres a small gap apart, the close passage's known answers (issue 18): the
//! single layer one sphere's traction induces at the other's vertices, through the
//! solver's own coupling (vertex rule beyond `solver.near_field_edges`, adaptive rule
//! within), against the exact values, at gaps 0.2 to 0.01 a and levels 3 to 5:
//!
//! - `S[n]`, the single layer of the unit normal traction, is exactly 0 outside the
//!   sphere (the Stokeslet is divergence-free). Its error is given in units of 2/3, the
//!   speed a unit traction gives a sphere of radius 1.
//! - A uniform traction `f` has the exterior field
//!   `u = (1/8πη)[(F/r + x (x·F)/r³) + (a²/3)(F/r³ − 3x (x·F)/r⁵)]`, `F = 4πa² f`; the
//!   error is relative to the largest exact speed at the targets, against the field of
//!   `F = 4πa² f` and of the force the mesh carries, `f` times its area (0.48 % less at
//!   level 3): the second separates the quadrature from the mesh's area.
//!
//! `cargo run --release --example two_spheres` (about 2 min) writes
//! `docs/results/two_spheres.csv` and `docs/results/two_spheres.svg`; `-- --replot`
//! redraws the chart from the CSV.
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::time::Instant;
use vesipair::mesh::geometry::Geometry;
use vesipair::mesh::{icosphere, Vec3};
use vesipair::plot::{Axis, Chart, Series};
use vesipair::stokes::exact::uniform_traction_sphere_flow;
use vesipair::stokes::{QuadratureOptions, SingleLayer, SurfaceRef};

const CSV: &str = "docs/results/two_spheres.csv";
const SVG: &str = "docs/results/two_spheres.svg";
const GAPS: [f64; 5] = [0.2, 0.1, 0.05, 0.02, 0.01];
const LEVELS: [u32; 3] = [3, 4, 5];
const QUANTITIES: [&str; 4] = [
    "normal",
    "uniform",
    "uniform_mesh_force",
    "uniform_mesh_force_cross_subtraction",
];

struct Row {
    level: u32,
    gap: f64,
    mean_edge: f64,
    quantity: String,
    error: f64,
    milliseconds: f64,
}

fn main() -> Result<()> {
    let rows = if std::env::args().any(|a| a == "--replot") {
        read_rows(&std::fs::read_to_string(CSV).with_context(|| format!("reading {CSV}"))?)?
    } else {
        let rows = measure_all()?;
        std::fs::write(CSV, to_csv(&rows)?)?;
        rows
    };
    std::fs::write(SVG, chart(&rows).to_svg())?;
    println!("wrote {CSV} and {SVG}");
    Ok(())
}

fn measure_all() -> Result<Vec<Row>> {
    let traction = Vec3::new(1.0, 0.5, -0.3);
    let mut rows = Vec::new();
    for level in LEVELS {
        let mesh = icosphere(level)?;
        let g = Geometry::new(&mesh.topology, &mesh.positions);
        let n = mesh.n_vertices();
        for gap in GAPS {
            let shift = Vec3::new(2.0 + gap, 0.0, 0.0);
            let targets: Vec<Vec3> = mesh.positions.iter().map(|p| p + shift).collect();
            let target_geometry = Geometry::new(&mesh.topology, &targets);
            let surfaces = [
                SurfaceRef {
                    topology: &mesh.topology,
                    positions: &targets,
                    geometry: &target_geometry,
                },
                SurfaceRef {
                    topology: &mesh.topology,
                    positions: &mesh.positions,
                    geometry: &g,
                },
            ];
            let start = Instant::now();
            let op = SingleLayer::new(&surfaces, &QuadratureOptions::default());
            let velocity = |nodal: &dyn Fn(usize) -> Vec3| {
                let mut forces = vec![Vec3::zeros(); n];
                forces.extend((0..n).map(nodal));
                let mut u = vec![Vec3::zeros(); 2 * n];
                op.apply(&forces, &mut u);
                u.truncate(n);
                u
            };
            let normal = velocity(&|j| g.vertex_normals[j] * g.vertex_areas[j]);
            let uniform = velocity(&|j| traction * g.vertex_areas[j]);
            let milliseconds = 1e3 * start.elapsed().as_secs_f64() / 2.0;
            let largest = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0, f64::max);
            let normal_error = largest(&mut normal.iter().map(|u| u.norm())) / (2.0 / 3.0);
            let exact: Vec<Vec3> = targets
                .iter()
                .map(|x| uniform_traction_sphere_flow(traction, 1.0, *x))
                .collect();
            let scale = largest(&mut exact.iter().map(|u| u.norm()));
            let error_against = |factor: f64| {
                largest(
                    &mut uniform
                        .iter()
                        .zip(&exact)
                        .map(|(u, e)| (u - e * factor).norm()),
                ) / scale
            };
            let uniform_error = error_against(1.0);
            // the exact field of the force the mesh carries, f times its area
            let mesh_force = g.area / (4.0 * std::f64::consts::PI);
            let mesh_force_error = error_against(mesh_force);
            // the same with the cross-membrane S[n] subtraction
            let subtracted = SingleLayer::new(
                &surfaces,
                &QuadratureOptions {
                    subtract_cross_normal: true,
                    ..QuadratureOptions::default()
                },
            );
            let mut forces = vec![Vec3::zeros(); n];
            forces.extend((0..n).map(|j| traction * g.vertex_areas[j]));
            let mut u = vec![Vec3::zeros(); 2 * n];
            subtracted.apply(&forces, &mut u);
            let subtracted_error = largest(
                &mut u[..n]
                    .iter()
                    .zip(&exact)
                    .map(|(u, e)| (u - e * mesh_force).norm()),
            ) / scale;
            println!(
                "level {level} (h = {:.4} a) gap {gap} a = {:.2} h: S[n] {normal_error:.3e}, uniform traction {uniform_error:.3e} ({mesh_force_error:.3e} against the mesh's force, {subtracted_error:.3e} with the cross subtraction; {milliseconds:.0} ms an evaluation)",
                g.mean_edge,
                gap / g.mean_edge
            );
            let errors = [
                normal_error,
                uniform_error,
                mesh_force_error,
                subtracted_error,
            ];
            for (quantity, error) in QUANTITIES.iter().zip(errors) {
                rows.push(Row {
                    level,
                    gap,
                    mean_edge: g.mean_edge,
                    quantity: quantity.to_string(),
                    error,
                    milliseconds,
                });
            }
        }
    }
    Ok(rows)
}

fn to_csv(rows: &[Row]) -> Result<String> {
    let mut out = String::from("level,gap,mean_edge,quantity,max_error,milliseconds\n");
    for r in rows {
        writeln!(
            out,
            "{},{},{:.6},{},{:.4e},{:.1}",
            r.level, r.gap, r.mean_edge, r.quantity, r.error, r.milliseconds
        )?;
    }
    Ok(out)
}

fn read_rows(text: &str) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        anyhow::ensure!(f.len() == 6, "{CSV} line {}: 6 fields expected", k + 1);
        let num = |i: usize| -> Result<f64> {
            f[i].parse()
                .with_context(|| format!("{CSV} line {}: field {}", k + 1, i + 1))
        };
        rows.push(Row {
            level: f[0]
                .parse()
                .with_context(|| format!("{CSV} line {}: level", k + 1))?,
            gap: num(1)?,
            mean_edge: num(2)?,
            quantity: f[3].into(),
            error: num(4)?,
            milliseconds: num(5)?,
        });
    }
    Ok(rows)
}

/// Error against the gap on log axes, per level; S[n] solid, the uniform traction dashed.
fn chart(rows: &[Row]) -> Chart {
    let mut series = Vec::new();
    for quantity in [
        "normal",
        "uniform_mesh_force",
        "uniform_mesh_force_cross_subtraction",
    ] {
        // the subtracted rule in the lighter shades of the same colours
        let colors = match quantity {
            "uniform_mesh_force_cross_subtraction" => ["#ff9896", "#aec7e8", "#98df8a"],
            _ => ["#d62728", "#1f77b4", "#2ca02c"],
        };
        for (level, color) in LEVELS.into_iter().zip(colors) {
            let points = rows
                .iter()
                .filter(|r| r.level == level && r.quantity == quantity)
                .map(|r| (r.gap, r.error.max(1e-16)))
                .collect();
            let label = match quantity {
                "normal" => format!("S[n], level {level}"),
                "uniform_mesh_force" => format!("uniform traction, level {level}"),
                _ => format!("uniform, cross S[n] subtraction, level {level}"),
            };
            let s = Series::new(label, color, points).with_markers();
            series.push(if quantity == "uniform_mesh_force" {
                s.dashed()
            } else {
                s
            });
        }
    }
    Chart {
        title: "Two unit spheres a gap apart: the single layer at one from the other's traction".into(),
        x: Axis::log("gap between the spheres (a)", (8e-3, 0.25)),
        y: Axis::log("largest error at the target sphere's vertices", (1e-5, 1e-2)),
        series,
        notes: vec![
            "S[n]: exact 0, error in units of 2/3 (a unit traction's sphere speed); the cross subtraction leaves only the vertex rule's beyond the near reach".into(),
            "uniform traction: relative to the exact exterior field of the force the mesh carries (f times its area)".into(),
            "the solver's coupling: vertex rule beyond 3 mean edges, adaptive near-singular rule (ratio 2, depth 5) within".into(),
        ],
    }
}
