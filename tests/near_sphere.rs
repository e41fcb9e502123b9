//! Near-spherical vesicles: the relaxation's integrator, the reach of the mesh's reduced
//! volume, and the step control that holds an explicit step within its limit.
use vesipair::config::{relax_params, relax_settings, step_params, Scene};
use vesipair::log::convert::{solver_stats, step_report};
use vesipair::log::proto::v1;
use vesipair::protocol::{initial_vesicle, round_reduced_volume};
use vesipair::sim::relax::{relax, RelaxError, RelaxOutcome};
use vesipair::sim::{Silent, SimError, Simulation, State};

fn scene(set: &[&str]) -> Result<Scene, vesipair::config::SceneError> {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    Scene::from_toml_str(Scene::DEFAULT_TOML, &set)
}

fn relaxed(scene: &Scene) -> Result<RelaxOutcome, RelaxError> {
    relax(
        initial_vesicle(scene, 0).expect("mesh"),
        relax_params(scene),
        &relax_settings(scene),
        &mut Silent,
    )
}

/// ν = 0.995 at level 3: Adams–Bashforth 2 at a fixed dt = 4e-4 is past its stability
/// limit (the near-sphere's tension), the default relaxation (SBDF2 under step control)
/// is not, and the mesh's reduced volume stays the prescribed one.
#[test]
fn a_near_sphere_relaxes_with_the_default_integrator_where_an_explicit_one_fails() {
    let explicit = scene(&[
        "vesicle.reduced_volume=0.995",
        "relax.integrator=ab2",
        "time.dt=4e-4",
        "time.tolerance=0",
    ])
    .unwrap();
    let failure = relaxed(&explicit).expect_err("AB2 at dt = 4e-4 is unstable at ν = 0.995");
    println!("relax.integrator = ab2: {failure}");
    assert!(matches!(failure, RelaxError::Sim(SimError::BlowUp { .. })));
    assert!(failure.to_string().contains("stability limit"), "{failure}");

    let default = scene(&["vesicle.reduced_volume=0.995"]).unwrap();
    let o = relaxed(&default).expect("steady");
    // the default mesh is relative: its ν is the scene's times its icosphere's
    let nu = o.vesicle.geometry().reduced_volume() / round_reduced_volume(&default, 0).unwrap();
    println!(
        "default (sbdf2): ψ = {:.4} rad after strain {:.1} ({} steps), ν = {nu:.9}",
        o.inclination, o.strain, o.steps
    );
    assert!((nu - 0.995).abs() < 1e-9, "ν = {nu}");
    // between the ν = 0.95 vesicle's 0.57 rad and the sphere's π/4
    assert!(
        o.inclination > 0.6 && o.inclination < std::f64::consts::FRAC_PI_4,
        "ψ = {}",
        o.inclination
    );
}

/// The step control keeps the explicit relaxation of the same vesicle within its
/// stability limit, with no change of `time.dt` = 4e-4.
#[test]
fn the_step_control_carries_an_explicit_relaxation_of_a_near_sphere() {
    let s = scene(&[
        "vesicle.reduced_volume=0.995",
        "relax.integrator=ab2",
        "time.dt=4e-4",
        "time.tolerance=1e-3",
    ])
    .unwrap();
    let o = relaxed(&s).expect("steady under step control");
    let mean_dt = o.strain / s.flow.capillary / o.steps as f64;
    println!(
        "ab2 under step control: ψ = {:.4} rad after strain {:.1}, {} steps, mean step {mean_dt:.3e} (time.dt {:.1e})",
        o.inclination, o.strain, o.steps, s.time.dt
    );
    assert!(mean_dt < s.time.dt, "the control shortened the steps");
    assert!(o.inclination > 0.6 && o.inclination < std::f64::consts::FRAC_PI_4);
}

/// A flat level-3 mesh cannot have ν = 0.999 (its icosphere's is 0.99852): the scene is
/// refused, naming the key and the remedy; with `solver.mesh_reduced_volume =
/// "relative"` (the default) the mesh stands for ν = 0.999 and relaxes.
#[test]
fn a_reduced_volume_beyond_the_flat_meshs_reach_is_refused_or_taken_relative() {
    let flat = "solver.mesh_reduced_volume=\"flat\"";
    let refused = scene(&["vesicle.reduced_volume=0.999", flat]).expect_err("out of reach");
    let text = refused.to_string();
    println!("{text}");
    assert!(
        text.contains("vesicle.reduced_volume") && text.contains("0.99852"),
        "{text}"
    );
    assert!(text.contains("solver.mesh_reduced_volume"), "{text}");
    let finer = ["vesicle.reduced_volume=0.999", "vesicle.mesh_level=4", flat];
    assert!(scene(&finer).is_ok());

    let s = scene(&["vesicle.reduced_volume=0.999"]).unwrap();
    let round = round_reduced_volume(&s, 0).expect("icosphere");
    let o = relaxed(&s).expect("steady");
    let nu = o.vesicle.geometry().reduced_volume() / round;
    println!(
        "relative: ψ = {:.4} rad, ν = {nu:.9} (mesh {:.6}, icosphere {round:.6})",
        o.inclination,
        nu * round
    );
    assert!((nu - 0.999).abs() < 1e-9, "ν = {nu}");
    assert!(o.inclination > 0.7 && o.inclination < std::f64::consts::FRAC_PI_4);
}

/// The step limit is part of the state: a simulation rebuilt from a state mid-run
/// (as a resumed run is) takes the same steps as the one that went on, and the limit
/// survives the log's solver record.
#[test]
fn the_step_limit_travels_with_the_state_and_the_log() {
    let s = scene(&[
        "vesicle.mesh_level=2",
        "vesicle.reduced_volume=0.99",
        "time.dt=2e-3",
        "time.tolerance=1e-4",
    ])
    .unwrap();
    let mut sim = Simulation::new(
        State::initial(vec![initial_vesicle(&s, 0).unwrap()]),
        step_params(&s),
    );
    let mut limited = None;
    for _ in 0..40 {
        let report = sim.step().expect("stable");
        let back = step_report(&solver_stats(&report), &v1::PairState::default());
        assert_eq!(back.step_limit, report.step_limit);
        assert_eq!(back.step_error, report.step_error);
        if report.step_limit.is_some() {
            limited = Some(report.step);
        }
    }
    println!(
        "last limited step {limited:?}, limit {:?}",
        sim.state.step_limit
    );
    assert!(limited.is_some(), "the control shortened some step");
    sim.reset_caches();
    let mut rebuilt = Simulation::new(sim.state.clone(), step_params(&s));
    for _ in 0..10 {
        let (a, b) = (sim.step().expect("stable"), rebuilt.step().expect("stable"));
        assert_eq!(a.dt.to_bits(), b.dt.to_bits());
    }
    assert_eq!(
        sim.state.vesicles[0].mesh.positions,
        rebuilt.state.vesicles[0].mesh.positions
    );
}
