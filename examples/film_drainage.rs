//! Film drainage, a close passage's known answer (issue 18): two ν = 1 vesicles pushed
//! head-on by equal and opposite forces approach as two rigid spheres do. Their drag
//! factor `F/(6πηaU)` (U: half the approach velocity) against Brenner's exact series
//! for a sphere towards a free surface (the pair's symmetry plane), at gaps 0.5 to
//! 0.02 a and levels 2 and 3, with the contact repulsion off, without and with the
//! cross-membrane `S[n]` subtraction (`solver.cross_normal_subtraction`). The same pair without the
//! forces gives the spurious approach velocity of the pinned tension (exactly 0), which
//! the drag factor is corrected for by linearity. Writes
//! `docs/results/film_drainage.csv` and `docs/results/film_drainage.svg`.
//!
//! `cargo run --release --example film_drainage` (about 10 min on 2 cores);
//! `-- --add-level 4 0.2,0.1,0.05` adds level 4 with the subtraction at those gaps;
//! `-- --replot` redraws the chart from the CSV; `-- --probe LEVEL GAP TENSION DT`
//! prints one measurement (with the subtraction) at another pinned tension (κ/a²) and
//! settling step (η a³/κ), writing nothing.
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::time::Instant;
use vesipair::plot::{Axis, Chart, Series};
use vesipair::protocol::mobility::{free_surface_drag, settled_pair_approach, Settling};
use vesipair::sim::StepParams;
use vesipair::stokes::QuadratureOptions;

const CSV: &str = "docs/results/film_drainage.csv";
const SVG: &str = "docs/results/film_drainage.svg";
const GAPS: [f64; 6] = [0.5, 0.2, 0.1, 0.05, 0.03, 0.02];
const LEVELS: [u32; 2] = [2, 3];
/// Force on each vesicle (κ/a): small enough that the gap closes by at most a few per
/// cent while the shapes settle.
const FORCE: f64 = 0.5;

struct Row {
    level: u32,
    /// `solver.cross_normal_subtraction`.
    subtraction: bool,
    start_gap: f64,
    gap: f64,
    drag: f64,
    exact: f64,
    /// Half the approach velocity without the forces (κ/(η a²)), exactly 0.
    unforced: f64,
    seconds: f64,
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let read = || -> Result<Vec<Row>> {
        read_rows(&std::fs::read_to_string(CSV).with_context(|| format!("reading {CSV}"))?)
    };
    let rows = match args.first().map(String::as_str) {
        Some("--replot") => read()?,
        // `--add-level L G,G,...`: measure level L (with the subtraction only) at the given
        // gaps, and add the rows to those already in the CSV
        Some("--add-level") => {
            let (Some(level), Some(gaps)) = (args.get(1), args.get(2)) else {
                anyhow::bail!("usage: film_drainage --add-level LEVEL GAP,GAP,...");
            };
            let level: u32 = level.parse().context("--add-level: the level")?;
            let gaps: Vec<f64> = gaps
                .split(',')
                .map(|g| g.parse().context("--add-level: a gap"))
                .collect::<Result<_>>()?;
            let mut rows = read()?;
            rows.retain(|r| r.level != level);
            rows.extend(measure_rule(quadrature(true), &[level], &gaps)?);
            std::fs::write(CSV, to_csv(&rows)?)?;
            rows
        }
        Some("--probe") => return probe(&args[1..]),
        Some(other) => {
            anyhow::bail!("unknown argument {other}: --replot, --add-level or --probe")
        }
        None => {
            let mut rows = measure_rule(quadrature(false), &LEVELS, &GAPS)?;
            rows.extend(measure_rule(quadrature(true), &LEVELS, &GAPS)?);
            std::fs::write(CSV, to_csv(&rows)?)?;
            rows
        }
    };
    std::fs::write(SVG, chart(&rows).to_svg())?;
    println!("wrote {CSV} and {SVG}");
    Ok(())
}

/// `--probe LEVEL GAP TENSION DT`: one drag measurement with the subtraction, printed.
fn probe(args: &[String]) -> Result<()> {
    anyhow::ensure!(
        args.len() == 4,
        "--probe takes LEVEL GAP TENSION DT, e.g. --probe 3 0.2 1000 2e-4"
    );
    let level: u32 = args[0].parse().context("--probe LEVEL")?;
    let gap: f64 = args[1].parse().context("--probe GAP (a)")?;
    let settling = Settling {
        tension: args[2].parse().context("--probe TENSION (κ/a²)")?,
        dt: args[3].parse().context("--probe DT (η a³/κ)")?,
    };
    let a = settled_pair_approach(level, gap, FORCE, quadrature(true), settling)?;
    let exact = free_surface_drag(1.0 + 0.5 * a.gap);
    println!(
        "level {level}, gap {gap} → {:.5} a, tension {} κ/a², dt {}: drag {:.5}, Brenner {exact:.5}, error {:+.2} %, unforced approach {:.2e}",
        a.gap,
        settling.tension,
        settling.dt,
        a.drag,
        100.0 * (a.drag / exact - 1.0),
        a.unforced
    );
    Ok(())
}

/// The scene's default quadrature, with or without the cross-membrane subtraction.
fn quadrature(subtract_cross_normal: bool) -> QuadratureOptions {
    QuadratureOptions {
        subtract_cross_normal,
        ..StepParams::default().quadrature
    }
}

fn measure_rule(quadrature: QuadratureOptions, levels: &[u32], gaps: &[f64]) -> Result<Vec<Row>> {
    let subtraction = quadrature.subtract_cross_normal;
    let mut rows = Vec::new();
    for &level in levels {
        for &start_gap in gaps {
            let start = Instant::now();
            let a = match settled_pair_approach(
                level,
                start_gap,
                FORCE,
                quadrature.clone(),
                Settling::default(),
            ) {
                Ok(a) => a,
                // the unforced drift can close a small gap while the shapes settle
                Err(e) => {
                    println!(
                        "subtraction {subtraction}, level {level} gap {start_gap}: failed, {e}"
                    );
                    continue;
                }
            };
            let exact = free_surface_drag(1.0 + 0.5 * a.gap);
            let row = Row {
                level,
                subtraction,
                start_gap,
                gap: a.gap,
                drag: a.drag,
                exact,
                unforced: a.unforced,
                seconds: start.elapsed().as_secs_f64(),
            };
            println!(
                "subtraction {subtraction}, level {level} gap {start_gap} → {:.5} a: drag {:.5}, Brenner {exact:.5}, error {:+.2} %, unforced approach {:.2e} against {:.2e} forced ({:.0} s)",
                row.gap,
                row.drag,
                100.0 * (row.drag / exact - 1.0),
                row.unforced,
                FORCE / (6.0 * std::f64::consts::PI * row.drag),
                row.seconds
            );
            rows.push(row);
        }
    }
    Ok(rows)
}

fn to_csv(rows: &[Row]) -> Result<String> {
    let mut out =
        String::from("level,cross_normal_subtraction,start_gap,gap,drag,brenner,relative_error,unforced_velocity,seconds\n");
    for r in rows {
        writeln!(
            out,
            "{},{},{},{:.6},{:.6},{:.6},{:.5},{:.4e},{:.1}",
            r.level,
            r.subtraction,
            r.start_gap,
            r.gap,
            r.drag,
            r.exact,
            r.drag / r.exact - 1.0,
            r.unforced,
            r.seconds
        )?;
    }
    Ok(out)
}

fn read_rows(text: &str) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        anyhow::ensure!(f.len() == 9, "{CSV} line {}: 9 fields expected", k + 1);
        let num = |i: usize| -> Result<f64> {
            f[i].parse()
                .with_context(|| format!("{CSV} line {}: field {}", k + 1, i + 1))
        };
        rows.push(Row {
            level: f[0]
                .parse()
                .with_context(|| format!("{CSV} line {}: level", k + 1))?,
            subtraction: f[1] == "true",
            start_gap: num(2)?,
            gap: num(3)?,
            drag: num(4)?,
            exact: num(5)?,
            unforced: num(7)?,
            seconds: num(8)?,
        });
    }
    Ok(rows)
}

/// |drag / Brenner − 1| against the gap, log axes, per level.
fn chart(rows: &[Row]) -> Chart {
    let mut series = Vec::new();
    for subtraction in [false, true] {
        for (level, color) in [(2, "#2ca02c"), (3, "#d62728"), (4, "#1f77b4")] {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.level == level && r.subtraction == subtraction)
                .map(|r| (r.gap, (r.drag / r.exact - 1.0).abs().max(1e-16)))
                .collect();
            if points.is_empty() {
                continue;
            }
            let label = match subtraction {
                false => format!("level {level}"),
                true => format!("level {level}, cross S[n] subtraction"),
            };
            let s = Series::new(label, color, points).with_markers();
            series.push(if subtraction { s } else { s.dashed() });
        }
    }
    Chart {
        title: "Film drainage: two ν = 1 vesicles pushed head-on, against Brenner's exact drag".into(),
        x: Axis::log("gap between the vesicles g (a)", (0.015, 0.6)),
        y: Axis::log("|drag factor / Brenner's − 1|", (1e-3, 1.0)),
        series,
        notes: vec![
            "the drag factor F/(6πηaU), U half the approach velocity; Brenner's series for a sphere towards a free surface".into(),
            "isotropic tension pinned at 100 κ/a², 200 SBDF2 steps of 1e-3, contact repulsion off".into(),
            "U is the forced run's less the unforced run's: the pinned tension alone drives a spurious approach".into(),
        ],
    }
}
