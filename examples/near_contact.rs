//! Near-contact study: where Δy stops converging because the meshes no longer resolve
//! the gap between the membranes.
//!
//! ```text
//! cargo run --release --example near_contact -- [--out docs/results/near_contact] [--levels 2,3] [--y0 0.1,0.25,0.5,1,1.5] [--x 5]
//! ```
//!
//! For each mesh level and initial offset y0 (z0 = 0, x from −X to +X, X = 5 a unless
//! `--x` says otherwise, the default scene otherwise), the pair is run with the contact regularisation at 0.5, 1 and 2
//! mean edge lengths (`solver.contact_range`). Where the meshes resolve the passage, Δy
//! does not depend on that purely numerical parameter; where they do not, its spread
//! over the three ranges is the size of the error a user would not otherwise see. The
//! smallest gap (in a and in mean edge lengths h) and the summary's `contact_resolved`
//! flag (the solver's own warning, `guard.unresolved_contact`) are listed beside it. A
//! run the guard stops (for example membranes that cross when the repulsion is too short)
//! is listed with its error and left out of the spread. Writes `OUT.csv` and `OUT.svg`
//! (spread of Δy against y0 per level).
use anyhow::{bail, Context, Result};
use vesipair::config::Scene;
use vesipair::plot::{Axis, Chart, Series};
use vesipair::protocol::cache;
use vesipair::protocol::{run_pair, PairSummary};
use vesipair::sim::Silent;

const RANGES: [f64; 3] = [0.5, 1.0, 2.0];

fn run(level: u32, y0: f64, half_length: f64, range: f64) -> Result<PairSummary> {
    let sets = vec![
        format!("vesicle.mesh_level={level}"),
        format!("pair.y0={y0}"),
        format!("pair.x0={}", -half_length),
        format!("pair.x_end={half_length}"),
        format!("solver.contact_range={range}"),
    ];
    let scene = Scene::from_toml_str(Scene::DEFAULT_TOML, &sets)?;
    let start = cache::relaxed_pair(&cache::default_dir(), &scene)?;
    Ok(run_pair(&scene, start, &mut Silent, &|| true)?)
}

fn list<T: std::str::FromStr>(s: &str, what: &str) -> Result<Vec<T>> {
    s.split(',')
        .map(|v| v.trim().parse::<T>().ok())
        .collect::<Option<Vec<T>>>()
        .with_context(|| format!("{what}: a comma-separated list of numbers"))
}

fn main() -> Result<()> {
    let mut out = String::from("docs/results/near_contact");
    let mut levels: Vec<u32> = vec![2, 3];
    let mut offsets: Vec<f64> = vec![0.1, 0.25, 0.5, 1.0, 1.5];
    let mut half_length = 5.0_f64;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = args.next().context("--out PATH (without extension)")?,
            "--levels" => levels = list(&args.next().context("--levels 2,3")?, "--levels")?,
            "--y0" => offsets = list(&args.next().context("--y0 0.25,0.5")?, "--y0")?,
            "--x" => {
                half_length = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .filter(|v: &f64| *v > 0.0)
                    .context("--x X: the run goes from x = −X to +X (a), X > 0")?
            }
            other => bail!("unknown argument {other}; expected --out, --levels, --y0 or --x"),
        }
    }
    let mut csv = String::from(
        "level,y0,contact_range_edges,status,delta_y,min_gap,mean_edge,min_gap_over_edge,contact_steps,contact_resolved,steps,seconds\n",
    );
    let mut spread_series = Vec::new();
    let colors = ["#1f77b4", "#2ca02c", "#9467bd"];
    for (k, &level) in levels.iter().enumerate() {
        let mut spreads = Vec::new();
        for &y0 in &offsets {
            let mut dys = Vec::new();
            for range in RANGES {
                let s = match run(level, y0, half_length, range) {
                    Ok(s) => s,
                    Err(e) => {
                        let cause = format!("{:#}", e).replace(',', ";");
                        println!("level {level} y0 {y0:<5} range {range:<4} failed: {cause}");
                        csv += &format!("{level},{y0},{range},failed: {cause},,,,,,,,\n");
                        continue;
                    }
                };
                println!(
                    "level {level} y0 {y0:<5} range {range:<4} Δy {:.6} a  gap {:.4} a = {:.2} h  contact steps {:>5}  resolved {}  {} steps {:.1} s",
                    s.delta_y,
                    s.min_gap,
                    s.min_gap / s.mean_edge,
                    s.contact_steps,
                    s.contact_resolved,
                    s.steps,
                    s.wall_seconds
                );
                csv += &format!(
                    "{level},{y0},{range},complete,{:.6},{:.5},{:.5},{:.4},{},{},{},{:.1}\n",
                    s.delta_y,
                    s.min_gap,
                    s.mean_edge,
                    s.min_gap / s.mean_edge,
                    s.contact_steps,
                    s.contact_resolved,
                    s.steps,
                    s.wall_seconds
                );
                dys.push(s.delta_y);
            }
            if dys.len() < 2 {
                println!("level {level} y0 {y0}: fewer than two runs completed, no spread");
                continue;
            }
            let (lo, hi) = dys
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let mid = 0.5 * (lo + hi);
            let spread = (hi - lo) / mid.abs();
            println!(
                "level {level} y0 {y0}: Δy spread over contact ranges {:.3} %",
                100.0 * spread
            );
            spreads.push((y0, 100.0 * spread));
        }
        let color = colors[k % colors.len()];
        spread_series.push(Series::new(format!("level {level}"), color, spreads).with_markers());
    }
    std::fs::write(format!("{out}.csv"), csv).with_context(|| format!("writing {out}.csv"))?;
    let ymax = spread_series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .fold(0.0, f64::max);
    let xmax = offsets.iter().copied().fold(0.0, f64::max);
    let chart = Chart {
        title: format!(
            "Δy sensitivity to the contact regularisation (Ca = 50, z0 = 0, x: −{half_length}a → {half_length}a)"
        ),
        x: Axis::linear("y0 (a)", (0.0, xmax * 1.05)),
        y: Axis::linear(
            "spread of Δy over contact range 0.5–2 h (%)",
            (0.0, (ymax * 1.1).max(0.1)),
        ),
        series: spread_series,
        notes: vec![
            "zero spread: the gap is resolved; Δy does not depend on the regularisation".into(),
        ],
    };
    std::fs::write(format!("{out}.svg"), chart.to_svg())
        .with_context(|| format!("writing {out}.svg"))?;
    println!("wrote {out}.csv and {out}.svg");
    Ok(())
}
