//! The `vesipair` command line: relax one vesicle, run a pair, benchmark a step.

mod sweep;
mod sweep_runner;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use vesipair::config::{step_params, KernelPrecisionName, Scene};
use vesipair::log::format::{topics, RunStatus};
use vesipair::log::proto::v1;
use vesipair::log::reader::{Log, Selection};
use vesipair::log::resume::resume_point;
use vesipair::log::writer::{summary_record, LogLevel, Recorder, TensionColors};
use vesipair::mesh::Vec3;
use vesipair::protocol::cache;
use vesipair::protocol::{
    initial_vesicle, place_pair, run_pair, start_pair, PairStart, PairSummary, RunError,
};
use vesipair::sim::relax::RelaxOutcome;
use vesipair::sim::{Observer, ObserverError, Simulation, State, StepReport, StepTimings};
use vesipair::stokes::kernel::{stokeslet_sum, Soa};
use vesipair::stokes::mixed::stokeslet_sum_mixed;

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
    fn observe(&mut self, _state: &State, report: &StepReport) -> Result<(), ObserverError> {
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
        Ok(())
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

struct RunProgress {
    bar: ProgressBar,
    x0: f64,
}

impl Observer for RunProgress {
    fn observe(&mut self, state: &State, report: &StepReport) -> Result<(), ObserverError> {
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
        Ok(())
    }
}

/// Progress bar and recorder together.
struct RunObservers<'a> {
    progress: RunProgress,
    recorder: &'a mut Recorder,
}

impl Observer for RunObservers<'_> {
    fn observe(&mut self, state: &State, report: &StepReport) -> Result<(), ObserverError> {
        self.progress.observe(state, report)?;
        self.recorder.observe(state, report)
    }
}

/// Set by Ctrl-C: the run ends its current step, finishes the log and exits non-zero.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn install_interrupt_handler() -> Result<()> {
    ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond interrupt: exiting at once (the log keeps its complete chunks)");
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupt: finishing the current step and the log (Ctrl-C again to exit at once)"
        );
    })
    .context("cannot install the Ctrl-C handler")
}

fn print_summary(summary: &PairSummary) {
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
}

/// Runs the pair from `start` into `recorder`, then finishes the log; on interrupt or
/// failure the log is finished too (with the reason as a `/log` error) before reporting.
fn execute(
    scene: &Scene,
    start: PairStart,
    mut recorder: Recorder,
    out: &Path,
    summary_path: Option<&Path>,
    quiet: bool,
) -> Result<()> {
    let span = ((scene.pair.x_end - scene.pair.x0) * 100.0) as u64;
    let progress = RunProgress {
        bar: bar(
            quiet,
            span,
            "pair [{elapsed_precise}] [{bar:30}] {percent}% ETA {eta} {msg}",
        ),
        x0: scene.pair.x0,
    };
    progress
        .bar
        .set_position(((start.state.r12().x - scene.pair.x0) * 100.0).max(0.0) as u64);
    let mut observers = RunObservers {
        progress,
        recorder: &mut recorder,
    };
    let result = run_pair(scene, start, &mut observers, &|| {
        !INTERRUPTED.load(Ordering::SeqCst)
    });
    observers.progress.bar.finish_and_clear();
    match result {
        Ok(summary) => {
            print_summary(&summary);
            if let Some(w) = summary.contact_warning() {
                eprintln!("warning: {w}");
                recorder.log(LogLevel::Warning, summary.steps, summary.sim_time, &w);
            }
            if let Some(path) = summary_path {
                std::fs::write(path, serde_json::to_string_pretty(&summary)? + "\n")
                    .with_context(|| format!("cannot write the summary {}", path.display()))?;
            }
            let stats = recorder
                .finish(None, summary_record(RunStatus::Complete, Some(&summary)))
                .with_context(|| {
                    format!(
                        "the run finished but its log {} is incomplete",
                        out.display()
                    )
                })?;
            if !quiet {
                eprintln!(
                    "log: {} ({:.1} MB, {} messages, {:.1} kB per step)",
                    out.display(),
                    stats.file_bytes as f64 / 1e6,
                    stats.messages,
                    stats.file_bytes as f64 / 1e3 / summary.steps.max(1) as f64
                );
            }
            Ok(())
        }
        Err(e) => {
            let (status, step) = match &e {
                RunError::Interrupted { step } => (RunStatus::Interrupted, *step),
                RunError::Observer { step, .. } | RunError::UnresolvedContact { step, .. } => {
                    (RunStatus::Failed, *step)
                }
                RunError::Sim(
                    vesipair::sim::SimError::BlowUp { step, .. }
                    | vesipair::sim::SimError::Tension { step, .. },
                ) => (RunStatus::Failed, *step),
                _ => (RunStatus::Failed, 0),
            };
            let time = step as f64 * scene.time.dt;
            recorder.log(LogLevel::Error, step, time, &e.to_string());
            let finished = recorder.finish(None, summary_record(status, None));
            let log_note = match finished {
                Ok(_) => format!("the log {} is readable up to the last step", out.display()),
                Err(w) => format!(
                    "the log {} could not be finished ({w}); its complete chunks remain readable",
                    out.display()
                ),
            };
            if let RunError::Interrupted { step } = e {
                bail!(
                    "interrupted at step {step}; {log_note}. Continue with: vesipair resume {}",
                    out.display()
                );
            }
            Err(anyhow::Error::new(e).context(log_note))
        }
    }
}

fn cmd_run(
    args: &SceneArgs,
    out: &Path,
    overwrite: bool,
    summary_path: Option<&Path>,
) -> Result<()> {
    let scene = load_scene(args)?;
    if out.exists() && !overwrite {
        bail!(
            "the log {} already exists: choose another --out FILE.mcap, or pass --overwrite to replace it",
            out.display()
        );
    }
    let first = relaxed(&scene, 0, args, false)?;
    let second = if scene.relax_key(1) == scene.relax_key(0) {
        first.clone()
    } else {
        relaxed(&scene, 1, args, false)?
    };
    if !args.quiet {
        print_relaxed(0, &first);
    }
    let start = start_pair(&scene, &first.vesicle, &second.vesicle)?;
    let recorder = Recorder::start_run(out, &scene, &start)?;
    execute(&scene, start, recorder, out, summary_path, args.quiet)
}

fn cmd_resume(path: &Path, summary_path: Option<&Path>, quiet: bool) -> Result<()> {
    let log = Log::open(path)?;
    if let Some(w) = log.warning() {
        eprintln!("warning: {}: {w}", path.display());
    }
    if log.status() == Some(RunStatus::Complete) {
        bail!(
            "{} is the log of a completed run: nothing to resume (its summary: vesipair inspect {})",
            path.display(),
            path.display()
        );
    }
    let point = resume_point(&log)?;
    let scene = Scene::from_toml_str(&point.info.scene_toml, &[])
        .with_context(|| format!("the scene recorded in {}", path.display()))?;
    if !quiet {
        eprintln!(
            "resuming {} from the checkpoint at step {} (t = {:.5}; the log reached step {})",
            path.display(),
            point.step,
            point.start.state.time,
            point.last_recorded_step
        );
    }
    // Copy the log up to the checkpoint into a new file, then put it in the old one's
    // place: the old log is replaced only once the copy is on disk.
    let tmp = path.with_extension("resume.tmp");
    let colors = TensionColors {
        min: point.info.tension_color_min,
        max: point.info.tension_color_max,
    };
    let mut recorder = Recorder::create(&tmp, &scene, point.start.state.vesicles.len(), colors)?;
    for f in log.raw(None, Selection::Steps(0, point.step))? {
        recorder.write_raw(&f.topic, f.step, f.log_time, f.data)?;
    }
    recorder.mark_recorded(&point.start.state);
    recorder.sync()?;
    drop(log);
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot replace {} by {}", path.display(), tmp.display()))?;
    execute(&scene, point.start, recorder, path, summary_path, quiet)
}

/// Values at a few recorded steps, for comparison with readers written elsewhere.
fn inspect_samples(log: &Log) -> Result<serde_json::Value> {
    let pairs = log.frames::<v1::PairState>(topics::PAIR, Selection::All)?;
    let mut samples = Vec::new();
    if !pairs.is_empty() {
        let picks = [0, pairs.len() / 2, pairs.len() - 1];
        for &k in &picks {
            let p = &pairs[k];
            let r = p.message.r12.unwrap_or_default();
            let mut vesicles = Vec::new();
            for i in 0..2 {
                let frames = log.frames::<v1::VesicleState>(
                    &topics::state(i),
                    Selection::Steps(p.step, p.step),
                )?;
                if let Some(f) = frames.first() {
                    let m = &f.message;
                    vesicles.push(serde_json::json!({
                        "vesicle": i, "area": m.area, "volume": m.volume,
                        "position0": m.positions.get(..3),
                        "tension0": m.tension.first(),
                        "velocity0": m.velocities.get(..3),
                        "tension_sum": m.tension.iter().sum::<f64>(),
                    }));
                }
            }
            samples.push(serde_json::json!({
                "step": p.step, "time": p.message.time, "log_time": vesipair::log::format::log_time(p.message.time),
                "r12": [r.x, r.y, r.z], "min_gap": p.message.min_gap, "vesicles": vesicles,
            }));
        }
    }
    Ok(serde_json::Value::Array(samples))
}

fn cmd_inspect(path: &Path, json: Option<&Path>) -> Result<()> {
    let log = Log::open(path)?;
    println!(
        "{}: {:.2} MB, {}",
        path.display(),
        log.file_bytes() as f64 / 1e6,
        if log.is_indexed() {
            "indexed (summary and chunk index present)"
        } else {
            "not indexed: recovered"
        }
    );
    if let Some(w) = log.warning() {
        println!("warning: {w}");
    }
    let topics_found = log.topics()?;
    println!(
        "\n{:<22} {:<28} {:>9} {:>17} {:>23} {:>11}",
        "topic", "schema", "messages", "steps", "time (η a³/κ)", "kB/message"
    );
    for t in &topics_found {
        println!(
            "{:<22} {:<28} {:>9} {:>17} {:>23} {:>11.2}",
            t.topic,
            t.schema,
            t.messages,
            format!("{}..{}", t.first_step, t.last_step),
            format!("{:.5}..{:.5}", t.first_time, t.last_time),
            t.bytes as f64 / 1e3 / t.messages.max(1) as f64
        );
    }
    if topics_found.is_empty() {
        println!("(no messages)");
    }
    if let Ok(info) = log.frames::<v1::RunInfo>(topics::RUN, Selection::All) {
        if let Some(f) = info.last() {
            let i = &f.message;
            let r = i.r12_initial.unwrap_or_default();
            println!(
                "\nrun: {}; initial R12 = ({}, {}, {}) a, R0 = {:.5} a; checkpoints every {} steps, states every {}, viewer topics every {}",
                i.code_version, r.x, r.y, r.z, i.r0, i.checkpoint_every, i.record_every, i.viz_every
            );
        }
    }
    for (name, m) in log.metadata_records() {
        println!("\nmetadata `{name}` ({} entries):", m.len());
        for (k, v) in m {
            println!("  {k} = {v}");
        }
    }
    for a in log.attachments() {
        println!(
            "\nattachment `{}` ({}, {} bytes)",
            a.name,
            a.media_type,
            a.data.len()
        );
    }
    if let Some(out) = json {
        write_inspect_json(&log, &topics_found, path, out)?;
    }
    Ok(())
}

fn write_inspect_json(
    log: &Log,
    topics_found: &[vesipair::log::reader::TopicSummary],
    path: &Path,
    out: &Path,
) -> Result<()> {
    let topics_json: Vec<serde_json::Value> = topics_found
        .iter()
        .map(|t| {
            serde_json::json!({
                "topic": t.topic, "schema": t.schema, "messages": t.messages,
                "first_step": t.first_step, "last_step": t.last_step,
                "first_time": t.first_time, "last_time": t.last_time,
            })
        })
        .collect();
    let metadata: BTreeMap<&str, &BTreeMap<String, String>> = log
        .metadata_records()
        .iter()
        .map(|(n, m)| (n.as_str(), m))
        .collect();
    let attachments: Vec<serde_json::Value> = log
        .attachments()
        .iter()
        .map(|a| serde_json::json!({"name": a.name, "media_type": a.media_type, "bytes": a.data.len()}))
        .collect();
    let v = serde_json::json!({
        "path": path.display().to_string(),
        "indexed": log.is_indexed(),
        "warning": log.warning(),
        "topics": topics_json,
        "metadata": metadata,
        "attachments": attachments,
        "samples": inspect_samples(log)?,
    });
    std::fs::write(out, serde_json::to_string_pretty(&v)? + "\n")
        .with_context(|| format!("cannot write {}", out.display()))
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
    let whole_stage = steps == 0;
    let mut taken = 0;
    let start = Instant::now();
    while if whole_stage {
        sim.state.r12().x < scene.pair.x_end
    } else {
        taken < steps
    } {
        let r = sim.step()?;
        t.stokes += r.timings.stokes;
        t.tension += r.timings.tension;
        t.forces += r.timings.forces;
        t.other += r.timings.other;
        iterations += r.tension_iterations;
        taken += 1;
    }
    let steps = taken.max(1);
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
    let sum_f64 = k0.elapsed().as_secs_f64() / reps as f64;
    let groups: Vec<std::ops::Range<usize>> = {
        let mut start = 0;
        sim.state
            .vesicles
            .iter()
            .map(|v| {
                start += v.mesh.n_vertices();
                start - v.mesh.n_vertices()..start
            })
            .collect()
    };
    let k1 = Instant::now();
    for _ in 0..reps {
        stokeslet_sum_mixed(&p, &p, &f, &groups, &mut u);
    }
    let sum_mixed = k1.elapsed().as_secs_f64() / reps as f64;
    // the floor: one point sum in the arithmetic the steps use
    let (sum_s, precision) = match scene.solver.kernel_precision {
        KernelPrecisionName::Mixed => (sum_mixed, "mixed"),
        KernelPrecisionName::F64 => (sum_f64, "f64"),
    };
    let per = |x: f64| 1e3 * x / steps as f64;
    println!(
        "vesipair bench: {n} vertices (2 × {}), {threads} threads, {steps} steps",
        n / 2
    );
    println!(
        "  step total      {:8.2} ms  ({:.1} full {precision} point sums)",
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
        "  kernel: one full Stokeslet sum {:.3} ms in f64 ({:.3e} interactions/s), {:.3} ms mixed ({:.3e}/s)",
        sum_f64 * 1e3,
        (n * n) as f64 / sum_f64,
        sum_mixed * 1e3,
        (n * n) as f64 / sum_mixed
    );
    let rec = bench_recording(&scene, &mut sim, steps)?;
    println!(
        "  recording: {:.2} ms/step plain, {:.2} ms/step recorded (every step; viewer topics every {}) = {:+.1} % overhead",
        rec.plain_ms, rec.recorded_ms, scene.record.viz_every, rec.overhead_percent
    );
    println!(
        "    {} pairs of identical {}-step blocks: median {:+.1} %, range {:+.1} .. {:+.1} %",
        rec.pairs,
        BENCH_BLOCK,
        rec.overhead_median_percent,
        rec.overhead_range_percent.0,
        rec.overhead_range_percent.1
    );
    println!(
        "  log: {:.1} kB/step on disk ({:.1} kB/step of messages, {}); writer thread busy {:.2} ms/step, {:.0} MB/s of messages",
        rec.file_bytes_per_step / 1e3,
        rec.payload_bytes_per_step / 1e3,
        match scene.record.compression {
            vesipair::config::LogCompression::Zstd =>
                format!("zstd level {}", scene.record.compression_level),
            other => other.as_str().to_string(),
        },
        rec.writer_busy_ms_per_step,
        rec.writer_mb_per_s
    );
    println!(
        "  recorder CPU per step: {:.3} ms on the solver's thread + {:.3} ms on the writer thread = {:.1} % of {} cores over a plain step",
        rec.observe_cpu_ms,
        rec.writer_cpu_ms,
        100.0 * (rec.observe_cpu_ms + rec.writer_cpu_ms) / (threads as f64 * rec.plain_ms),
        threads
    );
    println!(
        "  recorder wall time on the solver's thread: {:.3} ms/step building and queueing messages; final wait for the writer {:.1} ms",
        rec.observe_ms, rec.finish_ms
    );
    for (topic, kb, count) in &rec.topics {
        println!("    {topic:<20} {kb:8.2} kB/message  × {count}");
    }
    if let Some(path) = json {
        let v = serde_json::json!({
            "vertices": n, "threads": threads, "steps": steps, "whole_pair_stage": whole_stage,
            "step_ms": 1e3 * wall, "stokes_ms": per(t.stokes), "tension_ms": per(t.tension),
            "forces_ms": per(t.forces), "rest_ms": per(t.other),
            "tension_iterations_mean": iterations as f64 / steps as f64,
            "kernel_sum_ms": sum_s * 1e3, "kernel_precision": precision,
            "kernel_interactions_per_s": (n * n) as f64 / sum_s,
            "kernel_sum_f64_ms": sum_f64 * 1e3, "kernel_sum_mixed_ms": sum_mixed * 1e3,
            "recording": {
                "plain_step_ms": rec.plain_ms, "recorded_step_ms": rec.recorded_ms,
                "overhead_percent": rec.overhead_percent,
                "overhead_median_percent": rec.overhead_median_percent,
                "overhead_range_percent": [rec.overhead_range_percent.0, rec.overhead_range_percent.1],
                "block_pairs": rec.pairs, "block_steps": BENCH_BLOCK,
                "writer_cpu_ms_per_step": rec.writer_cpu_ms,
                "observe_cpu_ms_per_step": rec.observe_cpu_ms,
                "file_bytes_per_step": rec.file_bytes_per_step,
                "payload_bytes_per_step": rec.payload_bytes_per_step,
                "writer_busy_ms_per_step": rec.writer_busy_ms_per_step,
                "writer_mb_per_s": rec.writer_mb_per_s,
                "observe_ms_per_step": rec.observe_ms, "finish_ms": rec.finish_ms,
                "viz_every": scene.record.viz_every,
                "compression": scene.record.compression.as_str(),
                "compression_level": scene.record.compression_level,
                "kb_per_message": rec.topics.iter().map(|(t, kb, _)| (t.clone(), *kb)).collect::<BTreeMap<_, _>>(),
            },
        });
        std::fs::write(path, serde_json::to_string_pretty(&v)? + "\n")?;
    }
    Ok(())
}

/// What recording costs, measured in one process by pairs of blocks of [`BENCH_BLOCK`]
/// steps that do exactly the same work: both blocks of a pair start from the same state
/// with the solver caches reset (as at a checkpoint), so they take bitwise the same steps,
/// preconditioner and quadrature rebuilds included; one is plain, one recorded
/// (alternating which comes first). A recorded block ends only when the writer thread has
/// taken in all its messages, so none of its work spills into the next block; finishing
/// the file is timed apart.
struct RecordingBench {
    plain_ms: f64,
    recorded_ms: f64,
    /// `Σ recorded / Σ plain − 1` over all pairs (%), and the median, smallest and largest
    /// of the pairs' own ratios.
    overhead_percent: f64,
    overhead_median_percent: f64,
    overhead_range_percent: (f64, f64),
    pairs: usize,
    file_bytes_per_step: f64,
    payload_bytes_per_step: f64,
    writer_busy_ms_per_step: f64,
    writer_mb_per_s: f64,
    /// CPU time per recorded step of the writer thread and of the recorder on the
    /// solver's thread (ms); 0 where thread CPU clocks are unavailable.
    writer_cpu_ms: f64,
    observe_cpu_ms: f64,
    /// Wall time in the recorder per recorded step on the solver's thread (building and
    /// queueing messages), and the final wait for the writer (ms).
    observe_ms: f64,
    finish_ms: f64,
    /// Topic, uncompressed kB per message, messages.
    topics: Vec<(String, f64, u64)>,
}

/// Steps per block of the recording benchmark.
const BENCH_BLOCK: u64 = 50;

fn bench_recording(scene: &Scene, sim: &mut Simulation, steps: u64) -> Result<RecordingBench> {
    use vesipair::log::writer::thread_cpu_seconds;
    let path = std::env::temp_dir().join(format!("vesipair-bench-{}.mcap", std::process::id()));
    let mut recorder = Recorder::create(
        &path,
        scene,
        sim.state.vesicles.len(),
        TensionColors::for_state(&sim.state),
    )?;
    recorder.begin(&v1::RunInfo::default(), &sim.state)?;
    recorder.drain()?;
    let pairs = (steps / BENCH_BLOCK).max(1) as usize;
    let (mut plain_s, mut recorded_s) = (0.0, 0.0);
    let (mut observe_s, mut observe_cpu_s) = (0.0, 0.0);
    let mut ratios = Vec::with_capacity(pairs);
    for pair in 0..pairs {
        let mut times = [0.0; 2];
        let order = if pair % 2 == 0 {
            [false, true]
        } else {
            [true, false]
        };
        let start = sim.state.clone();
        for record in order {
            sim.state = start.clone();
            sim.reset_caches();
            let t0 = Instant::now();
            for _ in 0..BENCH_BLOCK {
                let report = sim.step()?;
                if record {
                    let (t, c) = (Instant::now(), thread_cpu_seconds());
                    recorder.observe(&sim.state, &report)?;
                    observe_s += t.elapsed().as_secs_f64();
                    observe_cpu_s += thread_cpu_seconds().zip(c).map_or(0.0, |(b, a)| b - a);
                }
            }
            if record {
                recorder.drain()?;
            }
            times[usize::from(record)] = t0.elapsed().as_secs_f64();
        }
        plain_s += times[0];
        recorded_s += times[1];
        ratios.push(times[1] / times[0] - 1.0);
    }
    let t = Instant::now();
    let stats = recorder.finish(None, BTreeMap::new())?;
    let finish_s = t.elapsed().as_secs_f64();
    let log = Log::open(&path)?;
    let topics = log
        .topics()?
        .into_iter()
        .map(|t| {
            (
                t.topic,
                t.bytes as f64 / 1e3 / t.messages.max(1) as f64,
                t.messages,
            )
        })
        .collect();
    drop(log);
    let _ = std::fs::remove_file(&path);
    ratios.sort_by(f64::total_cmp);
    let recorded_steps = (pairs as u64 * BENCH_BLOCK) as f64;
    Ok(RecordingBench {
        plain_ms: 1e3 * plain_s / recorded_steps,
        recorded_ms: 1e3 * recorded_s / recorded_steps,
        overhead_percent: 100.0 * (recorded_s / plain_s - 1.0),
        overhead_median_percent: 100.0 * ratios[pairs / 2],
        overhead_range_percent: (100.0 * ratios[0], 100.0 * ratios[pairs - 1]),
        pairs,
        file_bytes_per_step: stats.file_bytes as f64 / recorded_steps,
        payload_bytes_per_step: stats.payload_bytes as f64 / recorded_steps,
        writer_busy_ms_per_step: 1e3 * stats.busy_seconds / recorded_steps,
        writer_mb_per_s: stats.payload_bytes as f64 / 1e6 / stats.busy_seconds.max(1e-9),
        writer_cpu_ms: 1e3 * stats.cpu_seconds / recorded_steps,
        observe_cpu_ms: 1e3 * observe_cpu_s / recorded_steps,
        observe_ms: 1e3 * observe_s / recorded_steps,
        finish_ms: 1e3 * finish_s,
        topics,
    })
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
