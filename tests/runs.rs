//! Whole-run behaviour on coarse meshes: determinism, the blow-up guard, relaxation,
//! the command line's handling of bad input.
use std::process::Command;
use vesipair::config::{relax_params, relax_settings, step_params, Scene};
use vesipair::mesh::Vec3;
use vesipair::protocol::{initial_vesicle, place_pair, run_pair, PairStart, RunError};
use vesipair::sim::relax::relax;
use vesipair::sim::{Silent, SimError, Simulation};

fn coarse_scene(extra: &[&str]) -> Scene {
    let mut set: Vec<String> = vec![
        "vesicle.mesh_level=2".into(),
        "pair.x0=-3".into(),
        "pair.y0=0.6".into(),
    ];
    set.extend(extra.iter().map(|s| s.to_string()));
    Scene::from_toml_str(Scene::DEFAULT_TOML, &set).expect("valid scene")
}

fn pair_sim(scene: &Scene) -> Simulation {
    let v = initial_vesicle(scene, 0).expect("mesh");
    let state = place_pair(
        &v,
        &v,
        Vec3::new(scene.pair.x0, scene.pair.y0, scene.pair.z0),
    );
    Simulation::new(state, step_params(scene))
}

#[test]
fn same_scene_gives_bitwise_identical_runs() {
    let scene = coarse_scene(&[]);
    let run = || {
        let mut sim = pair_sim(&scene);
        for _ in 0..5 {
            sim.step().expect("stable");
        }
        sim.state
            .vesicles
            .iter()
            .flat_map(|v| {
                v.mesh
                    .positions
                    .iter()
                    .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            })
            .collect::<Vec<u64>>()
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b, "two runs of the same scene differ");
}

#[test]
fn too_large_a_step_is_reported_as_blow_up_with_step_and_remedy() {
    // an explicit integrator at fixed steps: the step control would shorten them
    let scene = coarse_scene(&["time.integrator=ab2", "time.tolerance=0", "time.dt=0.02"]);
    let mut sim = pair_sim(&scene);
    let mut failure = None;
    for _ in 0..200 {
        if let Err(e) = sim.step() {
            failure = Some(e);
            break;
        }
    }
    let e = failure.expect("dt = 0.02 at level 2 must be detected as unstable");
    let text = e.to_string();
    println!("guard reported: {text}");
    assert!(text.contains("step"), "{text}");
    match e {
        SimError::BlowUp { remedy, .. } => assert!(remedy.contains("time.dt")),
        SimError::Tension { .. } => assert!(text.contains("reduce the time step")),
        other => panic!("unexpected error {other}"),
    }
}

#[test]
fn relaxation_reaches_steady_tank_treading() {
    let scene = coarse_scene(&["time.dt=2e-4"]);
    let o = relax(
        initial_vesicle(&scene, 0).expect("mesh"),
        relax_params(&scene),
        &relax_settings(&scene),
        &mut Silent,
    )
    .expect("steady");
    println!(
        "L2 relaxation: ψ = {:.4} rad after strain {:.1}, period {:.4}, R0 = {:.4} a",
        o.inclination, o.strain, o.period, o.cross_section_radius
    );
    // tank-treading vesicles at λ = 1 incline between 0 and 45° to the flow
    assert!(
        o.inclination > 0.1 && o.inclination < std::f64::consts::FRAC_PI_4,
        "ψ = {}",
        o.inclination
    );
    // the membrane goes round in about 4π/γ̇ (sphere: rotation at γ̇/2)
    let sphere_period = 4.0 * std::f64::consts::PI / scene.flow.capillary;
    assert!(
        o.period > sphere_period && o.period < 2.0 * sphere_period,
        "period {} vs sphere {}",
        o.period,
        sphere_period
    );
    let g = o.vesicle.geometry();
    assert!((g.area / o.vesicle.reference_area - 1.0).abs() < 1e-4);
}

fn vesipair(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_vesipair"))
        .args(args)
        .output()
        .expect("binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_input_is_rejected_naming_field_value_and_range() {
    for (set, field, value) in [
        (
            "vesicle.reduced_volume=1.2",
            "vesicle.reduced_volume",
            "1.2",
        ),
        ("flow.capillary=-1", "flow.capillary", "-1"),
        ("time.dt=0", "time.dt", "0"),
        ("vesicle.mesh_level=9", "vesicle.mesh_level", "9"),
        ("pair.x0=0.1", "overlap", "pair.x0"),
    ] {
        let (ok, err) = vesipair(&["scene", "--set", set]);
        println!("--set {set}: {}", err.trim());
        assert!(!ok, "{set} must fail");
        assert!(err.contains(field) && err.contains(value), "{set}: {err}");
    }
    let (ok, err) = vesipair(&["scene", "--set", "flow.shear=3"]);
    assert!(!ok && err.contains("shear"), "{err}");
    let (ok, err) = vesipair(&["run", "/nonexistent/scene.toml"]);
    assert!(!ok && err.contains("/nonexistent/scene.toml"), "{err}");
}

/// A close passage the level-2 meshes cannot resolve (y0 = 0.3 a: the gap falls below
/// one mean edge length, 0.31 a) is flagged in the summary with a warning naming
/// `solver.contact_range` and the remedy, or, with `guard.unresolved_contact = "error"`,
/// stops the run with an error naming the step; a far passage (y0 = 2.5 a) is resolved.
#[test]
fn an_unresolved_close_passage_is_flagged_or_stops_the_run() {
    let run = |extra: &[&str]| {
        let scene = coarse_scene(extra);
        let v = initial_vesicle(&scene, 0).expect("mesh");
        let state = place_pair(
            &v,
            &v,
            Vec3::new(scene.pair.x0, scene.pair.y0, scene.pair.z0),
        );
        run_pair(&scene, PairStart::fresh(state), &mut Silent, &|| true)
    };
    let close = run(&["pair.y0=0.3", "pair.x_end=3"]).expect("a warned run finishes");
    println!(
        "y0 = 0.3: min gap {:.3e} a, edge {:.3e} a, contact steps {}",
        close.min_gap, close.mean_edge, close.contact_steps
    );
    assert!(!close.contact_resolved);
    let w = close.contact_warning().expect("a warning");
    assert!(
        w.contains("solver.contact_range") && w.contains("vesicle.mesh_level"),
        "{w}"
    );

    let err = run(&[
        "pair.y0=0.3",
        "pair.x_end=3",
        "guard.unresolved_contact=error",
    ])
    .expect_err("the error policy stops the run");
    let text = err.to_string();
    println!("error policy: {text}");
    assert!(matches!(err, RunError::UnresolvedContact { step, .. } if step > 0));
    assert!(
        text.contains("guard.unresolved_contact") && text.contains("step"),
        "{text}"
    );

    let far = run(&["pair.y0=2.5", "pair.x_end=3"]).expect("far passage");
    println!("y0 = 2.5: min gap {:.3e} a", far.min_gap);
    assert!(far.contact_resolved && far.contact_warning().is_none());
}

/// A one-vesicle scene computes no pair terms: no near-singular corrections between
/// membranes, no contact, no gap (infinite); a close pair does compute them.
#[test]
fn a_single_vesicle_computes_no_pair_terms() {
    let scene = coarse_scene(&[]);
    let v = initial_vesicle(&scene, 0).expect("mesh");
    let state = vesipair::sim::State::initial(vec![v]);
    let mut sim = Simulation::new(state, step_params(&scene));
    for _ in 0..3 {
        let r = sim.step().expect("stable");
        assert_eq!((r.near_pairs, r.contact_pairs, r.separations), (0, 0, 0));
        assert!(r.min_gap.is_infinite() && !r.far_coupling && r.far_error.is_none());
    }
    let mut pair = pair_sim(&coarse_scene(&["pair.x0=-1", "pair.y0=1.8"]));
    let r = pair.step().expect("stable");
    println!(
        "close pair (gap {:.3} a): {} near-singular pairs between the membranes",
        r.min_gap, r.near_pairs
    );
    assert!(r.near_pairs > 0);
}

/// The far coupling switches itself on from its error budget, not a distance (level 2,
/// budget 1e-4: its estimated error is 2e-5 of Ca at 10 a, 1e-3 at 3 a): a pair 10 a
/// apart uses it after the first error estimate and moves as with full coupling to
/// within what the budget allows; a pair 3 a apart never does; with
/// `solver.far_tolerance = 0` it is never used.
#[test]
fn the_far_coupling_is_chosen_by_its_error_budget() {
    let steps = 24;
    let run = |extra: &[&str]| {
        let scene = coarse_scene(extra);
        let mut sim = pair_sim(&scene);
        let mut far = 0;
        for _ in 0..steps {
            far += usize::from(sim.step().expect("stable").far_coupling);
        }
        (far, sim.state.r12())
    };
    let (far, r12) = run(&["pair.x0=-10", "solver.far_tolerance=1e-4"]);
    let (none, r12_full) = run(&["pair.x0=-10", "solver.far_tolerance=0"]);
    let (close, _) = run(&["solver.far_tolerance=1e-4"]);
    let scene = coarse_scene(&[]);
    // the budget bounds each vertex's velocity error by 1e-4·Ca: over the run's time,
    // R12 (a difference of two centroids) can be off by at most twice that times t
    let bound = 2.0 * 1e-4 * scene.flow.capillary * steps as f64 * scene.time.dt;
    let difference = (r12 - r12_full).norm();
    println!(
        "10 a apart: far coupling in {far} of {steps} steps, R12 differs from full coupling by {difference:.3e} a (budget bound {bound:.3e} a); 3 a apart: {close} steps"
    );
    assert_eq!(
        far,
        steps - 1,
        "far apart the far coupling is used from step 2"
    );
    assert_eq!(none, 0, "far_tolerance = 0 turns it off");
    assert_eq!(close, 0, "3 a apart its error is above the budget");
    assert!(
        difference > 0.0 && difference < bound,
        "{difference:.3e} against {bound:.3e}"
    );
}
