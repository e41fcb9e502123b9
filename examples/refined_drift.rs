//! Local refinement of the facing patches (`pair.refine_levels`; docs/near-contact.md,
//! "Local refinement of the facing patches"): how fast a refined vesicle alone moves
//! where it should not.
//!
//! 1. A sphere (ν = 1) at rest, the band refined once or twice, its new vertices on the
//!    curved patches (as `pair.refine_levels` places them) or on the sphere itself: its
//!    forces balance, so its area-weighted mean velocity is spurious. Both bending
//!    schemes.
//! 2. The relaxed tank-treading vesicle of the default scene (Ca = 50, ν = 0.95) in
//!    shear, refined once or twice: its centroid velocity, which vanishes by symmetry on
//!    a uniform mesh (x: along the flow; y: across it, what moves Δy); refined once, also
//!    with the refined part's vertices moved in by the difference of the flat triangles'
//!    sag below the surface (`sag offset`), and without the subtraction of `(f·n) S_h[n]`
//!    from the single layer (`no S_h[n] subtraction`); and `S_h[n]` itself, the discrete
//!    single layer of the unit normal, which vanishes for exact quadrature.
//!
//! `cargo run --release --example refined_drift` (about 3 min on 2 cores with the
//! relaxations in the usual cache, which it fills otherwise) writes `docs/results/refined_drift.csv`.
use anyhow::{Context, Result};
use std::fmt::Write as _;
use vesipair::config::{step_params, BendingSchemeName, Scene};
use vesipair::membrane::Vesicle;
use vesipair::mesh::{icosphere, Vec3};
use vesipair::protocol::cache::{default_dir, load_or_relax};
use vesipair::protocol::facing::{refine_facing, FacingPath};
use vesipair::sim::{Silent, Simulation, State};
use vesipair::stokes::{SingleLayer, SurfaceRef};

const CSV: &str = "docs/results/refined_drift.csv";

/// One step of `vesicle` alone under `scene`: its area-weighted mean velocity and its
/// centroid velocity (κ/(η a²)).
fn velocities(vesicle: &Vesicle, scene: &Scene, subtract_normal: bool) -> Result<(Vec3, Vec3)> {
    let mut params = step_params(scene);
    params.dt = 1e-6;
    params.quadrature.subtract_normal = subtract_normal;
    let mut sim = Simulation::new(State::initial(vec![vesicle.clone()]), params);
    let report = sim.step()?;
    let g = vesicle.geometry();
    let mean = g.area_mean(&report.velocities[0]);
    let centroid = (sim.state.vesicles[0].geometry().centroid - g.centroid) / report.dt;
    Ok((mean, centroid))
}

/// `S_h[n]`, the point rule with its singular and two-ring corrections applied to the
/// unit normal (zero for exact quadrature), on `v`: printed, and returned as a CSV row
/// `S_h[n] rms …` with its area-weighted mean in the velocity columns.
fn normal_residual(v: &Vesicle, scene: &Scene, level: u32, refine: u32) -> Result<String> {
    let mut options = step_params(scene).quadrature;
    options.subtract_normal = false;
    let g = v.geometry();
    let surf = SurfaceRef {
        topology: &v.mesh.topology,
        positions: &v.mesh.positions,
        geometry: &g,
    };
    let normals: Vec<Vec3> = g
        .vertex_normals
        .iter()
        .zip(&g.vertex_areas)
        .map(|(n, a)| n * *a)
        .collect();
    let mut u = vec![Vec3::zeros(); normals.len()];
    SingleLayer::new(&[surf], &options).apply(&normals, &mut u);
    let mean = g.area_mean(&u);
    let squares: Vec<Vec3> = u
        .iter()
        .map(|x| Vec3::new(x.norm_squared(), 0.0, 0.0))
        .collect();
    let rms = g.area_mean(&squares).x.sqrt();
    println!(
        "S_h[n] on L{level}+{refine}: mean ({:+.3e}, {:+.3e}), rms {rms:.3e}",
        mean.x, mean.y
    );
    Ok(format!(
        "S_h[n] rms {rms:.3e},{level},{refine},{},{},patches,{:.4e},{:.4e},,\n",
        v.mesh.n_vertices(),
        scene.solver.bending_scheme.as_str(),
        mean.x,
        mean.y
    ))
}

/// The mean depth (a) of a level's flat triangles inside the unit sphere: one minus the
/// icosphere's volume-equivalent radius.
fn sag(level: u32) -> Result<f64> {
    Ok(1.0
        - Vesicle::new(icosphere(level)?)
            .geometry()
            .equivalent_radius())
}

/// `v` (refined once from `level`) with each vertex moved inward along its normal by the
/// difference between the coarse and the fine triangles' sag, weighted by the share of
/// refined faces around it: the refined part's flat triangles then lie as deep inside
/// the surface as the coarse part's.
fn sag_compensated(v: &Vesicle, level: u32) -> Result<Vesicle> {
    let (coarse, fine) = (sag(level)?, sag(level + 1)?);
    let t = v.mesh.topology.clone();
    let g = v.geometry();
    let mut mesh = v.mesh.clone();
    for (i, x) in mesh.positions.iter_mut().enumerate() {
        let faces = t.vertex_faces(i);
        let refined = faces.iter().filter(|&&f| t.face_generation(f) > 0).count();
        let share = refined as f64 / faces.len() as f64;
        *x -= g.vertex_normals[i] * ((coarse - fine) * share);
    }
    Ok(Vesicle::new(mesh))
}

fn main() -> Result<()> {
    let path = FacingPath::new(Vec3::new(-10.0, 0.5, 0.0), 0).context("an offset")?;
    let mut csv = String::from(
        "case,level,refine_levels,vertices,bending_scheme,placement,mean_ux,mean_uy,centroid_ux,centroid_uy\n",
    );
    let mut row = |case: &str,
                   level: u32,
                   refine: u32,
                   v: &Vesicle,
                   scene: &Scene,
                   placement: &str|
     -> Result<()> {
        let subtract = !placement.contains("no S_h[n]");
        let (mean, centroid) = velocities(v, scene, subtract)?;
        let scheme = scene.solver.bending_scheme.as_str();
        println!(
            "{case} L{level}+{refine} ({} vertices, {scheme}, {placement}): mean u = ({:+.3e}, {:+.3e}), centroid velocity ({:+.3e}, {:+.3e})",
            v.mesh.n_vertices(), mean.x, mean.y, centroid.x, centroid.y
        );
        writeln!(
            csv,
            "{case},{level},{refine},{},{scheme},{placement},{:.4e},{:.4e},{:.4e},{:.4e}",
            v.mesh.n_vertices(),
            mean.x,
            mean.y,
            centroid.x,
            centroid.y
        )?;
        Ok(())
    };
    for scheme in [
        BendingSchemeName::Julicher,
        BendingSchemeName::VoronoiCotangent,
    ] {
        let mut at_rest = Scene::default();
        at_rest.flow.capillary = 0.0;
        at_rest.time.tolerance = 0.0;
        at_rest.solver.bending_scheme = scheme;
        for level in 2..=4u32 {
            let sphere = Vesicle::new(icosphere(level)?);
            for refine in 0..=(5 - level).min(if level == 4 { 1 } else { 2 }) {
                let on_patches = refine_facing(&sphere, path, refine, 40.0)?;
                row(
                    "sphere at rest",
                    level,
                    refine,
                    &on_patches,
                    &at_rest,
                    "patches",
                )?;
                if refine > 0 {
                    let mut mesh = on_patches.mesh.clone();
                    mesh.positions.iter_mut().for_each(|p| *p = p.normalize());
                    row(
                        "sphere at rest",
                        level,
                        refine,
                        &Vesicle::new(mesh),
                        &at_rest,
                        "sphere",
                    )?;
                }
            }
        }
    }
    let dir = default_dir();
    let mut residuals: Vec<String> = Vec::new();
    for scheme in [
        BendingSchemeName::Julicher,
        BendingSchemeName::VoronoiCotangent,
    ] {
        for (level, top) in [(3u32, 2u32), (4, 1)] {
            let mut scene = Scene::default();
            scene.vesicle.mesh_level = level;
            scene.solver.bending_scheme = scheme;
            let (relaxed, _) = load_or_relax(&dir, &scene, 0, false, &mut Silent)?;
            scene.time.tolerance = 0.0;
            for refine in 0..=top {
                let v = refine_facing(&relaxed.vesicle, path, refine, 40.0)?;
                row("relaxed in shear", level, refine, &v, &scene, "patches")?;
                if refine == 1 {
                    let sagged = sag_compensated(&v, level)?;
                    let offset = "patches; sag offset";
                    row("relaxed in shear", level, refine, &sagged, &scene, offset)?;
                }
                if refine <= 1 {
                    let plain = "patches; no S_h[n] subtraction";
                    row("relaxed in shear", level, refine, &v, &scene, plain)?;
                    residuals.push(normal_residual(&v, &scene, level, refine)?);
                }
            }
        }
    }
    csv.extend(residuals);
    std::fs::write(CSV, csv)?;
    println!("wrote {CSV}");
    Ok(())
}
