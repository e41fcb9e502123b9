//! `vesipair-farfield LOG...`: fits the far-field constants T_xx, T_xy, T_yy of
//! physics.md §7 to recorded R12 trajectories by linear least squares on y(x) (jointly
//! over several logs of the same vesicles and shear rate), with standard errors, the
//! residual, the validity check (smallest gap along each path) and the Δy, Δz the fit
//! predicts against those recorded. Cross-check: the same constants from the force
//! dipole of each vesicle's recorded membrane forces (bending and tension, recomputed
//! from the recorded positions and tensions), `T = D/4π`.
//!
//! A joint fit is one law with one set of constants, so its logs must be runs of the same
//! physics: logs that differ in any scene key that changes a trajectory other than the
//! offsets ([`vesipair::config::passage_keys`]) are refused, naming each differing key
//! with its values and logs, and so is a run given twice (it would be fitted twice).

#[path = "common.rs"]
mod common;

use anyhow::{bail, Result};
use clap::Parser;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vesipair::analysis::displacement::PairSample;
use vesipair::analysis::farfield::{
    constants_from_dipole, fit, force_dipole, predicted_displacement, trajectory_y, FarFieldFit,
    Trajectory,
};
use vesipair::cli::{count, number};
use vesipair::config::{differing_keys, passage_keys, physics_keys, OFFSET_KEYS};
use vesipair::log::reader::Selection;
use vesipair::log::runlog::RunLog;
use vesipair::membrane::forces::membrane_forces;
use vesipair::mesh::Vec3;
use vesipair::plot::{Axis, Chart, Scale, Series};

/// Far-field constants T_xx, T_xy, T_yy fitted to recorded trajectories, beside the force dipoles.
///
/// Lengths in a, γ̇ = Ca. The logs must be runs of the same physics that differ only in
/// their offsets pair.y0, pair.z0; others are refused, naming the keys that differ.
#[derive(Parser)]
#[command(
    name = "vesipair-farfield",
    version,
    after_help = "Example:\n  vesipair-farfield far_y3.mcap far_y4.mcap --min-distance 4 --json far.json --plot far.svg"
)]
struct Args {
    /// Run logs (MCAP) of the same physics at different offsets pair.y0, pair.z0.
    #[arg(required = true)]
    logs: Vec<PathBuf>,
    /// Fit only samples with |R12| at least this (a): the law is asymptotic.
    #[arg(long, default_value_t = 4.0, value_name = "A")]
    min_distance: f64,
    /// Recorded states per vesicle (evenly spread over those with |R12| at least
    /// --min-distance) whose force dipoles are averaged for the cross-check; 0 skips it.
    #[arg(long, default_value_t = 20, value_name = "N")]
    stresslet_states: usize,
    /// Per log: recorded and predicted Δy, Δz, smallest gap (CSV).
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// The constants, their errors and the per-log checks (JSON).
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Recorded against fitted y(x) (SVG).
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    gaps: common::GapOption,
}

/// One log of the joint fit.
struct Run {
    /// The log's path as given.
    name: String,
    run: RunLog,
    /// The samples with |R12| ≥ --min-distance, and the initial y, z.
    trajectory: Trajectory,
    /// Recorded Δy, Δz (a): the last R12 less the initial.
    delta: (f64, f64),
    /// Smallest gap along the path (a).
    min_gap: f64,
    /// (x, y) of every R12 sample (a).
    path: Vec<(f64, f64)>,
}

fn main() -> ExitCode {
    common::quiet_broken_pipe();
    let args = Args::parse();
    common::exit(run(&args))
}

fn run(args: &Args) -> Result<()> {
    if !(args.min_distance.is_finite() && args.min_distance >= 0.0) {
        bail!(
            "--min-distance = {} must be finite and ≥ 0 (a)",
            args.min_distance
        );
    }
    common::check_outputs(&[
        ("--csv", args.csv.as_deref()),
        ("--json", args.json.as_deref()),
        ("--plot", args.plot.as_deref()),
    ])?;
    let runs = read_runs(args)?;
    let shear = runs[0].run.scene().flow.capillary;
    let trajectories: Vec<Trajectory> = runs.iter().map(|r| r.trajectory.clone()).collect();
    let f = fit(&trajectories, shear)?;
    print_fit(&f, runs.len(), shear, args.min_distance);
    let cross_check = if args.stresslet_states > 0 {
        cross_check(args, &runs[0].run, &f)?
    } else {
        Vec::new()
    };
    let per_log = print_logs(&runs, &f, shear);
    if let Some(path) = &args.csv {
        write_csv(path, &per_log)?;
    }
    if let Some(path) = &args.json {
        write_json(path, &f, shear, args.min_distance, per_log, cross_check)?;
    }
    if let Some(path) = &args.plot {
        let chart = fit_chart(&runs, &f, shear, args.min_distance);
        common::write(path, &chart.to_svg())?;
    }
    Ok(())
}

/// Whether R12 of `s` is at least `min_distance` (a) long.
fn far_enough(s: &PairSample, min_distance: f64) -> bool {
    (s.r12[0].powi(2) + s.r12[1].powi(2) + s.r12[2].powi(2)).sqrt() >= min_distance
}

/// Every log of the fit, refused if a run is given twice or the runs differ in a scene
/// key that changes the physics other than the offsets.
fn read_runs(args: &Args) -> Result<Vec<Run>> {
    let opened = args
        .logs
        .iter()
        .map(|path| common::open_run(path, args.gaps.allow_gaps))
        .collect::<Result<Vec<RunLog>>>()?;
    let physics: Vec<BTreeMap<String, String>> =
        opened.iter().map(|r| physics_keys(r.scene())).collect();
    common::refuse_repeats(&args.logs, &physics)?;
    let keys: Vec<BTreeMap<String, String>> =
        opened.iter().map(|r| passage_keys(r.scene())).collect();
    let differing = differing_keys(&keys);
    if !differing.is_empty() {
        let named: Vec<(String, &BTreeMap<String, String>)> = args
            .logs
            .iter()
            .map(|p| p.display().to_string())
            .zip(&keys)
            .collect();
        bail!(
            "the logs are not runs of the same physics, which one joint fit needs (they may differ only in {}); they differ in\n{}\nfit each set of logs separately",
            OFFSET_KEYS.join(", "),
            common::describe_differences(&named, &differing)
        );
    }
    args.logs
        .iter()
        .zip(opened)
        .map(|(path, run)| read_run(path, run, args.min_distance))
        .collect()
}

fn read_run(path: &Path, run: RunLog, min_distance: f64) -> Result<Run> {
    let samples = run.pair_samples()?;
    let (y_i, z_i) = (samples[0].r12[1], samples[0].r12[2]);
    let far: Vec<&PairSample> = samples
        .iter()
        .filter(|s| far_enough(s, min_distance))
        .collect();
    let min_gap = samples
        .iter()
        .map(|s| s.min_gap)
        .fold(f64::INFINITY, f64::min);
    let last = samples[samples.len() - 1].r12;
    Ok(Run {
        name: path.display().to_string(),
        run,
        trajectory: Trajectory {
            x: far.iter().map(|s| s.r12[0]).collect(),
            y: far.iter().map(|s| s.r12[1]).collect(),
            y_i,
            z_i,
        },
        delta: (last[1] - y_i, last[2] - z_i),
        min_gap,
        path: samples.iter().map(|s| (s.r12[0], s.r12[1])).collect(),
    })
}

fn print_fit(f: &FarFieldFit, logs: usize, shear: f64, min_distance: f64) {
    println!(
        "far-field fit over {}, {} with |R12| ≥ {} a, γ̇ = Ca = {}:",
        count(logs, "log", "logs"),
        count(f.samples, "sample", "samples"),
        number(min_distance),
        number(shear)
    );
    for (name, k) in [("T_xx", 0), ("T_xy", 1), ("T_yy", 2)] {
        println!(
            "  {name} = {} ± {}",
            number(f.t[k]),
            number(f.standard_errors[k])
        );
    }
    println!("  rms residual of y {} a", number(f.rms_residual));
}

/// Prints and returns (as JSON) the constants of the force dipoles of `run` against the
/// fit `f`.
fn cross_check(args: &Args, run: &RunLog, f: &FarFieldFit) -> Result<Vec<serde_json::Value>> {
    println!(
        "\ncross-check: T = D/4π from the force dipole D of each vesicle's recorded membrane forces, mean over up to {} with |R12| ≥ {} a (log {}):",
        count(args.stresslet_states, "state", "states"),
        number(args.min_distance),
        args.logs[0].display()
    );
    let mut out = Vec::new();
    for (vesicle, (t, states)) in
        stresslet_constants(run, args.min_distance, args.stresslet_states)?
            .into_iter()
            .enumerate()
    {
        let n = |x: f64| number(x);
        println!(
            "  vesicle {} ({}): T_xx {}, T_xy {}, T_yy {}, T_zz {}; fit − dipole: {}, {}, {}",
            vesicle + 1,
            count(states, "state", "states"),
            n(t[0]),
            n(t[1]),
            n(t[2]),
            n(t[3]),
            n(f.t[0] - t[0]),
            n(f.t[1] - t[1]),
            n(f.t[2] - t[2])
        );
        out.push(serde_json::json!({
            "vesicle": vesicle, "states": states,
            "t_xx": t[0], "t_xy": t[1], "t_yy": t[2], "t_zz": t[3],
            "relative_difference_of_fit": [
                (f.t[0] - t[0]) / t[0].abs().max(1e-300),
                (f.t[1] - t[1]) / t[1].abs().max(1e-300),
                (f.t[2] - t[2]) / t[2].abs().max(1e-300),
            ],
        }));
    }
    Ok(out)
}

/// Prints and returns (as JSON) per log the recorded and predicted Δy, Δz and the
/// validity check.
fn print_logs(runs: &[Run], f: &FarFieldFit, shear: f64) -> Vec<serde_json::Value> {
    let lw = common::name_width(runs.iter().map(|r| r.name.as_str()));
    println!(
        "\n{:<lw$} {:>8} {:>8} {:>11} {:>11} {:>10} {:>11} {:>9}",
        "log", "y_i", "z_i", "Δy rec.", "Δy fit", "rel. diff", "Δz fit", "min gap"
    );
    let mut per_log = Vec::new();
    for (r, offset) in runs.iter().zip(&f.offsets) {
        let (name, tr, (dy, dz), gap) = (&r.name, &r.trajectory, r.delta, r.min_gap);
        let (py, pz) = predicted_displacement(tr.y_i, tr.z_i, f.t, shear);
        let valid = gap > 1.0;
        println!(
            "{:<lw$} {:>8} {:>8} {:>11} {:>11} {:>10} {:>11} {:>9}{}",
            name,
            common::offset_text(tr.y_i),
            common::offset_text(tr.z_i),
            number(dy),
            number(py),
            number((py - dy) / dy.abs().max(1e-300)),
            number(pz),
            number(gap),
            if valid {
                ""
            } else {
                "  (gap < 1 a: a close encounter, the far-field law need not hold)"
            }
        );
        per_log.push(serde_json::json!({
            "log": name, "y_i": tr.y_i, "z_i": tr.z_i, "delta_y_recorded": dy, "delta_z_recorded": dz,
            "delta_y_predicted": py, "delta_z_predicted": pz, "offset": offset, "min_gap": gap,
            "far_field_valid": valid,
        }));
    }
    per_log
}

fn write_csv(path: &Path, per_log: &[serde_json::Value]) -> Result<()> {
    let header = [
        "log",
        "y_i",
        "z_i",
        "delta_y_recorded",
        "delta_y_predicted",
        "delta_z_recorded",
        "delta_z_predicted",
        "min_gap",
    ];
    let rows: Vec<Vec<String>> = per_log
        .iter()
        .map(|v| header.iter().map(|k| v[*k].to_string()).collect())
        .collect();
    common::write_csv(path, &header, &rows)
}

fn write_json(
    path: &Path,
    f: &FarFieldFit,
    shear: f64,
    min_distance: f64,
    per_log: Vec<serde_json::Value>,
    cross_check: Vec<serde_json::Value>,
) -> Result<()> {
    common::write_json(
        path,
        &serde_json::json!({
            "shear_rate": shear, "min_distance": min_distance, "samples": f.samples,
            "t_xx": f.t[0], "t_xy": f.t[1], "t_yy": f.t[2],
            "standard_errors": f.standard_errors, "rms_residual": f.rms_residual,
            "logs": per_log,
            "stresslet_cross_check": cross_check,
        }),
    )
}

/// A linear axis framing one coordinate of every recorded path.
fn path_axis(label: &str, runs: &[Run], coordinate: fn(&(f64, f64)) -> f64) -> Axis {
    let values = runs.iter().flat_map(|r| r.path.iter().map(coordinate));
    Axis::framing(label, Scale::Linear, values)
}

/// Recorded against fitted y(x), per log.
fn fit_chart(runs: &[Run], f: &FarFieldFit, shear: f64, min_distance: f64) -> Chart {
    let mut series = Vec::new();
    for (k, (r, offset)) in runs.iter().zip(&f.offsets).enumerate() {
        let color = common::PALETTE[k % common::PALETTE.len()];
        let tr = &r.trajectory;
        let all = common::thin(&r.path, 400);
        let fit = all
            .iter()
            .map(|&(x, _)| (x, trajectory_y(x, tr.y_i, tr.z_i, f.t, shear) + offset))
            .collect();
        series.push(Series::new(format!("recorded {}", r.name), color, all));
        series.push(Series::new("fit", color, fit).dashed());
    }
    Chart {
        title: "R12: recorded and far-field fit".into(),
        x: path_axis("x (a)", runs, |p| p.0),
        y: path_axis("y (a)", runs, |p| p.1),
        series,
        notes: vec![
            format!(
                "T_xx {}, T_xy {}, T_yy {}",
                number(f.t[0]),
                number(f.t[1]),
                number(f.t[2])
            ),
            format!("fitted where |R12| ≥ {} a", number(min_distance)),
        ],
    }
}

/// Per vesicle of `run`: the far-field constants `[T_xx, T_xy, T_yy, T_zz]` of the force
/// dipole of its membrane forces (bending by the scene's scheme, and tension), averaged
/// over up to `states` recorded states (evenly spread) at which |R12| ≥ `min_distance`,
/// and the number of states used.
fn stresslet_constants(
    run: &RunLog,
    min_distance: f64,
    states: usize,
) -> Result<Vec<([f64; 4], usize)>> {
    let scheme = vesipair::config::step_params(run.scene()).bending;
    let far: BTreeSet<u64> = run
        .pair_samples()?
        .iter()
        .filter(|s| far_enough(s, min_distance))
        .map(|s| s.step)
        .collect();
    let as_array = |v: &[Vec3]| v.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
    let mut out = Vec::new();
    for i in 0..2 {
        let topology = run.mesh(i)?.topology;
        let frames: Vec<_> = run
            .states(i, Selection::All)?
            .into_iter()
            .filter(|f| far.contains(&f.step) && f.message.tension.len() == topology.n_vertices)
            .collect();
        if frames.is_empty() {
            bail!(
                "{}: no recorded state of vesicle {} with |R12| ≥ {} a",
                run.path().display(),
                i + 1,
                number(min_distance)
            );
        }
        let stride = frames.len().div_ceil(states).max(1);
        let used: Vec<_> = frames.iter().step_by(stride).map(|f| &f.message).collect();
        let mut mean = [0.0; 4];
        for s in &used {
            let forces = membrane_forces(&topology, &s.positions, &s.tension, scheme);
            let t =
                constants_from_dipole(&force_dipole(&as_array(&s.positions), &as_array(&forces)));
            (0..4).for_each(|k| mean[k] += t[k] / used.len() as f64);
        }
        out.push((mean, used.len()));
    }
    Ok(out)
}
