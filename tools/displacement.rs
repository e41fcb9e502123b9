//! `vesipair-displacement LOG...`: net displacements Δy, Δz of recorded pair runs, the
//! smallest gap and where it occurred, any initial attraction, Δy/R0 with R0 the xy
//! cross-section radius; given several logs, the interaction curve Δy(y0) grouped by
//! z0, Ca and ν with a fit of the empirical law's ξ.

#[path = "common.rs"]
mod common;

use anyhow::{bail, Result};
use clap::Parser;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use vesipair::analysis::displacement::{displacement, empirical_law, fit_xi, Displacement, XiFit};
use vesipair::plot::{Chart, Series};

/// Displacements and interaction curves from recorded runs (lengths in a).
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run logs (MCAP) written by `vesipair run` (or its examples with --logs).
    #[arg(required = true)]
    logs: Vec<PathBuf>,
    /// One row per log (CSV).
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Rows and the ξ fits (JSON).
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// The interaction curve Δy/R0 against y0/R0 with the fitted and the ξ = 0.92 law (SVG).
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    gaps: common::GapOption,
}

struct Row {
    log: String,
    y0: f64,
    z0: f64,
    capillary: f64,
    nu: f64,
    r0: f64,
    complete: bool,
    d: Displacement,
}

/// An interaction curve: a group of runs of equal z0/R0, Ca and ν, its points
/// (y0/R0, Δy/R0) by increasing y0/R0 and the fit of ξ to them.
struct Curve {
    group: String,
    points: Vec<(f64, f64)>,
    fit: Option<XiFit>,
}

fn main() -> Result<()> {
    common::quiet_broken_pipe();
    let args = Args::parse();
    let rows = args
        .logs
        .iter()
        .map(|path| read_row(path, args.gaps.allow_gaps))
        .collect::<Result<Vec<Row>>>()?;
    print_rows(&rows);
    let curves = interaction_curves(&rows);
    print_curves(&curves);
    if let Some(path) = &args.csv {
        write_csv(path, &rows)?;
    }
    if let Some(path) = &args.json {
        write_json(path, &rows, &curves)?;
    }
    if let Some(path) = &args.plot {
        common::write(path, &curve_chart(&rows, &curves).to_svg())?;
    }
    Ok(())
}

/// The displacement of the run at `path`, warning if the run did not finish.
fn read_row(path: &Path, allow_gaps: bool) -> Result<Row> {
    let run = common::open_run(path, allow_gaps)?;
    let samples = run.pair_samples()?;
    let Some(d) = displacement(&samples) else {
        bail!("{}: fewer than two recorded steps", path.display());
    };
    let complete = run.complete();
    if !complete {
        eprintln!(
            "warning: {}: the run did not finish; Δy is up to its last recorded step",
            path.display()
        );
    }
    let scene = run.scene();
    Ok(Row {
        log: path.display().to_string(),
        y0: d.initial[1],
        z0: d.initial[2],
        capillary: scene.flow.capillary,
        nu: scene.vesicle(0).reduced_volume,
        r0: run.info().r0,
        complete,
        d,
    })
}

fn print_rows(rows: &[Row]) {
    println!(
        "{:<40} {:>8} {:>8} {:>6} {:>6} {:>9} {:>9} {:>8} {:>8} {:>8} {:>10}",
        "log",
        "y0/R0",
        "z0/R0",
        "Ca",
        "ν",
        "Δy (a)",
        "Δz (a)",
        "Δy/R0",
        "min gap",
        "at x",
        "attraction"
    );
    for r in rows {
        println!(
            "{:<40} {:>8.4} {:>8.4} {:>6} {:>6} {:>9.5} {:>9.2e} {:>8.5} {:>8.4} {:>8.3} {:>10.2e}{}",
            r.log, r.y0 / r.r0, r.z0 / r.r0, r.capillary, r.nu, r.d.delta_y, r.d.delta_z,
            r.d.delta_y / r.r0, r.d.min_gap, r.d.min_gap_x, r.d.initial_attraction,
            if r.complete { "" } else { "  (unfinished)" }
        );
    }
}

/// The runs grouped by equal z0/R0 (to 1e-3), Ca and ν, each group with its fit of ξ.
fn interaction_curves(rows: &[Row]) -> Vec<Curve> {
    let mut groups: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        // rounded to 1e-3, and + 0.0 turns −0.000 (a round-off negative z0) into 0.000
        let z = (1e3 * r.z0 / r.r0).round() / 1e3 + 0.0;
        let key = format!("z0/R0 = {z:.3}, Ca = {}, ν = {}", r.capillary, r.nu);
        groups.entry(key).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|(group, mut members)| {
            members.sort_by(|a, b| (a.y0 / a.r0).total_cmp(&(b.y0 / b.r0)));
            let points: Vec<(f64, f64)> = members
                .iter()
                .map(|r| (r.y0 / r.r0, r.d.delta_y / r.r0))
                .collect();
            let fit = fit_xi(&points);
            Curve { group, points, fit }
        })
        .collect()
}

fn print_curves(curves: &[Curve]) {
    for c in curves {
        match &c.fit {
            Some(f) => println!(
                "\n{}: {} runs; empirical law fit ξ = {:.4} ± {:.4} (rms residual {:.4} in Δy/R0; the experiments' ξ = 0.92)",
                c.group, c.points.len(), f.xi, f.standard_error, f.rms_residual
            ),
            None => println!("\n{}: {} run(s); too few for a ξ fit", c.group, c.points.len()),
        }
    }
}

fn write_csv(path: &Path, rows: &[Row]) -> Result<()> {
    let header = [
        "log",
        "y0",
        "z0",
        "r0",
        "y0_over_r0",
        "z0_over_r0",
        "capillary",
        "reduced_volume",
        "delta_y",
        "delta_z",
        "delta_y_over_r0",
        "min_gap",
        "min_gap_x",
        "initial_attraction",
        "complete",
    ];
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r.log.clone(),
                format!("{:.9}", r.y0),
                format!("{:.9}", r.z0),
                format!("{:.9}", r.r0),
                format!("{:.6}", r.y0 / r.r0),
                format!("{:.6}", r.z0 / r.r0),
                r.capillary.to_string(),
                r.nu.to_string(),
                format!("{:.9}", r.d.delta_y),
                format!("{:.3e}", r.d.delta_z),
                format!("{:.6}", r.d.delta_y / r.r0),
                format!("{:.6}", r.d.min_gap),
                format!("{:.4}", r.d.min_gap_x),
                format!("{:.3e}", r.d.initial_attraction),
                r.complete.to_string(),
            ]
        })
        .collect();
    common::write_csv(path, &header, &table)
}

fn write_json(path: &Path, rows: &[Row], curves: &[Curve]) -> Result<()> {
    let runs: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "log": r.log, "y0": r.y0, "z0": r.z0, "r0": r.r0, "capillary": r.capillary,
                "reduced_volume": r.nu, "delta_y": r.d.delta_y, "delta_z": r.d.delta_z,
                "delta_y_over_r0": r.d.delta_y / r.r0, "min_gap": r.d.min_gap,
                "min_gap_x": r.d.min_gap_x, "initial_attraction": r.d.initial_attraction,
                "complete": r.complete,
            })
        })
        .collect();
    let curves: Vec<serde_json::Value> = curves
        .iter()
        .map(|c| {
            let fit = c.fit;
            serde_json::json!({
                "group": c.group, "points_y0_over_r0_delta_y_over_r0": c.points,
                "xi": fit.map(|f| f.xi), "xi_standard_error": fit.map(|f| f.standard_error),
                "rms_residual": fit.map(|f| f.rms_residual),
            })
        })
        .collect();
    common::write_json(
        path,
        &serde_json::json!({"runs": runs, "interaction_curves": curves}),
    )
}

/// Δy/R0 against y0/R0 per group, with the fitted and the ξ = 0.92 law.
fn curve_chart(rows: &[Row], curves: &[Curve]) -> Chart {
    let y_max = rows.iter().map(|r| r.y0 / r.r0).fold(3.0, f64::max);
    let law = |xi: f64| -> Vec<(f64, f64)> {
        (0..=120)
            .map(|k| y_max * k as f64 / 120.0)
            .map(|y| (y, empirical_law(y, xi)))
            .collect()
    };
    let mut series = Vec::new();
    for (k, c) in curves.iter().enumerate() {
        let color = common::PALETTE[k % common::PALETTE.len()];
        series.push(Series {
            label: c.group.clone(),
            points: c.points.clone(),
            color: color.into(),
            markers: true,
            dashed: false,
        });
        if let Some(f) = &c.fit {
            series.push(Series {
                label: format!("law, fitted ξ = {:.3}", f.xi),
                points: law(f.xi),
                color: color.into(),
                markers: false,
                dashed: true,
            });
        }
    }
    series.push(Series {
        label: "law, ξ = 0.92 (experiments)".into(),
        points: law(0.92),
        color: "#000000".into(),
        markers: false,
        dashed: true,
    });
    Chart {
        title: "Net transverse displacement against initial offset".into(),
        x_label: "y0 / R0".into(),
        y_label: "Δy / R0".into(),
        x_range: (0.0, y_max * 1.05),
        y_range: (0.0, 1.2),
        series,
        notes: vec!["Δy/R0 = ((y0/R0)⁴ + ξ)^(1/4) − y0/R0".into()],
    }
}
