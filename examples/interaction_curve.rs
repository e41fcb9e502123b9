//! Reproduces the paper's interaction curve Δy(y0) (Gires et al. 2014, Fig. 6) at one Ca:
//! pair runs from x0 = −10a to x_end = +10a at z0 = 0 for y0/R0 in a list, R0 being the
//! relaxed vesicle's xy cross-section radius. Writes a CSV table, a JSON record of every
//! run and an SVG chart beside the paper's empirical law (ξ = 0.92).
//!
//! cargo run --release --example interaction_curve -- --out docs/results/interaction_curve_ca50
//! (extra scene overrides: --set vesicle.mesh_level=4 --set time.dt=5e-5 ...;
//! --logs DIR records each run's log as DIR/y0_over_r0_<value>.mcap)

use anyhow::{Context, Result};
use std::io::Write;
use vesipair::config::Scene;
use vesipair::log::writer::{summary_record, Recorder};
use vesipair::mesh::Vec3;
use vesipair::plot::{Axis, Chart, Series};
use vesipair::protocol::cache;
use vesipair::protocol::{check_no_overlap, place_pair, run_pair, PairStart, PairSummary};

use vesipair::sim::Silent;

/// The paper's empirical law Δy/R0 = ((y0/R0)⁴ + ξ)^{1/4} − y0/R0.
fn law(y: f64, xi: f64) -> f64 {
    (y.powi(4) + xi).powf(0.25) - y
}

fn main() -> Result<()> {
    let mut out = String::from("docs/results/interaction_curve_ca50");
    let mut sets: Vec<String> = Vec::new();
    let mut logs: Option<std::path::PathBuf> = None;
    let mut values: Vec<f64> = vec![0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0];
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = args.next().context("--out needs a path prefix")?,
            "--logs" => {
                let dir = std::path::PathBuf::from(args.next().context("--logs needs a directory")?);
                std::fs::create_dir_all(&dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
                logs = Some(dir);
            }
            "--set" => sets.push(args.next().context("--set needs key=value")?),
            "--values" => {
                values = args
                    .next()
                    .context("--values needs a comma list")?
                    .split(',')
                    .map(|v| v.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .context("--values: numbers y0/R0")?
            }
            other => anyhow::bail!(
                "unknown argument {other}: use --out PREFIX, --set KEY=VALUE, --values a,b,c, --logs DIR"
            ),
        }
    }
    let base = Scene::from_toml_str(Scene::DEFAULT_TOML, &sets)?;
    let (relaxed, _) = cache::load_or_relax(&cache::default_dir(), &base, 0, false, &mut Silent)?;
    let level = base.vesicle(0).mesh_level;
    let r0 = relaxed.cross_section_radius;
    eprintln!(
        "R0 = {r0:.4} a, ψ = {:.4} rad, Ca = {}, level {level}, dt = {}",
        relaxed.inclination, base.flow.capillary, base.time.dt
    );
    let mut rows: Vec<(f64, PairSummary)> = Vec::new();
    let mut failures: Vec<(f64, String)> = Vec::new();
    for &v in &values {
        let mut scene = base.clone();
        scene.pair.y0 = v * r0;
        let r12 = Vec3::new(scene.pair.x0, scene.pair.y0, scene.pair.z0);
        let state = place_pair(&relaxed.vesicle, &relaxed.vesicle, r12);
        check_no_overlap(&state)?;
        let start = PairStart::fresh(state);
        let result = match &logs {
            Some(dir) => {
                let path = dir.join(format!("y0_over_r0_{v}.mcap"));
                let mut recorder = Recorder::start_run(&path, &scene, &start)?;
                let r = run_pair(&scene, start, &mut recorder, &|| true);
                let summary = match &r {
                    Ok(s) => {
                        summary_record(vesipair::log::format::RunStatus::Complete, Some(s), None)
                    }
                    Err(e) => summary_record(
                        vesipair::log::format::RunStatus::Failed,
                        None,
                        Some(&e.to_string()),
                    ),
                };
                recorder
                    .finish(None, summary)
                    .with_context(|| format!("log {}", path.display()))?;
                r
            }
            None => run_pair(&scene, start, &mut Silent, &|| true),
        };
        match result {
            Ok(s) => {
                eprintln!(
                    "y0/R0 = {v:4}: Δy/R0 = {:.5} (Δy = {:.5} a), {} steps, {:.0} s, min gap {:.3} a",
                    s.delta_y / r0,
                    s.delta_y,
                    s.steps,
                    s.wall_seconds,
                    s.min_gap
                );
                rows.push((v, s));
                write_outputs(&out, &base, &relaxed, &sets, &values, &rows, &failures)?;
            }
            Err(e) => {
                eprintln!("y0/R0 = {v:4}: FAILED: {e}");
                failures.push((v, e.to_string()));
                write_outputs(&out, &base, &relaxed, &sets, &values, &rows, &failures)?;
            }
        }
    }
    eprintln!("wrote {out}.csv, {out}.json, {out}.svg");
    Ok(())
}

/// Writes the CSV, JSON and SVG for the runs so far (called after every run, so an
/// interrupted sweep keeps what it finished).
fn write_outputs(
    out: &str,
    base: &Scene,
    relaxed: &vesipair::sim::relax::RelaxOutcome,
    sets: &[String],
    values: &[f64],
    rows: &[(f64, PairSummary)],
    failures: &[(f64, String)],
) -> Result<()> {
    let r0 = relaxed.cross_section_radius;
    let level = base.vesicle(0).mesh_level;
    let mut csv = std::fs::File::create(format!("{out}.csv"))
        .with_context(|| format!("cannot write {out}.csv"))?;
    writeln!(csv, "y0_over_r0,y0,delta_y_over_r0,delta_y,delta_z,min_gap,steps,wall_seconds,area_drift_max,volume_drift_max,tension_iterations_mean,law_xi_0.92")?;
    for (v, s) in rows {
        writeln!(
            csv,
            "{v},{:.6},{:.6},{:.6},{:.2e},{:.5},{},{:.1},{:.3e},{:.3e},{:.2},{:.6}",
            s.y0,
            s.delta_y / r0,
            s.delta_y,
            s.delta_z,
            s.min_gap,
            s.steps,
            s.wall_seconds,
            s.area_drift_max,
            s.volume_drift_max,
            s.tension_iterations_mean,
            law(*v, 0.92)
        )?;
    }
    for (v, e) in failures {
        writeln!(csv, "{v},{:.6},,,,,,,,,,{:.6}", v * r0, law(*v, 0.92))?;
        let _ = e;
    }
    let record = serde_json::json!({
        "r0": r0, "inclination": relaxed.inclination, "period": relaxed.period, "overrides": sets,
        "runs": rows.iter().map(|(_, s)| s).collect::<Vec<_>>(),
        "failed": failures.iter().map(|(v, e)| serde_json::json!({"y0_over_r0": v, "error": e})).collect::<Vec<_>>(),
    });
    std::fs::write(
        format!("{out}.json"),
        serde_json::to_string_pretty(&record)? + "\n",
    )?;
    let ymax = rows.iter().map(|(_, s)| s.delta_y / r0).fold(1.0, f64::max) * 1.1;
    let xmax = values.iter().copied().fold(0.0, f64::max) * 1.05;
    let chart = Chart {
        title: format!(
            "Interaction curve, Ca = {}, ν = {}, z0 = 0, x: −10a → +10a",
            base.flow.capillary, base.vesicle.reduced_volume
        ),
        x: Axis::linear("y0 / R0", (0.0, xmax)),
        y: Axis::linear("Δy / R0", (0.0, ymax)),
        series: vec![
            Series::new(
                format!("vesipair (level {level}, dt = {})", base.time.dt),
                "#1f77b4",
                rows.iter().map(|(v, s)| (*v, s.delta_y / r0)).collect(),
            )
            .with_markers(),
            Series::new(
                "empirical law, ξ = 0.92",
                "#d62728",
                (0..=100)
                    .map(|k| k as f64 * xmax / 100.0)
                    .map(|y| (y, law(y, 0.92)))
                    .collect(),
            )
            .dashed(),
            Series::new(
                "paper: Δy/R0 < 0.1 beyond 2.5",
                "#999",
                vec![(2.5, 0.1), (xmax, 0.1)],
            )
            .dashed(),
        ],
        notes: std::iter::once("paper: Δy/R0 → about 1 as y0 → 0".to_string())
            .chain(
                failures
                    .iter()
                    .map(|(v, _)| format!("y0/R0 = {v}: run failed (see JSON)")),
            )
            .collect(),
    };
    std::fs::write(format!("{out}.svg"), chart.to_svg())?;
    Ok(())
}
