//! Near-spherical vesicles (docs/near-sphere.md): the relaxed inclination ψ, the
//! tank-treading period and the mean tension against ν, from 0.95 to 0.999, at levels 3
//! and 4 (and 2 at ν = 0.95 and 0.99, for the convergence table), with the mesh's reduced
//! volume `flat` (where the level reaches the ν) and `relative`; and at level 3 the
//! largest stable Adams–Bashforth 2 step from the relaxed shape, by bisection.
//!
//! `cargo run --release --example near_sphere` (about 20 min on 2 cores) writes
//! `docs/results/near_sphere.csv` and `docs/results/near_sphere.svg`; `-- --replot`
//! redraws the chart from the CSV.
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::time::Instant;
use vesipair::config::{relax_params, relax_settings, step_params, IntegratorName, Scene};
use vesipair::membrane::Vesicle;
use vesipair::plot::{Axis, Chart, Series};
use vesipair::protocol::{initial_vesicle, round_reduced_volume};
use vesipair::sim::relax::relax;
use vesipair::sim::{Silent, Simulation, State};

const CSV: &str = "docs/results/near_sphere.csv";
const SVG: &str = "docs/results/near_sphere.svg";
const NUS: [f64; 7] = [0.95, 0.97, 0.98, 0.99, 0.995, 0.998, 0.999];
/// Steps a trial of the AB2 bisection must pass, and the bracket's relative width.
const TRIAL_STEPS: u64 = 300;
const BRACKET: f64 = 1.02;

/// One relaxed vesicle.
struct Row {
    level: u32,
    nu: f64,
    definition: String,
    psi: f64,
    period: f64,
    /// Area-weighted mean tension (κ/a²).
    tension: f64,
    /// Largest stable AB2 step from the relaxed shape (η a³/κ; level 3, flat only).
    ab2_dt_max: Option<f64>,
    wall_seconds: f64,
}

fn main() -> Result<()> {
    let rows = if std::env::args().any(|a| a == "--replot") {
        read_rows(&std::fs::read_to_string(CSV).with_context(|| format!("reading {CSV}"))?)?
    } else {
        let rows = measure_all()?;
        std::fs::write(CSV, to_csv(&rows)?)?;
        rows
    };
    std::fs::write(SVG, chart(&rows).to_svg())?;
    println!("wrote {CSV} and {SVG}");
    Ok(())
}

fn scene(level: u32, nu: f64, definition: &str) -> Result<Scene, String> {
    let set = [
        format!("vesicle.mesh_level={level}"),
        format!("vesicle.reduced_volume={nu}"),
        format!("solver.mesh_reduced_volume=\"{definition}\""),
    ];
    Scene::from_toml_str(Scene::DEFAULT_TOML, &set).map_err(|e| e.to_string())
}

fn measure_all() -> Result<Vec<Row>> {
    let mut cases: Vec<(u32, f64)> = vec![(2, 0.95), (2, 0.99)];
    for level in [3, 4] {
        cases.extend(NUS.iter().map(|&nu| (level, nu)));
    }
    let mut rows = Vec::new();
    for (level, nu) in cases {
        for definition in ["flat", "relative"] {
            // a flat mesh cannot reach a ν above its icosphere's: that scene is refused
            let Ok(s) = scene(level, nu, definition) else {
                println!("level {level} ν {nu} {definition}: out of the flat mesh's reach");
                continue;
            };
            let row = measure(&s, level, nu, definition)?;
            println!(
                "level {level} ν {nu} {definition:>8}: ψ = {:.4} rad, period {:.5}, mean tension {:.1} κ/a², AB2 dt_max {:?}, {:.1} s",
                row.psi, row.period, row.tension, row.ab2_dt_max, row.wall_seconds
            );
            rows.push(row);
        }
    }
    Ok(rows)
}

fn measure(s: &Scene, level: u32, nu: f64, definition: &str) -> Result<Row> {
    let start = Instant::now();
    let o = relax(
        initial_vesicle(s, 0)?,
        relax_params(s),
        &relax_settings(s),
        &mut Silent,
    )?;
    let wall_seconds = start.elapsed().as_secs_f64();
    let round = round_reduced_volume(s, 0)?;
    let measured = o.vesicle.geometry().reduced_volume() / round;
    anyhow::ensure!(
        (measured - nu).abs() < 1e-9,
        "relaxed ν {measured} against {nu}"
    );
    let ab2_dt_max = if level == 3 && definition == "flat" {
        Some(ab2_limit(s, &o.vesicle)?)
    } else {
        None
    };
    Ok(Row {
        level,
        nu,
        definition: definition.into(),
        psi: o.inclination,
        period: o.period,
        tension: mean_tension(&o.vesicle),
        ab2_dt_max,
        wall_seconds,
    })
}

fn mean_tension(v: &Vesicle) -> f64 {
    let g = v.geometry();
    let weighted: f64 = v
        .tension
        .iter()
        .zip(&g.vertex_areas)
        .map(|(z, a)| z * a)
        .sum();
    weighted / g.area
}

/// The largest AB2 step that takes [`TRIAL_STEPS`] steps from the relaxed `vesicle`
/// past the guard, bisected geometrically to [`BRACKET`].
fn ab2_limit(s: &Scene, vesicle: &Vesicle) -> Result<f64> {
    let stable = |dt: f64| -> Result<bool> {
        let mut trial = s.clone();
        trial.time.dt = dt;
        trial.time.integrator = IntegratorName::Ab2;
        let mut sim = Simulation::new(State::initial(vec![vesicle.clone()]), step_params(&trial));
        Ok((0..TRIAL_STEPS).all(|_| sim.step().is_ok()))
    };
    let (mut lo, mut hi) = (1e-4, 2e-4);
    while stable(hi)? {
        (lo, hi) = (hi, 2.0 * hi);
    }
    while !stable(lo)? {
        (lo, hi) = (0.5 * lo, lo);
    }
    while hi / lo > BRACKET {
        let mid = (lo * hi).sqrt();
        if stable(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

fn to_csv(rows: &[Row]) -> Result<String> {
    let mut out = String::from(
        "level,nu,mesh_reduced_volume,psi_rad,period,mean_tension,ab2_dt_max,wall_seconds\n",
    );
    for r in rows {
        let dt = r.ab2_dt_max.map_or(String::new(), |d| format!("{d:.4e}"));
        writeln!(
            out,
            "{},{},{},{:.6},{:.6},{:.3},{dt},{:.1}",
            r.level, r.nu, r.definition, r.psi, r.period, r.tension, r.wall_seconds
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
            nu: num(1)?,
            definition: f[2].into(),
            psi: num(3)?,
            period: num(4)?,
            tension: num(5)?,
            ab2_dt_max: if f[6].is_empty() { None } else { Some(num(6)?) },
            wall_seconds: num(7)?,
        });
    }
    Ok(rows)
}

/// ψ in degrees against the excess of ν below 1, log axis, per level and definition.
fn chart(rows: &[Row]) -> Chart {
    let mut series = Vec::new();
    // level 4 first, so that level 3's relative line, which nearly coincides, shows
    for (level, color) in [(4, "#1f77b4"), (3, "#d62728")] {
        for definition in ["flat", "relative"] {
            let points = rows
                .iter()
                .filter(|r| r.level == level && r.definition == definition)
                .map(|r| (1.0 - r.nu, r.psi.to_degrees()))
                .collect();
            let s =
                Series::new(format!("level {level}, {definition}"), color, points).with_markers();
            series.push(if definition == "flat" { s.dashed() } else { s });
        }
    }
    Chart {
        title: "Inclination of a tank-treading vesicle near the sphere (Ca = 50)".into(),
        x: Axis::log("1 − ν", (8e-4, 6e-2)),
        y: Axis::linear("inclination ψ (degrees)", (30.0, 45.0)),
        series,
        notes: vec![
            "flat: the mesh's flat triangles have ν (level 3 reaches at most 0.99852); relative: ν times its icosphere's".into(),
            "relaxed with SBDF2 at dt = 4e-4; ψ → 45° as ν → 1".into(),
            "the relative lines of levels 3 and 4 nearly coincide (0.03–0.24 % apart)".into(),
        ],
    }
}
