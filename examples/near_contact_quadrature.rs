//! Quadrature error near contact against adaptive refinement (issue 5, item 3).
//!
//! ```text
//! cargo run --release --example near_contact_quadrature -- [--out docs/results/near_contact_quadrature] [--no-runs]
//! ```
//!
//! The velocity one membrane induces on the other is integrated, for targets within
//! `solver.near_field_edges` of it, by adaptively subdividing each nearby source triangle
//! until every piece is `ratio` times its size away from the target (at most `depth`
//! halvings; scene keys `solver.near_subdivision_ratio` and `solver.near_subdivision_depth`).
//! This example measures that quadrature's error, with the self corrections held fixed,
//! against a reference refined far beyond it (ratio 16, depth 12), in three settings:
//!
//! 1. **Spheres** (level 3, radius 1 a) a gap `g` apart, `g` from one mean edge `h` down
//!    to `h/1000`; the source sphere carries a smooth traction (uniform plus a normal
//!    part varying as cos θ). This finds the gap below which each (ratio, depth) stops
//!    converging.
//! 2. **The closest approach of real passages**: the default scene (level 3, x from
//!    −5 a) at y0 = 0.1 and 0.5 a, stopped at its smallest gap; the membranes' bending
//!    and tension forces (the contact repulsion left out) at that instant. The error in
//!    the normal velocity of the vertices within one edge of the other membrane is also
//!    given in units of `Ca · gap`, the scale of the relative velocity across the film.
//! 3. **Δy** of the same passages (x from −5 to 5 a) with the default quadrature and
//!    with ratio 4 (error about 8× smaller), to set the quadrature's share of Δy beside
//!    the contact regularisation's (docs/near-contact.md). Skipped with `--no-runs`.
//!
//! Writes `OUT.csv` (parts 1–2), `OUT_runs.csv` (part 3) and `OUT.svg` (part 1: error
//! against gap).
use anyhow::{bail, Context, Result};
use std::cell::{Cell, RefCell};
use std::time::Instant;
use vesipair::config::step_params;
use vesipair::config::Scene;
use vesipair::membrane::forces::membrane_forces;
use vesipair::mesh::geometry::Geometry;
use vesipair::mesh::{icosphere, Mesh, Vec3};
use vesipair::plot::{Axis, Chart, Scale, Series};
use vesipair::protocol::cache;
use vesipair::protocol::run_pair;
use vesipair::sim::{Observer, ObserverError, State, StepReport};
use vesipair::stokes::{QuadratureOptions, SelfQuadrature, SingleLayer, SurfaceRef};

/// (ratio, depth) of the rules compared; the first is the solver's default.
const RULES: [(f64, u32); 7] = [
    (2.0, 5),
    (1.0, 5),
    (3.0, 5),
    (4.0, 5),
    (2.0, 3),
    (2.0, 8),
    (4.0, 8),
];
const REFERENCE: (f64, u32) = (16.0, 12);

fn options(ratio: f64, depth: u32) -> QuadratureOptions {
    QuadratureOptions {
        subdivision_ratio: ratio,
        max_subdivision: depth,
        ..Default::default()
    }
}

/// Velocity at every vertex of `meshes` from `forces` with the cross-membrane rule of
/// `options` and the given self corrections, and the seconds the operator took to build
/// (the near-singular cross corrections: the self ones are reused).
fn velocity(
    meshes: &[(&Mesh, &Geometry)],
    own: &[&SelfQuadrature],
    forces: &[Vec3],
    options: &QuadratureOptions,
) -> (Vec<Vec3>, f64) {
    let surfaces: Vec<SurfaceRef> = meshes
        .iter()
        .map(|(m, g)| SurfaceRef {
            topology: &m.topology,
            positions: &m.positions,
            geometry: g,
        })
        .collect();
    let t = Instant::now();
    let op = SingleLayer::with_self_quadrature(&surfaces, own, options);
    let seconds = t.elapsed().as_secs_f64();
    let mut u = vec![Vec3::zeros(); forces.len()];
    op.apply(forces, &mut u);
    (u, seconds)
}

struct Comparison {
    /// Largest velocity error at the selected vertices over the largest reference speed
    /// there.
    relative: f64,
    /// Largest error of the normal velocity at the selected vertices (κ/(η a²)).
    normal: f64,
}

fn compare(u: &[Vec3], reference: &[Vec3], normals: &[Vec3], selected: &[usize]) -> Comparison {
    let scale = selected
        .iter()
        .map(|&i| reference[i].norm())
        .fold(0.0, f64::max);
    let (mut worst, mut normal) = (0.0_f64, 0.0_f64);
    for &i in selected {
        let e = u[i] - reference[i];
        worst = worst.max(e.norm());
        normal = normal.max(e.dot(&normals[i]).abs());
    }
    Comparison {
        relative: worst / scale,
        normal,
    }
}

/// Part 1: spheres a gap apart. Returns CSV rows and the chart's series.
fn spheres(csv: &mut String) -> Result<Vec<Series>> {
    let mesh = icosphere(3)?;
    let geometry = Geometry::new(&mesh.topology, &mesh.positions);
    let h = geometry.mean_edge;
    let n = mesh.n_vertices();
    let own_a = SelfQuadrature::new(
        &SurfaceRef {
            topology: &mesh.topology,
            positions: &mesh.positions,
            geometry: &geometry,
        },
        &QuadratureOptions::default(),
    );
    let gaps_in_edges = [1.0, 0.3, 0.1, 0.03, 0.01, 0.003, 0.001];
    let mut points: Vec<Vec<(f64, f64)>> = vec![Vec::new(); RULES.len() + 1];
    let traction = Vec3::new(0.2, 1.0, -0.4);
    println!("part 1: level-3 spheres (h = {h:.4} a), smooth traction on the second");
    for &g in &gaps_in_edges {
        let shift = Vec3::new(2.0 + g * h, 0.0, 0.0);
        let mut moved = mesh.clone();
        moved.positions.iter_mut().for_each(|p| *p += shift);
        let moved_geometry = Geometry::new(&moved.topology, &moved.positions);
        // the self corrections are translation invariant: the first sphere's serve both
        let meshes = [(&mesh, &geometry), (&moved, &moved_geometry)];
        let own = [&own_a, &own_a];
        let mut forces = vec![Vec3::zeros(); 2 * n];
        for j in 0..n {
            let normal = moved_geometry.vertex_normals[j];
            let cos_theta = (moved.positions[j] - shift).x;
            forces[n + j] =
                (traction + normal * (3.0 * cos_theta)) * moved_geometry.vertex_areas[j];
        }
        let selected: Vec<usize> = (0..n)
            .filter(|&i| (mesh.positions[i] - shift).norm() - 1.0 < 3.0 * h)
            .collect();
        let (reference, ref_seconds) =
            velocity(&meshes, &own, &forces, &options(REFERENCE.0, REFERENCE.1));
        let mut line = format!("  gap {g:<6} h:");
        let no_near_rule = QuadratureOptions {
            near_field_edges: 0.0,
            ..Default::default()
        };
        let (u, _) = velocity(&meshes, &own, &forces, &no_near_rule);
        let point_rule = compare(&u, &reference, &geometry.vertex_normals, &selected);
        *csv += &format!(
            "spheres,{g},{:.5},point rule,,{:.4e},{:.4e},,\n",
            g * h,
            point_rule.relative,
            point_rule.normal
        );
        points[RULES.len()].push((g, point_rule.relative.max(1e-16)));
        line += &format!(" point {:.1e}", point_rule.relative);
        for (k, &rule) in RULES.iter().enumerate() {
            let (u, seconds) = velocity(&meshes, &own, &forces, &options(rule.0, rule.1));
            let c = compare(&u, &reference, &geometry.vertex_normals, &selected);
            *csv += &format!(
                "spheres,{g},{:.5},{},{},{:.4e},{:.4e},,{:.2}\n",
                g * h,
                rule.0,
                rule.1,
                c.relative,
                c.normal,
                1e3 * seconds
            );
            points[k].push((g, c.relative.max(1e-16)));
            line += &format!("  ({}, {}) {:.1e}", rule.0, rule.1, c.relative);
        }
        println!("{line}  [reference built in {:.0} ms]", 1e3 * ref_seconds);
    }
    let colors = [
        "#d62728", "#ff7f0e", "#2ca02c", "#1f77b4", "#8c564b", "#9467bd", "#17becf", "#7f7f7f",
    ];
    let mut series: Vec<Series> = RULES
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let default = if k == 0 { " (default)" } else { "" };
            let label = format!("ratio {}, depth {}{default}", r.0, r.1);
            let series = Series::new(label, colors[k], points[k].clone()).with_markers();
            if r.1 != 5 {
                series.dashed()
            } else {
                series
            }
        })
        .collect();
    let label = "point rule (no near-singular treatment)";
    let point_rule = points[RULES.len()].clone();
    series.push(
        Series::new(label, colors[RULES.len()], point_rule)
            .with_markers()
            .dashed(),
    );
    Ok(series)
}

/// Keeps the state at the smallest gap and asks the run to stop once the gap has grown
/// to twice that after falling below an edge.
struct Closest {
    mean_edge: f64,
    best: RefCell<Option<(f64, State)>>,
    done: Cell<bool>,
}

impl Observer for &Closest {
    fn observe(&mut self, state: &State, report: &StepReport) -> Result<(), ObserverError> {
        let gap = report.min_gap;
        let mut best = self.best.borrow_mut();
        match best.as_ref() {
            Some((g, _)) if *g <= gap => {
                if *g < self.mean_edge && gap > 2.0 * g {
                    self.done.set(true);
                }
            }
            _ => *best = Some((gap, state.clone())),
        }
        Ok(())
    }
}

fn passage_scene(y0: f64, extra: &[String]) -> Result<Scene> {
    let mut sets = vec![
        format!("pair.y0={y0}"),
        "pair.x0=-5".to_string(),
        "pair.x_end=5".to_string(),
    ];
    sets.extend_from_slice(extra);
    Ok(Scene::from_toml_str(Scene::DEFAULT_TOML, &sets)?)
}

/// Part 2: the closest approach of the passage at `y0`.
fn closest_approach(y0: f64, csv: &mut String) -> Result<()> {
    let scene = passage_scene(y0, &[])?;
    let start = cache::relaxed_pair(&cache::default_dir(), &scene)?;
    let mean_edge = start.state.vesicles[0].geometry().mean_edge;
    let closest = Closest {
        mean_edge,
        best: RefCell::new(None),
        done: Cell::new(false),
    };
    let mut observer = &closest;
    let stop = || !closest.done.get();
    match run_pair(&scene, start, &mut observer, &stop) {
        Ok(_) | Err(vesipair::protocol::RunError::Interrupted { .. }) => {}
        Err(e) => return Err(e).context(format!("the passage at y0 = {y0}")),
    }
    let Some((gap, state)) = closest.best.into_inner() else {
        bail!("the passage at y0 = {y0} took no step");
    };
    let params = step_params(&scene);
    let geometries: Vec<Geometry> = state.vesicles.iter().map(|v| v.geometry()).collect();
    let mut forces = Vec::new();
    let mut normals = Vec::new();
    for (v, g) in state.vesicles.iter().zip(&geometries) {
        forces.extend(membrane_forces(
            &v.mesh.topology,
            &v.mesh.positions,
            &v.tension,
            params.bending,
        ));
        normals.extend(g.vertex_normals.iter().copied());
    }
    let own: Vec<SelfQuadrature> = state
        .vesicles
        .iter()
        .zip(&geometries)
        .map(|(v, g)| {
            SelfQuadrature::new(
                &SurfaceRef {
                    topology: &v.mesh.topology,
                    positions: &v.mesh.positions,
                    geometry: g,
                },
                &QuadratureOptions::default(),
            )
        })
        .collect();
    let own_refs: Vec<&SelfQuadrature> = own.iter().collect();
    let meshes: Vec<(&Mesh, &Geometry)> = state
        .vesicles
        .iter()
        .zip(&geometries)
        .map(|(v, g)| (&v.mesh, g))
        .collect();
    // vertices within one edge of the other membrane (by vertex distance)
    let n0 = state.vesicles[0].mesh.n_vertices();
    let all: Vec<Vec3> = state
        .vesicles
        .iter()
        .flat_map(|v| v.mesh.positions.iter().copied())
        .collect();
    let selected: Vec<usize> = (0..all.len())
        .filter(|&i| {
            let others = if i < n0 { n0..all.len() } else { 0..n0 };
            others
                .map(|j| (all[i] - all[j]).norm())
                .fold(f64::INFINITY, f64::min)
                < mean_edge
        })
        .collect();
    let ca = scene.flow.capillary;
    let (reference, _) = velocity(
        &meshes,
        &own_refs,
        &forces,
        &options(REFERENCE.0, REFERENCE.1),
    );
    println!(
        "part 2: y0 = {y0} a at its smallest gap {gap:.4} a = {:.2} h (x = {:.2} a, step {}), {} vertices within one edge",
        gap / mean_edge,
        state.r12().x,
        state.step,
        selected.len()
    );
    for &rule in &RULES {
        let (u, seconds) = velocity(&meshes, &own_refs, &forces, &options(rule.0, rule.1));
        let c = compare(&u, &reference, &normals, &selected);
        let film = c.normal / (ca * gap);
        println!(
            "  ratio {} depth {}: velocity error {:.2e} of the largest, normal error {:.2e} κ/(η a²) = {:.2e} Ca·gap; cross corrections {:.1} ms",
            rule.0,
            rule.1,
            c.relative,
            c.normal,
            film,
            1e3 * seconds
        );
        *csv += &format!(
            "closest y0={y0},{:.4},{gap:.5},{},{},{:.4e},{:.4e},{:.4e},{:.2}\n",
            gap / mean_edge,
            rule.0,
            rule.1,
            c.relative,
            c.normal,
            film,
            1e3 * seconds
        );
    }
    Ok(())
}

/// Part 3: Δy of the passage at `y0` with the default rule and with ratio 4.
fn passages(y0: f64, runs: &mut String) -> Result<()> {
    for rule in [(2.0, 5), (4.0, 5)] {
        let scene = passage_scene(
            y0,
            &[
                format!("solver.near_subdivision_ratio={}", rule.0),
                format!("solver.near_subdivision_depth={}", rule.1),
            ],
        )?;
        let start = cache::relaxed_pair(&cache::default_dir(), &scene)?;
        let s = run_pair(&scene, start, &mut vesipair::sim::Silent, &|| true)
            .with_context(|| format!("the passage at y0 = {y0}, ratio {}", rule.0))?;
        println!(
            "part 3: y0 = {y0} a, ratio {} depth {}: Δy = {:.6} a, smallest gap {:.4} a, {} steps, {:.1} s",
            rule.0, rule.1, s.delta_y, s.min_gap, s.steps, s.wall_seconds
        );
        *runs += &format!(
            "{y0},{},{},{:.6},{:.5},{},{:.1}\n",
            rule.0, rule.1, s.delta_y, s.min_gap, s.steps, s.wall_seconds
        );
    }
    Ok(())
}

fn main() -> Result<()> {
    let mut out = String::from("docs/results/near_contact_quadrature");
    let mut with_runs = true;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = args.next().context("--out PATH (without extension)")?,
            "--no-runs" => with_runs = false,
            other => bail!("unknown argument {other}; expected --out PATH or --no-runs"),
        }
    }
    let mut csv = String::from(
        "case,gap_over_edge,gap,ratio,depth,velocity_error,normal_error,normal_error_over_ca_gap,build_ms\n",
    );
    let series = spheres(&mut csv)?;
    for y0 in [0.1, 0.5] {
        closest_approach(y0, &mut csv)?;
    }
    std::fs::write(format!("{out}.csv"), &csv).with_context(|| format!("writing {out}.csv"))?;
    let errors = series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let chart = Chart {
        title: "Near-singular quadrature between level-3 spheres: error against gap".into(),
        x: Axis::log("gap / mean edge", (10f64.powf(-3.2), 10f64.powf(0.2))),
        y: Axis::framing(
            "largest velocity error / largest velocity",
            Scale::Log,
            errors,
        ),
        series,
        notes: vec![format!(
            "reference: ratio {}, depth {}; targets within 3 edges of the source sphere",
            REFERENCE.0, REFERENCE.1
        )],
    };
    std::fs::write(format!("{out}.svg"), chart.to_svg())
        .with_context(|| format!("writing {out}.svg"))?;
    println!("wrote {out}.csv and {out}.svg");
    if with_runs {
        let mut runs = String::from("y0,ratio,depth,delta_y,min_gap,steps,seconds\n");
        for y0 in [0.1, 0.5] {
            passages(y0, &mut runs)?;
        }
        std::fs::write(format!("{out}_runs.csv"), runs)
            .with_context(|| format!("writing {out}_runs.csv"))?;
        println!("wrote {out}_runs.csv");
    }
    Ok(())
}
