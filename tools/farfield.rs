//! `vesipair-farfield LOG...`: fits the far-field constants T_xx, T_xy, T_yy of
//! physics.md §7 to recorded R12 trajectories by linear least squares on y(x) (jointly
//! over several logs of the same vesicles and shear rate), with standard errors, the
//! residual, the validity check (smallest gap along each path) and the Δy, Δz the fit
//! predicts against those recorded. Cross-check: the same constants from the force
//! dipole of each vesicle's recorded membrane forces (bending and tension, recomputed
//! from the recorded positions and tensions), `T = D/4π`.

#[path = "common.rs"]
mod common;

use anyhow::{bail, Result};
use clap::Parser;
use std::path::PathBuf;
use vesipair::analysis::farfield::{
    constants_from_dipole, fit, force_dipole, predicted_displacement, trajectory_y, Trajectory,
};
use vesipair::plot::{Chart, Series};

/// Far-field constants from recorded runs (lengths a, γ̇ = Ca).
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run logs (MCAP) of the same vesicles at the same Ca (different offsets).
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
}

/// The vesicle and flow parameters a joint fit needs to be equal across logs.
const SAME: [&str; 5] = [
    "flow.capillary",
    "vesicle.reduced_volume",
    "vesicle.radius",
    "vesicle.mesh_level",
    "time.dt",
];

fn main() -> Result<()> {
    common::quiet_broken_pipe();
    let args = Args::parse();
    if !(args.min_distance.is_finite() && args.min_distance >= 0.0) {
        bail!(
            "--min-distance = {} must be finite and ≥ 0 (a)",
            args.min_distance
        );
    }
    let mut runs = Vec::new();
    let mut reference: Option<(PathBuf, Vec<String>)> = None;
    for path in &args.logs {
        let log = common::open_log(path)?;
        let params: Vec<String> = SAME
            .iter()
            .map(|k| {
                log.metadata("run")
                    .and_then(|m| m.get(*k))
                    .cloned()
                    .unwrap_or_default()
            })
            .collect();
        match &reference {
            None => reference = Some((path.clone(), params.clone())),
            Some((first, p)) if *p != params => {
                let k = p.iter().zip(&params).position(|(a, b)| a != b).unwrap_or(0);
                bail!(
                    "{} has {} = {} but {} has {}: a joint fit needs the same vesicles and flow",
                    path.display(),
                    SAME[k],
                    params[k],
                    first.display(),
                    p[k]
                );
            }
            Some(_) => {}
        }
        let shear = common::run_number(&log, "flow.capillary")?;
        let samples = common::pair_samples(&log)?;
        let (y_i, z_i) = (samples[0].r12[1], samples[0].r12[2]);
        let far: Vec<&_> = samples
            .iter()
            .filter(|s| {
                (s.r12[0].powi(2) + s.r12[1].powi(2) + s.r12[2].powi(2)).sqrt() >= args.min_distance
            })
            .collect();
        let min_gap = samples
            .iter()
            .map(|s| s.min_gap)
            .fold(f64::INFINITY, f64::min);
        let last = samples[samples.len() - 1].r12;
        runs.push((
            path.display().to_string(),
            shear,
            Trajectory {
                x: far.iter().map(|s| s.r12[0]).collect(),
                y: far.iter().map(|s| s.r12[1]).collect(),
                y_i,
                z_i,
            },
            (last[1] - y_i, last[2] - z_i),
            min_gap,
            samples
                .iter()
                .map(|s| (s.r12[0], s.r12[1]))
                .collect::<Vec<_>>(),
        ));
    }
    let shear = runs[0].1;
    let trajectories: Vec<Trajectory> = runs.iter().map(|r| r.2.clone()).collect();
    let f = fit(&trajectories, shear)?;
    println!(
        "far-field fit over {} log(s), {} samples with |R12| ≥ {} a, γ̇ = Ca = {shear}:",
        runs.len(),
        f.samples,
        args.min_distance
    );
    for (name, k) in [("T_xx", 0), ("T_xy", 1), ("T_yy", 2)] {
        println!("  {name} = {:+.6e} ± {:.2e}", f.t[k], f.standard_errors[k]);
    }
    println!("  rms residual of y {:.3e} a", f.rms_residual);
    let mut cross_check = Vec::new();
    if args.stresslet_states > 0 {
        println!(
            "\ncross-check: T = D/4π from the force dipole D of each vesicle's recorded membrane forces, mean over up to {} states with |R12| ≥ {} a (log {}):",
            args.stresslet_states,
            args.min_distance,
            args.logs[0].display()
        );
        let log = common::open_log(&args.logs[0])?;
        for (vesicle, (t, states)) in
            stresslet_constants(&log, args.min_distance, args.stresslet_states)?
                .into_iter()
                .enumerate()
        {
            println!(
                "  vesicle {vesicle} ({states} states): T_xx {:+.4e}, T_xy {:+.4e}, T_yy {:+.4e}, T_zz {:+.4e}; fit − dipole: {:+.2e}, {:+.2e}, {:+.2e}",
                t[0], t[1], t[2], t[3], f.t[0] - t[0], f.t[1] - t[1], f.t[2] - t[2]
            );
            cross_check.push(serde_json::json!({
                "vesicle": vesicle, "states": states,
                "t_xx": t[0], "t_xy": t[1], "t_yy": t[2], "t_zz": t[3],
                "relative_difference_of_fit": [
                    (f.t[0] - t[0]) / t[0].abs().max(1e-300),
                    (f.t[1] - t[1]) / t[1].abs().max(1e-300),
                    (f.t[2] - t[2]) / t[2].abs().max(1e-300),
                ],
            }));
        }
    }
    println!(
        "\n{:<40} {:>8} {:>8} {:>11} {:>11} {:>10} {:>11} {:>9}",
        "log", "y_i", "z_i", "Δy rec.", "Δy fit", "rel. diff", "Δz fit", "min gap"
    );
    let mut per_log = Vec::new();
    for (r, offset) in runs.iter().zip(&f.offsets) {
        let (name, _, tr, (dy, dz), gap, _) = r;
        let (py, pz) = predicted_displacement(tr.y_i, tr.z_i, f.t, shear);
        let valid = *gap > 1.0;
        println!(
            "{:<40} {:>8.4} {:>8.4} {:>11.5e} {:>11.5e} {:>10.2e} {:>11.3e} {:>9.4}{}",
            name,
            tr.y_i,
            tr.z_i,
            dy,
            py,
            (py - dy) / dy.abs().max(1e-300),
            pz,
            gap,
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
    if let Some(path) = &args.csv {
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
        common::write_csv(path, &header, &rows)?;
    }
    if let Some(path) = &args.json {
        common::write_json(
            path,
            &serde_json::json!({
                "shear_rate": shear, "min_distance": args.min_distance, "samples": f.samples,
                "t_xx": f.t[0], "t_xy": f.t[1], "t_yy": f.t[2],
                "standard_errors": f.standard_errors, "rms_residual": f.rms_residual,
                "logs": per_log,
                "stresslet_cross_check": cross_check,
            }),
        )?;
    }
    if let Some(path) = &args.plot {
        let mut series = Vec::new();
        for (k, ((name, _, tr, _, _, all), offset)) in runs.iter().zip(&f.offsets).enumerate() {
            let color = common::PALETTE[k % common::PALETTE.len()];
            let all = common::thin(all, 400);
            series.push(Series {
                label: format!("recorded {name}"),
                points: all.clone(),
                color: color.into(),
                markers: false,
                dashed: false,
            });
            series.push(Series {
                label: "fit".into(),
                points: all
                    .iter()
                    .map(|&(x, _)| (x, trajectory_y(x, tr.y_i, tr.z_i, f.t, shear) + offset))
                    .collect(),
                color: color.into(),
                markers: false,
                dashed: true,
            });
        }
        let chart = Chart {
            title: "R12: recorded and far-field fit".into(),
            x_label: "x (a)".into(),
            y_label: "y (a)".into(),
            x_range: common::padded_range(runs.iter().flat_map(|r| r.5.iter().map(|p| p.0))),
            y_range: common::padded_range(runs.iter().flat_map(|r| r.5.iter().map(|p| p.1))),
            series,
            notes: vec![
                format!(
                    "T_xx {:+.3e}, T_xy {:+.3e}, T_yy {:+.3e}",
                    f.t[0], f.t[1], f.t[2]
                ),
                format!("fitted where |R12| ≥ {} a", args.min_distance),
            ],
        };
        common::write(path, &chart.to_svg())?;
    }
    Ok(())
}

/// Per vesicle of `log`: the far-field constants `[T_xx, T_xy, T_yy, T_zz]` of the force
/// dipole of its membrane forces, averaged over up to `states` recorded states (evenly
/// spread) at which |R12| ≥ `min_distance`, and the number of states used.
fn stresslet_constants(
    log: &vesipair::log::reader::Log,
    min_distance: f64,
    states: usize,
) -> Result<Vec<([f64; 4], usize)>> {
    use std::collections::BTreeSet;
    use vesipair::log::format::topics;
    use vesipair::log::proto::v1;
    use vesipair::log::reader::Selection;
    use vesipair::mesh::{Topology, Vec3};
    let info = common::run_info(log)?;
    let scene = vesipair::config::Scene::from_toml_str(&info.scene_toml, &[])?;
    let scheme = vesipair::config::step_params(&scene).bending;
    let far: BTreeSet<u64> = common::pair_samples(log)?
        .iter()
        .filter(|s| (s.r12[0].powi(2) + s.r12[1].powi(2) + s.r12[2].powi(2)).sqrt() >= min_distance)
        .map(|s| s.step)
        .collect();
    let mut out = Vec::new();
    for i in 0..2 {
        let Some(mesh) = log
            .require::<v1::MeshTopology>(&topics::mesh(i))?
            .into_iter()
            .next()
            .map(|f| f.message)
        else {
            bail!("{}: no mesh topology of vesicle {i}", log.path().display());
        };
        let faces: Vec<[usize; 3]> = mesh
            .triangles
            .chunks_exact(3)
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
            .collect();
        let topology = Topology::from_faces(faces, mesh.vertex_count as usize)?;
        let frames: Vec<_> = log
            .frames::<v1::VesicleState>(&topics::state(i), Selection::All)?
            .into_iter()
            .filter(|f| far.contains(&f.step) && f.message.tension.len() == topology.n_vertices)
            .collect();
        if frames.is_empty() {
            bail!(
                "{}: no recorded state of vesicle {i} with |R12| ≥ {min_distance} a",
                log.path().display()
            );
        }
        let stride = frames.len().div_ceil(states).max(1);
        let used: Vec<_> = frames.iter().step_by(stride).collect();
        let mut mean = [0.0; 4];
        for f in &used {
            let positions: Vec<Vec3> = f
                .message
                .positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect();
            let forces = vesipair::membrane::forces::membrane_forces(
                &topology,
                &positions,
                &f.message.tension,
                scheme,
            );
            let as_array = |v: &[Vec3]| v.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
            let t = constants_from_dipole(&force_dipole(&as_array(&positions), &as_array(&forces)));
            (0..4).for_each(|k| mean[k] += t[k] / used.len() as f64);
        }
        out.push((mean, used.len()));
    }
    Ok(out)
}
