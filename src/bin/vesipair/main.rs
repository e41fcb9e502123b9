//! The `vesipair` command line: relax one vesicle, run a pair, resume, inspect a log,
//! benchmark a step, print the scene, run a sweep.

mod bench;
mod inspect;
mod progress;
mod run;
mod sweep;
mod sweep_runner;
mod sweep_status;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use vesipair::cli::{check_output_dir, print_error};
use vesipair::config::Scene;
use vesipair::protocol::cache;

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

/// The scene: a file and `--set` overrides.
#[derive(Args, Clone, Default)]
pub(crate) struct SceneArgs {
    /// Scene file (TOML) [default: the embedded default scene, the paper's typical case:
    /// `vesipair scene` prints it].
    #[arg(long = "scene", value_name = "SCENE.toml")]
    pub(crate) scene: Option<PathBuf>,
    /// The scene file given without `--scene` (as in earlier versions).
    #[arg(value_name = "SCENE.toml", hide = true, conflicts_with = "scene")]
    pub(crate) scene_positional: Option<PathBuf>,
    /// Override a scene key, e.g. --set flow.capillary=10 --set pair.y0=1.5 (repeatable).
    /// Every key with its value and unit: `vesipair scene`; their meaning: docs/scene.md.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Worker threads (0: all cores); overrides solver.threads.
    #[arg(long, value_name = "N")]
    pub(crate) threads: Option<usize>,
}

/// What the commands that relax vesicles share: the cache and the progress bars.
#[derive(Args, Clone, Default)]
pub(crate) struct WorkArgs {
    /// Directory of the relaxed-vesicle cache [default: $VESIPAIR_CACHE or ~/.cache/vesipair].
    #[arg(long, value_name = "DIR")]
    pub(crate) cache_dir: Option<PathBuf>,
    /// No progress bars.
    #[arg(long, short)]
    pub(crate) quiet: bool,
}

impl WorkArgs {
    /// The cache directory, checked to take files before any work.
    pub(crate) fn checked_cache_dir(&self) -> Result<PathBuf> {
        let dir = self.cache_dir.clone().unwrap_or_else(cache::default_dir);
        check_output_dir("--cache-dir", &dir)?;
        Ok(dir)
    }
}

#[derive(Subcommand)]
enum Command {
    /// Relax one vesicle in shear to steady tank-treading; print its inclination ψ (rad,
    /// degrees) and tank-treading period (η a³/κ); cache the shape.
    Relax {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        work: WorkArgs,
        /// Which vesicle's parameters to relax (1 or 2).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=2))]
        vesicle: u8,
        /// Recompute even if a cached relaxation exists.
        #[arg(long)]
        force: bool,
    },
    /// Run a pair interaction: relax (or reuse the cache), place the vesicles at
    /// R12 = (x0, y0, z0) a, integrate until R12.x ≥ x_end.
    #[command(
        after_help = "Example: vesipair run --set vesicle.mesh_level=2 --set pair.y0=1 --out y1.mcap --json y1.json\nEvery scene key with its value: vesipair scene; their meaning and units: docs/scene.md."
    )]
    Run {
        #[command(flatten)]
        scene: SceneArgs,
        #[command(flatten)]
        work: WorkArgs,
        /// The run log (MCAP): every step's meshes, velocities (κ/(η a²)), tensions (κ/a²),
        /// R12 (a), solver statistics, and Foxglove viewer topics.
        #[arg(long, value_name = "FILE.mcap", default_value = "run.mcap")]
        out: PathBuf,
        /// Replace an existing log at --out (by default an existing log is never touched).
        #[arg(long)]
        overwrite: bool,
        /// Write the run summary (JSON: status, delta_y, delta_z, r0 in a; wall_seconds;
        /// drifts ...; for a run that did not complete, its status and the reason).
        #[arg(long, visible_alias = "summary", value_name = "FILE.json")]
        json: Option<PathBuf>,
    },
    /// Continue an interrupted or failed run from the last checkpoint in its log (see
    /// record.checkpoint_every); the result is bitwise that of an uninterrupted run.
    /// The log is replaced by the completed one.
    #[command(after_help = "Example: vesipair resume run.mcap --set time.max_steps=5000000")]
    Resume {
        /// Log of the interrupted or failed run (MCAP).
        log: PathBuf,
        /// Override a key of the recorded scene that does not change the trajectory
        /// (repeatable): time.max_steps, solver.threads, guard.*, record.flush_seconds.
        /// A failed run is resumed only with time.max_steps or a guard.* key, to lift what
        /// stopped it.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Worker threads (0: all cores); overrides solver.threads.
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// Write the run summary (JSON, as for `run`).
        #[arg(long, visible_alias = "summary", value_name = "FILE.json")]
        json: Option<PathBuf>,
        /// No progress bars.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Print what a log holds: topics with message counts and step/time ranges, run
    /// parameters, the run's /log lines (warnings, the error that ended it), summary and
    /// attachments. Works on truncated logs.
    Inspect {
        /// The log (MCAP).
        log: PathBuf,
        /// Also write the contents as JSON: topics with counts and step ranges, metadata
        /// (numbers, booleans and lists as such), /log lines, and sample values (R12 in a,
        /// tensions in κ/a², positions in a) at the first, middle and last recorded steps,
        /// for cross-checks with other readers.
        #[arg(long, value_name = "FILE.json")]
        json: Option<PathBuf>,
    },
    /// Time the steps of the default pair and the Stokeslet kernel.
    Bench {
        #[command(flatten)]
        scene: SceneArgs,
        /// Directory of the relaxed-vesicle cache whose shape is timed if present (else
        /// the unrelaxed one) [default: $VESIPAIR_CACHE or ~/.cache/vesipair].
        #[arg(long, value_name = "DIR")]
        cache_dir: Option<PathBuf>,
        /// Steps to time (after 3 warm-up steps); 0 = the whole pair stage, until
        /// R12.x ≥ pair.x_end (the default run's steps: about 550 at the defaults).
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

impl SceneArgs {
    /// The scene file, given with `--scene` or without.
    pub(crate) fn file(&self) -> Option<&Path> {
        self.scene.as_deref().or(self.scene_positional.as_deref())
    }

    /// The `--set` overrides, `--threads` last.
    pub(crate) fn overrides(&self) -> Vec<String> {
        let mut set = self.set.clone();
        if let Some(t) = self.threads {
            set.push(format!("solver.threads={t}"));
        }
        set
    }
}

/// The scene of `args`, parsed, overridden and validated.
pub(crate) fn load_scene(args: &SceneArgs) -> Result<Scene> {
    let set = args.overrides();
    Ok(match args.file() {
        Some(path) => Scene::from_file(path, &set)?,
        None => Scene::from_toml_str(Scene::DEFAULT_TOML, &set)?,
    })
}

/// Sizes the global thread pool by `solver.threads` (0: rayon's default, all cores).
pub(crate) fn init_threads(threads: usize) -> Result<()> {
    if threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .with_context(|| format!("cannot start {threads} worker threads"))?;
    }
    Ok(())
}

/// `vesipair sweep`: runs the points as child processes of this executable; Ctrl-C
/// reaches the children (their logs end as interrupted) and starts no further points.
fn cmd_sweep(args: &sweep::SweepArgs) -> Result<()> {
    install_interrupt_handler()?;
    if args.status {
        return sweep::print_status(args).map_err(Into::into);
    }
    if let (Some(dir), false) = (&args.cache_dir, args.dry_run) {
        check_output_dir("--cache-dir", dir)?;
    }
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

fn main() -> ExitCode {
    #[cfg(unix)]
    // SAFETY: restores the default SIGPIPE action (output piped into `head` then ends the
    // program quietly instead of a panic in println!) before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match run_command(&Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            print_error(e.as_ref());
            ExitCode::FAILURE
        }
    }
}

fn run_command(command: &Command) -> Result<()> {
    match command {
        Command::Relax {
            scene: args,
            work,
            vesicle,
            force,
        } => {
            let scene = load_scene(args)?;
            let dir = work.checked_cache_dir()?;
            init_threads(scene.solver.threads)?;
            let index = usize::from(*vesicle) - 1;
            let o = relaxed(&scene, index, &dir, work.quiet, *force)?;
            print_relaxed(&scene, index, &o)?;
        }
        Command::Run {
            scene,
            work,
            out,
            overwrite,
            json,
        } => {
            install_interrupt_handler()?;
            cmd_run(scene, work, out, *overwrite, json.as_deref())?
        }
        Command::Resume {
            log,
            set,
            threads,
            json,
            quiet,
        } => {
            install_interrupt_handler()?;
            cmd_resume(log, set, *threads, json.as_deref(), *quiet)?
        }
        Command::Inspect { log, json } => cmd_inspect(log, json.as_deref())?,
        Command::Bench {
            scene,
            cache_dir,
            steps,
            json,
        } => cmd_bench(scene, cache_dir.as_deref(), *steps, json.as_deref())?,
        Command::Scene { scene } => print!("{}", load_scene(scene)?.to_toml_string()),
        Command::Sweep(args) => cmd_sweep(args)?,
    }
    Ok(())
}
