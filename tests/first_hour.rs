//! The first hour as a user (issue 17): every failure caught before any work, explained
//! once, and recoverable; one convention for every command; numbers and words for
//! people. Each test runs the `vesipair` binary as a user would, on level-2 scenes of a
//! few hundred steps.
use crate::common::Dir;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use vesipair::log::reader::Log;
use vesipair::protocol::PairSummary;

/// A level-2 pair over x = −3 … −1 a at y0 = 0.5 a: 177 steps, about 2 s.
const SCENE: [&str; 8] = [
    "--set",
    "vesicle.mesh_level=2",
    "--set",
    "pair.x0=-3",
    "--set",
    "pair.x_end=-1",
    "--set",
    "record.checkpoint_every=20",
];

/// The binary under test: `VESIPAIR_BIN` if set (to run these checks against another
/// build), else the one cargo built.
fn vesipair() -> Command {
    let exe = std::env::var_os("VESIPAIR_BIN").unwrap_or(env!("CARGO_BIN_EXE_vesipair").into());
    let mut c = Command::new(exe);
    c.env("RUST_BACKTRACE", "0");
    c
}

fn run(args: &[&str]) -> (bool, String, String) {
    let out = vesipair().args(args).output().expect("binary runs");
    texts(out)
}

fn texts(out: Output) -> (bool, String, String) {
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn path(p: &Path) -> &str {
    p.to_str().expect("UTF-8 temp path")
}

/// `vesipair run -q` of [`SCENE`] with `extra` arguments.
fn pair_run(dir: &Dir, extra: &[&str]) -> (bool, String, String) {
    let cache = dir.file("cache");
    let mut args = vec!["run", "-q", "--cache-dir", path(&cache)];
    args.extend(SCENE);
    args.extend(extra);
    run(&args)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("JSON written")).expect("JSON")
}

/// Item 1: a pair that cannot reach `pair.x_end` (y0 ≤ 0, no shear, or far more steps
/// than `time.max_steps`) is refused by the scene check, with the estimate.
#[test]
fn a_pair_that_cannot_reach_x_end_is_refused_before_any_work() {
    for (set, names) in [
        ("pair.y0=-0.5", ["pair.y0", "-0.5"]),
        ("pair.y0=0", ["pair.y0", "never reaches"]),
        ("flow.capillary=0", ["flow.capillary", "> 0"]),
        (
            "pair.y0=1e-6",
            ["about 1.5e8 steps", "time.max_steps = 2000000"],
        ),
    ] {
        let (ok, _, err) = run(&["scene", "--set", set]);
        println!("--set {set}: {}", err.trim());
        assert!(!ok, "{set} must be refused");
        for n in names {
            assert!(err.contains(n), "{set}: `{n}` not in {err}");
        }
    }
    // the limit can be raised
    let (ok, _, err) = run(&[
        "scene",
        "--set",
        "pair.y0=1e-6",
        "--set",
        "time.max_steps=1000000000000",
    ]);
    assert!(ok, "{err}");
}

/// Item 2: unwritable `--json` and `--cache-dir` targets are found before the
/// relaxation: no log, no cache entry.
#[test]
fn output_paths_are_checked_before_any_work() {
    let dir = Dir::new("first-hour-outputs");
    let log = dir.file("run.mcap");
    let missing = dir.file("no/such/folder/summary.json");
    let (ok, _, err) = pair_run(&dir, &["--out", path(&log), "--json", path(&missing)]);
    println!("{}", err.trim());
    assert!(
        !ok && err.contains("--json") && err.contains("does not exist"),
        "{err}"
    );
    assert!(!log.exists(), "nothing recorded before the check");
    assert!(
        !dir.file("cache").exists(),
        "no relaxation before the check"
    );

    let not_a_dir = dir.file("file");
    std::fs::write(&not_a_dir, "").expect("write");
    let (ok, _, err) = run(&[
        "run",
        "-q",
        "--cache-dir",
        path(&not_a_dir),
        "--out",
        path(&log),
    ]);
    println!("{}", err.trim());
    assert!(
        !ok && err.contains("--cache-dir") && err.contains("not a directory"),
        "{err}"
    );
    assert!(!log.exists());

    let (ok, _, err) = run(&["inspect", path(&dir.0)]);
    println!("{}", err.trim());
    assert!(!ok && err.contains("is a directory"), "{err}");
}

/// Item 3: `solver.threads` is checked, and `vesipair scene` starts no thread pool.
#[test]
fn thread_counts_are_checked_and_scene_starts_no_threads() {
    let mut child = vesipair()
        .args(["scene", "--set", "solver.threads=99999"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let start = Instant::now();
    while child.try_wait().expect("polls").is_none() {
        if start.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("`scene --set solver.threads=99999` still running after 30 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let (ok, _, err) = texts(child.wait_with_output().expect("exits"));
    println!("{}", err.trim());
    assert!(
        !ok && err.contains("solver.threads") && err.contains("99999"),
        "{err}"
    );
    let (ok, out, err) = run(&["scene", "--set", "solver.threads=64"]);
    assert!(ok && out.contains("threads = 64"), "{err}");
}

/// Items 4 and 5: a run stopped by `time.max_steps` says why in its headline (once),
/// writes a `failed` summary with the reason, and is refused by `resume` until the limit
/// is raised; raised, the run continues from its last checkpoint to the result of a run
/// that never stopped. Keys that would change the trajectory are refused by name.
/// Item 6: `inspect` shows the run's /log lines, and its JSON gives typed metadata.
#[test]
fn a_failed_run_says_why_and_resumes_once_its_limit_is_raised() {
    let dir = Dir::new("first-hour-resume");
    let (full, full_json) = (dir.file("full.mcap"), dir.file("full.json"));
    let (ok, _, err) = pair_run(&dir, &["--out", path(&full), "--json", path(&full_json)]);
    assert!(ok, "{err}");
    let reference: PairSummary = serde_json::from_value(json(&full_json)).expect("summary");

    let (log, summary) = (dir.file("failed.mcap"), dir.file("failed.json"));
    // stopped two thirds of the way, after its last checkpoint (every 20 steps)
    let max_steps = reference.steps * 2 / 3;
    let checkpoint = max_steps / 20 * 20;
    assert!(
        checkpoint > 0,
        "the reference run is {} steps",
        reference.steps
    );
    let max_steps_set = format!("time.max_steps={max_steps}");
    let limit = ["--set", max_steps_set.as_str()];
    let (ok, _, err) = pair_run(
        &dir,
        &[&["--out", path(&log), "--json", path(&summary)], &limit[..]].concat(),
    );
    println!("{}", err.trim());
    assert!(!ok);
    let headline = err.lines().find(|l| l.starts_with("error: ")).unwrap_or("");
    assert!(
        headline.contains(&format!("time.max_steps = {max_steps}")),
        "headline: {headline}"
    );
    let repeated = err
        .lines()
        .filter(|l| l.contains("reached time.max_steps"))
        .count();
    assert_eq!(repeated, 1, "the reason is said once: {err}");
    assert!(err.contains("vesipair resume") && err.contains("--set time.max_steps="));
    let failed = json(&summary);
    assert_eq!(failed["status"], "failed");
    assert!(failed["reason"]
        .as_str()
        .is_some_and(|r| r.contains("time.max_steps")));

    // inspect shows the error that ended the run, in text and JSON
    let inspect_json = dir.file("inspect.json");
    let (ok, out, err) = run(&["inspect", path(&log), "--json", path(&inspect_json)]);
    assert!(ok, "{err}");
    assert!(
        out.contains("error: the run reached time.max_steps"),
        "{out}"
    );
    // item 11: numbers for people (the recorded x0 is -3.0000000000000004)
    assert!(out.contains("initial R12 = (-3, 0.5, "), "{out}");
    assert!(
        !out.contains("0000000") && !out.contains("9999999"),
        "{out}"
    );
    let lines = json(&inspect_json)["log_lines"].clone();
    assert!(
        lines
            .as_array()
            .is_some_and(|l| l.iter().any(|x| x["level"] == "error")),
        "{lines}"
    );

    let (ok, _, err) = run(&["resume", path(&log), "-q"]);
    println!("{}", err.trim());
    assert!(
        !ok && err.contains("failed run") && err.contains("time.max_steps"),
        "{err}"
    );
    // a thread count does not lift a step limit
    let (ok, _, err) = run(&["resume", path(&log), "-q", "--threads", "1"]);
    assert!(!ok && err.contains("failed run"), "{err}");
    let (ok, _, err) = run(&["resume", path(&log), "-q", "--set", "pair.y0=1"]);
    println!("{}", err.trim());
    assert!(
        !ok && err.contains("`pair.y0`") && err.contains("trajectory"),
        "{err}"
    );

    let resumed_json = dir.file("resumed.json");
    let (ok, _, err) = run(&[
        "resume",
        path(&log),
        "--set",
        "time.max_steps=100000",
        "--json",
        path(&resumed_json),
    ]);
    println!("{}", err.trim());
    assert!(ok, "{err}");
    assert!(
        err.contains(&format!("checkpoint at step {checkpoint}")),
        "{err}"
    );
    let resumed: PairSummary = serde_json::from_value(json(&resumed_json)).expect("summary");
    assert_eq!(json(&resumed_json)["status"], "complete");
    assert_eq!(resumed.delta_y.to_bits(), reference.delta_y.to_bits());
    assert_eq!(resumed.steps, reference.steps);

    // the resumed log records the scene it finished with, and says it was resumed
    let finished = Log::open(&log).expect("opens");
    assert_eq!(
        finished
            .metadata("run")
            .and_then(|m| m.get("time.max_steps"))
            .map(String::as_str),
        Some("100000")
    );
    let (ok, out, _) = run(&["inspect", path(&log), "--json", path(&inspect_json)]);
    let resumed_at = format!("resumed at step {checkpoint} with --set time.max_steps=100000");
    assert!(ok && out.contains(&resumed_at), "{out}");
    let meta = json(&inspect_json)["metadata"].clone();
    println!("typed metadata: {}", meta["summary"]);
    assert!(meta["summary"]["delta_y"].is_f64(), "{meta}");
    assert!(meta["summary"]["contact_resolved"].is_boolean(), "{meta}");
    assert!(meta["summary"]["mesh_levels"].is_array(), "{meta}");
    assert_eq!(meta["run"]["pair.x0"], -3.0);
    assert_eq!(meta["summary"]["status"], "complete");
}

/// Item 10, the binary's part: `--json` for every machine-readable output (`--summary`
/// kept as an alias), `--scene FILE` for `run` as for `sweep`, no option a command
/// ignores, the keys' listing named in `run --help`.
#[test]
fn every_command_takes_the_same_options() {
    let dir = Dir::new("first-hour-options");
    let scene = dir.file("scene.toml");
    let (ok, toml, _) = run(&["scene", "--set", "vesicle.mesh_level=2"]);
    assert!(ok);
    std::fs::write(&scene, toml).expect("write");
    let (log, summary) = (dir.file("a.mcap"), dir.file("a.json"));
    let (ok, _, err) = pair_run(
        &dir,
        &[
            "--scene",
            path(&scene),
            "--set",
            "pair.x_end=-2.9",
            "--out",
            path(&log),
            "--summary",
            path(&summary),
        ],
    );
    assert!(ok, "{err}");
    assert!(json(&summary)["delta_y"].is_f64());
    let sweep = dir.file("sweep");
    let (ok, _, err) = run(&[
        "sweep",
        path(&sweep),
        "--scene",
        path(&scene),
        "--regions",
        "A",
        "--spacing",
        "A=1",
        "--refine-y",
        "none",
        "--extent",
        "3",
        "--dry-run",
    ]);
    println!("{}", err.trim());
    assert!(ok, "{err}");
    // no y0 <= 0.1 line in a lattice without one
    assert!(!err.contains("y0 ≤"), "{err}");

    let (ok, _, err) = run(&["scene", "--cache-dir", path(&dir.0)]);
    assert!(
        !ok && err.contains("--cache-dir"),
        "scene takes no cache: {err}"
    );
    let (ok, out, _) = run(&["run", "--help"]);
    assert!(
        ok && out.contains("vesipair scene") && out.contains("docs/scene.md"),
        "{out}"
    );
    assert!(out.contains("--json") && out.contains("Example:"), "{out}");
    let (ok, out, _) = run(&["--version"]);
    assert!(ok && out.starts_with("vesipair "), "{out}");
}

/// Item 11, the binary's part: no Rust type names in errors, the nearest key suggested
/// for a misspelt one, the dry run's step count for people.
#[test]
fn errors_and_numbers_are_written_for_people() {
    let (ok, _, err) = run(&["scene", "--set", "time.dt=1e400"]);
    println!("{}", err.trim());
    assert!(
        !ok && err.contains("time.dt") && err.contains("1e400"),
        "{err}"
    );
    assert!(
        !err.contains("f64") && !err.contains("invalid type"),
        "{err}"
    );
    let (ok, _, err) = run(&["scene", "--set", "record.every=2.5"]);
    println!("{}", err.trim());
    assert!(
        !ok && err.contains("whole number") && !err.contains("u64"),
        "{err}"
    );
    let dir = Dir::new("first-hour-words");
    let file = dir.file("bad.toml");
    std::fs::write(&file, "[time]\ndt = \"small\"\n").expect("write");
    let (ok, _, err) = run(&["scene", "--scene", path(&file)]);
    println!("{}", err.trim());
    assert!(
        !ok && err.contains("a number") && !err.contains("f64"),
        "{err}"
    );

    let (ok, _, err) = run(&["scene", "--set", "pair.yo=1"]);
    println!("{}", err.trim());
    assert!(!ok && err.contains("did you mean `pair.y0`?"), "{err}");
    let (ok, _, err) = run(&["scene", "--set", "flow.capilary=1"]);
    assert!(
        !ok && err.contains("did you mean `flow.capillary`?"),
        "{err}"
    );

    let sweep = dir.file("sweep");
    let (ok, out, err) = run(&[
        "sweep",
        path(&sweep),
        "--regions",
        "A",
        "--spacing",
        "A=2",
        "--refine-y",
        "none",
        "--extent",
        "3",
        "--dry-run",
    ]);
    println!("{}{}", err.trim(), out.trim());
    assert!(ok, "{err}");
    let total = out.lines().last().unwrap_or("");
    assert!(
        total.starts_with("about ") && !total.contains("e2"),
        "{total}"
    );
    assert!(
        !err.contains("1 pairs") && !err.contains("1 points"),
        "{err}"
    );
}

/// Item 11: the unresolved-contact warning quotes the sensitivity of Δy to the contact
/// range measured nearest to the run's level and offset (docs/results/near_contact.csv),
/// not one figure for every run.
#[test]
fn the_contact_warning_quotes_the_sensitivity_measured_for_the_offset() {
    let study = std::fs::read_to_string("docs/results/near_contact.csv").expect("study table");
    let delta_y = |level: &str, y0: &str, range: &str| -> f64 {
        study
            .lines()
            .map(|l| l.split(',').collect::<Vec<_>>())
            .find(|f| f.len() > 4 && f[0] == level && f[1] == y0 && f[2] == range)
            .and_then(|f| f[4].parse().ok())
            .expect("measured")
    };
    let mut summary: PairSummary =
        serde_json::from_str(include_str!("../docs/results/default_run.json")).expect("summary");
    for (y0, key) in [(0.5, "0.5"), (1.1, "1")] {
        summary.y0 = y0;
        let w = summary
            .contact_warning()
            .expect("the default run is unresolved");
        let (d1, d2) = (delta_y("3", key, "1"), delta_y("3", key, "2"));
        let percent = format!("{:.0} %", 100.0 * ((d2 - d1) / d1).abs());
        println!("y0 = {y0}: {w}");
        assert!(
            w.contains(&percent) && w.contains(&format!("y0 = {key} a")),
            "{w}"
        );
        assert!(!w.contains("several per cent"), "{w}");
    }
}

/// Item 11: the relaxation reports how far it is from steady (its progress bar's
/// measure), reaching 1 when it stops, long before `relax.max_strain`.
#[test]
fn the_relaxation_reports_its_progress_towards_steady() {
    use vesipair::config::{relax_params, relax_settings, Scene};
    use vesipair::sim::{Observer, ObserverError, RelaxWindow, State, StepReport};
    struct Windows(Vec<RelaxWindow>);
    impl Observer for Windows {
        fn observe(&mut self, _: &State, _: &StepReport) -> Result<(), ObserverError> {
            Ok(())
        }
        fn relax_window(&mut self, w: &RelaxWindow) {
            self.0.push(w.clone());
        }
    }
    let scene =
        Scene::from_toml_str(Scene::DEFAULT_TOML, &["vesicle.mesh_level=2".into()]).expect("scene");
    let mut windows = Windows(Vec::new());
    let o = vesipair::sim::relax::relax(
        vesipair::protocol::initial_vesicle(&scene, 0).expect("mesh"),
        relax_params(&scene),
        &relax_settings(&scene),
        &mut windows,
    )
    .expect("steady");
    let w = &windows.0;
    for x in w {
        println!(
            "strain {:5.1}: {:8.2}× the tolerances, progress {:.2}",
            x.strain, x.excess, x.progress
        );
    }
    assert!(w.len() >= 2, "{} windows", w.len());
    assert_eq!(w[0].progress, 0.0);
    let last = w.last().expect("a window");
    assert!(last.excess < 1.0 && last.progress == 1.0, "{last:?}");
    assert!(w.iter().all(|x| (0.0..=1.0).contains(&x.progress)));
    println!(
        "steady at strain {:.1} of relax.max_strain = {}",
        o.strain, scene.relax.max_strain
    );
    assert!(o.strain < 0.5 * scene.relax.max_strain);
}

/// Item 8: a Ctrl-C that lands during the last step lets the run complete, and the run
/// says so (on stderr and in its log) instead of promising an interrupt. Level 4 makes
/// the one step of the pair stage long (seconds) enough to be hit; the relaxation is
/// cut to one window of one step by loose tolerances.
#[test]
fn an_interrupt_during_the_last_step_is_reported() {
    let dir = Dir::new("first-hour-last-step");
    let cache = dir.file("cache");
    let scene = [
        "--set",
        "vesicle.mesh_level=4",
        "--set",
        "pair.x0=-3",
        "--set",
        "pair.x_end=-2.995",
        "--set",
        "relax.window_strain=0.02",
        "--set",
        "relax.angle_tolerance=1",
        "--set",
        "relax.shape_tolerance=1",
    ];
    let (ok, _, err) = run(&[&["relax", "-q", "--cache-dir", path(&cache)], &scene[..]].concat());
    assert!(ok, "{err}");
    let log = dir.file("last.mcap");
    let child = vesipair()
        .args([
            "run",
            "-q",
            "--cache-dir",
            path(&cache),
            "--out",
            path(&log),
        ])
        .args(scene)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let start = Instant::now();
    while !log.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no log after 120 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // the log exists once step 0 is recorded: the one step is under way
    std::thread::sleep(Duration::from_millis(300));
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(sent.success());
    let (ok, _, err) = texts(child.wait_with_output().expect("exits"));
    println!("{}", err.trim());
    assert!(ok, "the run completed: {err}");
    assert!(
        err.contains("the interrupt came during the last step"),
        "{err}"
    );
    let (ok, out, _) = run(&["inspect", path(&log)]);
    assert!(
        ok && out.contains("the interrupt came during the last step"),
        "{out}"
    );
}

/// A deflated vesicle relaxed from the default 45° tangles its mesh while it turns (level
/// 3, ν = 0.8, Ca = 10: blow-up at a strain of about 1.4 whatever the step): the error
/// names the remedy, and the remedy works.
#[test]
fn a_deflated_relaxation_that_blows_up_names_its_starting_inclination() {
    let dir = Dir::new("first-hour-deflated");
    let cache = dir.file("cache");
    let base = [
        "relax",
        "-q",
        "--cache-dir",
        path(&cache),
        "--set",
        "vesicle.reduced_volume=0.8",
        "--set",
        "flow.capillary=10",
    ];
    let (ok, _, err) = run(&base);
    println!("{err}");
    assert!(
        !ok && err.contains("numerical blow-up") && err.contains("relax.initial_inclination"),
        "{err}"
    );
    let mut fixed = base.to_vec();
    fixed.extend(["--set", "relax.initial_inclination=0.4"]);
    let (ok, out, err) = run(&fixed);
    println!("{out}");
    assert!(ok && out.contains("inclination ψ = 0.36"), "{out}\n{err}");
}
