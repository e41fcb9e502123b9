//! The close passage against the mesh level and the contact range (docs/near-contact.md):
//! collects the `vesipair run --json` summaries that `examples/passage_levels.sh` writes
//! into `docs/results/passage_levels.csv`, prints the table with the observed order of
//! Δy in h wherever three levels were run, and charts Δy and the smallest gap against
//! the mean edge h (`docs/results/passage_levels.svg`, `docs/results/passage_gaps.svg`).
//!
//! `cargo run --release --example passage_levels -- DIR` (seconds: it runs nothing);
//! `-- --replot` redraws the charts from the CSV.
use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;
use vesipair::log::format::topics;
use vesipair::log::proto::v1;
use vesipair::log::reader::{Log, Selection};
use vesipair::plot::{Axis, Chart, Series};

const CSV: &str = "docs/results/passage_levels.csv";
const SVG_DY: &str = "docs/results/passage_levels.svg";
const SVG_GAP: &str = "docs/results/passage_gaps.svg";
const HEADER: &str = "run,y0,level,mean_edge,contact_distance,tolerance,delta_y,min_gap,steps,wall_seconds,contact_work,contact_steps";

/// One completed run of the study.
struct Row {
    run: String,
    y0: f64,
    level: u32,
    /// Mean edge h (a).
    mean_edge: f64,
    /// `solver.contact_distance` δ (a); 0: the range is one mean edge.
    contact_distance: f64,
    /// `time.tolerance` (a).
    tolerance: f64,
    delta_y: f64,
    min_gap: f64,
    steps: u64,
    wall_seconds: f64,
    /// Work of the contact repulsion over the run (κ).
    contact_work: f64,
    contact_steps: u64,
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let rows = match args.first().map(String::as_str) {
        Some("--replot") => {
            read_csv(&std::fs::read_to_string(CSV).with_context(|| format!("reading {CSV}"))?)?
        }
        Some(dir) => {
            let rows = collect(Path::new(dir))?;
            std::fs::write(CSV, to_csv(&rows)?).with_context(|| format!("writing {CSV}"))?;
            print!("{}", trajectories(Path::new(dir), &rows)?);
            rows
        }
        None => bail!(
            "usage: passage_levels DIR (the summaries of examples/passage_levels.sh) | --replot"
        ),
    };
    print!("{}", table(&rows)?);
    std::fs::write(SVG_DY, chart(&rows, Quantity::DeltaY).to_svg())?;
    std::fs::write(SVG_GAP, chart(&rows, Quantity::Gap).to_svg())?;
    println!("wrote {CSV}, {SVG_DY} and {SVG_GAP}");
    Ok(())
}

/// The completed runs' summaries in `dir`, by name; failed runs are reported and left out.
fn collect(dir: &Path) -> Result<Vec<Row>> {
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    let mut rows = Vec::new();
    for path in paths {
        let text = std::fs::read_to_string(&path)?;
        let v: Value =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        let run = path
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        if v["status"] != "complete" {
            println!("{run}: {} ({}), left out", v["status"], v["reason"]);
            continue;
        }
        let num = |key: &str| -> Result<f64> {
            v[key]
                .as_f64()
                .with_context(|| format!("{}: no number `{key}`", path.display()))
        };
        rows.push(Row {
            // the initial R12.y, within rounding of the scene's pair.y0
            y0: (num("y0")? * 1e6).round() / 1e6,
            level: v["mesh_levels"][0]
                .as_u64()
                .and_then(|l| u32::try_from(l).ok())
                .with_context(|| format!("{}: no `mesh_levels`", path.display()))?,
            mean_edge: num("mean_edge")?,
            contact_distance: num("contact_distance")?,
            tolerance: match v["tolerance"].as_f64() {
                Some(t) => t,
                None => recorded_tolerance(&path.with_extension("mcap"))?,
            },
            delta_y: num("delta_y")?,
            min_gap: num("min_gap")?,
            steps: num("steps")? as u64,
            wall_seconds: num("wall_seconds")?,
            // summaries of builds before the contact power was recorded lack it
            contact_work: v["contact_work"].as_f64().unwrap_or(f64::NAN),
            contact_steps: num("contact_steps")? as u64,
            run,
        });
    }
    Ok(rows)
}

/// `time.tolerance` from a log's run metadata, for the summaries of builds that did not
/// write it.
fn recorded_tolerance(log: &Path) -> Result<f64> {
    let log = Log::open(log).with_context(|| format!("opening {}", log.display()))?;
    let value = log
        .metadata("run")
        .and_then(|m| m.get("time.tolerance"))
        .with_context(|| {
            format!(
                "{}: no time.tolerance in its metadata",
                log.path().display()
            )
        })?;
    value
        .parse()
        .with_context(|| format!("{}: time.tolerance = {value}", log.path().display()))
}

fn to_csv(rows: &[Row]) -> Result<String> {
    let mut out = format!("{HEADER}\n");
    for r in rows {
        writeln!(
            out,
            "{},{},{},{:.6},{},{:e},{:.6},{:.6},{},{:.1},{:.6e},{}",
            r.run,
            r.y0,
            r.level,
            r.mean_edge,
            r.contact_distance,
            r.tolerance,
            r.delta_y,
            r.min_gap,
            r.steps,
            r.wall_seconds,
            r.contact_work,
            r.contact_steps
        )?;
    }
    Ok(out)
}

fn read_csv(text: &str) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        anyhow::ensure!(f.len() == 12, "{CSV} line {}: 12 fields expected", k + 1);
        let num = |i: usize| -> Result<f64> {
            f[i].parse()
                .with_context(|| format!("{CSV} line {}: field {}", k + 1, i + 1))
        };
        rows.push(Row {
            run: f[0].into(),
            y0: num(1)?,
            level: num(2)? as u32,
            mean_edge: num(3)?,
            contact_distance: num(4)?,
            tolerance: num(5)?,
            delta_y: num(6)?,
            min_gap: num(7)?,
            steps: num(8)? as u64,
            wall_seconds: num(9)?,
            contact_work: num(10)?,
            contact_steps: num(11)? as u64,
        });
    }
    Ok(rows)
}

/// The contact model of a row, as the table and the charts name it.
fn contact_label(delta: f64) -> String {
    if delta > 0.0 {
        format!("δ = {delta} a")
    } else {
        "range one edge".into()
    }
}

/// The study's step control tolerance: the largest of the runs' (the others are its
/// step-halving checks).
fn main_tolerance(rows: &[Row]) -> f64 {
    rows.iter().map(|r| r.tolerance).fold(0.0, f64::max)
}

/// The series of the study: the runs at the main tolerance, by offset and contact
/// model, in the order of their level.
fn series_rows(rows: &[Row]) -> Vec<((f64, f64), Vec<&Row>)> {
    let tolerance = main_tolerance(rows);
    let mut keys: Vec<(f64, f64)> = Vec::new();
    for r in rows {
        if !keys.contains(&(r.y0, r.contact_distance)) {
            keys.push((r.y0, r.contact_distance));
        }
    }
    keys.into_iter()
        .map(|key| {
            let mut members: Vec<&Row> = rows
                .iter()
                .filter(|r| (r.y0, r.contact_distance) == key && r.tolerance == tolerance)
                .collect();
            members.sort_by_key(|r| r.level);
            (key, members)
        })
        .collect()
}

/// The observed order of `f(h)` from three levels halving h:
/// `p = log2((f₃ − f₄)/(f₄ − f₅))`, and the Richardson limit `f₅ + (f₅ − f₄)/(2^p − 1)`.
fn observed_order(f: [f64; 3]) -> Option<(f64, f64)> {
    let ratio = (f[0] - f[1]) / (f[1] - f[2]);
    (ratio > 0.0).then(|| {
        let p = ratio.log2();
        (p, f[2] + (f[2] - f[1]) / (2f64.powf(p) - 1.0))
    })
}

/// The markdown table of the runs, with level-to-level changes and the observed order.
fn table(rows: &[Row]) -> Result<String> {
    let mut out = String::from(
        "| y0 (a) | contact | level | h (a) | Δy (a) | vs the level below | smallest gap (a) | contact work (κ) | steps | wall (s) |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for ((y0, delta), members) in series_rows(rows) {
        let mut previous: Option<f64> = None;
        for r in &members {
            let change = previous.map_or(String::new(), |p| {
                format!("{:+.2} %", 100.0 * (r.delta_y / p - 1.0))
            });
            writeln!(
                out,
                "| {y0} | {} | {} | {:.4} | {:.5} | {change} | {:.4} | {} | {} | {:.0} |",
                contact_label(delta),
                r.level,
                r.mean_edge,
                r.delta_y,
                r.min_gap,
                if r.contact_work.is_nan() {
                    "not recorded".into()
                } else {
                    format!("{:.3}", r.contact_work)
                },
                r.steps,
                r.wall_seconds
            )?;
            previous = Some(r.delta_y);
        }
        if let [.., a, b, c] = members.as_slice() {
            if b.level == a.level + 1 && c.level == b.level + 1 {
                match observed_order([a.delta_y, b.delta_y, c.delta_y]) {
                    Some((p, limit)) => writeln!(
                        out,
                        "| {y0} | {} | order | | p = {p:.2} | limit {limit:.5} | | | | |",
                        contact_label(delta)
                    )?,
                    None => writeln!(
                        out,
                        "| {y0} | {} | order | | not monotone | | | | | |",
                        contact_label(delta)
                    )?,
                }
            }
        }
    }
    let tolerance = main_tolerance(rows);
    for r in rows.iter().filter(|r| r.tolerance < tolerance) {
        let reference = rows.iter().find(|s| {
            s.level == r.level
                && s.y0 == r.y0
                && s.contact_distance == r.contact_distance
                && s.tolerance == tolerance
        });
        let change = reference.map_or(String::new(), |s| {
            format!(
                "{:+.3} % against tolerance {:e}",
                100.0 * (r.delta_y / s.delta_y - 1.0),
                s.tolerance
            )
        });
        writeln!(
            out,
            "\n{}: level {}, tolerance {:e}: Δy = {:.5} a ({change}), smallest gap {:.4} a, {} steps, {:.0} s",
            r.run, r.level, r.tolerance, r.delta_y, r.min_gap, r.steps, r.wall_seconds
        )?;
    }
    Ok(out)
}

/// Where along the passage R12.x the trajectories are compared (a).
const SAMPLES: [f64; 9] = [-2.5, -1.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 5.0];

/// R12.y where R12.x first reaches each of [`SAMPLES`], from a log's `/pair` records
/// (linear between the steps about it); `None` past the end of a partial log.
fn trajectory(log: &Path) -> Result<Vec<Option<f64>>> {
    let log = Log::open(log).with_context(|| format!("opening {}", log.display()))?;
    let frames = log.frames::<v1::PairState>(topics::PAIR, Selection::All)?;
    let points: Vec<(f64, f64)> = frames
        .iter()
        .filter_map(|f| f.message.r12.as_ref().map(|r| (r.x, r.y)))
        .collect();
    Ok(SAMPLES
        .iter()
        .map(|&x| {
            points
                .windows(2)
                .find(|w| w[0].0 < x && w[1].0 >= x)
                .map(|w| {
                    let s = (x - w[0].0) / (w[1].0 - w[0].0);
                    w[0].1 + s * (w[1].1 - w[0].1)
                })
        })
        .collect())
}

/// The markdown table of R12.y along the passage for the default contact's runs at the
/// main tolerance, from their logs in `dir`, with the differences between levels.
fn trajectories(dir: &Path, rows: &[Row]) -> Result<String> {
    let mut out = String::from("\n| y0 (a) | level |");
    for x in SAMPLES {
        write!(out, " x = {x} |")?;
    }
    out.push_str("\n|---|---|");
    out.push_str(&"---|".repeat(SAMPLES.len()));
    out.push('\n');
    for ((y0, delta), members) in series_rows(rows) {
        if delta > 0.0 {
            continue;
        }
        let mut previous: Option<Vec<Option<f64>>> = None;
        for r in members {
            let ys = trajectory(&dir.join(format!("{}.mcap", r.run)))?;
            write!(out, "| {y0} | {} |", r.level)?;
            for y in &ys {
                match y {
                    Some(y) => write!(out, " {y:.4} |")?,
                    None => out.push_str(" |"),
                }
            }
            out.push('\n');
            if let Some(p) = &previous {
                write!(out, "| {y0} | {} − {} |", r.level - 1, r.level)?;
                for (a, b) in p.iter().zip(&ys) {
                    match (a, b) {
                        (Some(a), Some(b)) => write!(out, " {:+.1e} |", a - b)?,
                        _ => out.push_str(" |"),
                    }
                }
                out.push('\n');
            }
            previous = Some(ys);
        }
    }
    Ok(out)
}

enum Quantity {
    DeltaY,
    Gap,
}

const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];

/// Δy (or the smallest gap) against h, one line per offset and contact model; y0 = 0.25 a
/// dashed.
fn chart(rows: &[Row], quantity: Quantity) -> Chart {
    let groups = series_rows(rows);
    let mut series = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, ((y0, delta), members)) in groups.iter().enumerate() {
        let points: Vec<(f64, f64)> = members
            .iter()
            .map(|r| {
                let y = match quantity {
                    Quantity::DeltaY => r.delta_y,
                    Quantity::Gap => r.min_gap,
                };
                (r.mean_edge, y)
            })
            .collect();
        for &(_, y) in &points {
            lo = lo.min(y);
            hi = hi.max(y);
        }
        let color = COLORS[k % COLORS.len()];
        let s = Series::new(
            format!("y0 = {y0} a, {}", contact_label(*delta)),
            color,
            points,
        )
        .with_markers();
        series.push(if *y0 < 0.5 { s.dashed() } else { s });
    }
    let pad = 0.08 * (hi - lo).max(1e-3);
    let (title, label, notes) = match quantity {
        Quantity::DeltaY => (
            "Δy of the close passage against the mesh (Ca = 50, ν = 0.95, x from −10 a to 10 a)",
            "Δy (a)",
            vec![
                "h: the mean edge at levels 3, 4, 5 (0.157, 0.078, 0.039 a); the defaults: SBDF2 under the step control".into(),
                "range one edge: the default contact repulsion, whose range shrinks with h; δ: a range fixed in a".into(),
            ],
        ),
        Quantity::Gap => (
            "Smallest gap of the close passage against the mesh (same runs)",
            "smallest vertex–vertex gap (a)",
            vec![
                "range one edge: the repulsion holds the gap at about 0.66 h at levels 3 and 4; at level 5 it never acts".into(),
                "δ fixed: the gap follows δ (0.6–0.9 δ)".into(),
            ],
        ),
    };
    Chart {
        title: title.into(),
        x: Axis::linear("mean edge h (a)", (0.0, 0.17)),
        y: Axis::linear(label, (lo - pad, hi + pad)),
        series,
        notes,
    }
}
