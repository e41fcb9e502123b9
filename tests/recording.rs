//! The run log: a run killed with SIGKILL or stopped with Ctrl-C leaves a readable log,
//! `vesipair resume` completes it with the uninterrupted run's result bit for bit, and
//! `vesipair inspect` handles truncated and non-MCAP files.
use crate::common::Dir;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use vesipair::log::format::topics;
use vesipair::log::proto::v1;
use vesipair::log::reader::{Log, Selection};
use vesipair::log::resume::resume_point;
use vesipair::protocol::PairSummary;

/// A level-2 pair over x = −3 … −1 a at steps of at most 1e-4 (under the default step
/// control): about 700 steps, a few seconds, long enough to be interrupted.
const SCENE: [&str; 12] = [
    "--set",
    "vesicle.mesh_level=2",
    "--set",
    "pair.x0=-3",
    "--set",
    "pair.x_end=-1",
    "--set",
    "record.checkpoint_every=50",
    "--set",
    "record.flush_seconds=0.2",
    "--set",
    "time.dt=1e-4",
];

fn vesipair() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vesipair"));
    c.env("RUST_BACKTRACE", "0");
    c
}

fn run_args<'a>(dir: &'a Dir, out: &'a Path, summary: &'a Path) -> Vec<std::ffi::OsString> {
    let mut a: Vec<std::ffi::OsString> = vec!["run".into(), "-q".into()];
    a.extend(SCENE.iter().map(Into::into));
    a.extend([
        "--out".into(),
        out.into(),
        "--summary".into(),
        summary.into(),
        "--cache-dir".into(),
        dir.file("cache").into(),
    ]);
    a
}

fn finished(out: Output, what: &str) -> Output {
    assert!(
        out.status.success(),
        "{what} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn summary(path: &Path) -> PairSummary {
    serde_json::from_str(&std::fs::read_to_string(path).expect("summary written"))
        .expect("summary JSON")
}

/// Polls the log a running child writes until its last checkpoint reaches `step`.
fn wait_for_checkpoint(child: &mut Child, log: &Path, step: u64) {
    let start = Instant::now();
    loop {
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the run ended ({status}) before it could be interrupted");
        }
        if let Ok(l) = Log::open(log) {
            if resume_point(&l).is_ok_and(|p| p.step >= step) {
                return;
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no checkpoint at step {step} after 300 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn killed_or_interrupted_runs_resume_to_the_uninterrupted_result() {
    let dir = Dir::new("resume");
    let (full_log, full_json) = (dir.file("full.mcap"), dir.file("full.json"));
    finished(
        vesipair()
            .args(run_args(&dir, &full_log, &full_json))
            .output()
            .expect("runs"),
        "uninterrupted run",
    );
    let reference = summary(&full_json);
    let log = Log::open(&full_log).expect("finished log opens");
    assert!(log.is_indexed() && log.warning().is_none());
    let states = log
        .frames::<v1::VesicleState>(&topics::state(1), Selection::All)
        .expect("states decode");
    assert_eq!(
        states.len() as u64,
        reference.steps + 1,
        "one state per step"
    );
    assert!(states.iter().enumerate().all(|(k, f)| f.step == k as u64));

    // SIGKILL partway: the complete chunks read back, and resume completes the run.
    let (killed_log, killed_json) = (dir.file("killed.mcap"), dir.file("killed.json"));
    let mut child = vesipair()
        .args(run_args(&dir, &killed_log, &killed_json))
        .stderr(Stdio::null())
        .spawn()
        .expect("starts");
    wait_for_checkpoint(&mut child, &killed_log, 150);
    child.kill().expect("SIGKILL");
    child.wait().expect("reaped");
    let truncated = Log::open(&killed_log).expect("a killed run's log opens");
    println!(
        "killed log: {} bytes, warning: {:?}",
        truncated.file_bytes(),
        truncated.warning()
    );
    assert!(!truncated.is_indexed() && truncated.warning().is_some());
    let pairs = truncated
        .frames::<v1::PairState>(topics::PAIR, Selection::All)
        .expect("complete chunks decode");
    assert!(pairs.len() >= 150, "{} steps recovered", pairs.len());
    assert!(
        pairs.len() < reference.steps as usize,
        "killed before the end"
    );
    finished(
        vesipair()
            .arg("inspect")
            .arg(&killed_log)
            .output()
            .expect("runs"),
        "inspect of a killed run's log",
    );
    finished(
        vesipair()
            .arg("resume")
            .arg(&killed_log)
            .arg("--summary")
            .arg(&killed_json)
            .arg("-q")
            .output()
            .expect("runs"),
        "resume after SIGKILL",
    );
    let resumed = summary(&killed_json);
    println!(
        "Δy uninterrupted {:.17} resumed {:.17} ({} steps); mean edge {:.17} and {:.17}",
        reference.delta_y, resumed.delta_y, resumed.steps, reference.mean_edge, resumed.mean_edge
    );
    // every field but the wall-clock ones is the uninterrupted run's, bit for bit
    let without_clock = |s: &PairSummary| {
        let mut s = s.clone();
        (s.wall_seconds, s.step_ms_mean) = (0.0, 0.0);
        serde_json::to_string(&s).expect("serialises")
    };
    assert_eq!(without_clock(&resumed), without_clock(&reference));
    assert_eq!(resumed.mean_edge.to_bits(), reference.mean_edge.to_bits());
    let completed = Log::open(&killed_log).expect("resumed log opens");
    assert!(completed.is_indexed());
    let pairs = completed
        .frames::<v1::PairState>(topics::PAIR, Selection::All)
        .expect("decodes");
    assert_eq!(pairs.len() as u64, reference.steps, "one /pair per step");
    assert!(pairs
        .iter()
        .enumerate()
        .all(|(k, f)| f.step == k as u64 + 1));

    // Ctrl-C (SIGINT): the run finishes its log properly, exits non-zero and says how to
    // resume.
    let (int_log, int_json) = (dir.file("int.mcap"), dir.file("int.json"));
    let mut child = vesipair()
        .args(run_args(&dir, &int_log, &int_json))
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    wait_for_checkpoint(&mut child, &int_log, 100);
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(sent.success());
    let out = child.wait_with_output().expect("exits");
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("after Ctrl-C: {}", stderr.trim());
    assert!(!out.status.success(), "an interrupted run exits non-zero");
    // the hint repeats the options the run was given
    let hint = format!(
        "vesipair resume {} --json {}",
        int_log.display(),
        int_json.display()
    );
    assert!(stderr.contains(&hint), "{stderr}");
    let interrupted = Log::open(&int_log).expect("opens");
    assert!(
        interrupted.is_indexed(),
        "an interrupted run finishes its log"
    );
    assert_eq!(
        interrupted
            .metadata("summary")
            .and_then(|m| m.get("status"))
            .map(String::as_str),
        Some("interrupted")
    );
    finished(
        vesipair()
            .arg("resume")
            .arg(&int_log)
            .arg("--json")
            .arg(&int_json)
            .arg("--threads")
            .arg("1")
            .arg("-q")
            .output()
            .expect("runs"),
        "resume after Ctrl-C",
    );
    assert_eq!(
        summary(&int_json).delta_y.to_bits(),
        reference.delta_y.to_bits()
    );
}

#[test]
fn inspect_rejects_non_mcap_and_survives_truncation_and_run_never_overwrites() {
    let dir = Dir::new("inspect");
    let junk = dir.file("notes.mcap");
    std::fs::write(&junk, "not a log\n").expect("write");
    let out = vesipair().arg("inspect").arg(&junk).output().expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    println!("{}", err.trim());
    assert!(!out.status.success());
    assert!(
        err.contains("not an MCAP file") && err.contains("notes.mcap"),
        "{err}"
    );
    let out = vesipair()
        .arg("inspect")
        .arg(dir.file("missing.mcap"))
        .output()
        .expect("runs");
    assert!(!out.status.success());

    // A short finished log, cut at many lengths: inspect never panics.
    let (log, json) = (dir.file("short.mcap"), dir.file("short.json"));
    let mut args = run_args(&dir, &log, &json);
    args.extend(["--set".into(), "pair.x_end=-2.95".into()]);
    finished(vesipair().args(args).output().expect("runs"), "short run");
    let bytes = std::fs::read(&log).expect("read");

    // a second run onto the same log refuses, leaving the recorded one intact
    let again = vesipair()
        .args(run_args(&dir, &log, &json))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&again.stderr);
    println!("{}", err.trim());
    assert!(
        !again.status.success() && err.contains("already exists"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&log).expect("read"),
        bytes,
        "the log is untouched"
    );

    let cut = dir.file("cut.mcap");
    for k in 1..=16 {
        let n = bytes.len() * k / 17;
        std::fs::write(&cut, &bytes[..n]).expect("write");
        let out = vesipair().arg("inspect").arg(&cut).output().expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "cut at {n} bytes: {err}");
        assert!(out.status.success(), "cut at {n} bytes: {err}");
    }
}
