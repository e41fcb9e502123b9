//! Where the explicit integrators stop being stable: a time step above the limit is
//! caught by the guard and reported, and every step the guard lets through is accurate.
use vesipair::config::step_params;
use vesipair::config::Scene;
use vesipair::mesh::Vec3;
use vesipair::protocol::initial_vesicle;
use vesipair::sim::{SimError, Simulation, State};

/// One level-2 vesicle of the default scene (ν = 0.95, Ca = 50) in shear from its
/// initial prolate shape, integrated to `t_end` with `dt` and `integrator`: the final
/// vertex positions relative to the centroid, or the guard's error. The steps are fixed
/// (`time.tolerance = 0`: no step control), and the self quadrature
/// is rebuilt every step (`quadrature_drift = 0`), so that what is measured is the
/// integrator's error: reusing it up to the default 0.02 edge lengths of drift adds an
/// error of about 5e-4 a here that does not shrink with dt.
fn run(dt: f64, integrator: &str, t_end: f64) -> Result<(Vec<Vec3>, f64), SimError> {
    let scene = Scene::from_toml_str(
        Scene::DEFAULT_TOML,
        &[
            "vesicle.mesh_level=2".to_string(),
            format!("time.dt={dt:e}"),
            format!("time.integrator={integrator}"),
            "time.tolerance=0".to_string(),
        ],
    )
    .expect("valid scene");
    let v = initial_vesicle(&scene, 0).expect("mesh");
    let edge = v.geometry().mean_edge;
    let state = State::initial(vec![v]);
    let mut params = step_params(&scene);
    params.quadrature_drift = 0.0;
    let mut sim = Simulation::new(state, params);
    let steps = (t_end / dt).round() as u64;
    for _ in 0..steps {
        sim.step()?;
    }
    let v = &sim.state.vesicles[0];
    let c = v.moments().centroid;
    Ok((v.mesh.positions.iter().map(|p| p - c).collect(), edge))
}

fn max_distance(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// On a ladder of steps doubling from 2.5e-4 to 3.2e-2 (level 2, Ca = 50, to t = 0.2,
/// i.e. 10 strain units; reference dt = 6.25e-5), every run either is stopped by the
/// guard with an error naming the step and the remedy, or ends within 2 % of a mean edge
/// length of the reference shape: no step passes the guard and returns a silently wrong
/// shape. Without the oscillation guard, Euler at dt = 8e-3 passed with an error of
/// 3.7e-2 a (12 % of an edge) at t = 0.4. The ladder must reach instability; no larger
/// step may pass once a smaller one was caught; Euler's observed order at small dt is
/// near 1, and AB2 is at least 3× more accurate than Euler there (its observed order on
/// this problem is also about 1, with a smaller constant; `--nocapture` prints both).
#[test]
fn steps_above_the_limit_are_caught_and_steps_below_it_are_accurate() {
    let t_end = 0.2;
    let ladder = [2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3, 8e-3, 1.6e-2, 3.2e-2];
    let mut smallest_error = Vec::new();
    for integrator in ["euler", "ab2"] {
        let (reference, edge) = run(6.25e-5, integrator, t_end).expect("dt = 6.25e-5 is stable");
        let tolerance = 0.02 * edge;
        let mut errors: Vec<(f64, f64)> = Vec::new();
        let mut caught = None;
        for dt in ladder {
            match run(dt, integrator, t_end) {
                Ok((shape, _)) => {
                    let e = max_distance(&shape, &reference);
                    println!("{integrator}: dt = {dt:.1e}: passes the guard, shape error {e:.3e} a (tolerance {tolerance:.3e} a)");
                    assert!(
                        caught.is_none(),
                        "{integrator}: dt = {dt:.1e} passed after {caught:?} was caught"
                    );
                    assert!(
                        e <= tolerance,
                        "{integrator}: dt = {dt:.1e} passes the guard but its shape error {e:.3e} a exceeds 2 % of an edge ({tolerance:.3e} a)"
                    );
                    errors.push((dt, e));
                }
                Err(err) => {
                    let text = err.to_string();
                    println!("{integrator}: dt = {dt:.1e}: caught: {text}");
                    assert!(text.contains("step"), "{text}");
                    match &err {
                        SimError::BlowUp { remedy, .. } => assert!(remedy.contains("time.dt")),
                        SimError::Tension { .. } => assert!(text.contains("reduce the time step")),
                        other => panic!("unexpected error {other}"),
                    }
                    caught.get_or_insert(dt);
                }
            }
        }
        let limit =
            caught.unwrap_or_else(|| panic!("{integrator}: the ladder never reached instability"));
        assert!(
            errors.len() >= 3,
            "{integrator}: fewer than three stable steps"
        );
        let ((dt0, e0), (dt1, e1)) = (errors[0], errors[1]);
        let observed = (e1 / e0).ln() / (dt1 / dt0).ln();
        println!("{integrator}: observed order {observed:.2} (dt {dt0:.1e} → {dt1:.1e}); first caught at dt = {limit:.1e}");
        if integrator == "euler" {
            assert!(
                (observed - 1.0).abs() < 0.35,
                "Euler: observed order {observed:.2}, expected ≈ 1"
            );
        }
        smallest_error.push(e0);
    }
    println!(
        "at dt = {:.1e}: Euler error / AB2 error = {:.1}",
        ladder[0],
        smallest_error[0] / smallest_error[1]
    );
    assert!(
        smallest_error[1] * 3.0 <= smallest_error[0],
        "AB2 ({:.3e} a) is not 3× more accurate than Euler ({:.3e} a)",
        smallest_error[1],
        smallest_error[0]
    );
}

/// The semi-implicit integrator (`sbdf2`, bending and tension linearised) removes the
/// bending step limit: on the same level-2 vesicle, AB2's largest stable step is found
/// by bisection (to 5 %, runs to t = 0.2), then `sbdf2` must pass the guard at 5× that
/// step, where AB2 itself is caught, and end within 5 % of a mean edge of the small-step
/// reference shape; between a quarter of that step and the step its observed order must
/// be near 2 (measured: 3.4 % and 0.20 % of an edge, order 2.0).
#[test]
fn the_semi_implicit_step_is_stable_at_five_times_the_explicit_limit() {
    let t_end = 0.2;
    let (reference, edge) = run(6.25e-5, "ab2", t_end).expect("dt = 6.25e-5 is stable");
    let (mut stable, mut unstable) = (2.5e-4, 3.2e-2);
    assert!(run(stable, "ab2", t_end).is_ok() && run(unstable, "ab2", t_end).is_err());
    while unstable / stable > 1.05 {
        let mid = (stable * unstable).sqrt();
        if run(mid, "ab2", t_end).is_ok() {
            stable = mid;
        } else {
            unstable = mid;
        }
    }
    let dt = 5.0 * stable;
    println!("AB2 stable up to dt = {stable:.3e} (level 2); semi-implicit at {dt:.3e}");
    let caught = run(dt, "ab2", t_end);
    assert!(caught.is_err(), "AB2 passed at 5× its own limit");
    let mut errors = Vec::new();
    for step in [dt, dt / 4.0] {
        let (shape, _) = run(step, "sbdf2", t_end)
            .unwrap_or_else(|e| panic!("sbdf2 at dt = {step:.3e} was stopped: {e}"));
        let e = max_distance(&shape, &reference);
        println!(
            "sbdf2: dt = {step:.3e}: shape error {e:.3e} a = {:.2} % of an edge",
            100.0 * e / edge
        );
        errors.push(e);
    }
    assert!(
        errors[0] <= 0.05 * edge,
        "sbdf2 at 5× the AB2 limit: shape error {:.3e} a exceeds 5 % of an edge",
        errors[0]
    );
    let observed = (errors[0] / errors[1]).ln() / 4f64.ln();
    println!("sbdf2: observed order {observed:.2} (dt/4 → dt)");
    assert!(
        observed > 1.5,
        "sbdf2: observed order {observed:.2} between dt/4 and dt, expected ≈ 2"
    );
}

/// Under the step control a step whose semi-implicit solve does not converge is retried
/// at half its size instead of stopping the run. Level 2 at dt = 2e-2 with at most 8
/// GMRES iterations: with fixed steps the first step fails, naming the iteration limit
/// as the remedy; under `time.tolerance` it is taken at a power-of-two fraction of
/// 2e-2 and the run goes on, its iterations counting every attempt.
#[test]
fn a_semi_implicit_solve_that_does_not_converge_halves_the_step_under_the_step_control() {
    let sim = |tolerance: &str| {
        let scene = Scene::from_toml_str(
            Scene::DEFAULT_TOML,
            &[
                "vesicle.mesh_level=2".to_string(),
                "time.dt=2e-2".to_string(),
                format!("time.tolerance={tolerance}"),
                "solver.implicit_max_iterations=8".to_string(),
            ],
        )
        .expect("valid scene");
        let v = initial_vesicle(&scene, 0).expect("mesh");
        Simulation::new(State::initial(vec![v]), step_params(&scene))
    };
    let message = sim("0")
        .step()
        .expect_err("8 iterations do not converge")
        .to_string();
    assert!(
        message.contains("semi-implicit solve did not converge")
            && message.contains("raise solver.implicit_max_iterations (now 8)"),
        "{message}"
    );
    let mut controlled = sim("1e-4");
    let first = controlled.step().expect("a shorter step converges");
    let halvings = (2e-2 / first.dt).log2();
    eprintln!(
        "first step {:.3e} ({halvings} halvings), {} iterations",
        first.dt, first.implicit_iterations
    );
    assert!(
        first.dt < 2e-2 && (halvings - halvings.round()).abs() < 1e-12,
        "{}",
        first.dt
    );
    assert!(first.implicit_iterations > 8);
    for _ in 0..3 {
        controlled.step().expect("the run goes on");
    }
}
