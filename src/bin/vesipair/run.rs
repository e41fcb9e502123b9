//! `vesipair run` and `vesipair resume`: relax (or reuse the cache), run the pair into its
//! log, and report; Ctrl-C finishes the current step and the log.

use anyhow::{bail, Context, Result};
use prost::Message as _;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use vesipair::cli::{check_optional_output, check_output_file, count};
use vesipair::config::Scene;
use vesipair::log::format::{topics, RunStatus, REASON_KEY, SUMMARY_RECORD};
use vesipair::log::reader::{Log, Selection};
use vesipair::log::resume::{resume_point, ResumePoint};
use vesipair::log::writer::{summary_record, LogLevel, Recorder, TensionColors};
use vesipair::protocol::{cache, facing, step_limit};
use vesipair::protocol::{run_pair, start_pair, PairStart, PairSummary, RunError};
use vesipair::sim::relax::RelaxOutcome;

use crate::progress::{bar, RelaxProgress, RunObservers, RunProgress};
use crate::{init_threads, load_scene, SceneArgs, WorkArgs};

/// Relaxed vesicle `index` (0/1): from the cache in `dir` if present, else computed and
/// cached.
pub(crate) fn relaxed(
    scene: &Scene,
    index: usize,
    dir: &Path,
    quiet: bool,
    force: bool,
) -> Result<RelaxOutcome> {
    let mut progress = RelaxProgress {
        bar: bar(quiet, 100, &format!("relax vesicle {} [{{elapsed_precise}}] [{{bar:30}}] {{pos}}% of the way to steady ETA {{eta}} {{msg}}", index + 1)),
    };
    let (outcome, provenance) = cache::load_or_relax(dir, scene, index, force, &mut progress)?;
    progress.bar.finish_and_clear();
    if !quiet {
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

/// The relaxed vesicle `index` of `scene` in one line; its reduced volume as the scene
/// prescribes it (`solver.mesh_reduced_volume`), with the mesh's own where they differ.
pub(crate) fn print_relaxed(scene: &Scene, index: usize, o: &RelaxOutcome) -> Result<()> {
    let mesh_nu = o.vesicle.geometry().reduced_volume();
    let round = vesipair::protocol::round_reduced_volume(scene, index)?;
    let nu = if round == 1.0 {
        format!("{mesh_nu:.6}")
    } else {
        format!(
            "{:.6} (the mesh's flat triangles: {mesh_nu:.6}, its icosphere's {round:.6})",
            mesh_nu / round
        )
    };
    println!("vesicle {}: inclination ψ = {:.4} rad ({:.2}°), tank-treading period {:.5} η a³/κ, reduced volume {nu}, xy cross-section radius R0 = {:.4} a", index + 1, o.inclination, o.inclination.to_degrees(), o.period, o.cross_section_radius);
    Ok(())
}

/// Set by Ctrl-C or SIGTERM (what `scancel` and a Slurm time limit send): the run ends
/// its current step, finishes the log and exits non-zero.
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
    .context("cannot install the Ctrl-C and SIGTERM handler")
}

pub(crate) fn print_summary(summary: &PairSummary) {
    println!(
        "Δy = {:+.5} a, Δz = {:+.5} a (Δy/R0 = {:+.4}, R0 = {:.4} a); {}, t = {:.4}, {:.1} s wall ({:.2} ms/step); min gap {:.4} a at x = {:.3}; drifts: area {:.2e}, volume {:.2e}; tension iterations {:.2}/step",
        summary.delta_y,
        summary.delta_z,
        summary.delta_y / summary.r0,
        summary.r0,
        count(summary.steps as usize, "step", "steps"),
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

/// Where a run's results go besides its log, and how to continue it.
pub(crate) struct Outputs<'a> {
    pub(crate) log: &'a Path,
    pub(crate) json: Option<&'a Path>,
    pub(crate) quiet: bool,
    /// `vesipair resume …` with the options this run was given.
    pub(crate) resume: String,
}

/// `vesipair resume LOG` with the options of the run that wrote it.
pub(crate) fn resume_command(
    log: &Path,
    json: Option<&Path>,
    threads: Option<usize>,
    quiet: bool,
) -> String {
    let mut c = format!("vesipair resume {}", log.display());
    if let Some(j) = json {
        c += &format!(" --json {}", j.display());
    }
    if let Some(t) = threads {
        c += &format!(" --threads {t}");
    }
    if quiet {
        c += " -q";
    }
    c
}

/// The summary file (`--json`): the run's status, for a run that did not complete the
/// reason and the step it stopped at, for a completed one every [`PairSummary`] field.
#[derive(serde::Serialize)]
struct SummaryFile<'a> {
    status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    reason: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    step: Option<u64>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    summary: Option<&'a PairSummary>,
}

fn write_summary(path: Option<&Path>, file: &SummaryFile) -> Result<()> {
    let Some(path) = path else {
        return Ok(());
    };
    std::fs::write(path, serde_json::to_string_pretty(file)? + "\n")
        .with_context(|| format!("cannot write the summary {}", path.display()))
}

/// Status and step of a run that stopped early.
fn stopped_at(e: &RunError) -> (RunStatus, u64) {
    match e {
        RunError::Interrupted { step } => (RunStatus::Interrupted, *step),
        RunError::Observer { step, .. } | RunError::UnresolvedContact { step, .. } => {
            (RunStatus::Failed, *step)
        }
        RunError::Sim(
            vesipair::sim::SimError::BlowUp { step, .. }
            | vesipair::sim::SimError::Tension { step, .. },
        ) => (RunStatus::Failed, *step),
        RunError::MaxSteps { max_steps, .. } => (RunStatus::Failed, *max_steps),
        _ => (RunStatus::Failed, 0),
    }
}

/// What lifts the limit that stopped a run, if resuming can.
fn resume_advice(e: &RunError, resume: &str) -> String {
    match e {
        RunError::MaxSteps { max_steps, .. } => format!(
            ". To continue it with a higher limit: {resume} --set time.max_steps={}",
            max_steps.saturating_mul(2)
        ),
        RunError::UnresolvedContact { .. } => format!(
            ". To continue it with a warning instead: {resume} --set guard.unresolved_contact=warn"
        ),
        _ => String::new(),
    }
}

/// Runs the pair from `start` into `recorder`, then finishes the log; on interrupt or
/// failure the log is finished too (with the reason as a `/log` error and in its summary)
/// before reporting.
pub(crate) fn execute(
    scene: &Scene,
    start: PairStart,
    mut recorder: Recorder,
    outputs: &Outputs,
) -> Result<()> {
    let span = ((scene.pair.x_end - scene.pair.x0) * 100.0) as u64;
    let progress = RunProgress {
        bar: bar(
            outputs.quiet,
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
        Ok(summary) => completed(summary, recorder, outputs),
        Err(e) => stopped(scene, &e, recorder, outputs),
    }
}

fn completed(summary: PairSummary, mut recorder: Recorder, outputs: &Outputs) -> Result<()> {
    print_summary(&summary);
    if let Some(w) = summary.contact_warning() {
        eprintln!("warning: {w}");
        recorder.log(LogLevel::Warning, summary.steps, summary.sim_time, &w);
    }
    if INTERRUPTED.load(Ordering::SeqCst) {
        let note = "the interrupt came during the last step: the run finished that step and is complete (nothing to resume)";
        eprintln!("note: {note}");
        recorder.log(LogLevel::Info, summary.steps, summary.sim_time, note);
    }
    let file = SummaryFile {
        status: RunStatus::Complete.as_str(),
        reason: None,
        step: None,
        summary: Some(&summary),
    };
    write_summary(outputs.json, &file)?;
    let log = outputs.log;
    let stats = recorder
        .finish(
            None,
            summary_record(RunStatus::Complete, Some(&summary), None),
        )
        .with_context(|| {
            format!(
                "the run finished but its log {} is incomplete",
                log.display()
            )
        })?;
    if !outputs.quiet {
        eprintln!(
            "log: {} ({:.1} MB, {} messages, {:.1} kB per step)",
            log.display(),
            stats.file_bytes as f64 / 1e6,
            stats.messages,
            stats.file_bytes as f64 / 1e3 / summary.steps.max(1) as f64
        );
    }
    Ok(())
}

fn stopped(scene: &Scene, e: &RunError, mut recorder: Recorder, outputs: &Outputs) -> Result<()> {
    let (status, step) = stopped_at(e);
    let reason = e.to_string();
    recorder.log(LogLevel::Error, step, step as f64 * scene.time.dt, &reason);
    let finished = recorder.finish(None, summary_record(status, None, Some(&reason)));
    let file = SummaryFile {
        status: status.as_str(),
        reason: Some(&reason),
        step: Some(step),
        summary: None,
    };
    let written = write_summary(outputs.json, &file);
    let log = outputs.log.display();
    let log_note = match finished {
        Ok(_) => format!("the log {log} is readable up to step {step}"),
        Err(w) => format!(
            "the log {log} could not be finished ({w}); its complete chunks remain readable"
        ),
    };
    written?;
    if let RunError::Interrupted { step } = e {
        bail!(
            "interrupted at step {step}; {log_note}. Continue with: {}",
            outputs.resume
        );
    }
    bail!("{reason}\n{log_note}{}", resume_advice(e, &outputs.resume))
}

pub(crate) fn cmd_run(
    args: &SceneArgs,
    work: &WorkArgs,
    out: &Path,
    overwrite: bool,
    json: Option<&Path>,
) -> Result<()> {
    let scene = load_scene(args)?;
    if out.exists() && !overwrite {
        bail!(
            "the log {} already exists: choose another --out FILE.mcap, or pass --overwrite to replace it",
            out.display()
        );
    }
    check_output_file("--out", out)?;
    check_optional_output("--json", json)?;
    let dir = work.checked_cache_dir()?;
    init_threads(scene.solver.threads)?;
    let warnings: Vec<String> = step_limit::step_warning(&scene)
        .into_iter()
        .chain(facing::refinement_warning(&scene))
        .collect();
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let first = relaxed(&scene, 0, &dir, work.quiet, false)?;
    let second = if scene.relax_key(1) == scene.relax_key(0) {
        first.clone()
    } else {
        relaxed(&scene, 1, &dir, work.quiet, false)?
    };
    if !work.quiet {
        print_relaxed(&scene, 0, &first)?;
    }
    let start = start_pair(&scene, &first.vesicle, &second.vesicle)?;
    let mut recorder = Recorder::start_run(out, &scene, &start)?;
    for w in &warnings {
        recorder.log(LogLevel::Warning, start.state.step, start.state.time, w);
    }
    let outputs = Outputs {
        log: out,
        json,
        quiet: work.quiet,
        resume: resume_command(out, json, args.threads, work.quiet),
    };
    execute(&scene, start, recorder, &outputs)
}

/// Keys of a recorded scene `resume --set` may change: none of them changes the
/// trajectory, only when the run stops and how its log is flushed.
const RESUME_KEYS: &[&str] = &[
    "time.max_steps",
    "solver.threads",
    "guard.max_velocity",
    "guard.min_angle_degrees",
    "guard.min_gap",
    "guard.oscillation_steps",
    "guard.unresolved_contact",
    "record.flush_seconds",
];

/// Whether the `key=value` of `resume --set` can lift what stopped a failed run (a step
/// limit or a guard), unlike the thread count or the flush interval.
fn lifts_a_stop(item: &str) -> bool {
    item.starts_with("time.max_steps") || item.starts_with("guard.")
}

/// Refuses `resume --set` keys that would change the recorded trajectory.
fn check_resume_keys(set: &[String]) -> Result<()> {
    for item in set {
        let key = item
            .split_once('=')
            .map_or(item.as_str(), |(k, _)| k)
            .trim();
        if !RESUME_KEYS.contains(&key) {
            bail!(
                "resume --set {item}: `{key}` would change the recorded run's trajectory, so its continuation would not be that run; allowed on resume: {} (start a new run with `vesipair run` to change anything else)",
                RESUME_KEYS.join(", ")
            );
        }
    }
    Ok(())
}

pub(crate) fn cmd_resume(
    path: &Path,
    set: &[String],
    threads: Option<usize>,
    json: Option<&Path>,
    quiet: bool,
) -> Result<()> {
    let mut set = set.to_vec();
    set.extend(threads.map(|t| format!("solver.threads={t}")));
    let set = set.as_slice();
    check_resume_keys(set)?;
    let log = Log::open(path)?;
    if let Some(w) = log.warning() {
        eprintln!("warning: {}: {w}", path.display());
    }
    match log.status() {
        Some(RunStatus::Complete) => bail!(
            "{} is the log of a completed run: nothing to resume (its summary: vesipair inspect {})",
            path.display(),
            path.display()
        ),
        Some(RunStatus::Failed) if !set.iter().any(|s| lifts_a_stop(s)) => {
            let reason = log
                .metadata(SUMMARY_RECORD)
                .and_then(|m| m.get(REASON_KEY))
                .map_or("no reason recorded", String::as_str);
            bail!(
                "{} is the log of a failed run ({reason}); resumed unchanged it would fail the same way: lift what stopped it with --set time.max_steps=N or a guard.* key",
                path.display()
            )
        }
        _ => {}
    }
    check_optional_output("--json", json)?;
    let point = resume_point(&log)?;
    let scene = Scene::from_toml_str(&point.info.scene_toml, set)?;
    init_threads(scene.solver.threads)?;
    if !quiet {
        eprintln!(
            "resuming {} from the checkpoint at step {} (t = {:.5}; the log reached step {})",
            path.display(),
            point.step,
            point.start.state.time,
            point.last_recorded_step
        );
    }
    let recorder = copy_until_checkpoint(&log, &point, &scene, set)?;
    drop(log);
    let tmp = path.with_extension("resume.tmp");
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot replace {} by {}", path.display(), tmp.display()))?;
    let outputs = Outputs {
        log: path,
        json,
        quiet,
        resume: resume_command(path, json, threads, quiet),
    };
    execute(&scene, point.start, recorder, &outputs)
}

/// Copies the log up to the checkpoint into `LOG.resume.tmp` (the old log is replaced
/// only once the copy is on disk), with the run record's scene replaced by the resumed
/// one when `--set` changed it, and a `/log` note of the changes.
fn copy_until_checkpoint(
    log: &Log,
    point: &ResumePoint,
    scene: &Scene,
    set: &[String],
) -> Result<Recorder> {
    let tmp = log.path().with_extension("resume.tmp");
    let colors = TensionColors {
        min: point.info.tension_color_min,
        max: point.info.tension_color_max,
    };
    let mut recorder = Recorder::create(&tmp, scene, point.start.state.vesicles.len(), colors)?;
    for f in log.raw(None, Selection::Steps(0, point.step))? {
        let data = if f.topic == topics::RUN && !set.is_empty() {
            let mut info = point.info.clone();
            info.scene_toml = scene.to_toml_string();
            info.encode_to_vec()
        } else {
            f.data
        };
        recorder.write_raw(&f.topic, f.step, f.log_time, data)?;
    }
    if !set.is_empty() {
        let state = &point.start.state;
        let note = format!(
            "resumed at step {} with {}",
            point.step,
            set.iter()
                .map(|s| format!("--set {s}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        recorder.log(LogLevel::Info, state.step, state.time, &note);
    }
    recorder.mark_recorded(&point.start.state);
    recorder.sync()?;
    Ok(recorder)
}
