//! A no-slip wall in the time step: a deformable vesicle in wall-bounded shear drifts
//! away from the wall (lift), while in free shear it keeps its height.
use vesipair::config::{step_params, Scene};
use vesipair::protocol::initial_vesicle;
use vesipair::sim::{Simulation, State};

/// The height change (a) of a level-2 ν = 0.95 vesicle's centroid over `steps` steps of
/// dt = 1e-3 at Ca = 10, starting from its prolate shape at the origin, with the scene
/// overrides `sets`.
fn height_change(sets: &[&str], steps: u64) -> f64 {
    let mut all = vec![
        "vesicle.mesh_level=2".to_string(),
        "flow.capillary=10".to_string(),
        "time.dt=1e-3".to_string(),
        "time.integrator=euler".to_string(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    let scene = Scene::from_toml_str(Scene::DEFAULT_TOML, &all).expect("valid scene");
    let v = initial_vesicle(&scene, 0).expect("mesh");
    let start = v.moments().centroid;
    let state = State {
        vesicles: vec![v],
        time: 0.0,
        step: 0,
    };
    let mut sim = Simulation::new(state, step_params(&scene));
    for _ in 0..steps {
        sim.step().expect("stable step");
    }
    sim.state.vesicles[0].moments().centroid.y - start.y
}

/// Wall 2 a below the centre (about 1 a below the membrane), 3 strain units: the
/// vesicle rises, and with the wall above it sinks as far; in free shear it keeps its
/// height to round-off.
#[test]
fn a_vesicle_in_wall_bounded_shear_rises_away_from_the_wall() {
    let steps = 300;
    let free = height_change(&[], steps);
    // the vesicle is stepped alone from the origin: its centre is 2 a above the wall
    let wall = height_change(&["wall.position=-2"], steps);
    // the wall 2 a above: the same scene turned by π about z (which maps the icosphere
    // and the prolate shape onto themselves), so the vesicle sinks as far
    let above = height_change(&["wall.position=2"], steps);
    println!(
        "height change over 3 strain units: {wall:.4e} a with the wall 2 a below, {above:.4e} a with it 2 a above, {free:.1e} a in free shear"
    );
    assert!(free.abs() < 1e-9, "free shear: {free}");
    assert!(wall > 1e-2, "with the wall below: {wall}");
    assert!(
        (above + wall).abs() < 1e-6 * wall,
        "with the wall above: {above}"
    );
}
