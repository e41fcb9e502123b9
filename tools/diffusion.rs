//! `vesipair-diffusion SWEEP_DIR`: the self-diffusion coefficients
//! `f_α = (3/2π) ∫∫ (Δ_α/2)² y0 dy0 dz0` (α = y, z; lengths in a) of a sweep made by
//! `vesipair sweep`, by the trapezoid rule on its lattice, per region (the paper's
//! Table 1) and in total, with the far-field estimate of the tail beyond the lattice.
//! Replays the logs (Δy, Δz from R12 of each), never simulates.
//!
//! The paper's total is over its full lattice, regions A, B and C ([0,8]²). The total of a
//! sweep of fewer regions is the sum over those only, so it is marked partial (`total
//! (partial: region A only)` in the text and chart, `partial` in CSV and JSON) and set
//! beside the paper's values of the same regions, not beside its full total.

#[path = "common.rs"]
mod common;

use anyhow::{Context, Result};
use clap::Parser;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vesipair::analysis::diffusion::{
    by_region, integrand, tail, total, Coefficients, Sample, Tail,
};
use vesipair::analysis::displacement::displacement;
use vesipair::cli::{count, number};
use vesipair::log::format::RunStatus;
use vesipair::plot::{Axis, ValueMap};
use vesipair::sweep::{Manifest, Region};

/// Self-diffusion coefficients f_y, f_z of a sweep per region and in total, with the tail.
///
/// Lengths in a; f dimensionless, D_s,α = φ γ̇ a² f_α. The total of a sweep that does not
/// cover regions A, B and C is marked partial and compared with the paper's values of
/// the same regions.
#[derive(Parser)]
#[command(
    name = "vesipair-diffusion",
    version,
    after_help = "Example:\n  vesipair-diffusion runs/table1 --csv f.csv --json f.json --plot f.svg"
)]
struct Args {
    /// Sweep directory written by `vesipair sweep` (holds sweep.json and points/).
    dir: PathBuf,
    /// The table (one row per group and region; `partial` marks a total over fewer
    /// regions than A, B and C) as CSV.
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Table, tail fit and per-point displacements (a) as JSON.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Map of (Δy/2)²·y0 (a³) over the (y0, z0) plane (SVG; one file per Ca, ν group:
    /// FILE.svg for the first, FILE-2.svg … for the others).
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// Points with √(y0² + z0²) at least this (a) fit the far-field decay of Δy that
    /// estimates the tail beyond the lattice.
    #[arg(long, value_name = "B", default_value_t = 4.0)]
    tail_min_distance: f64,
    #[command(flatten)]
    gaps: common::GapOption,
}

/// One point of the sweep with what its log gave.
struct PointRow {
    id: String,
    y0: f64,
    z0: f64,
    delta: Option<(f64, f64)>,
    /// Why there is no displacement (missing, unreadable, incomplete).
    problem: Option<String>,
}

/// The paper's total over its full lattice, regions A, B and C: f_y (± 10 %), f_z.
const PAPER_TOTAL: (f64, f64) = (0.032, 0.011);

/// The regions a sweep covers: its total is the paper's total only if they are A, B, C.
struct Coverage {
    regions: BTreeSet<Region>,
}

impl Coverage {
    /// A total over fewer regions than the paper's full lattice.
    fn partial(&self) -> bool {
        Region::ALL.iter().any(|r| !self.regions.contains(r))
    }

    /// `total`, or `total (partial: region A only)`.
    fn total_label(&self) -> String {
        if !self.partial() {
            return "total".into();
        }
        let names: Vec<String> = self.regions.iter().map(Region::to_string).collect();
        let list = match names.as_slice() {
            [one] => format!("region {one}"),
            [rest @ .., last] => format!("regions {} and {last}", rest.join(", ")),
            [] => "no region".into(),
        };
        format!("total (partial: {list} only)")
    }

    /// The paper's values `(f_y, f_z)` over the same regions: its total for the full
    /// lattice, else the sum of its per-region values.
    fn paper_total(&self) -> (f64, f64) {
        if !self.partial() {
            return PAPER_TOTAL;
        }
        let (y, z) = self.regions.iter().fold((0.0, 0.0), |(y, z), r| {
            let (py, pz) = r.paper_values();
            (y + py, z + pz)
        });
        // the paper gives three decimals: 0.028 + 0.003 is 0.031, not 0.031000000000000003
        let round = |x: f64| (x * 1e3).round() / 1e3;
        (round(y), round(z))
    }
}

struct Group {
    capillary: f64,
    reduced_volume: f64,
    rows: Vec<PointRow>,
    samples: Vec<Sample>,
    regions: BTreeMap<Region, Coefficients>,
    total: Coefficients,
    tail: Option<Tail>,
}

impl Group {
    fn new(capillary: f64, reduced_volume: f64) -> Group {
        Group {
            capillary,
            reduced_volume,
            rows: Vec::new(),
            samples: Vec::new(),
            regions: BTreeMap::new(),
            total: Coefficients::default(),
            tail: None,
        }
    }

    /// The coefficients per region and in total, and the tail beyond the lattice of
    /// `side` (a) from the points at least `tail_min_distance` (a) out.
    fn integrate(&mut self, side: f64, tail_min_distance: f64) {
        self.regions = by_region(&self.samples);
        self.total = total(&self.samples, &self.regions);
        self.tail = tail(&self.samples, side, tail_min_distance);
    }
}

fn main() -> ExitCode {
    common::quiet_broken_pipe();
    let args = Args::parse();
    common::exit(run(&args))
}

fn run(args: &Args) -> Result<()> {
    common::check_outputs(&[
        ("--csv", args.csv.as_deref()),
        ("--json", args.json.as_deref()),
    ])?;
    let manifest = Manifest::load(&args.dir)?;
    // every map of --plot, one per (Ca, ν) group, before any log is read
    if let Some(path) = &args.plot {
        for k in 0..group_count(&manifest) {
            common::check_outputs(&[("--plot", Some(&map_path(path, k)))])?;
        }
    }
    let coverage = Coverage {
        regions: manifest.spec.regions.iter().copied().collect(),
    };
    let side = lattice_side(&manifest);
    let mut groups = read_groups(&args.dir, &manifest, args.gaps.allow_gaps);
    for g in &mut groups {
        g.integrate(side, args.tail_min_distance);
    }
    for g in &groups {
        print_group(g, &coverage, side, args.tail_min_distance);
    }
    if let Some(path) = &args.csv {
        write_csv(path, &groups, &coverage)?;
    }
    if let Some(path) = &args.json {
        write_json(path, &args.dir, &groups, &coverage)?;
    }
    if let Some(path) = &args.plot {
        write_plots(path, &groups, &coverage, side)?;
    }
    Ok(())
}

/// The number of (Ca, ν) groups of the sweep's points.
fn group_count(manifest: &Manifest) -> usize {
    let mut seen: Vec<(f64, f64)> = Vec::new();
    for p in &manifest.points {
        if !seen.contains(&(p.capillary, p.reduced_volume)) {
            seen.push((p.capillary, p.reduced_volume));
        }
    }
    seen.len()
}

/// The map of group `k` (0-based): `path` for the first, `STEM-2.svg` … beside it.
fn map_path(path: &Path, k: usize) -> PathBuf {
    if k == 0 {
        path.to_path_buf()
    } else {
        common::sibling_chart(path, &(k + 1).to_string())
    }
}

/// Side (a) of the square the sweep's regions cover.
fn lattice_side(manifest: &Manifest) -> f64 {
    manifest
        .spec
        .regions
        .iter()
        .map(|r| match r {
            Region::A => 2.0,
            Region::B => 4.0,
            Region::C => 8.0,
        })
        .fold(0.0, f64::max)
}

/// The points of the sweep in `dir` with what their logs give, grouped by (Ca, ν) in
/// manifest order.
fn read_groups(dir: &Path, manifest: &Manifest, allow_gaps: bool) -> Vec<Group> {
    let mut groups: Vec<Group> = Vec::new();
    for p in &manifest.points {
        let (delta, problem) = read_point(&dir.join(&p.log), allow_gaps);
        let k = match groups
            .iter()
            .position(|g| g.capillary == p.capillary && g.reduced_volume == p.reduced_volume)
        {
            Some(k) => k,
            None => {
                groups.push(Group::new(p.capillary, p.reduced_volume));
                groups.len() - 1
            }
        };
        groups[k].rows.push(PointRow {
            id: p.id.clone(),
            y0: p.y0,
            z0: p.z0,
            delta,
            problem,
        });
        groups[k].samples.push(Sample {
            y0: p.y0,
            z0: p.z0,
            weights: p.weights.clone(),
            delta,
        });
    }
    groups
}

/// Δy, Δz (a) of the point whose log is at `path`, or why there is none.
fn read_point(path: &Path, allow_gaps: bool) -> (Option<(f64, f64)>, Option<String>) {
    if !path.exists() {
        return (None, Some("no log (not run yet)".to_string()));
    }
    match read_delta(path, allow_gaps) {
        Ok((d, Some(RunStatus::Complete))) => (Some(d), None),
        Ok((_, Some(status))) => (None, Some(format!("run {status} (not complete)"))),
        Ok((_, None)) => (
            None,
            Some("run not finished (no summary: still running or killed)".into()),
        ),
        Err(e) => {
            // on one line, each cause said once
            let e: &(dyn std::error::Error + 'static) = e.as_ref();
            let text = vesipair::cli::error_report(e).replace("\n  because: ", ": ");
            (None, Some(text))
        }
    }
}

/// Δy, Δz (a) of a log from its recorded R12, and how the run ended.
fn read_delta(path: &Path, allow_gaps: bool) -> Result<((f64, f64), Option<RunStatus>)> {
    let run = common::open_run(path, allow_gaps)?;
    let samples = run.pair_samples()?;
    let d = displacement(&samples)
        .with_context(|| format!("{}: fewer than two recorded steps", path.display()))?;
    Ok(((d.delta_y, d.delta_z), run.status()))
}

/// One row per region, the total and the tail, per group; `partial` is true on the total
/// of a sweep over fewer regions than A, B and C, whose paper values are then those of
/// the same regions.
fn write_csv(path: &Path, groups: &[Group], coverage: &Coverage) -> Result<()> {
    let header = [
        "capillary",
        "reduced_volume",
        "region",
        "f_y",
        "f_z",
        "points",
        "missing",
        "paper_f_y",
        "paper_f_z",
        "partial",
    ];
    let mut table = Vec::new();
    for g in groups {
        let mut row = |name: String, c: &Coefficients, paper: Option<(f64, f64)>, partial| {
            table.push(vec![
                g.capillary.to_string(),
                g.reduced_volume.to_string(),
                name,
                format!("{:.6e}", c.f_y),
                format!("{:.6e}", c.f_z),
                c.points.to_string(),
                c.missing.to_string(),
                paper.map_or(String::new(), |p| p.0.to_string()),
                paper.map_or(String::new(), |p| p.1.to_string()),
                bool::to_string(&partial),
            ]);
        };
        for (r, c) in &g.regions {
            row(r.to_string(), c, Some(r.paper_values()), false);
        }
        let paper = Some(coverage.paper_total());
        row("total".into(), &g.total, paper, coverage.partial());
        if let Some(t) = &g.tail {
            let c = Coefficients {
                f_y: t.f_y,
                f_z: t.f_z,
                points: t.points,
                missing: 0,
            };
            row("tail".into(), &c, None, false);
        }
    }
    common::write_csv(path, &header, &table)
}

fn write_json(path: &Path, dir: &Path, groups: &[Group], coverage: &Coverage) -> Result<()> {
    let groups_json: Vec<serde_json::Value> =
        groups.iter().map(|g| group_json(g, coverage)).collect();
    common::write_json(
        path,
        &serde_json::json!({
            "sweep": dir.display().to_string(),
            "formula": "f_alpha = (3/(2 pi)) sum_points w (delta_alpha/2)^2 y0 (trapezoid rule; lengths in a)",
            "groups": groups_json,
        }),
    )
}

/// A group's table and points; its `total` says whether it is `partial` and over which
/// `regions`, with the paper's values of the same regions.
fn group_json(g: &Group, coverage: &Coverage) -> serde_json::Value {
    let regions: BTreeMap<String, serde_json::Value> = g
        .regions
        .iter()
        .map(|(r, c)| {
            (
                r.to_string(),
                serde_json::json!({
                    "f_y": c.f_y, "f_z": c.f_z, "points": c.points, "missing": c.missing,
                    "paper_f_y": r.paper_values().0, "paper_f_z": r.paper_values().1,
                }),
            )
        })
        .collect();
    let points: Vec<serde_json::Value> = g
        .rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "id": r.id, "y0": r.y0, "z0": r.z0,
                "delta_y": r.delta.map(|d| d.0), "delta_z": r.delta.map(|d| d.1),
                "problem": r.problem,
            })
        })
        .collect();
    serde_json::json!({
        "capillary": g.capillary, "reduced_volume": g.reduced_volume,
        "regions": regions,
        "total": {
            "f_y": g.total.f_y, "f_z": g.total.f_z, "points": g.total.points, "missing": g.total.missing,
            "partial": coverage.partial(),
            "regions": coverage.regions.iter().map(Region::to_string).collect::<Vec<_>>(),
            "paper_f_y": coverage.paper_total().0, "paper_f_z": coverage.paper_total().1,
        },
        "paper_total_f_y": PAPER_TOTAL.0,
        "paper_total_f_z": PAPER_TOTAL.1,
        "tail": g.tail.map(|t| serde_json::json!({
            "c1": t.c1, "c2": t.c2, "points": t.points, "rms_residual": t.rms_residual,
            "outside_side": t.side, "f_z_y_min": t.y_min, "f_y": t.f_y, "f_z": t.f_z,
            "law": "delta_y = (c1 b^2 + c2 y0^2)/b^4, delta_z = delta_y z0/y0",
        })),
        "points": points,
    })
}

/// One map per group ([`map_path`]), its total (marked partial if it is) under the title.
fn write_plots(path: &Path, groups: &[Group], coverage: &Coverage, side: f64) -> Result<()> {
    for (k, g) in groups.iter().enumerate() {
        let map = ValueMap {
            title: format!(
                "(Δy/2)²·y0 over the initial offsets, Ca = {}, ν = {}",
                number(g.capillary),
                number(g.reduced_volume)
            ),
            notes: vec![format!(
                "{}: f_y = {}, f_z = {}",
                coverage.total_label(),
                number(g.total.f_y),
                number(g.total.f_z)
            )],
            x: Axis::linear("y0 (a)", (-0.2, side + 0.2)),
            y: Axis::linear("z0 (a)", (-0.2, side + 0.2)),
            points: g
                .rows
                .iter()
                .map(|r| {
                    (
                        r.y0,
                        r.z0,
                        r.delta.map_or(f64::NAN, |d| integrand(d.0, r.y0)),
                    )
                })
                .collect(),
            value_label: "(Δy/2)² y0 (a³), log scale".into(),
            decades: 5.0,
        };
        common::write(&map_path(path, k), &map.to_svg())?;
    }
    Ok(())
}

/// The group's table: per region, the total (marked partial if it is, beside the paper's
/// values of the same regions) and the tail; then the points without a result.
fn print_group(g: &Group, coverage: &Coverage, side: f64, min_distance: f64) {
    println!(
        "Ca = {}, ν = {}: {}, {} with a complete run",
        number(g.capillary),
        number(g.reduced_volume),
        count(g.rows.len(), "point", "points"),
        g.total.points
    );
    let label = coverage.total_label();
    let w = label.chars().count().max(8);
    println!(
        "{:<w$} {:>11} {:>11} {:>8} {:>8} {:>11} {:>11}",
        "region", "f_y", "f_z", "points", "missing", "paper f_y", "paper f_z"
    );
    let line = |name: &str, c: &Coefficients, paper: (String, String)| {
        println!(
            "{name:<w$} {:>11} {:>11} {:>8} {:>8} {:>11} {:>11}",
            number(c.f_y),
            number(c.f_z),
            c.points,
            c.missing,
            paper.0,
            paper.1
        );
    };
    for (r, c) in &g.regions {
        let (py, pz) = r.paper_values();
        line(&r.to_string(), c, (number(py), number(pz)));
    }
    let (py, pz) = coverage.paper_total();
    if coverage.partial() {
        line(&label, &g.total, (number(py), number(pz)));
        println!(
            "(the paper's values of the same regions; its total over the full lattice, regions A, B and C, is f_y = {} ± 10 %, f_z = {})",
            number(PAPER_TOTAL.0),
            number(PAPER_TOTAL.1)
        );
    } else {
        line(
            &label,
            &g.total,
            (format!("{} ±10%", number(py)), number(pz)),
        );
    }
    print_tail(g.tail.as_ref(), side, min_distance);
    let missing: Vec<&PointRow> = g.rows.iter().filter(|r| r.delta.is_none()).collect();
    if !missing.is_empty() {
        println!(
            "missing or incomplete ({}; left out of the sums, which are then lower bounds):",
            missing.len()
        );
        for r in missing {
            println!(
                "  {} (y0 = {}, z0 = {}): {}",
                r.id,
                number(r.y0),
                number(r.z0),
                r.problem.as_deref().unwrap_or("?")
            );
        }
    }
    println!();
}

fn print_tail(tail: Option<&Tail>, side: f64, min_distance: f64) {
    let n = number;
    match tail {
        Some(t) => println!(
            "tail outside [0,{}]² (far-field decay Δy = (c1 b² + c2 y0²)/b⁴, Δz = Δy z0/y0, fitted to {} with b ≥ {} a: c1 = {}, c2 = {} a², rms residual {} a): f_y ≈ {}, f_z ≈ {} (f_z cut at y0 ≥ {} a; it diverges as the cut goes to 0)",
            n(side), count(t.points, "point", "points"), n(min_distance), n(t.c1), n(t.c2),
            n(t.rms_residual), n(t.f_y), n(t.f_z), n(t.y_min)
        ),
        None => println!(
            "tail: not estimated (fewer than two complete points with b = √(y0² + z0²) ≥ {} a, or a degenerate fit)",
            n(min_distance)
        ),
    }
}
