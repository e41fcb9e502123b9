//! A no-slip wall in the time step: a deformable vesicle in wall-bounded shear drifts
//! away from the wall (lift), while in free shear it keeps its height; a sphere pushed
//! through still fluid has the mobility of a rigid sphere near a wall.
use crate::common::orders;
use vesipair::config::{step_params, Scene};
use vesipair::mesh::Vec3;
use vesipair::protocol::initial_vesicle;
use vesipair::protocol::mobility::{brenner_drag, settled_sphere_mobility};
use vesipair::sim::{Simulation, State};
use vesipair::wall::Wall;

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
    let state = State::initial(vec![v]);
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

/// The settled mobility of a level-`level` ν = 1 vesicle ([`settled_sphere_mobility`])
/// with its centre `height` (a) above a wall below it (`None`: free space), and the
/// height at which it was measured.
fn mobility(level: u32, height: Option<f64>, force: Vec3) -> (f64, f64) {
    let m = settled_sphere_mobility(level, height.map(|h| Wall::new(-h, true)), force)
        .expect("a stable run");
    (m.mobility, m.height)
}

/// Far from the wall the rigid sphere's mobility returns with its leading corrections in
/// ξ = a/h: `1 − (9/8)ξ + ξ³/2` towards the wall (Lorentz; Brenner's series) and
/// `1 − (9/16)ξ + ξ³/8` parallel to it (Faxén), both up to O(ξ⁴). The ν = 1 vesicle,
/// held spherical by its isotropic tension, moves as a rigid sphere; parallel to the
/// wall its surface may also rotate, which enters only at O(ξ⁴).
#[test]
fn far_from_the_wall_a_sphere_has_the_mobility_corrections_of_lorentz_and_faxen() {
    let level = 3;
    let towards = Vec3::new(0.0, -10.0, 0.0);
    let along = Vec3::new(10.0, 0.0, 0.0);
    let (free, _) = mobility(level, None, towards);
    println!("level {level}: free-space mobility {free:.6} (exact 1)");
    assert!((free - 1.0).abs() < 3e-3, "free space: {free}");
    for h in [5.0, 10.0, 20.0] {
        let (normal, at) = mobility(level, Some(h), towards);
        let (parallel, at_parallel) = mobility(level, Some(h), along);
        let lorentz = 1.0 - 9.0 / 8.0 / at + 0.5 / at.powi(3);
        let faxen = 1.0 - 9.0 / 16.0 / at_parallel + 0.125 / at_parallel.powi(3);
        // the leading correction's coefficient, with the level's free-space error removed
        let c_normal = (1.0 - normal / free) * at;
        let c_parallel = (1.0 - parallel / free) * at_parallel;
        println!(
            "h/a = {at:.3}: towards the wall {normal:.6} (series {lorentz:.6}, error {:+.2e}; 1/Brenner {:.6}), (1 − M)h/a = {c_normal:.4} (9/8 + O(ξ²)); parallel {parallel:.6} (series {faxen:.6}, error {:+.2e}), (1 − M)h/a = {c_parallel:.4} (9/16 + O(ξ²))",
            normal / lorentz - 1.0,
            1.0 / brenner_drag(at),
            parallel / faxen - 1.0
        );
        let xi = 1.0 / h;
        assert!(
            (normal / lorentz - 1.0).abs() < 3e-3,
            "towards, h = {h}: {normal}"
        );
        assert!(
            (parallel / faxen - 1.0).abs() < 3e-3,
            "parallel, h = {h}: {parallel}"
        );
        let rel = |c: f64, exact: f64| (c / exact - 1.0).abs();
        assert!(
            rel(c_normal, 9.0 / 8.0) < 0.03 + 0.5 * xi * xi,
            "9/8: {c_normal}"
        );
        assert!(
            rel(c_parallel, 9.0 / 16.0) < 0.03 + 0.5 * xi * xi,
            "9/16: {c_parallel}"
        );
    }
}

/// Close to the wall a ν = 1 vesicle pushed towards it has Brenner's drag factor: within
/// 1 % at level 3 for h/a = 1.5, 2 and 4 (the height when measured is a little less),
/// with the errors at levels 2 and 3 and their observed order in the mesh size printed.
/// Level 4 (100 s a case) is in docs/wall.md, from `examples/wall_mobility.rs`.
#[test]
fn near_the_wall_a_sphere_pushed_towards_it_has_brenners_drag() {
    let towards = Vec3::new(0.0, -10.0, 0.0);
    for h in [1.5, 2.0, 4.0] {
        let errors: Vec<(f64, f64)> = (2..=3)
            .map(|level| {
                let (m, at) = mobility(level, Some(h), towards);
                (at, 1.0 / m / brenner_drag(at) - 1.0)
            })
            .collect();
        let order = orders(&errors.iter().map(|e| e.1.abs()).collect::<Vec<_>>());
        println!(
            "h/a = {h} (measured at {:.4}): drag factor {:.5} (Brenner); relative error at levels 2, 3: {:+.3e} {:+.3e}; observed order {:.2}",
            errors[1].0,
            brenner_drag(errors[1].0),
            errors[0].1,
            errors[1].1,
            order[0]
        );
        assert!(
            errors[1].1.abs() < 1e-2,
            "level 3, h = {h}: {:+.3e}",
            errors[1].1
        );
        assert!(
            errors[1].1.abs() < errors[0].1.abs(),
            "level 3 is no better at h = {h}"
        );
    }
}

/// Film drainage (examples/film_drainage.rs has gaps 0.5–0.02 a at levels 2 and 3): two
/// level-2 ν = 1 vesicles 0.2 a apart pushed head-on. Unforced they must not move; the
/// pinned tension's balanced normal force drives a spurious approach through the
/// near-field rule's error, which the cross-membrane S[n] subtraction removes. The drag
/// is then within 10 % of Brenner's (the film is under-resolved at this level).
#[test]
fn two_vesicles_pushed_together_drain_their_film_against_brenners_drag() {
    use vesipair::protocol::mobility::{free_surface_drag, settled_pair_approach, Settling};
    use vesipair::sim::StepParams;
    use vesipair::stokes::QuadratureOptions;
    let run = |subtract_cross_normal: bool| {
        let quadrature = QuadratureOptions {
            subtract_cross_normal,
            ..StepParams::default().quadrature
        };
        settled_pair_approach(2, 0.2, 0.5, quadrature, Settling::default()).expect("settles")
    };
    let (plain, subtracted) = (run(false), run(true));
    let exact = free_surface_drag(1.0 + 0.5 * subtracted.gap);
    let forced = 0.5 / (6.0 * std::f64::consts::PI * subtracted.drag);
    println!(
        "gap {:.4} a: unforced approach {:.2e} without, {:.2e} with the subtraction, against {forced:.2e} forced; drag {:.4} against Brenner's {exact:.4} ({:+.2} %)",
        subtracted.gap,
        plain.unforced,
        subtracted.unforced,
        subtracted.drag,
        100.0 * (subtracted.drag / exact - 1.0)
    );
    assert!(plain.unforced.abs() > 5.0 * forced, "{plain:?}");
    assert!(subtracted.unforced.abs() < 0.2 * forced, "{subtracted:?}");
    assert!(
        (subtracted.drag / exact - 1.0).abs() < 0.1,
        "{subtracted:?}"
    );
}
