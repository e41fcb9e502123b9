//! Two rigid spheres pushed head-on, through the solver's own single layer (issue 18:
//! which part of the close passage is responsible for the film's missing pressure).
//!
//! Each sphere is an icosphere of radius 1; they move towards each other at unit speed,
//! a gap `g` apart. The nodal forces `F` solve the first-kind problem `S_h F = U` (GMRES,
//! the single layer with every correction the solver uses), and each sphere's drag
//! `λ = |Σ F|/(6πηaU)` is compared with Brenner's (1961) exact two-sphere value
//! (`protocol::mobility::free_surface_drag`, lubrication limit `a/(2g)`). A rigid surface has no tangential
//! slip to lose, so what error is left here is the quadrature's and the flat mesh's:
//! against the membranes' film drainage (`examples/film_drainage`, same gaps) it tells
//! the coupling quadrature's share of the film's error from the membrane mechanics'.
//!
//! `cargo run --release --example rigid_drag` (about 5 min) writes
//! `docs/results/rigid_drag.csv` and `docs/results/rigid_drag.svg`; `-- --replot` redraws
//! the chart from the CSV.
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::time::Instant;
use vesipair::plot::{Axis, Chart, Series};
use vesipair::protocol::mobility::{free_surface_drag, rigid_pair_drag};
use vesipair::stokes::QuadratureOptions;

const CSV: &str = "docs/results/rigid_drag.csv";
const SVG: &str = "docs/results/rigid_drag.svg";
const GAPS: [f64; 5] = [0.5, 0.2, 0.1, 0.05, 0.02];
const LEVELS: [u32; 3] = [3, 4, 5];

struct Row {
    level: u32,
    gap: f64,
    mean_edge: f64,
    drag: f64,
    brenner: f64,
    iterations: usize,
    seconds: f64,
}

impl Row {
    fn relative_error(&self) -> f64 {
        self.drag / self.brenner - 1.0
    }
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if let Some(k) = args.iter().position(|a| a == "--probe") {
        return probe(&args[k + 1..]);
    }
    let rows = if std::env::args().any(|a| a == "--replot") {
        read_rows(&std::fs::read_to_string(CSV).with_context(|| format!("reading {CSV}"))?)?
    } else {
        let mut rows = Vec::new();
        for level in LEVELS {
            for gap in GAPS {
                let row = measure(level, gap, &QuadratureOptions::default())?;
                println!(
                    "level {level} (h = {:.4} a) gap {gap} a = {:.2} h: drag {:.4} against Brenner's {:.4} ({:+.2} %), {} GMRES iterations, {:.1} s",
                    row.mean_edge,
                    gap / row.mean_edge,
                    row.drag,
                    row.brenner,
                    100.0 * row.relative_error(),
                    row.iterations,
                    row.seconds
                );
                rows.push(row);
            }
        }
        std::fs::write(CSV, to_csv(&rows)?)?;
        rows
    };
    std::fs::write(SVG, chart(&rows).to_svg())?;
    println!("wrote {CSV} and {SVG}");
    Ok(())
}

/// `--probe LEVEL GAP NEAR_FIELD_EDGES PATCHES`: one measurement with the near-singular
/// reach and its triangles (flat or curved patches) changed, printed only.
fn probe(args: &[String]) -> Result<()> {
    anyhow::ensure!(
        args.len() == 4,
        "--probe takes LEVEL GAP NEAR_FIELD_EDGES PATCHES (flat or curved), e.g. --probe 5 0.2 3 curved"
    );
    let level: u32 = args[0].parse().context("--probe LEVEL")?;
    let gap: f64 = args[1].parse().context("--probe GAP (a)")?;
    let near_field_edges: f64 = args[2].parse().context("--probe NEAR_FIELD_EDGES")?;
    let curved_near_field = match args[3].as_str() {
        "flat" => false,
        "curved" => true,
        other => anyhow::bail!("--probe PATCHES: {other:?} is not flat or curved"),
    };
    let quadrature = QuadratureOptions {
        near_field_edges,
        curved_near_field,
        ..QuadratureOptions::default()
    };
    let row = measure(level, gap, &quadrature)?;
    println!(
        "level {level}, gap {gap} a, near-singular reach {near_field_edges} edges, {} patches: drag {:.4} against Brenner's {:.4} ({:+.2} %), {} GMRES iterations, {:.1} s",
        args[3],
        row.drag,
        row.brenner,
        100.0 * row.relative_error(),
        row.iterations,
        row.seconds
    );
    Ok(())
}

/// The drag factor of either sphere at `gap`, and how the solve went.
fn measure(level: u32, gap: f64, quadrature: &QuadratureOptions) -> Result<Row> {
    let start = Instant::now();
    let rigid = rigid_pair_drag(level, gap, quadrature)?;
    Ok(Row {
        level,
        gap,
        mean_edge: rigid.mean_edge,
        drag: rigid.drag,
        brenner: free_surface_drag(1.0 + 0.5 * gap),
        iterations: rigid.iterations,
        seconds: start.elapsed().as_secs_f64(),
    })
}

fn to_csv(rows: &[Row]) -> Result<String> {
    let mut out =
        String::from("level,gap,mean_edge,drag,brenner,relative_error,iterations,seconds\n");
    for r in rows {
        writeln!(
            out,
            "{},{},{:.6},{:.6},{:.6},{:.5},{},{:.1}",
            r.level,
            r.gap,
            r.mean_edge,
            r.drag,
            r.brenner,
            r.relative_error(),
            r.iterations,
            r.seconds
        )?;
    }
    Ok(out)
}

fn read_rows(text: &str) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        anyhow::ensure!(f.len() == 8, "{CSV} line {}: 8 fields expected", k + 1);
        let num = |i: usize| -> Result<f64> {
            f[i].parse()
                .with_context(|| format!("{CSV} line {}: field {}", k + 1, i + 1))
        };
        rows.push(Row {
            level: f[0]
                .parse()
                .with_context(|| format!("{CSV} line {}: level", k + 1))?,
            gap: num(1)?,
            mean_edge: num(2)?,
            drag: num(3)?,
            brenner: num(4)?,
            iterations: f[6]
                .parse()
                .with_context(|| format!("{CSV} line {}: iterations", k + 1))?,
            seconds: num(7)?,
        });
    }
    Ok(rows)
}

/// The drag's relative error against the gap on log axes: the rigid spheres per level,
/// beside the membranes' film drainage (`docs/results/film_drainage.csv`) when present.
fn chart(rows: &[Row]) -> Chart {
    let colors = ["#d62728", "#1f77b4", "#2ca02c"];
    let mut series = Vec::new();
    for (level, color) in LEVELS.into_iter().zip(colors) {
        let points: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.level == level)
            .map(|r| (r.gap, r.relative_error().abs().max(1e-3)))
            .collect();
        if !points.is_empty() {
            series.push(
                Series::new(format!("rigid spheres, level {level}"), color, points).with_markers(),
            );
        }
    }
    for (level, color) in [(3, "#d62728"), (4, "#1f77b4")] {
        let points = membrane_errors(level);
        if !points.is_empty() {
            series.push(
                Series::new(
                    format!("membranes (film drainage), level {level}"),
                    color,
                    points,
                )
                .with_markers()
                .dashed(),
            );
        }
    }
    Chart {
        title: "Head-on drag across a gap: rigid spheres against membranes, through the same single layer".into(),
        x: Axis::log("gap between the spheres (a)", (0.015, 0.6)),
        y: Axis::log("|drag / Brenner's exact drag − 1|", (1e-3, 1.0)),
        series,
        notes: vec![
            "rigid: S_h F = U solved by GMRES (1e-7) with the solver's quadrature; no tangential slip".into(),
            "membranes (dashed): ν = 1 vesicles, tension pinned at 100 κ/a², cross S[n] subtraction (examples/film_drainage)".into(),
        ],
    }
}

/// `(gap, |relative error|)` of the film-drainage runs with the cross subtraction at
/// `level`, from its CSV (empty if absent).
fn membrane_errors(level: u32) -> Vec<(f64, f64)> {
    let Ok(text) = std::fs::read_to_string("docs/results/film_drainage.csv") else {
        return Vec::new();
    };
    text.lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            let matches = f.len() >= 7 && f[0] == level.to_string() && f[1] == "true";
            let gap: f64 = f.get(3)?.parse().ok()?;
            let error: f64 = f.get(6)?.parse().ok()?;
            matches.then_some((gap, error.abs()))
        })
        .collect()
}
