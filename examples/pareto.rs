//! Accuracy against cost: the error in Δy on the reference case against the pair stage's
//! wall time, for a set of method choices (integrator — Euler, AB2, semi-implicit SBDF2 —,
//! dt or the step control's tolerance, mesh level, point-sum precision, bending scheme).
//! Every configuration takes fixed steps (`time.tolerance = 0`) unless it names a
//! tolerance.
//!
//! ```text
//! cargo run --release --example pareto -- [--out docs/results/pareto] [--only LABEL,LABEL...] [--keep] [--replot]
//! ```
//!
//! The reference case is the default scene (ν = 0.95, Ca = 50, R12 from (−10, 0.5, 0) a
//! to x = 10 a). Each configuration is relaxed (through the cache, not timed) and its pair
//! stage run without recording; the wall time is that stage's. The reference Δy is the
//! configuration labelled `reference` (level 3, AB2, dt = 5e-5, f64 sums): the most accurate
//! level-3 run affordable here. Its distance
//! from the Richardson extrapolation of Euler at dt = 1e-4 and 5e-5 is printed as a
//! check. Level-3 errors against it are time-discretisation and precision errors only.
//! The whole error a user gets is against the mesh-resolved Δy, level 5's
//! (docs/results/passage_levels.csv, examples/passage_levels.sh), which the configuration
//! `L4_sbdf2_tol1e-4` (level 4 with the defaults) puts beside level 3's, and
//! `L3_window3`, `L4_window3` with the quadrature window beside both. Writes `OUT.csv`,
//! `OUT.svg` (|error| against the level-3 reference, against seconds on log axes, the
//! default choice marked) and `OUT_mesh.svg` (the same against level 5). `--keep` takes
//! the configurations not named by `--only` (the reference included) from the existing
//! `OUT.csv` instead of dropping them; `--replot` runs nothing and redraws both charts
//! from the existing `OUT.csv`.
use anyhow::{bail, Context, Result};
use vesipair::config::Scene;
use vesipair::plot::{Axis, Chart, Scale, Series};
use vesipair::protocol::cache;
use vesipair::protocol::run_pair;
use vesipair::sim::Silent;

struct Config {
    label: &'static str,
    group: &'static str,
    sets: &'static [&'static str],
}

const CONFIGS: &[Config] = &[
    Config {
        label: "reference",
        group: "reference",
        sets: &[
            "time.integrator=ab2",
            "time.dt=5e-5",
            "solver.kernel_precision=f64",
        ],
    },
    Config {
        label: "euler_dt5e-5_f64",
        group: "euler, f64",
        sets: &[
            "time.integrator=euler",
            "time.dt=5e-5",
            "solver.kernel_precision=f64",
        ],
    },
    Config {
        label: "euler_dt1e-4_f64",
        group: "euler, f64",
        sets: &[
            "time.integrator=euler",
            "time.dt=1e-4",
            "solver.kernel_precision=f64",
        ],
    },
    Config {
        label: "euler_dt2e-4_f64",
        group: "euler, f64",
        sets: &[
            "time.integrator=euler",
            "time.dt=2e-4",
            "solver.kernel_precision=f64",
        ],
    },
    Config {
        label: "ab2_dt1e-4_f64",
        group: "ab2, f64",
        sets: &[
            "time.integrator=ab2",
            "time.dt=1e-4",
            "solver.kernel_precision=f64",
        ],
    },
    Config {
        label: "ab2_dt2e-4_f64",
        group: "ab2, f64",
        sets: &[
            "time.integrator=ab2",
            "time.dt=2e-4",
            "solver.kernel_precision=f64",
        ],
    },
    Config {
        label: "ab2_dt4e-4_f64",
        group: "ab2, f64",
        sets: &[
            "time.integrator=ab2",
            "time.dt=4e-4",
            "solver.kernel_precision=f64",
        ],
    },
    Config {
        label: "ab2_dt2e-4",
        group: "ab2, mixed precision",
        sets: &["time.integrator=ab2", "time.dt=2e-4"],
    },
    Config {
        label: "ab2_dt4e-4",
        group: "ab2, mixed precision",
        sets: &["time.integrator=ab2", "time.dt=4e-4"],
    },
    Config {
        label: "ab2_dt4e-4_cotangent",
        group: "ab2 + cotangent bending",
        sets: &[
            "time.integrator=ab2",
            "time.dt=4e-4",
            "solver.bending_scheme=cotangent",
        ],
    },
    Config {
        label: "sbdf2_dt2.6e-3_c8e-4_f64",
        group: "sbdf2, f64",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=2.6e-3",
            "time.contact_dt=8e-4",
            "solver.kernel_precision=f64",
        ],
    },
    Config {
        label: "sbdf2_dt2.6e-3_c6e-4",
        group: "sbdf2 (dt while apart, contact_dt when close)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=2.6e-3",
            "time.contact_dt=6e-4",
        ],
    },
    Config {
        label: "sbdf2_dt2.6e-3_c8e-4",
        group: "sbdf2 (dt while apart, contact_dt when close)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=2.6e-3",
            "time.contact_dt=8e-4",
        ],
    },
    Config {
        label: "sbdf2_dt2.6e-3_c1e-3",
        group: "sbdf2 (dt while apart, contact_dt when close)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=2.6e-3",
            "time.contact_dt=1e-3",
        ],
    },
    Config {
        label: "sbdf2_dt5e-3_c8e-4",
        group: "sbdf2 (dt while apart, contact_dt when close)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=5e-3",
            "time.contact_dt=8e-4",
        ],
    },
    Config {
        label: "sbdf2_dt5e-3_tol3e-4",
        group: "sbdf2 under step control (time.dt, time.tolerance)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=5e-3",
            "time.tolerance=3e-4",
        ],
    },
    Config {
        label: "sbdf2_dt5e-3_tol1e-4",
        group: "sbdf2 under step control (time.dt, time.tolerance)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=5e-3",
            "time.tolerance=1e-4",
        ],
    },
    Config {
        label: "sbdf2_dt5e-3_tol1e-3",
        group: "sbdf2 under step control (time.dt, time.tolerance)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=5e-3",
            "time.tolerance=1e-3",
        ],
    },
    Config {
        label: "sbdf2_dt2.6e-3_tol3e-5",
        group: "sbdf2 under step control (time.dt, time.tolerance)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=2.6e-3",
            "time.tolerance=3e-5",
        ],
    },
    Config {
        label: "sbdf2_dt2.6e-3_tol1e-4",
        group: "sbdf2 under step control (time.dt, time.tolerance)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=2.6e-3",
            "time.tolerance=1e-4",
        ],
    },
    Config {
        label: "sbdf2_dt1e-2_tol3e-4",
        group: "sbdf2 under step control (time.dt, time.tolerance)",
        sets: &[
            "time.integrator=sbdf2",
            "time.dt=1e-2",
            "time.tolerance=3e-4",
        ],
    },
    Config {
        label: "L4_sbdf2_tol1e-4",
        group: "level 4, the defaults",
        sets: &["vesicle.mesh_level=4", "time.tolerance=1e-4"],
    },
    Config {
        label: "L3_window3",
        group: "quadrature window 3 edges (levels 3, 4)",
        sets: &["solver.quadrature_window=3", "time.tolerance=1e-4"],
    },
    Config {
        label: "L4_window3",
        group: "quadrature window 3 edges (levels 3, 4)",
        sets: &[
            "vesicle.mesh_level=4",
            "solver.quadrature_window=3",
            "time.tolerance=1e-4",
        ],
    },
    Config {
        label: "L2_ab2_dt4e-4",
        group: "level 2",
        sets: &[
            "vesicle.mesh_level=2",
            "time.integrator=ab2",
            "time.dt=4e-4",
        ],
    },
    Config {
        label: "L2_euler_dt1e-4",
        group: "level 2",
        sets: &[
            "vesicle.mesh_level=2",
            "time.integrator=euler",
            "time.dt=1e-4",
        ],
    },
];

struct Outcome {
    label: String,
    group: String,
    sets: String,
    steps: u64,
    seconds: f64,
    delta_y: f64,
    iterations: f64,
}

/// The scene of a configuration: the default scene with fixed steps (`time.tolerance = 0`)
/// unless the configuration sets a tolerance, then its own settings.
fn scene_of<'a>(sets: impl IntoIterator<Item = &'a str>) -> Result<Scene> {
    let sets: Vec<String> = std::iter::once("time.tolerance=0")
        .chain(sets)
        .map(str::to_string)
        .collect();
    Ok(Scene::from_toml_str(Scene::DEFAULT_TOML, &sets)?)
}

fn run(c: &Config) -> Result<Outcome> {
    let scene = scene_of(c.sets.iter().copied())?;
    let start = cache::relaxed_pair(&cache::default_dir(), &scene)
        .with_context(|| format!("relaxing for {}", c.label))?;
    let s = run_pair(&scene, start, &mut Silent, &|| true)
        .with_context(|| format!("pair stage of {}", c.label))?;
    Ok(Outcome {
        label: c.label.to_string(),
        group: c.group.to_string(),
        sets: c.sets.join(" "),
        steps: s.steps,
        seconds: s.wall_seconds,
        delta_y: s.delta_y,
        iterations: s.tension_iterations_mean,
    })
}

/// A CSV field, quoted when it holds a comma or a quote.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The fields of a CSV line, with quoted fields unquoted.
fn csv_fields(line: &str) -> Vec<String> {
    let (mut fields, mut field) = (Vec::new(), String::new());
    let (mut quoted, mut chars) = (false, line.chars().peekable());
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(std::mem::take(&mut field)),
            c => field.push(c),
        }
    }
    fields.push(field);
    fields
}

/// One row of a CSV this example wrote. Files written before the group was quoted hold
/// groups with bare commas: the fields beyond ten are folded back into the group.
fn parse_row(line: &str) -> Result<Outcome> {
    let mut f = csv_fields(line);
    if f.len() < 10 {
        bail!("expected 10 fields, found {}", f.len());
    }
    let extra = f.len() - 10;
    let group = f.drain(1..2 + extra).collect::<Vec<_>>().join(",");
    Ok(Outcome {
        label: f[0].clone(),
        group,
        sets: f[1].clone(),
        steps: f[2].parse()?,
        seconds: f[3].parse()?,
        delta_y: f[5].parse()?,
        iterations: f[7].parse()?,
    })
}

fn main() -> Result<()> {
    let mut out = String::from("docs/results/pareto");
    let mut only: Option<Vec<String>> = None;
    let mut keep = false;
    let mut replot = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = args.next().context("--out PATH (without extension)")?,
            "--only" => {
                only = Some(
                    args.next()
                        .context("--only LABEL,LABEL")?
                        .split(',')
                        .map(str::to_string)
                        .collect(),
                )
            }
            "--keep" => keep = true,
            "--replot" => replot = true,
            other => bail!("unknown argument {other}; expected --out, --only, --keep or --replot"),
        }
    }
    let default_scene = Scene::from_toml_str(Scene::DEFAULT_TOML, &[])?;
    let default_label = CONFIGS
        .iter()
        .find(|c| scene_of(c.sets.iter().copied()).is_ok_and(|s| s == default_scene))
        .map_or("", |c| c.label);
    let mut results = Vec::new();
    // --keep: the rows of an existing OUT.csv that this run does not redo (the reference
    // included), so that a few configurations can be added or rerun
    let kept: Vec<Outcome> = if keep || replot {
        let path = format!("{out}.csv");
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {path}"))?;
        text.lines()
            .skip(1)
            .map(|line| parse_row(line).with_context(|| format!("{path}: {line}")))
            .collect::<Result<_>>()?
    } else {
        Vec::new()
    };
    let selected = |label: &str| match &only {
        Some(o) => o.iter().any(|l| l == label) || (label == "reference" && !keep),
        None => true,
    };
    for c in CONFIGS {
        if replot || !selected(c.label) {
            if let Some(k) = kept.iter().find(|k| k.label == c.label) {
                results.push(Outcome {
                    label: k.label.clone(),
                    group: k.group.clone(),
                    sets: k.sets.clone(),
                    ..*k
                });
            }
            continue;
        }
        let r = run(c)?;
        println!(
            "{:<24} {:>6} steps {:>8.1} s  Δy = {:.6} a  ({:.2} GMRES its/step)",
            r.label, r.steps, r.seconds, r.delta_y, r.iterations
        );
        results.push(r);
    }
    let reference = results
        .iter()
        .find(|r| r.label == "reference")
        .context("no reference result")?
        .delta_y;
    let dy = |label: &str| results.iter().find(|r| r.label == label).map(|r| r.delta_y);
    if let (Some(a), Some(b)) = (dy("euler_dt1e-4_f64"), dy("euler_dt5e-5_f64")) {
        let richardson = 2.0 * b - a;
        println!(
            "reference Δy = {reference:.6} a; Richardson extrapolation of Euler (1e-4, 5e-5): {richardson:.6} a ({:+.3} %)",
            100.0 * (richardson / reference - 1.0)
        );
    }
    let mut csv = String::from("label,group,settings,steps,pair_seconds,ms_per_step,delta_y,rel_error,gmres_per_step,default\n");
    for r in &results {
        let is_default = r.label == default_label;
        csv += &format!(
            "{},{},{},{},{:.2},{:.3},{:.6},{:.4e},{:.3},{}\n",
            r.label,
            csv_field(&r.group),
            r.sets,
            r.steps,
            r.seconds,
            1e3 * r.seconds / r.steps.max(1) as f64,
            r.delta_y,
            (r.delta_y - reference).abs() / reference,
            r.iterations,
            is_default
        );
    }
    if !replot {
        std::fs::write(format!("{out}.csv"), csv).with_context(|| format!("writing {out}.csv"))?;
    }
    let level5 = level5_delta_y()?;
    let charts = [
        (
            format!("{out}.svg"),
            (
                reference,
                format!("Δy_ref = {reference:.6} a (level 3, AB2, dt = 5e-5)"),
            ),
            "Error in Δy against pair-stage wall time (reference case, 2 cores)",
        ),
        (
            format!("{out}_mesh.svg"),
            (
                level5,
                format!("Δy_ref = {level5:.6} a: level 5, the mesh-resolved value ({LEVELS_CSV})"),
            ),
            "Error in Δy against level 5's, the error a user gets (reference case, 2 cores)",
        ),
    ];
    for (path, against, title) in charts {
        let chart = pareto_chart(&results, against, title, default_label);
        std::fs::write(&path, chart.to_svg()).with_context(|| format!("writing {path}"))?;
    }
    for r in &results {
        println!(
            "{:<24} against level 5: {:+.3} %",
            r.label,
            100.0 * (r.delta_y / level5 - 1.0)
        );
    }
    if replot {
        println!("wrote {out}.svg and {out}_mesh.svg from {out}.csv");
    } else {
        println!("wrote {out}.csv, {out}.svg and {out}_mesh.svg");
    }
    Ok(())
}

/// The level study's table (examples/passage_levels.rs).
const LEVELS_CSV: &str = "docs/results/passage_levels.csv";

/// Δy of the reference case at level 5 (run `y0.5_l5` of [`LEVELS_CSV`]), the first level
/// that resolves its close passage: the value the chart of the whole error is drawn against.
fn level5_delta_y() -> Result<f64> {
    let text =
        std::fs::read_to_string(LEVELS_CSV).with_context(|| format!("reading {LEVELS_CSV}"))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().context("an empty table")?.split(',').collect();
    let column = header
        .iter()
        .position(|h| *h == "delta_y")
        .context("no delta_y column")?;
    let row = lines.find(|l| l.starts_with("y0.5_l5,")).with_context(|| {
        format!("{LEVELS_CSV} has no row y0.5_l5 (run examples/passage_levels.sh)")
    })?;
    let field = row.split(',').nth(column).context("a short row")?;
    Ok(field.parse()?)
}

/// Error in Δy against `reference` (its value and a note naming it) and the pair stage's
/// wall time, both on log axes: one dashed series per group of method choices, and the
/// default choice in red.
fn pareto_chart(
    results: &[Outcome],
    (reference, reference_note): (f64, String),
    title: &str,
    default_label: &str,
) -> Chart {
    let point = |r: &Outcome| {
        let e = ((r.delta_y - reference).abs() / reference).max(1e-6);
        (r.seconds, e)
    };
    let colors = [
        "#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#ff7f0e", "#17becf", "#e377c2", "#7f7f7f",
        "#bcbd22", "#393b79", "#8c6d31",
    ];
    let mut groups: Vec<&str> = Vec::new();
    for r in results.iter().filter(|r| r.label != "reference") {
        if !groups.contains(&r.group.as_str()) {
            groups.push(&r.group);
        }
    }
    let mut series: Vec<Series> = groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let points = results.iter().filter(|r| r.group == *g).map(point);
            Series::new(*g, colors[k % colors.len()], points.collect())
                .with_markers()
                .dashed()
        })
        .collect();
    if let Some(d) = results.iter().find(|r| r.label == default_label) {
        let label = format!("default ({default_label})");
        series.push(Series::new(label, "#d62728", vec![point(d)]).with_markers());
    }
    let points: Vec<(f64, f64)> = series.iter().flat_map(|s| s.points.clone()).collect();
    Chart {
        title: title.into(),
        x: Axis::framing(
            "pair-stage wall time (s)",
            Scale::Log,
            points.iter().map(|p| p.0),
        ),
        y: Axis::framing("|Δy/Δy_ref − 1|", Scale::Log, points.iter().map(|p| p.1)),
        series,
        notes: vec![
            reference_note,
            "errors below 10⁻⁶ drawn at 10⁻⁶".into(),
            "fixed steps unless a tolerance is named; contact_dt: the step within 3 mean edges"
                .into(),
        ],
    }
}
