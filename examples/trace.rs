//! Prints the pair state every N steps of a run (R12, gap, tension iterations, cost):
//! a quick look at a run without the recorder.
//!
//! cargo run --release --example trace -- [--every N] [--set key=value]...
use anyhow::{Context, Result};
use vesipair::config::Scene;
use vesipair::protocol::cache;
use vesipair::protocol::run_pair;

use vesipair::sim::{Observer, ObserverError, State, StepReport};

struct Trace {
    every: u64,
}
impl Observer for Trace {
    fn observe(&mut self, state: &State, r: &StepReport) -> Result<(), ObserverError> {
        if r.step % self.every == 0 {
            let x = state.r12();
            let angle = state
                .vesicles
                .iter()
                .map(|v| {
                    vesipair::mesh::geometry::min_angle(&v.mesh.topology, &v.mesh.positions)
                        .to_degrees()
                })
                .fold(180.0, f64::min);
            println!(
                "step {:6} t {:.4} dt {:.2e} err {:.1e} R12 ({:8.4} {:8.5} {:8.5}) gap {:.4} contacts {} its {} implicit {} res {:.1e} area {:+.1e} vol {:+.1e} angle {:.1} {:.1} ms",
                r.step,
                r.time,
                r.dt,
                r.step_error.unwrap_or(0.0),
                x.x,
                x.y,
                x.z,
                r.min_gap,
                r.contact_pairs,
                r.tension_iterations,
                r.implicit_iterations,
                r.tension_residual,
                r.area_drift[0],
                r.volume_drift[0],
                angle,
                r.timings.total() * 1e3
            );
        }
        Ok(())
    }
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
    let start = cache::relaxed_pair(&cache::default_dir(), &scene)?;
    let s = run_pair(&scene, start, &mut Trace { every }, &|| true)?;
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(())
}
