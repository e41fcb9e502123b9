//! `vesipair-area LOG`: the paper's appendix diagnostics of area conservation, replayed
//! from a run log. For every step, the largest relative face-area change if each face
//! were advected by the full membrane velocity over that step, and the share of faces in
//! [0, 1e-4], (1e-4, 1e-3], (1e-3, 1e-2], (1e-2, ∞); the global area, volume and reduced-
//! volume drift against time.

#[path = "common.rs"]
mod common;

use anyhow::{bail, Result};
use clap::Parser;
use std::collections::BTreeMap;
use std::path::PathBuf;
use vesipair::analysis::area::{advected_face_area_changes, face_area_stats, FaceAreaStats};
use vesipair::log::format::topics;
use vesipair::log::proto::v1;
use vesipair::log::reader::Selection;
use vesipair::mesh::Vec3;
use vesipair::plot::{Chart, Series};

/// Area conservation of a recorded run (the appendix figures of Gires et al. 2014).
///
/// Face-area changes are dimensionless; time in η a³/κ.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run log (MCAP) written by `vesipair run`.
    log: PathBuf,
    /// Per-step table: step, time, max face-area change, the four bin shares, and per
    /// vesicle the area, volume and reduced-volume drift.
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Summary over the run (JSON).
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Charts: PREFIX_faces.svg (max change and bin shares against time) and
    /// PREFIX_global.svg (area, volume, reduced-volume drift against time).
    #[arg(long, value_name = "PREFIX")]
    plot: Option<String>,
}

struct Row {
    step: u64,
    time: f64,
    faces: FaceAreaStats,
    /// Per vesicle: A/A⁰ − 1, V/V⁰ − 1, ν/ν⁰ − 1 of the recorded (projected) state.
    drift: Vec<[f64; 3]>,
}

fn reduced_volume(area: f64, volume: f64) -> f64 {
    6.0 * std::f64::consts::PI.sqrt() * volume / area.powf(1.5)
}

fn main() -> Result<()> {
    common::quiet_broken_pipe();
    let args = Args::parse();
    let log = common::open_log(&args.log)?;
    let dt: f64 = log
        .metadata("run")
        .and_then(|m| m.get("time.dt"))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    let mut per_vesicle = Vec::new();
    for i in 0..2 {
        let mesh = log.require::<v1::MeshTopology>(&topics::mesh(i))?;
        let Some(mesh) = mesh.into_iter().next_back().map(|f| f.message) else {
            bail!("no mesh topology of vesicle {i}");
        };
        let faces: Vec<[usize; 3]> = mesh
            .triangles
            .chunks_exact(3)
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
            .collect();
        let states = log.frames::<v1::VesicleState>(&topics::state(i), Selection::All)?;
        per_vesicle.push((mesh, faces, states));
    }
    let v3 = |flat: &[f64]| -> Vec<Vec3> {
        flat.chunks_exact(3)
            .map(|p| Vec3::new(p[0], p[1], p[2]))
            .collect()
    };
    // rows at the steps where both vesicles have the previous positions and this step's
    // velocities
    let mut rows: Vec<Row> = Vec::new();
    let mut by_step: Vec<BTreeMap<u64, &v1::VesicleState>> = per_vesicle
        .iter()
        .map(|(_, _, s)| s.iter().map(|f| (f.step, &f.message)).collect())
        .collect();
    let steps: Vec<u64> = by_step[0].keys().copied().filter(|s| *s > 0).collect();
    for step in steps {
        let mut changes = Vec::new();
        let mut drift = Vec::new();
        let mut complete = true;
        for (i, (mesh, faces, _)) in per_vesicle.iter().enumerate() {
            let (Some(prev), Some(now)) = (by_step[i].get(&(step - 1)), by_step[i].get(&step))
            else {
                complete = false;
                break;
            };
            if now.velocities.len() != now.positions.len() {
                complete = false;
                break;
            }
            changes.extend(advected_face_area_changes(
                faces,
                &v3(&prev.positions),
                &v3(&now.velocities),
                dt,
            ));
            let nu0 = reduced_volume(mesh.reference_area, mesh.reference_volume);
            drift.push([
                now.area / mesh.reference_area - 1.0,
                now.volume / mesh.reference_volume - 1.0,
                reduced_volume(now.area, now.volume) / nu0 - 1.0,
            ]);
        }
        if complete {
            rows.push(Row {
                step,
                time: by_step[0][&step].time,
                faces: face_area_stats(&changes),
                drift,
            });
        }
    }
    by_step.clear();
    if rows.is_empty() {
        bail!(
            "{}: no pair of consecutive recorded states with velocities (record.every must be 1 for this diagnostic)",
            args.log.display()
        );
    }

    // per-step drift made by one step, before the projection back onto A⁰, V⁰
    let solver = log.frames::<v1::SolverStats>(topics::SOLVER, Selection::All)?;
    let step_drift: BTreeMap<u64, (f64, f64)> = solver
        .iter()
        .map(|f| {
            let m = &f.message;
            let largest = |d: &[f64]| d.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            (f.step, (largest(&m.area_drift), largest(&m.volume_drift)))
        })
        .collect();

    // summary
    let n = rows.len() as f64;
    let max_change = rows.iter().map(|r| r.faces.max).fold(0.0, f64::max);
    let mean_shares: Vec<f64> = (0..4)
        .map(|b| rows.iter().map(|r| r.faces.shares[b]).sum::<f64>() / n)
        .collect();
    let worst_share_above = rows.iter().map(|r| r.faces.shares[3]).fold(0.0, f64::max);
    let mut maxima: Vec<f64> = rows.iter().map(|r| r.faces.max).collect();
    maxima.sort_by(f64::total_cmp);
    let median_max = maxima[maxima.len() / 2];
    let drift_max = |k: usize| {
        rows.iter()
            .flat_map(|r| r.drift.iter().map(move |d| d[k].abs()))
            .fold(0.0, f64::max)
    };
    println!(
        "{}: {} steps with face-area data (dt = {dt})",
        args.log.display(),
        rows.len()
    );
    println!("  largest face-area change over the run   {max_change:.3e}");
    println!("  median over steps of the per-step max   {median_max:.3e}");
    println!("  mean share of faces per bin  [0,1e-4] {:.4}  (1e-4,1e-3] {:.4}  (1e-3,1e-2] {:.4}  >1e-2 {:.2e}", mean_shares[0], mean_shares[1], mean_shares[2], mean_shares[3]);
    println!("  largest share above 1e-2 in any step     {worst_share_above:.3e}");
    let before = step_drift
        .values()
        .fold((0.0f64, 0.0f64), |a, d| (a.0.max(d.0), a.1.max(d.1)));
    println!(
        "  largest drift made by one step (before the projection): area {:.2e}, volume {:.2e}",
        before.0, before.1
    );
    println!("  recorded-state drift (after projection): area {:.2e}, volume {:.2e}, reduced volume {:.2e}", drift_max(0), drift_max(1), drift_max(2));
    println!(
        "\n{:>8} {:>10} {:>11} {:>8} {:>8} {:>8} {:>9}",
        "step", "t", "max change", "<=1e-4", "<=1e-3", "<=1e-2", ">1e-2"
    );
    let every = (rows.len() / 20).max(1);
    for r in rows.iter().step_by(every) {
        let s = r.faces.shares;
        println!(
            "{:>8} {:>10.5} {:>11.3e} {:>8.4} {:>8.4} {:>8.4} {:>9.2e}",
            r.step, r.time, r.faces.max, s[0], s[1], s[2], s[3]
        );
    }

    if let Some(path) = &args.csv {
        let header = [
            "step",
            "time",
            "max_face_area_change",
            "share_le_1e-4",
            "share_1e-4_1e-3",
            "share_1e-3_1e-2",
            "share_gt_1e-2",
            "area_drift_1",
            "volume_drift_1",
            "reduced_volume_drift_1",
            "area_drift_2",
            "volume_drift_2",
            "reduced_volume_drift_2",
        ];
        let table: Vec<Vec<String>> = rows
            .iter()
            .map(|r| {
                let mut v = vec![
                    r.step.to_string(),
                    format!("{:.9}", r.time),
                    format!("{:.6e}", r.faces.max),
                ];
                v.extend(r.faces.shares.iter().map(|s| format!("{s:.6}")));
                v.extend(
                    r.drift
                        .iter()
                        .flat_map(|d| d.iter().map(|x| format!("{x:.3e}"))),
                );
                v
            })
            .collect();
        common::write_csv(path, &header, &table)?;
    }
    if let Some(path) = &args.json {
        common::write_json(
            path,
            &serde_json::json!({
                "log": args.log.display().to_string(),
                "steps": rows.len(), "dt": dt,
                "max_face_area_change": max_change,
                "median_step_max_face_area_change": median_max,
                "mean_bin_shares": {"le_1e-4": mean_shares[0], "1e-4_1e-3": mean_shares[1], "1e-3_1e-2": mean_shares[2], "gt_1e-2": mean_shares[3]},
                "max_share_gt_1e-2": worst_share_above,
                "step_drift_before_projection_max": {"area": before.0, "volume": before.1},
                "recorded_drift_max": {"area": drift_max(0), "volume": drift_max(1), "reduced_volume": drift_max(2)},
            }),
        )?;
    }
    if let Some(prefix) = &args.plot {
        // at most about 800 points per series keeps the SVG small
        let stride = rows.len().div_ceil(800).max(1);
        let rows: Vec<&Row> = rows.iter().step_by(stride).collect();
        let t_range = common::padded_range(rows.iter().map(|r| r.time));
        let lg = |x: f64| x.max(1e-16).log10();
        let series = |label: &str, color: &str, f: &dyn Fn(&Row) -> f64| Series {
            label: label.into(),
            points: rows.iter().map(|r| (r.time, f(r))).collect(),
            color: color.into(),
            markers: false,
            dashed: false,
        };
        let faces = Chart {
            title: "Local area change of a face advected by the full velocity over one step".into(),
            x_label: "t (η a³/κ)".into(),
            y_label: "log10 of the value".into(),
            x_range: t_range,
            y_range: (-8.0, 0.5),
            series: vec![
                series("max over faces", "#000000", &|r| lg(r.faces.max)),
                series("share of faces > 1e-2", "#d62728", &|r| {
                    lg(r.faces.shares[3])
                }),
                series("share in (1e-3, 1e-2]", "#ff7f0e", &|r| {
                    lg(r.faces.shares[2])
                }),
                series("share in (1e-4, 1e-3]", "#2ca02c", &|r| {
                    lg(r.faces.shares[1])
                }),
                series("share in [0, 1e-4]", "#1f77b4", &|r| lg(r.faces.shares[0])),
            ],
            notes: vec![
                format!("{}", args.log.display()),
                "share 0 drawn at -16 (off scale)".into(),
            ],
        };
        common::write(
            &PathBuf::from(format!("{prefix}_faces.svg")),
            &faces.to_svg(),
        )?;
        let drift_series = |label: &str, color: &str, i: usize, k: usize, dashed: bool| Series {
            label: label.into(),
            points: rows
                .iter()
                .map(|r| (r.time, lg(r.drift[i][k].abs())))
                .collect(),
            color: color.into(),
            markers: false,
            dashed,
        };
        let global = Chart {
            title: "Global area and volume drift: per step before, and of the states after, the projection".into(),
            x_label: "t (η a³/κ)".into(),
            y_label: "log10 |relative drift|".into(),
            x_range: t_range,
            y_range: (-16.0, -3.0),
            series: vec![
                Series {
                    label: "area, one step, before projection".into(),
                    points: rows.iter().filter_map(|r| step_drift.get(&r.step).map(|d| (r.time, lg(d.0)))).collect(),
                    color: "#9467bd".into(),
                    markers: false,
                    dashed: false,
                },
                Series {
                    label: "volume, one step, before projection".into(),
                    points: rows.iter().filter_map(|r| step_drift.get(&r.step).map(|d| (r.time, lg(d.1)))).collect(),
                    color: "#8c564b".into(),
                    markers: false,
                    dashed: false,
                },
                drift_series("area, vesicle 1", "#1f77b4", 0, 0, false),
                drift_series("volume, vesicle 1", "#d62728", 0, 1, false),
                drift_series("reduced volume, vesicle 1", "#2ca02c", 0, 2, false),
                drift_series("area, vesicle 2", "#1f77b4", 1, 0, true),
                drift_series("volume, vesicle 2", "#d62728", 1, 1, true),
            ],
            notes: vec![format!("{}", args.log.display())],
        };
        common::write(
            &PathBuf::from(format!("{prefix}_global.svg")),
            &global.to_svg(),
        )?;
    }
    Ok(())
}
