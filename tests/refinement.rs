//! Local refinement (`pair.refine_levels`): a refined sphere at rest must not swim, and a
//! refined mesh must survive the log.
use vesipair::config::{step_params, BendingSchemeName, Scene};
use vesipair::membrane::Vesicle;
use vesipair::mesh::{icosphere, Vec3};
use vesipair::protocol::facing::{refine_facing, FacingPath};
use vesipair::sim::{Simulation, State};

/// The area-weighted mean velocity (κ/(η a²)) of `vesicle` alone in a fluid at rest,
/// from one step: a sphere's bending and tension forces are balanced, so any is spurious.
fn swimming_speed(vesicle: &Vesicle, scheme: BendingSchemeName) -> Vec3 {
    let mut scene = Scene::default();
    scene.flow.capillary = 0.0;
    scene.time.tolerance = 0.0;
    scene.solver.bending_scheme = scheme;
    let mut params = step_params(&scene);
    params.dt = 1e-6;
    let mut sim = Simulation::new(State::initial(vec![vesicle.clone()]), params);
    let report = sim.step().expect("one step at rest");
    vesicle.geometry().area_mean(&report.velocities[0])
}

/// A level-2 sphere with the band facing the partner refined once, its vertices put on
/// the sphere: with the barycentric dual areas (the Jülicher scheme) its discrete bending
/// force makes it swim across the band; with the Voronoi areas it hardly does. At levels
/// 2 to 4 the Jülicher speed is 0.17–0.21 κ/(η a²) whatever the level (not an error that
/// shrinks with h), the Voronoi one 9.0e-3, 2.8e-3, 8.9e-4 (docs/results/refined_drift.csv).
#[test]
fn a_refined_sphere_at_rest_hardly_swims_with_the_voronoi_areas() {
    let path = FacingPath::new(Vec3::new(-10.0, 0.5, 0.0), 0).expect("an offset");
    let sphere = Vesicle::new(icosphere(2).expect("icosphere"));
    let mut refined = refine_facing(&sphere, path, 1, 40.0).expect("refined");
    refined
        .mesh
        .positions
        .iter_mut()
        .for_each(|p| *p = p.normalize());
    let refined = Vesicle::new(refined.mesh);
    let uniform = swimming_speed(&sphere, BendingSchemeName::VoronoiCotangent).norm();
    let voronoi = swimming_speed(&refined, BendingSchemeName::VoronoiCotangent).norm();
    let julicher = swimming_speed(&refined, BendingSchemeName::Julicher).norm();
    println!(
        "level 2 sphere at rest, swimming speed (κ/(η a²)): uniform {uniform:.2e}, refined once: voronoi_cotangent {voronoi:.2e}, julicher {julicher:.2e}"
    );
    assert!(uniform < 1e-6, "the uniform sphere swims at {uniform}");
    assert!(voronoi < 2e-2, "the refined sphere swims at {voronoi}");
    assert!(voronoi < julicher / 10.0);
}
