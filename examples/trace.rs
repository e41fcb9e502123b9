//! Prints the pair state every N steps of a run (R12, gap, tension iterations, cost):
//! a quick look at a run without the recorder.
//!
//! cargo run --release --example trace -- [--every N] [--set key=value]...
use anyhow::{Context, Result};
use vesipair::cache;
use vesipair::mesh::Vec3;
use vesipair::run::{initial_vesicle, place_pair, relax_settings, run_pair, step_params};
use vesipair::scene::Scene;
use vesipair::sim::relax::relax;
use vesipair::sim::{Observer, State, StepReport};

struct Trace {
    every: u64,
}
impl Observer for Trace {
    fn observe(&mut self, state: &State, r: &StepReport) {
        if r.step % self.every == 0 {
            let x = state.r12();
            let angle = state
                .vesicles
                .iter()
                .map(|v| {
                    vesipair::geometry::min_angle(&v.mesh.topology, &v.mesh.positions).to_degrees()
                })
                .fold(180.0, f64::min);
            println!(
                "step {:6} t {:.4} R12 ({:8.4} {:8.5} {:8.5}) gap {:.4} contacts {} its {} res {:.1e} area {:+.1e} vol {:+.1e} angle {:.1} {:.1} ms",
                r.step,
                r.time,
                x.x,
                x.y,
                x.z,
                r.min_gap,
                r.contact_pairs,
                r.tension_iterations,
                r.tension_residual,
                r.area_drift[0],
                r.volume_drift[0],
                angle,
                r.timings.total() * 1e3
            );
        }
    }
}

struct Quiet;
impl Observer for Quiet {
    fn observe(&mut self, _: &State, _: &StepReport) {}
}

fn main() -> Result<()> {
    let mut every = 100;
    let mut sets = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--every" => every = args.next().context("--every N")?.parse()?,
            "--set" => sets.push(args.next().context("--set key=value")?),
            other => anyhow::bail!("unknown argument {other}"),
        }
    }
    let scene = Scene::from_toml_str(Scene::DEFAULT_TOML, &sets)?;
    let dir = cache::default_dir();
    let (key, level) = (scene.relax_key(0), scene.vesicle(0).mesh_level);
    let relaxed = match cache::load(&dir, &key, level) {
        Some(o) => o,
        None => {
            let o = relax(
                initial_vesicle(&scene, 0)?,
                step_params(&scene),
                &relax_settings(&scene),
                &mut Quiet,
            )?;
            cache::save(&dir, &key, level, &o)?;
            o
        }
    };
    let state = place_pair(
        &relaxed.vesicle,
        &relaxed.vesicle,
        Vec3::new(scene.pair.x0, scene.pair.y0, scene.pair.z0),
    );
    let s = run_pair(&scene, state, &mut Trace { every }, &|| true)?;
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(())
}
