//! `vesipair-area LOG`: the paper's appendix diagnostics of area conservation, replayed
//! from a run log. For every step, the largest relative face-area change if each face
//! were advected by the full membrane velocity over that step, and the share of faces in
//! [0, 1e-4], (1e-4, 1e-3], (1e-3, 1e-2], (1e-2, ∞); the global area, volume and reduced-
//! volume drift against time.

#[path = "common.rs"]
mod common;

use anyhow::{bail, Result};
use clap::Parser;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vesipair::analysis::area::{advected_face_area_changes, face_area_stats, FaceAreaStats};
use vesipair::cli::{count, number};
use vesipair::log::reader::Selection;
use vesipair::log::runlog::{RecordedMesh, RecordedState, RunLog};
use vesipair::plot::{Axis, Chart, Scale, Series};

/// The paper's appendix diagnostics of a run log: face-area change per step, area and
/// volume drift.
///
/// Gires et al. 2014, appendix. Face-area changes are dimensionless; time in η a³/κ.
/// Needs a log with every state recorded (record.every = 1, the default).
#[derive(Parser)]
#[command(
    name = "vesipair-area",
    version,
    after_help = "Example:\n  vesipair-area run.mcap --plot area.svg --json area.json"
)]
struct Args {
    /// Run log (MCAP) written by `vesipair run`.
    log: PathBuf,
    /// Per-step table: step, time, max face-area change, the four bin shares, and per
    /// vesicle the area, volume and reduced-volume drift.
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Summary over the run (JSON).
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Two charts: FILE.svg, the largest face-area change and the bin shares against
    /// time; and FILE-global.svg beside it (from the stem of FILE), the area, volume and
    /// reduced-volume drift against time.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    gaps: common::GapOption,
}

struct Row {
    step: u64,
    time: f64,
    faces: FaceAreaStats,
    /// Per vesicle: A/A⁰ − 1, V/V⁰ − 1, ν/ν⁰ − 1 of the recorded (projected) state.
    drift: Vec<[f64; 3]>,
}

/// A step's `/solver` record: the time it reached, and the largest |relative drift| of
/// area and volume it made before the projection back onto A⁰, V⁰.
struct StepRecord {
    time: f64,
    drift: (f64, f64),
}

/// The run's summary over its rows.
struct Summary {
    max_change: f64,
    median_max: f64,
    mean_shares: [f64; 4],
    worst_share_above: f64,
    /// Largest drift made by one step before the projection: area, volume.
    before: (f64, f64),
    /// Largest |drift| of the recorded states: area, volume, reduced volume.
    recorded: [f64; 3],
}

fn reduced_volume(area: f64, volume: f64) -> f64 {
    6.0 * std::f64::consts::PI.sqrt() * volume / area.powf(1.5)
}

fn main() -> ExitCode {
    common::quiet_broken_pipe();
    let args = Args::parse();
    common::exit(area(&args))
}

/// The second chart of `--plot FILE.svg`: FILE-global.svg.
fn global_chart_path(plot: &Path) -> PathBuf {
    common::sibling_chart(plot, "global")
}

fn area(args: &Args) -> Result<()> {
    let global = args.plot.as_deref().map(global_chart_path);
    common::check_outputs(&[
        ("--csv", args.csv.as_deref()),
        ("--json", args.json.as_deref()),
        ("--plot", args.plot.as_deref()),
        ("--plot", global.as_deref()),
    ])?;
    let run = common::open_run(&args.log, args.gaps.allow_gaps)?;
    let dt = run.scene().time.dt;
    let steps = step_records(&run)?;
    let rows = face_rows(&run, dt, &steps)?;
    if rows.is_empty() {
        bail!(
            "{}: no pair of consecutive recorded states with velocities (record.every must be 1 for this diagnostic)",
            args.log.display()
        );
    }
    let summary = summarize(&rows, &steps);
    print_summary(&args.log, dt, &rows, &summary);
    print_table(&rows);
    if let Some(path) = &args.csv {
        write_csv(path, &rows)?;
    }
    if let Some(path) = &args.json {
        write_json(path, &args.log, dt, rows.len(), &summary)?;
    }
    if let Some(path) = &args.plot {
        write_plots(path, &args.log, &rows, &steps)?;
    }
    Ok(())
}

/// The `/solver` record of every step, by step.
fn step_records(run: &RunLog) -> Result<BTreeMap<u64, StepRecord>> {
    let largest = |d: &[f64]| d.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    Ok(run
        .solver()?
        .into_iter()
        .map(|f| {
            let m = &f.message;
            let record = StepRecord {
                time: m.time,
                drift: (largest(&m.area_drift), largest(&m.volume_drift)),
            };
            (f.step, record)
        })
        .collect())
}

/// One row per step at which both vesicles have the previous recorded state and this
/// step's velocities, advected over the scene's `dt`.
fn face_rows(run: &RunLog, dt: f64, steps: &BTreeMap<u64, StepRecord>) -> Result<Vec<Row>> {
    let mut vesicles = Vec::new();
    for i in 0..2 {
        let mesh = run.mesh(i)?;
        let states: BTreeMap<u64, (f64, RecordedState)> = run
            .states(i, Selection::All)?
            .into_iter()
            .map(|f| (f.step, (f.time, f.message)))
            .collect();
        vesicles.push((mesh, states));
    }
    let mut rows = Vec::new();
    for (&step, &(frame_time, _)) in vesicles[0].1.range(1..) {
        let per_vesicle: Option<Vec<(Vec<f64>, [f64; 3])>> = vesicles
            .iter()
            .map(|(mesh, states)| vesicle_step(mesh, states, step, dt))
            .collect();
        let Some(per_vesicle) = per_vesicle else {
            continue;
        };
        let changes: Vec<f64> = per_vesicle
            .iter()
            .flat_map(|(c, _)| c.iter().copied())
            .collect();
        rows.push(Row {
            step,
            // the record's own time: a frame's time is its log_time, rounded to 1 ns
            time: steps.get(&step).map_or(frame_time, |s| s.time),
            faces: face_area_stats(&changes),
            drift: per_vesicle.into_iter().map(|(_, d)| d).collect(),
        });
    }
    Ok(rows)
}

/// Of one membrane at `step`: the area changes of its faces advected by this step's
/// velocities from the previous positions over `dt`, and the drift of its state; `None`
/// without the previous state or this step's velocities.
fn vesicle_step(
    mesh: &RecordedMesh,
    states: &BTreeMap<u64, (f64, RecordedState)>,
    step: u64,
    dt: f64,
) -> Option<(Vec<f64>, [f64; 3])> {
    let (_, prev) = states.get(&(step - 1))?;
    let (_, now) = states.get(&step)?;
    if now.velocities.len() != now.positions.len() {
        return None;
    }
    let changes =
        advected_face_area_changes(&mesh.topology.faces, &prev.positions, &now.velocities, dt);
    let (a0, v0) = (mesh.record.reference_area, mesh.record.reference_volume);
    let nu0 = reduced_volume(a0, v0);
    let drift = [
        now.area / a0 - 1.0,
        now.volume / v0 - 1.0,
        reduced_volume(now.area, now.volume) / nu0 - 1.0,
    ];
    Some((changes, drift))
}

fn summarize(rows: &[Row], steps: &BTreeMap<u64, StepRecord>) -> Summary {
    let n = rows.len() as f64;
    let mut maxima: Vec<f64> = rows.iter().map(|r| r.faces.max).collect();
    maxima.sort_by(f64::total_cmp);
    let drift_max = |k: usize| {
        rows.iter()
            .flat_map(|r| r.drift.iter().map(move |d| d[k].abs()))
            .fold(0.0, f64::max)
    };
    Summary {
        max_change: rows.iter().map(|r| r.faces.max).fold(0.0, f64::max),
        median_max: maxima[maxima.len() / 2],
        mean_shares: std::array::from_fn(|b| {
            rows.iter().map(|r| r.faces.shares[b]).sum::<f64>() / n
        }),
        worst_share_above: rows.iter().map(|r| r.faces.shares[3]).fold(0.0, f64::max),
        before: steps.values().fold((0.0f64, 0.0f64), |a, s| {
            (a.0.max(s.drift.0), a.1.max(s.drift.1))
        }),
        recorded: [drift_max(0), drift_max(1), drift_max(2)],
    }
}

fn print_summary(log: &Path, dt: f64, rows: &[Row], s: &Summary) {
    println!(
        "{}: {} with face-area data (dt = {})",
        log.display(),
        count(rows.len(), "step", "steps"),
        number(dt)
    );
    println!(
        "  largest face-area change over the run   {}",
        number(s.max_change)
    );
    println!(
        "  median over steps of the per-step max   {}",
        number(s.median_max)
    );
    let m = s.mean_shares.map(number);
    println!(
        "  mean share of faces per bin  [0,1e-4] {}  (1e-4,1e-3] {}  (1e-3,1e-2] {}  >1e-2 {}",
        m[0], m[1], m[2], m[3]
    );
    println!(
        "  largest share above 1e-2 in any step     {}",
        number(s.worst_share_above)
    );
    println!(
        "  largest drift made by one step (before the projection): area {}, volume {}",
        number(s.before.0),
        number(s.before.1)
    );
    let d = s.recorded.map(number);
    println!(
        "  recorded-state drift (after projection): area {}, volume {}, reduced volume {}",
        d[0], d[1], d[2]
    );
}

/// About 20 rows, evenly spread.
fn print_table(rows: &[Row]) {
    println!(
        "\n{:>8} {:>10} {:>11} {:>8} {:>8} {:>8} {:>9}",
        "step", "t", "max change", "<=1e-4", "<=1e-3", "<=1e-2", ">1e-2"
    );
    let every = (rows.len() / 20).max(1);
    for r in rows.iter().step_by(every) {
        let s = r.faces.shares.map(number);
        println!(
            "{:>8} {:>10} {:>11} {:>8} {:>8} {:>8} {:>9}",
            r.step,
            number(r.time),
            number(r.faces.max),
            s[0],
            s[1],
            s[2],
            s[3]
        );
    }
}

fn write_csv(path: &Path, rows: &[Row]) -> Result<()> {
    let header = [
        "step",
        "time",
        "max_face_area_change",
        "share_le_1e-4",
        "share_1e-4_1e-3",
        "share_1e-3_1e-2",
        "share_gt_1e-2",
        "area_drift_1",
        "volume_drift_1",
        "reduced_volume_drift_1",
        "area_drift_2",
        "volume_drift_2",
        "reduced_volume_drift_2",
    ];
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut v = vec![
                r.step.to_string(),
                format!("{:.9}", r.time),
                format!("{:.6e}", r.faces.max),
            ];
            v.extend(r.faces.shares.iter().map(|s| format!("{s:.6}")));
            v.extend(
                r.drift
                    .iter()
                    .flat_map(|d| d.iter().map(|x| format!("{x:.3e}"))),
            );
            v
        })
        .collect();
    common::write_csv(path, &header, &table)
}

fn write_json(path: &Path, log: &Path, dt: f64, steps: usize, s: &Summary) -> Result<()> {
    let (m, d) = (s.mean_shares, s.recorded);
    common::write_json(
        path,
        &serde_json::json!({
            "log": log.display().to_string(),
            "steps": steps, "dt": dt,
            "max_face_area_change": s.max_change,
            "median_step_max_face_area_change": s.median_max,
            "mean_bin_shares": {"le_1e-4": m[0], "1e-4_1e-3": m[1], "1e-3_1e-2": m[2], "gt_1e-2": m[3]},
            "max_share_gt_1e-2": s.worst_share_above,
            "step_drift_before_projection_max": {"area": s.before.0, "volume": s.before.1},
            "recorded_drift_max": {"area": d[0], "volume": d[1], "reduced_volume": d[2]},
        }),
    )
}

/// The face-area chart to `path` and the drift chart beside it ([`global_chart_path`]),
/// at most about 800 points per series (keeps the SVG small).
fn write_plots(
    path: &Path,
    log: &Path,
    rows: &[Row],
    steps: &BTreeMap<u64, StepRecord>,
) -> Result<()> {
    let stride = rows.len().div_ceil(800).max(1);
    let rows: Vec<&Row> = rows.iter().step_by(stride).collect();
    common::write(path, &faces_chart(log, &rows).to_svg())?;
    common::write(
        &global_chart_path(path),
        &global_chart(log, &rows, steps).to_svg(),
    )
}

/// A line without markers.
fn line(label: &str, color: &str, points: Vec<(f64, f64)>, dashed: bool) -> Series {
    let series = Series::new(label, color, points);
    if dashed {
        series.dashed()
    } else {
        series
    }
}

/// The time axis of both charts.
fn time_axis(rows: &[&Row]) -> Axis {
    Axis::framing("t (η a³/κ)", Scale::Linear, rows.iter().map(|r| r.time))
}

fn faces_chart(log: &Path, rows: &[&Row]) -> Chart {
    let series = |label: &str, color: &str, f: &dyn Fn(&Row) -> f64| {
        line(
            label,
            color,
            rows.iter().map(|r| (r.time, f(r))).collect(),
            false,
        )
    };
    Chart {
        title: "Local area change of a face advected by the full velocity over one step".into(),
        x: time_axis(rows),
        y: Axis::log("relative area change, share of faces", (1e-8, 3.0)),
        series: vec![
            series("max over faces", "#000000", &|r| r.faces.max),
            series("share of faces > 1e-2", "#d62728", &|r| r.faces.shares[3]),
            series("share in (1e-3, 1e-2]", "#ff7f0e", &|r| r.faces.shares[2]),
            series("share in (1e-4, 1e-3]", "#2ca02c", &|r| r.faces.shares[1]),
            series("share in [0, 1e-4]", "#1f77b4", &|r| r.faces.shares[0]),
        ],
        notes: vec![
            format!("{}", log.display()),
            "a share of 0 has no place on the log axis: the line breaks there".into(),
        ],
    }
}

fn global_chart(log: &Path, rows: &[&Row], steps: &BTreeMap<u64, StepRecord>) -> Chart {
    let drift = |label: &str, color: &str, i: usize, k: usize, dashed: bool| {
        let points = rows
            .iter()
            .map(|r| (r.time, r.drift[i][k].abs().max(1e-16)))
            .collect();
        line(label, color, points, dashed)
    };
    let before = |label: &str, color: &str, f: fn(&StepRecord) -> f64| {
        let points = rows
            .iter()
            .filter_map(|r| steps.get(&r.step).map(|s| (r.time, f(s).max(1e-16))))
            .collect();
        line(label, color, points, false)
    };
    Chart {
        title:
            "Global area and volume drift: per step before, and of the states after, the projection"
                .into(),
        x: time_axis(rows),
        y: Axis::log("|relative drift|", (1e-16, 1e-3)),
        series: vec![
            before("area, one step, before projection", "#9467bd", |s| {
                s.drift.0
            }),
            before("volume, one step, before projection", "#8c564b", |s| {
                s.drift.1
            }),
            drift("area, vesicle 1", "#1f77b4", 0, 0, false),
            drift("volume, vesicle 1", "#d62728", 0, 1, false),
            drift("reduced volume, vesicle 1", "#2ca02c", 0, 2, false),
            drift("area, vesicle 2", "#1f77b4", 1, 0, true),
            drift("volume, vesicle 2", "#d62728", 1, 1, true),
        ],
        notes: vec![
            format!("{}", log.display()),
            "drifts below 10⁻¹⁶ (round-off) drawn at 10⁻¹⁶".into(),
        ],
    }
}
