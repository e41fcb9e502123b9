//! The `vesipair` command line: relax one vesicle, run a pair, resume, inspect a log,
//! benchmark a step, print the scene, run a sweep.

mod bench;
mod inspect;
mod progress;
mod run;
mod sweep;
mod sweep_runner;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use vesipair::config::Scene;

use crate::bench::cmd_bench;
use crate::inspect::cmd_inspect;
use crate::run::{
    cmd_resume, cmd_run, install_interrupt_handler, print_relaxed, relaxed, INTERRUPTED,
};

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
pub(crate) struct SceneArgs {
    /// Scene file (TOML); the embedded default (the paper's typical case) if omitted.
    pub(crate) scene: Option<PathBuf>,
    /// Override a scene key, e.g. --set flow.capillary=10 --set pair.y0=1.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Worker threads (0: all cores); overrides solver.threads.
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Directory of the relaxed-vesicle cache [default: $VESIPAIR_CACHE or ~/.cache/vesipair].
    #[arg(long, value_name = "DIR")]
    pub(crate) cache_dir: Option<PathBuf>,
    /// No progress bars.
    #[arg(long, short)]
    pub(crate) quiet: bool,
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
        /// The run log (MCAP): every step's meshes, velocities (κ/(η a²)), tensions (κ/a²),
        /// R12 (a), solver statistics, and Foxglove viewer topics.
        #[arg(long, value_name = "FILE.mcap", default_value = "run.mcap")]
        out: PathBuf,
        /// Replace an existing log at --out (by default an existing log is never touched).
        #[arg(long)]
        overwrite: bool,
        /// Write the run summary (JSON: delta_y, delta_z, r0 in a; wall_seconds; drifts ...).
        #[arg(long, value_name = "FILE.json")]
        summary: Option<PathBuf>,
    },
    /// Continue an interrupted run from the last checkpoint in its log (see
    /// record.checkpoint_every); the result is bitwise that of an uninterrupted run.
    /// The log is replaced by the completed one.
    Resume {
        /// Log of the interrupted run (MCAP).
        log: PathBuf,
        /// Write the run summary (JSON, as for `run`).
        #[arg(long, value_name = "FILE.json")]
        summary: Option<PathBuf>,
        /// No progress bars.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Print what a log holds: topics with message counts and step/time ranges, run
    /// parameters, summary and attachments. Works on truncated logs.
    Inspect {
        /// The log (MCAP).
        log: PathBuf,
        /// Also write the contents as JSON: topics with counts and step ranges, metadata,
        /// and sample values (R12 in a, tensions in κ/a², positions in a) at the first,
        /// middle and last recorded steps, for cross-checks with other readers.
        #[arg(long, value_name = "FILE.json")]
        json: Option<PathBuf>,
    },
    /// Time the steps of the default pair and the Stokeslet kernel.
    Bench {
        #[command(flatten)]
        scene: SceneArgs,
        /// Steps to time (after 3 warm-up steps); 0 = the whole pair stage, until
        /// R12.x ≥ pair.x_end (the default run's steps: about 1300 at the defaults).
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
    /// Run a lattice of initial offsets (y0, z0) over the paper's regions A, B, C (lengths
    /// in a) for the self-diffusion integral; resumable, shardable (--shard K/N or a SLURM
    /// array). Evaluate with `vesipair-diffusion SWEEP_DIR`.
    Sweep(sweep::SweepArgs),
}

pub(crate) fn load_scene(args: &SceneArgs) -> Result<Scene> {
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

/// `vesipair sweep`: runs the points as child processes of this executable; Ctrl-C
/// reaches the children (their logs end as interrupted) and starts no further points.
fn cmd_sweep(args: &sweep::SweepArgs) -> Result<()> {
    install_interrupt_handler()?;
    let exe = std::env::current_exe().context("cannot locate the vesipair executable")?;
    let tally = sweep::execute(args, exe, &|| !INTERRUPTED.load(Ordering::SeqCst))?;
    if args.dry_run {
        return Ok(());
    }
    print!("{tally}");
    if !tally.all_complete() {
        bail!(
            "{} of {} points are not complete: run `vesipair sweep {}` again to continue{}",
            tally.in_shard - tally.done - tally.skipped - tally.resumed,
            tally.in_shard,
            args.dir.display(),
            if tally.failed.is_empty() && tally.previously_failed.is_empty() {
                ""
            } else {
                " (add --retry-failed to re-run failed points)"
            }
        );
    }
    Ok(())
}

fn main() -> Result<()> {
    #[cfg(unix)]
    // SAFETY: restores the default SIGPIPE action (output piped into `head` then ends the
    // program quietly instead of a panic in println!) before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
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
        Command::Run {
            scene,
            out,
            overwrite,
            summary,
        } => {
            install_interrupt_handler()?;
            cmd_run(scene, out, *overwrite, summary.as_deref())?
        }
        Command::Resume {
            log,
            summary,
            quiet,
        } => {
            install_interrupt_handler()?;
            cmd_resume(log, summary.as_deref(), *quiet)?
        }
        Command::Inspect { log, json } => cmd_inspect(log, json.as_deref())?,
        Command::Bench { scene, steps, json } => cmd_bench(scene, *steps, json.as_deref())?,
        Command::Scene { scene } => print!("{}", load_scene(scene)?.to_toml_string()),
        Command::Sweep(args) => cmd_sweep(args)?,
    }
    Ok(())
}
