//! What the far coupling (`solver.far_tolerance`: membranes far apart interact through
//! the forces gathered onto their next coarser mesh level) saves and costs: the pair
//! stage of the default scene at y0 ∈ {0.1, 0.5, 1, 3} a, x from −10 a to +10 a, with the
//! coupling off (budget 0: the reference), at the default budget 1e-5 and at 1e-4.
//!
//! ```text
//! cargo run --release --example far_coupling -- [--out docs/results/far_coupling] [--y0 0.1,0.5,1,3]
//! ```
//!
//! Writes `OUT.csv` and `OUT.json`: per run the steps, the steps with the far coupling,
//! the pair stage's wall time and its ratio to the budget-0 run of the same y0 (measured
//! one after the other in this process), Δy and its difference from the budget-0 run.
use anyhow::{bail, Context, Result};
use vesipair::config::Scene;
use vesipair::protocol::cache;
use vesipair::protocol::run_pair;
use vesipair::sim::Silent;

const BUDGETS: [f64; 3] = [0.0, 1e-5, 1e-4];

struct Row {
    y0: f64,
    budget: f64,
    steps: u64,
    far_steps: u64,
    seconds: f64,
    delta_y: f64,
}

fn main() -> Result<()> {
    let mut out = String::from("docs/results/far_coupling");
    let mut offsets = vec![0.1, 0.5, 1.0, 3.0];
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = args.next().context("--out PATH (without extension)")?,
            "--y0" => {
                offsets = args
                    .next()
                    .context("--y0 Y,Y,... (a)")?
                    .split(',')
                    .map(|v| v.parse::<f64>().with_context(|| format!("--y0 value {v}")))
                    .collect::<Result<_>>()?
            }
            other => bail!("unknown argument {other}; expected --out or --y0"),
        }
    }
    let mut rows = Vec::new();
    for &y0 in &offsets {
        for &budget in &BUDGETS {
            let sets = vec![
                format!("pair.y0={y0}"),
                format!("solver.far_tolerance={budget}"),
            ];
            let scene = Scene::from_toml_str(Scene::DEFAULT_TOML, &sets)?;
            let start = cache::relaxed_pair(&cache::default_dir(), &scene)?;
            let s = run_pair(&scene, start, &mut Silent, &|| true)
                .with_context(|| format!("pair stage at y0 = {y0}, budget {budget}"))?;
            println!(
                "y0 = {y0:4} a, budget {budget:.0e}: {:5} steps ({:5} far) {:7.2} s  Δy = {:.8} a",
                s.steps, s.far_coupling_steps, s.wall_seconds, s.delta_y
            );
            rows.push(Row {
                y0,
                budget,
                steps: s.steps,
                far_steps: s.far_coupling_steps,
                seconds: s.wall_seconds,
                delta_y: s.delta_y,
            });
        }
    }
    let mut csv = String::from(
        "y0,far_tolerance,steps,far_steps,pair_seconds,speedup,delta_y,delta_y_change,delta_y_rel_change\n",
    );
    let mut json = Vec::new();
    for r in &rows {
        let Some(base) = rows.iter().find(|b| b.y0 == r.y0 && b.budget == 0.0) else {
            continue;
        };
        let speedup = base.seconds / r.seconds;
        let change = r.delta_y - base.delta_y;
        csv += &format!(
            "{},{:e},{},{},{:.2},{:.3},{:.8},{:.3e},{:.3e}\n",
            r.y0,
            r.budget,
            r.steps,
            r.far_steps,
            r.seconds,
            speedup,
            r.delta_y,
            change,
            change / base.delta_y
        );
        json.push(serde_json::json!({
            "y0": r.y0, "far_tolerance": r.budget, "steps": r.steps, "far_steps": r.far_steps,
            "pair_seconds": r.seconds, "speedup": speedup, "delta_y": r.delta_y,
            "delta_y_change": change, "delta_y_rel_change": change / base.delta_y,
        }));
    }
    std::fs::write(format!("{out}.csv"), csv).with_context(|| format!("writing {out}.csv"))?;
    let doc = serde_json::json!({
        "machine_threads": rayon::current_num_threads(),
        "scene": "default (ν = 0.95, Ca = 50, level 3, AB2 dt = 4e-4, mixed sums), x from −10 to 10 a",
        "runs": json,
    });
    std::fs::write(
        format!("{out}.json"),
        serde_json::to_string_pretty(&doc)? + "\n",
    )
    .with_context(|| format!("writing {out}.json"))?;
    println!("wrote {out}.csv and {out}.json");
    Ok(())
}
