//! `vesipair run` and `vesipair resume`: relax (or reuse the cache), run the pair into its
//! log, and report; Ctrl-C finishes the current step and the log.

use anyhow::{bail, Context, Result};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use vesipair::config::{step_params, Scene};
use vesipair::log::format::RunStatus;
use vesipair::log::reader::{Log, Selection};
use vesipair::log::resume::resume_point;
use vesipair::log::writer::{summary_record, LogLevel, Recorder, TensionColors};
use vesipair::protocol::cache;
use vesipair::protocol::{run_pair, start_pair, PairStart, PairSummary, RunError};
use vesipair::sim::relax::RelaxOutcome;

use crate::progress::{bar, RelaxProgress, RunObservers, RunProgress};
use crate::{load_scene, SceneArgs};

/// Relaxed vesicle `index` (0/1): from the cache if present, else computed and cached.
pub(crate) fn relaxed(
    scene: &Scene,
    index: usize,
    args: &SceneArgs,
    force: bool,
) -> Result<RelaxOutcome> {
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

pub(crate) fn print_relaxed(index: usize, o: &RelaxOutcome) {
    let g = o.vesicle.geometry();
    println!("vesicle {}: inclination ψ = {:.4} rad ({:.2}°), tank-treading period {:.5} η a³/κ, reduced volume {:.4}, xy cross-section radius R0 = {:.4} a", index + 1, o.inclination, o.inclination.to_degrees(), o.period, g.reduced_volume(), o.cross_section_radius);
}

/// Set by Ctrl-C: the run ends its current step, finishes the log and exits non-zero.
pub(crate) static INTERRUPTED: AtomicBool = AtomicBool::new(false);

pub(crate) fn install_interrupt_handler() -> Result<()> {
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

pub(crate) fn print_summary(summary: &PairSummary) {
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
pub(crate) fn execute(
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

pub(crate) fn cmd_run(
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

pub(crate) fn cmd_resume(path: &Path, summary_path: Option<&Path>, quiet: bool) -> Result<()> {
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
