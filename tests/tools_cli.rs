//! The offline tools as a user first meets them (issue 17): output paths checked before
//! any work, an error said once with a failing exit code, logs of different physics
//! grouped or refused, a partial sweep's total marked so, one convention for `--json`,
//! `--plot`, `--help` and `--version`, and numbers written for people. Each test makes its
//! logs with tiny level-2 runs (x from −3 to −2.5 a: 25–100 steps, well under a second).
use crate::common::Dir;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use vesipair::cli::number;

const TOOLS: [&str; 4] = [
    "vesipair-area",
    "vesipair-displacement",
    "vesipair-farfield",
    "vesipair-diffusion",
];

fn tool(name: &str) -> Command {
    let exe = match name {
        "vesipair-area" => env!("CARGO_BIN_EXE_vesipair-area"),
        "vesipair-displacement" => env!("CARGO_BIN_EXE_vesipair-displacement"),
        "vesipair-farfield" => env!("CARGO_BIN_EXE_vesipair-farfield"),
        "vesipair-diffusion" => env!("CARGO_BIN_EXE_vesipair-diffusion"),
        _ => panic!("no tool {name}"),
    };
    let mut c = Command::new(exe);
    c.env("RUST_BACKTRACE", "0");
    c
}

/// What a program printed, and whether it succeeded.
struct Ran {
    ok: bool,
    code: Option<i32>,
    out: String,
    err: String,
}

fn ran(o: Output, what: &str) -> Ran {
    let r = Ran {
        ok: o.status.success(),
        code: o.status.code(),
        out: String::from_utf8_lossy(&o.stdout).into_owned(),
        err: String::from_utf8_lossy(&o.stderr).into_owned(),
    };
    println!("$ {what}\n{}{}", r.out, r.err);
    r
}

fn run_tool<S: AsRef<OsStr>>(name: &str, args: &[S]) -> Ran {
    let shown: Vec<String> = args
        .iter()
        .map(|a| a.as_ref().to_string_lossy().into_owned())
        .collect();
    let o = tool(name).args(args).output().expect("spawn");
    ran(o, &format!("{name} {}", shown.join(" ")))
}

/// A tiny pair run (level 2, x from −3 to −2.5 a, viewer topics off) with the extra
/// `--set` overrides, its log at `DIR/NAME.mcap`; the relaxation is cached in `DIR/cache`.
fn make_log(dir: &Dir, name: &str, sets: &[&str]) -> PathBuf {
    let out = dir.file(&format!("{name}.mcap"));
    let mut c = Command::new(env!("CARGO_BIN_EXE_vesipair"));
    c.env("RUST_BACKTRACE", "0").args(["run", "-q"]);
    for s in [
        "vesicle.mesh_level=2",
        "pair.x0=-3",
        "pair.x_end=-2.5",
        "record.viz_every=1000000",
    ]
    .iter()
    .chain(sets)
    {
        c.arg("--set").arg(s);
    }
    c.arg("--cache-dir")
        .arg(dir.file("cache"))
        .arg("--out")
        .arg(&out);
    let o = c.output().expect("spawn");
    assert!(
        o.status.success(),
        "run {name}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// A sweep of region A alone at spacing 2 (the points y0 = 2, z0 = 0 and 2) over x from
/// −1 to 1 a: two runs of about 25 steps.
fn make_sweep(dir: &Dir) -> PathBuf {
    let sweep = dir.file("sweep");
    let o = Command::new(env!("CARGO_BIN_EXE_vesipair"))
        .env("RUST_BACKTRACE", "0")
        .arg("sweep")
        .arg(&sweep)
        .arg("-q")
        .arg("--cache-dir")
        .arg(dir.file("cache"))
        .args([
            "--set",
            "vesicle.mesh_level=2",
            "--set",
            "record.viz_every=1000000",
            "--regions",
            "A",
            "--spacing",
            "A=2",
            "--refine-y",
            "none",
            "--extent",
            "1",
            "--extent-near",
            "1",
            "--threads",
            "1",
            "--jobs",
            "2",
        ])
        .output()
        .expect("spawn");
    assert!(
        o.status.success(),
        "sweep: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    sweep
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn tools_check_output_paths_before_any_work() {
    let dir = Dir::new("tools-outputs");
    let log = make_log(&dir, "a", &[]);
    let sweep = make_sweep(&dir);
    let (csv, missing) = (dir.file("out.csv"), dir.file("missing/out.json"));
    for name in TOOLS {
        let input = if name == "vesipair-diffusion" {
            &sweep
        } else {
            &log
        };
        let mut args: Vec<&OsStr> = vec![input.as_os_str()];
        if name == "vesipair-farfield" {
            args.extend(["--min-distance", "2"].map(OsStr::new));
        }
        let mut bad_json = args.clone();
        bad_json.extend([
            OsStr::new("--csv"),
            csv.as_os_str(),
            OsStr::new("--json"),
            missing.as_os_str(),
        ]);
        let r = run_tool(name, &bad_json);
        assert!(!r.ok, "{name} accepted an unwritable --json");
        assert!(
            r.err.contains("--json") && r.err.contains("does not exist"),
            "{name}: the error names the option and why: {}",
            r.err
        );
        assert!(
            r.out.is_empty(),
            "{name} computed before refusing the output: {}",
            r.out
        );
        assert!(!csv.exists(), "{name} wrote --csv before refusing --json");
        let mut bad_plot = args.clone();
        bad_plot.extend([OsStr::new("--plot"), dir.0.as_os_str()]);
        let r = run_tool(name, &bad_plot);
        assert!(
            !r.ok && r.err.contains("--plot") && r.err.contains("is a directory"),
            "{name}: a folder as --plot: {}",
            r.err
        );
        assert!(r.out.is_empty(), "{name} computed first: {}", r.out);
    }
}

#[test]
fn tools_report_an_error_once_and_fail() {
    let dir = Dir::new("tools-errors");
    let not_a_log = dir.file("text.mcap");
    std::fs::write(&not_a_log, "not an MCAP file\n").expect("write");
    for name in TOOLS {
        for input in [dir.file("nothere.mcap"), not_a_log.clone()] {
            let r = run_tool(name, &[&input]);
            assert_eq!(r.code, Some(1), "{name} must fail with exit code 1");
            assert!(
                !r.err.contains("Caused by") && !r.err.contains("Error: "),
                "{name}: one report, no anyhow chain: {}",
                r.err
            );
            assert_eq!(
                r.err.lines().filter(|l| l.starts_with("error: ")).count(),
                1,
                "{name}: one error: {}",
                r.err
            );
            // no line says again what an earlier one said
            let said: Vec<&str> = r
                .err
                .lines()
                .map(|l| {
                    let l = l.trim();
                    l.strip_prefix("error: ")
                        .or_else(|| l.strip_prefix("because: "))
                        .unwrap_or(l)
                })
                .filter(|l| !l.is_empty())
                .collect();
            for (k, line) in said.iter().enumerate() {
                assert!(
                    !said[..k].iter().any(|before| before.contains(line)),
                    "{name}: `{line}` is said twice: {}",
                    r.err
                );
            }
        }
    }
}

#[test]
fn incomparable_logs_are_grouped_or_refused() {
    let dir = Dir::new("tools-physics");
    let a = make_log(&dir, "a", &[]);
    let b = make_log(&dir, "b", &["pair.y0=1"]);
    let c = make_log(&dir, "c", &["time.dt=0.0002"]);
    let copy = dir.file("a-copy.mcap");
    std::fs::copy(&a, &copy).expect("copy");
    let json = dir.file("d.json");

    // displacement: one interaction curve per set of physics keys, the keys shown
    let r = run_tool(
        "vesipair-displacement",
        &[&a, &b, &c, &"--json".into(), &json],
    );
    assert!(r.ok, "{}", r.err);
    assert!(
        r.out.contains("time.dt"),
        "the differing key is shown: {}",
        r.out
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    let curves = v["interaction_curves"].as_array().expect("curves");
    assert_eq!(
        curves.len(),
        2,
        "dt 2.6e-3 (a, b) and 2e-4 (c) apart: {v:#}"
    );
    let groups: Vec<&str> = curves.iter().filter_map(|c| c["group"].as_str()).collect();
    assert!(
        groups.iter().any(|g| g.contains("time.dt = 0.0002"))
            && groups.iter().any(|g| g.contains("time.dt = 0.0026")),
        "{groups:?}"
    );
    let r = run_tool("vesipair-displacement", &[&a, &a]);
    assert!(
        !r.ok && r.err.contains("twice"),
        "the same log twice: {}",
        r.err
    );

    // farfield: one joint fit over the same physics only
    let far = |logs: &[&PathBuf]| {
        let mut args: Vec<&OsStr> = logs.iter().map(|p| p.as_os_str()).collect();
        args.extend(["--min-distance", "2", "--stresslet-states", "2"].map(OsStr::new));
        run_tool("vesipair-farfield", &args)
    };
    let r = far(&[&a, &a]);
    assert!(
        !r.ok && r.err.contains("twice"),
        "the same log twice: {}",
        r.err
    );
    let r = far(&[&a, &copy]);
    assert!(
        !r.ok && r.err.contains("same run"),
        "a copy of a log: {}",
        r.err
    );
    let r = far(&[&a, &b, &c]);
    assert!(
        !r.ok && r.err.contains("time.dt") && r.err.contains("c.mcap"),
        "different dt: {}",
        r.err
    );
    let r = far(&[&a, &b]);
    assert!(r.ok, "the same physics at two offsets: {}", r.err);
}

#[test]
fn diffusion_marks_a_partial_total() {
    let dir = Dir::new("tools-partial");
    let sweep = make_sweep(&dir);
    let (csv, json, svg) = (dir.file("f.csv"), dir.file("f.json"), dir.file("f.svg"));
    let r = run_tool(
        "vesipair-diffusion",
        &[
            sweep.as_os_str(),
            OsStr::new("--csv"),
            csv.as_os_str(),
            OsStr::new("--json"),
            json.as_os_str(),
            OsStr::new("--plot"),
            svg.as_os_str(),
        ],
    );
    assert!(r.ok, "{}", r.err);
    assert!(
        r.out.contains("total (partial: region A only)"),
        "text: {}",
        r.out
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    assert_eq!(v["groups"][0]["total"]["partial"], true, "{v:#}");
    let table = std::fs::read_to_string(&csv).expect("csv");
    let header: Vec<&str> = table.lines().next().unwrap_or("").split(',').collect();
    let column = header.iter().position(|h| *h == "partial");
    let total = table.lines().find(|l| l.contains(",total,"));
    assert!(
        column.is_some_and(|k| total.is_some_and(|t| t.split(',').nth(k) == Some("true"))),
        "CSV: {table}"
    );
    let map = std::fs::read_to_string(&svg).expect("svg");
    assert!(map.contains("partial: region A only"), "chart: {map}");
}

#[test]
fn tools_follow_the_command_line_conventions() {
    for name in TOOLS {
        let r = run_tool(name, &["--version"]);
        assert_eq!(
            r.out.trim(),
            format!("{name} {}", env!("CARGO_PKG_VERSION")),
            "{name} --version"
        );
        let r = run_tool(name, &["--help"]);
        let first = r.out.lines().next().unwrap_or("");
        assert!(
            !first.is_empty() && first.len() <= 100 && r.out.lines().nth(1) == Some(""),
            "{name}: --help opens with one line of what it does: {}",
            r.out
        );
        let last = r.out.trim_end().lines().last().unwrap_or("");
        assert!(
            r.out.contains("Example:") && last.trim_start().starts_with(&format!("{name} ")),
            "{name}: --help ends with an example command: {}",
            r.out
        );
        for option in ["--json <FILE.json>", "--plot <FILE.svg>"] {
            assert!(r.out.contains(option), "{name} has {option}: {}", r.out);
        }
        // (clap drops the summary's full stop under -h)
        let short = run_tool(name, &["-h"]);
        assert_eq!(
            short.out.lines().next(),
            Some(first.trim_end_matches('.')),
            "{name}: -h opens with the same line"
        );
    }
    // --plot writes the file named (and area's second chart beside it, from its stem)
    let dir = Dir::new("tools-plot");
    let log = make_log(&dir, "a", &[]);
    let charts = dir.file("charts");
    std::fs::create_dir_all(&charts).expect("dir");
    let r = run_tool(
        "vesipair-area",
        &[
            log.as_os_str(),
            OsStr::new("--plot"),
            charts.join("area.svg").as_os_str(),
        ],
    );
    assert!(r.ok, "{}", r.err);
    assert_eq!(files_in(&charts), ["area-global.svg", "area.svg"]);
    let r = run_tool(
        "vesipair-displacement",
        &[
            log.as_os_str(),
            OsStr::new("--plot"),
            charts.join("d.svg").as_os_str(),
        ],
    );
    assert!(r.ok, "{}", r.err);
    assert!(charts.join("d.svg").exists());
}

/// Whether `t`, a number not as [`number`] writes it, is still a short exact spelling
/// for people (`0.0004`, `1e-3`): at most 4 significant digits (3 before an exponent),
/// no trailing zero after the point, no exponent 0, and zero written `0`.
fn short_spelling(t: &str, x: f64) -> bool {
    let (mantissa, exponent) = match t.split_once(['e', 'E']) {
        Some((m, e)) => (m, Some(e)),
        None => (t, None),
    };
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    let significant = digits.trim_start_matches('0').len();
    let most = if exponent.is_some() { 3 } else { 4 };
    significant <= most
        && !(mantissa.contains('.') && mantissa.ends_with('0'))
        && exponent.is_none_or(|e| {
            !e.trim_start_matches(['-', '+'])
                .trim_start_matches('0')
                .is_empty()
        })
        && (x != 0.0 || t == "0")
}

/// What in `text` is not written for people: a number neither as [`number`] writes it
/// nor a short exact spelling (`-3.999999999999998`, `1.200e2`, `2.42e0`, `0.0000`), a
/// `(s)` plural, or `1` with a plural noun.
fn unreadable(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let separators = |c: char| c.is_whitespace() || ",;:()[]=±<>|/".contains(c);
    for token in text.split(separators) {
        let t = token.trim_start_matches('+').trim_end_matches(['.', '%']);
        if !(t.contains('.') || t.contains('e')) {
            continue;
        }
        if let Ok(x) = t.parse::<f64>() {
            if x.is_finite() && number(x) != t && !short_spelling(t, x) {
                out.push(format!("`{token}` (for people: {})", number(x)));
            }
        }
    }
    let words: Vec<&str> = text.split_whitespace().collect();
    for w in words.windows(2) {
        let n = w[0].trim_start_matches(['(', '[']);
        let noun = w[1].trim_end_matches([',', ';', ':', ')', '.']);
        if n == "1"
            && noun.len() > 2
            && noun.ends_with('s')
            && noun.chars().all(char::is_alphabetic)
        {
            out.push(format!("`1 {noun}`"));
        }
    }
    if text.contains("(s)") {
        out.push("a `(s)` plural".into());
    }
    out
}

#[test]
fn tools_write_numbers_for_people() {
    let dir = Dir::new("tools-numbers");
    let a = make_log(&dir, "a", &[]);
    let b = make_log(&dir, "b", &["pair.y0=1"]);
    let sweep = make_sweep(&dir);
    let runs = [
        run_tool("vesipair-area", &[&a]),
        run_tool("vesipair-displacement", &[&a]),
        run_tool("vesipair-displacement", &[&a, &b]),
        run_tool(
            "vesipair-farfield",
            &[a.as_os_str(), b.as_os_str()]
                .into_iter()
                .chain(["--min-distance", "2", "--stresslet-states", "2"].map(OsStr::new))
                .collect::<Vec<_>>(),
        ),
        run_tool("vesipair-diffusion", &[&sweep]),
    ];
    let mut problems = Vec::new();
    for r in &runs {
        assert!(r.ok, "{}", r.err);
        problems.extend(unreadable(&r.out));
        problems.extend(unreadable(&r.err));
    }
    assert!(problems.is_empty(), "not for people: {problems:#?}");
}

#[test]
fn displacement_reads_wall_scenes() {
    let dir = Dir::new("tools-wall");
    let free = make_log(&dir, "free", &[]);
    let wall = make_log(&dir, "wall", &["wall.position=-2"]);
    let (csv, svg) = (dir.file("d.csv"), dir.file("t.svg"));
    let r = run_tool(
        "vesipair-displacement",
        &[
            &free,
            &wall,
            &"--csv".into(),
            &csv,
            &"--trajectory".into(),
            &svg,
        ],
    );
    assert!(r.ok, "{}", r.err);
    assert!(
        r.out.contains("Heights of the centroids above the wall"),
        "{}",
        r.out
    );
    let table = std::fs::read_to_string(&csv).expect("csv");
    let lines: Vec<&str> = table.lines().collect();
    let column = |name: &str| {
        lines[0]
            .split(',')
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("{name} in {}", lines[0]))
    };
    let field = |line: &str, k: usize| line.split(',').nth(k).unwrap_or("").to_string();
    let h1 = column("wall_height_1_initial");
    // vesicle 1 starts at y = −y0/2 = −0.25 a, 1.75 a above the wall at −2 a
    let start: f64 = field(lines[2], h1).parse().expect("a height");
    assert!((start - 1.75).abs() < 1e-9, "vesicle 1 starts at {start}");
    assert!(field(lines[1], h1).is_empty(), "free space has no height");
    let chart = std::fs::read_to_string(&svg).expect("svg");
    assert!(
        chart.contains(">free<") && chart.contains(">wall<"),
        "both runs in the legend"
    );
}
