//! The `vesipair` command line: relax one vesicle, run a pair, benchmark a step.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;
use vesipair::cache;
use vesipair::mesh::Vec3;
use vesipair::run::{check_no_overlap, initial_vesicle, place_pair, run_pair, step_params};
use vesipair::scene::Scene;
use vesipair::sim::relax::RelaxOutcome;
use vesipair::sim::{Observer, Simulation, State, StepReport, StepTimings};
use vesipair::stokes::kernel::{stokeslet_sum, Soa};

/// Boundary-integral simulation of two lipid vesicles in shear flow (Gires et al. 2014).
///
/// Units: length a (volume-equivalent radius), time η a³/κ, velocity κ/(η a²),
/// tension κ/a². Ca = η γ̇ a³/κ is the shear rate in these units.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Clone)]
struct SceneArgs {
    /// Scene file (TOML); the embedded default (the paper's typical case) if omitted.
    scene: Option<PathBuf>,
    /// Override a scene key, e.g. --set flow.capillary=10 --set pair.y0=1.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Worker threads (0: all cores); overrides solver.threads.
    #[arg(long)]
    threads: Option<usize>,
    /// Directory of the relaxed-vesicle cache [default: $VESIPAIR_CACHE or ~/.cache/vesipair].
    #[arg(long, value_name = "DIR")]
    cache_dir: Option<PathBuf>,
    /// No progress bars.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Relax one vesicle in shear to steady tank-treading; print its inclination ψ (rad,
    /// degrees) and tank-treading period (η a³/κ); cache the shape.
    Relax {
        #[command(flatten)]
        scene: SceneArgs,
        /// Which vesicle's parameters to relax (1 or 2).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=2))]
        vesicle: u8,
        /// Recompute even if a cached relaxation exists.
        #[arg(long)]
        force: bool,
    },
    /// Run a pair interaction: relax (or reuse the cache), place the vesicles at
    /// R12 = (x0, y0, z0) a, integrate until R12.x ≥ x_end.
    Run {
        #[command(flatten)]
        scene: SceneArgs,
        /// Write the run summary (JSON: delta_y, delta_z, r0 in a; wall_seconds; drifts ...).
        #[arg(long, value_name = "FILE.json")]
        summary: Option<PathBuf>,
    },
    /// Time the steps of the default pair and the Stokeslet kernel.
    Bench {
        #[command(flatten)]
        scene: SceneArgs,
        /// Steps to time (after 3 warm-up steps).
        #[arg(long, default_value_t = 30)]
        steps: u64,
        /// Write the figures as JSON.
        #[arg(long, value_name = "FILE.json")]
        json: Option<PathBuf>,
    },
    /// Print the fully resolved scene (defaults filled, overrides applied) as TOML.
    Scene {
        #[command(flatten)]
        scene: SceneArgs,
    },
}

fn load_scene(args: &SceneArgs) -> Result<Scene> {
    let mut set = args.set.clone();
    if let Some(t) = args.threads {
        set.push(format!("solver.threads={t}"));
    }
    let scene = match &args.scene {
        Some(path) => Scene::from_file(path, &set)?,
        None => Scene::from_toml_str(Scene::DEFAULT_TOML, &set)?,
    };
    if scene.solver.threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(scene.solver.threads)
            .build_global()
            .context("cannot set the thread count")?;
    }
    Ok(scene)
}

fn bar(quiet: bool, len: u64, template: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb
}

struct RelaxProgress {
    bar: ProgressBar,
    strain_per_step: f64,
}

impl Observer for RelaxProgress {
    fn observe(&mut self, _state: &State, report: &StepReport) {
        if report.step % 20 == 0 {
            self.bar
                .set_position((report.step as f64 * self.strain_per_step * 10.0) as u64);
            self.bar.set_message(format!(
                "step {} | {} tension its | {:.1} ms/step",
                report.step,
                report.tension_iterations,
                report.timings.total() * 1e3
            ));
        }
    }
}

/// Relaxed vesicle `index` (0/1): from the cache if present, else computed and cached.
fn relaxed(scene: &Scene, index: usize, args: &SceneArgs, force: bool) -> Result<RelaxOutcome> {
    let dir = args.cache_dir.clone().unwrap_or_else(cache::default_dir);
    let params = step_params(scene);
    let max = (scene.relax.max_strain * 10.0) as u64;
    let mut progress = RelaxProgress {
        bar: bar(args.quiet, max, &format!("relax vesicle {} [{{elapsed_precise}}] [{{bar:30}}] strain {{pos}}/{{len}} (×0.1) ETA {{eta}} {{msg}}", index + 1)),
        strain_per_step: params.capillary * params.dt,
    };
    let (outcome, provenance) = cache::load_or_relax(&dir, scene, index, force, &mut progress)?;
    progress.bar.finish_and_clear();
    if !args.quiet {
        match provenance {
            cache::Provenance::Cached(path) => eprintln!(
                "vesicle {}: relaxed shape from cache {}",
                index + 1,
                path.display()
            ),
            cache::Provenance::Computed(path) => eprintln!(
                "vesicle {}: relaxed in {} steps (strain {:.1}); cached at {}",
                index + 1,
                outcome.steps,
                outcome.strain,
                path.display()
            ),
        }
    }
    Ok(outcome)
}

fn print_relaxed(index: usize, o: &RelaxOutcome) {
    let g = o.vesicle.geometry();
    println!("vesicle {}: inclination ψ = {:.4} rad ({:.2}°), tank-treading period {:.5} η a³/κ, reduced volume {:.4}, xy cross-section radius R0 = {:.4} a", index + 1, o.inclination, o.inclination.to_degrees(), o.period, g.reduced_volume(), o.cross_section_radius);
}

struct RunProgress {
    bar: ProgressBar,
    x0: f64,
}

impl Observer for RunProgress {
    fn observe(&mut self, state: &State, report: &StepReport) {
        if report.step % 10 == 0 {
            let r = state.r12();
            self.bar
                .set_position(((r.x - self.x0) * 100.0).max(0.0) as u64);
            self.bar.set_message(format!(
                "R12 = ({:.3}, {:.4}, {:.4}) gap {:.3} | {:.1} ms/step",
                r.x,
                r.y,
                r.z,
                report.min_gap,
                report.timings.total() * 1e3
            ));
        }
    }
}

fn cmd_run(args: &SceneArgs, summary_path: Option<&Path>) -> Result<()> {
    let scene = load_scene(args)?;
    let first = relaxed(&scene, 0, args, false)?;
    let second = if scene.relax_key(1) == scene.relax_key(0) {
        first.clone()
    } else {
        relaxed(&scene, 1, args, false)?
    };
    if !args.quiet {
        print_relaxed(0, &first);
    }
    let r12 = Vec3::new(scene.pair.x0, scene.pair.y0, scene.pair.z0);
    let state = place_pair(&first.vesicle, &second.vesicle, r12);
    check_no_overlap(&state)?;
    let span = ((scene.pair.x_end - scene.pair.x0) * 100.0) as u64;
    let mut progress = RunProgress {
        bar: bar(
            args.quiet,
            span,
            "pair [{elapsed_precise}] [{bar:30}] {percent}% ETA {eta} {msg}",
        ),
        x0: scene.pair.x0,
    };
    let summary = run_pair(&scene, state, &mut progress, &|| true)?;
    progress.bar.finish_and_clear();
    println!(
        "Δy = {:+.5} a, Δz = {:+.5} a (Δy/R0 = {:+.4}, R0 = {:.4} a); {} steps, t = {:.4}, {:.1} s wall ({:.2} ms/step); min gap {:.4} a at x = {:.3}; drifts: area {:.2e}, volume {:.2e}; tension iterations {:.2}/step",
        summary.delta_y,
        summary.delta_z,
        summary.delta_y / summary.r0,
        summary.r0,
        summary.steps,
        summary.sim_time,
        summary.wall_seconds,
        summary.step_ms_mean,
        summary.min_gap,
        summary.min_gap_x,
        summary.area_drift_max,
        summary.volume_drift_max,
        summary.tension_iterations_mean
    );
    if let Some(path) = summary_path {
        std::fs::write(path, serde_json::to_string_pretty(&summary)? + "\n")
            .with_context(|| format!("cannot write the summary {}", path.display()))?;
    }
    Ok(())
}

fn cmd_bench(args: &SceneArgs, steps: u64, json: Option<&Path>) -> Result<()> {
    let scene = load_scene(args)?;
    let threads = rayon::current_num_threads();
    // Unrelaxed prolate shapes suffice for timing; use the cached relaxed one if present.
    let dir = args.cache_dir.clone().unwrap_or_else(cache::default_dir);
    let v = match cache::load(&dir, &scene.relax_key(0), scene.vesicle(0).mesh_level) {
        Some(o) => o.vesicle,
        None => initial_vesicle(&scene, 0)?,
    };
    let state = place_pair(
        &v,
        &v,
        Vec3::new(scene.pair.x0, scene.pair.y0, scene.pair.z0),
    );
    let n = state
        .vesicles
        .iter()
        .map(|v| v.mesh.n_vertices())
        .sum::<usize>();
    let mut sim = Simulation::new(state, step_params(&scene));
    for _ in 0..3 {
        sim.step()?;
    }
    let mut t = StepTimings::default();
    let mut iterations = 0;
    let start = Instant::now();
    for _ in 0..steps {
        let r = sim.step()?;
        t.stokes += r.timings.stokes;
        t.tension += r.timings.tension;
        t.forces += r.timings.forces;
        t.other += r.timings.other;
        iterations += r.tension_iterations;
    }
    let wall = start.elapsed().as_secs_f64() / steps as f64;
    // kernel throughput: one full sum over all point pairs
    let pts: Vec<Vec3> = sim
        .state
        .vesicles
        .iter()
        .flat_map(|v| v.mesh.positions.iter().copied())
        .collect();
    let p = Soa::from_vec3(&pts);
    let f = Soa::from_vec3(&pts.iter().map(|x| x * 0.3).collect::<Vec<_>>());
    let mut u = Soa::zeros(n);
    let reps = 20;
    let k0 = Instant::now();
    for _ in 0..reps {
        stokeslet_sum(&p, &p, &f, &mut u);
    }
    let sum_s = k0.elapsed().as_secs_f64() / reps as f64;
    let per = |x: f64| 1e3 * x / steps as f64;
    println!(
        "vesipair bench: {n} vertices (2 × {}), {threads} threads, {steps} steps",
        n / 2
    );
    println!(
        "  step total      {:8.2} ms  ({:.1} kernel sums)",
        1e3 * wall,
        wall / sum_s
    );
    println!(
        "  stokes          {:8.2} ms  (operator set-up, bending/shear velocity)",
        per(t.stokes)
    );
    println!(
        "  tension solve   {:8.2} ms  ({:.2} GMRES iterations/step)",
        per(t.tension),
        iterations as f64 / steps as f64
    );
    println!(
        "  forces          {:8.2} ms  (geometry, bending)",
        per(t.forces)
    );
    println!(
        "  rest            {:8.2} ms  (vertex update, corrections, guard)",
        per(t.other)
    );
    println!(
        "  kernel: one full Stokeslet sum {:.3} ms = {:.3e} interactions/s",
        sum_s * 1e3,
        (n * n) as f64 / sum_s
    );
    if let Some(path) = json {
        let v = serde_json::json!({
            "vertices": n, "threads": threads, "steps": steps,
            "step_ms": 1e3 * wall, "stokes_ms": per(t.stokes), "tension_ms": per(t.tension),
            "forces_ms": per(t.forces), "rest_ms": per(t.other),
            "tension_iterations_mean": iterations as f64 / steps as f64,
            "kernel_sum_ms": sum_s * 1e3, "kernel_interactions_per_s": (n * n) as f64 / sum_s,
        });
        std::fs::write(path, serde_json::to_string_pretty(&v)? + "\n")?;
    }
    Ok(())
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match &cli.command {
        Command::Relax {
            scene: args,
            vesicle,
            force,
        } => {
            let scene = load_scene(args)?;
            let index = usize::from(*vesicle) - 1;
            if scene.flow.capillary <= 0.0 {
                bail!("relaxation needs flow in the scene: flow.capillary = {} (allowed: > 0 for relax)", scene.flow.capillary);
            }
            let o = relaxed(&scene, index, args, *force)?;
            print_relaxed(index, &o);
        }
        Command::Run { scene, summary } => cmd_run(scene, summary.as_deref())?,
        Command::Bench { scene, steps, json } => {
            cmd_bench(scene, (*steps).max(1), json.as_deref())?
        }
        Command::Scene { scene } => print!("{}", load_scene(scene)?.to_toml_string()),
    }
    Ok(())
}
