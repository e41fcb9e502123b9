//! `vesipair sweep` and `vesipair-diffusion` end to end on a tiny sweep (level 2, region
//! A at spacing 1 without the y0 = 0.1 line: 6 points, x from −3 to 3 a): shards cover
//! the lattice once, an interrupted sweep resumes without redoing finished points, the
//! diffusion tool integrates the result.
use crate::common::Dir;
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant, SystemTime};
use vesipair::log::reader::Log;
use vesipair::log::resume::resume_point;
use vesipair::sweep::Manifest;

const LATTICE: [&str; 20] = [
    "--set",
    "vesicle.mesh_level=2",
    "--set",
    "record.checkpoint_every=50",
    "--set",
    "record.flush_seconds=0.2",
    "--set",
    "record.viz_every=1000000",
    "--regions",
    "A",
    "--spacing",
    "A=1",
    "--refine-y",
    "none",
    "--extent",
    "3",
    "--extent-near",
    "3",
    "--threads",
    "1",
];

fn sweep(dir: &Dir, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vesipair"));
    c.env("RUST_BACKTRACE", "0")
        .arg("sweep")
        .arg(dir.0.join("sweep"))
        .arg("-q")
        .arg("--cache-dir")
        .arg(dir.0.join("cache"))
        .args(extra);
    c
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn ok(o: Output, what: &str) -> String {
    let (out, err) = text(&o);
    assert!(o.status.success(), "{what} failed:\n{out}\n{err}");
    println!("{what}:\n{out}");
    out
}

/// The counts of the sweep's closing line.
fn counts(stdout: &str) -> BTreeMap<String, usize> {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("sweep: "))
        .unwrap_or_else(|| panic!("no tally in {stdout}"));
    let mut out = BTreeMap::new();
    let words: Vec<&str> = line
        .split([' ', ',', ':', ';', '('])
        .filter(|w| !w.is_empty())
        .collect();
    for w in words.windows(2) {
        if let Ok(n) = w[0].parse::<usize>() {
            out.entry(w[1].to_string()).or_insert(n);
        }
    }
    out
}

fn mtimes(dir: &Path, m: &Manifest) -> BTreeMap<String, SystemTime> {
    m.points
        .iter()
        .filter_map(|p| {
            let t = std::fs::metadata(dir.join(&p.log)).ok()?.modified().ok()?;
            Some((p.id.clone(), t))
        })
        .collect()
}

#[test]
fn a_tiny_sweep_shards_resumes_and_integrates() {
    let clock = Instant::now();
    let dir = Dir::new("sweep");
    let sd = dir.0.join("sweep");
    let mut first_args: Vec<&str> = LATTICE.to_vec();
    first_args.extend(["--shard", "1/2", "--jobs", "2"]);

    // shard 1 of 2 creates the manifest and runs points 0, 2, 4
    let out = ok(
        sweep(&dir, &first_args).output().expect("spawn"),
        "shard 1/2",
    );
    let c1 = counts(&out);
    let manifest = Manifest::load(&sd).expect("manifest written");
    assert_eq!(manifest.points.len(), 6, "{:?}", manifest.points);
    assert_eq!((c1["points"], c1["done"]), (3, 3), "{out}");
    for (i, p) in manifest.points.iter().enumerate() {
        assert_eq!(sd.join(&p.log).exists(), i % 2 == 0, "{}", p.id);
    }
    let t_shard1 = clock.elapsed().as_secs_f64();
    let before = mtimes(&sd, &manifest);

    // shard 2 of 2, one point at a time, interrupted (Ctrl-C to its process group)
    // once its first run has a checkpoint
    let mut child = sweep(&dir, &["--shard", "2/2", "--jobs", "1"])
        .process_group(0)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let first = sd.join(&manifest.points[1].log);
    let start = Instant::now();
    loop {
        if let Ok(l) = Log::open(&first) {
            if resume_point(&l).is_ok_and(|p| p.step >= 50) {
                break;
            }
        }
        assert!(
            child.try_wait().expect("wait").is_none(),
            "the sweep ended before it could be interrupted"
        );
        assert!(start.elapsed() < Duration::from_secs(60), "no checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: sends SIGINT to the process group of the child just spawned.
    let sent = unsafe { libc::kill(-(child.id() as i32), libc::SIGINT) };
    assert_eq!(sent, 0, "kill failed");
    let o = child.wait_with_output().expect("wait");
    let (out, err) = text(&o);
    println!("interrupted shard 2/2:\n{out}\n{err}");
    assert!(
        !o.status.success(),
        "an interrupted sweep must exit non-zero"
    );
    let c2 = counts(&out);
    assert_eq!(
        (c2["points"], c2["done"], c2["interrupted"]),
        (3, 0, 3),
        "{out}"
    );
    assert!(err.contains("not complete"), "{err}");
    // --status reads the same from the files: 3 complete, the interrupted one stopped
    let status = ok(
        sweep(&dir, &["--status"]).output().expect("spawn"),
        "--status",
    );
    println!("{status}");
    assert!(
        status.contains("3 complete, 0 running") && status.contains("1 stopped"),
        "{status}"
    );
    assert!(status.contains("ETA ≈"), "{status}");

    // the whole sweep again, with no lattice options: reuses the manifest, skips the
    // finished points without touching their logs, resumes the interrupted one
    let out = ok(
        sweep(&dir, &["--jobs", "2"]).output().expect("spawn"),
        "full sweep",
    );
    let c = counts(&out);
    assert_eq!(
        (
            c["points"],
            c["done"],
            c["skipped"],
            c["resumed"],
            c["failed"]
        ),
        (6, 2, 3, 1, 0),
        "{out}"
    );
    let after = mtimes(&sd, &manifest);
    for (id, t) in &before {
        assert_eq!(after.get(id), Some(t), "{id} was rewritten");
    }
    // two shards together covered the lattice exactly once
    assert_eq!(c1["points"] + c2["points"], manifest.points.len());
    let out = ok(sweep(&dir, &[]).output().expect("spawn"), "nothing left");
    assert_eq!(counts(&out)["skipped"], 6, "{out}");

    // other parameters for the same directory are refused
    let o = sweep(&dir, &["--spacing", "A=2"]).output().expect("spawn");
    let (_, err) = text(&o);
    assert!(
        !o.status.success() && err.contains("spacing A: given 2, manifest 1"),
        "{err}"
    );

    // the diffusion tool
    let json = dir.0.join("f.json");
    let o = Command::new(env!("CARGO_BIN_EXE_vesipair-diffusion"))
        .env("RUST_BACKTRACE", "0")
        .arg(&sd)
        .arg("--json")
        .arg(&json)
        .arg("--csv")
        .arg(dir.0.join("f.csv"))
        .arg("--plot")
        .arg(dir.0.join("f.svg"))
        .output()
        .expect("spawn");
    let out = ok(o, "vesipair-diffusion");
    assert!(out.contains("total") && out.contains("0.028"), "{out}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    let g = &v["groups"][0];
    assert_eq!(g["total"]["points"], 6);
    assert_eq!(g["total"]["missing"], 0);
    let fy = g["regions"]["A"]["f_y"].as_f64().expect("f_y");
    assert!(fy > 0.0 && fy.is_finite(), "{fy}");
    // Δ of each point from its log agrees with the run's own summary
    for p in g["points"].as_array().expect("points") {
        let id = p["id"].as_str().expect("id");
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(sd.join(format!("points/{id}.json"))).expect("summary"),
        )
        .expect("summary json");
        let (a, b) = (p["delta_y"].as_f64(), s["delta_y"].as_f64());
        assert!(
            a.is_some() && (a.unwrap_or(0.0) - b.unwrap_or(1.0)).abs() < 1e-12,
            "{id}"
        );
    }
    let svg = std::fs::read_to_string(dir.0.join("f.svg")).expect("svg");
    assert_eq!(svg.matches("<title>").count(), 6);

    // no manifest: a clear error
    let o = Command::new(env!("CARGO_BIN_EXE_vesipair-diffusion"))
        .env("RUST_BACKTRACE", "0")
        .arg(dir.0.join("nowhere"))
        .output()
        .expect("spawn");
    let (_, err) = text(&o);
    assert!(
        !o.status.success() && err.contains("no sweep manifest"),
        "{err}"
    );
    // failing points (a blow-up guard no run passes) are reported, marked and left alone
    // unless retried; the diffusion tool lists them as missing
    let mut failing: Vec<&str> = LATTICE.to_vec();
    failing.retain(|a| *a != "A=1" && *a != "--spacing");
    failing.extend(["--spacing", "A=2", "--set", "guard.max_velocity=1e-9"]);
    let fail_dir = dir.0.join("failing");
    let run_failing = |extra: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_vesipair"));
        c.env("RUST_BACKTRACE", "0")
            .arg("sweep")
            .arg(&fail_dir)
            .arg("-q")
            .arg("--cache-dir")
            .arg(dir.0.join("cache"))
            .args(extra);
        let o = c.output().expect("spawn");
        let (out, err) = text(&o);
        println!("failing sweep {extra:?}:\n{out}{err}");
        assert!(
            !o.status.success(),
            "a sweep with failed points must exit non-zero"
        );
        (counts(&out), out, err)
    };
    let (c, out, _) = run_failing(&failing);
    assert_eq!((c["points"], c["failed"]), (2, 2), "{out}");
    assert!(
        out.contains("guard.max_velocity"),
        "the reason is reported: {out}"
    );
    let fm = Manifest::load(&fail_dir).expect("manifest");
    for p in &fm.points {
        assert!(
            fail_dir.join(&p.log).with_extension("failed").exists(),
            "{}",
            p.id
        );
    }
    let logs_before = mtimes(&fail_dir, &fm);
    let (c, out, err) = run_failing(&[]);
    assert_eq!((c["done"], c["failed"]), (0, 0), "{out}");
    assert!(
        out.contains("failed before") && err.contains("--retry-failed"),
        "{out}{err}"
    );
    assert_eq!(
        mtimes(&fail_dir, &fm),
        logs_before,
        "failed points were re-run"
    );
    let (c, out, _) = run_failing(&["--retry-failed"]);
    assert_eq!(c["failed"], 2, "{out}");
    let o = Command::new(env!("CARGO_BIN_EXE_vesipair-diffusion"))
        .arg(&fail_dir)
        .output()
        .expect("spawn");
    let out = ok(o, "vesipair-diffusion on failed points");
    assert!(out.contains("missing or incomplete (2;"), "{out}");

    println!(
        "tiny sweep: shard 1/2 (3 points, with the relaxation) {t_shard1:.1} s; whole test {:.1} s",
        clock.elapsed().as_secs_f64()
    );
}
