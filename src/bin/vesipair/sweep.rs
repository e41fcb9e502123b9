//! The options of `vesipair sweep` (clap) and the command itself: create or reuse the
//! manifest, pick the shard, run the points, report.

use crate::sweep_runner::{run_sweep, RunOptions, Tally};
use crate::sweep_status::read_progress;
use std::path::PathBuf;
use vesipair::cli::{count, number};
use vesipair::config::Scene;
use vesipair::sweep::{
    base_scene, open_or_create, parse_list, parse_regions, parse_spacing, Manifest, Shard,
    SpecRequest, SweepError,
};

/// Options of `vesipair sweep` (lengths in a, the volume-equivalent radius).
#[derive(clap::Args, Debug, Clone)]
pub struct SweepArgs {
    /// Sweep directory: sweep.json (the manifest), scene.toml (the base scene),
    /// points/<id>.mcap (logs) and points/<id>.json (summaries). Created if absent; an
    /// existing sweep is continued (finished points skipped, interrupted ones resumed).
    pub dir: PathBuf,
    /// Base scene (TOML) for a new sweep [default: the embedded default scene]. Each
    /// point overrides pair.x0, pair.x_end, pair.y0, pair.z0, flow.capillary and
    /// vesicle.reduced_volume.
    #[arg(long, value_name = "SCENE.toml")]
    pub scene: Option<PathBuf>,
    /// Override a base-scene key, e.g. --set vesicle.mesh_level=2 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Regions of initial offsets (y0, z0), lengths in a: A = [0,2]², B = [0,4]² \ A,
    /// C = [0,8]² \ [0,4]² [default: A,B,C].
    #[arg(long, value_name = "A,B,C")]
    pub regions: Option<String>,
    /// Lattice spacing per region (a); must divide 2 (A, B) or 4 (C)
    /// [default: A=0.5,B=1,C=2].
    #[arg(long, value_name = "A=H,B=H,C=H")]
    pub spacing: Option<String>,
    /// Extra y0 lines (a, comma-separated) refining the lattice near the origin; "none"
    /// for none [default: 0.1].
    #[arg(long, value_name = "Y,...")]
    pub refine_y: Option<String>,
    /// |x0| = |x_end|: each point runs from R12.x = −X to +X (a) [default: 40].
    #[arg(long, value_name = "X")]
    pub extent: Option<f64>,
    /// |x0| = |x_end| (a) for points with y0 ≤ --near-y [default: 80].
    #[arg(long, value_name = "X")]
    pub extent_near: Option<f64>,
    /// Offset y0 (a) at or below which --extent-near applies [default: 0.1].
    #[arg(long, value_name = "Y")]
    pub near_y: Option<f64>,
    /// Capillary numbers Ca = η γ̇ a³/κ (dimensionless, comma-separated) crossed with the
    /// lattice [default: the scene's flow.capillary].
    #[arg(long, value_name = "CA,...")]
    pub capillary: Option<String>,
    /// Reduced volumes ν (dimensionless, in (0,1], comma-separated) crossed with the
    /// lattice [default: the scene's vesicle.reduced_volume].
    #[arg(long, value_name = "NU,...")]
    pub reduced_volume: Option<String>,
    /// Points run at the same time [default: the number of cores].
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Solver threads per point [default: cores / jobs, at least 1].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Run only shard K of N (K 1-based: 1/2 and 2/2 together make the sweep): point i of
    /// the manifest (0-based) belongs to shard (i mod N) + 1. Without it, a SLURM array
    /// task uses SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN of SLURM_ARRAY_TASK_COUNT.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Number of shards of a SLURM array (instead of SLURM_ARRAY_TASK_COUNT).
    #[arg(long, value_name = "N")]
    pub shard_count: Option<usize>,
    /// Re-run points whose earlier run failed (by default they are reported and left).
    #[arg(long)]
    pub retry_failed: bool,
    /// Write (or check) the manifest and list the points; run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Print how far the existing sweep in DIR has got — points by state, steps done
    /// against the estimate, wall time per step and an ETA — read from its files alone
    /// (so also for a sweep running elsewhere, e.g. on a cluster); run nothing.
    #[arg(long, conflicts_with = "dry_run")]
    pub status: bool,
    /// Directory of the relaxed-vesicle cache passed to the runs
    /// [default: $VESIPAIR_CACHE or ~/.cache/vesipair].
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

impl SweepArgs {
    /// The lattice options given (parsed).
    pub fn request(&self) -> Result<SpecRequest, SweepError> {
        let list = |v: &Option<String>| v.as_deref().map(parse_list).transpose();
        Ok(SpecRequest {
            regions: self.regions.as_deref().map(parse_regions).transpose()?,
            spacing: self.spacing.as_deref().map(parse_spacing).transpose()?,
            refine_y: match self.refine_y.as_deref() {
                Some("none") => Some(Vec::new()),
                other => other.map(parse_list).transpose()?,
            },
            extent: self.extent,
            extent_near: self.extent_near,
            near_y: self.near_y,
            capillaries: list(&self.capillary)?,
            reduced_volumes: list(&self.reduced_volume)?,
        })
    }

    /// The base scene, if one was given (`--scene` or `--set`), its recording thinned
    /// where it does not give the keys (`thin_recording`).
    pub fn scene(&self) -> Result<Option<Scene>, SweepError> {
        if self.scene.is_none() && self.set.is_empty() {
            return Ok(None);
        }
        base_scene(self.scene.as_deref(), &self.set).map(Some)
    }

    /// The shard: `--shard`, else a SLURM array task, else the whole sweep.
    pub fn shard(&self) -> Result<Shard, SweepError> {
        match &self.shard {
            Some(text) => Shard::parse(text),
            None => Ok(
                Shard::from_slurm(|k| std::env::var(k).ok(), self.shard_count)?
                    .unwrap_or(Shard::ALL),
            ),
        }
    }
}

/// `vesipair sweep DIR --status`: the progress of the shard (all points unless a shard
/// is given), read from the sweep's files.
pub fn print_status(args: &SweepArgs) -> Result<(), SweepError> {
    let manifest = Manifest::load(&args.dir)?;
    let shard = args.shard()?;
    let dt = manifest.scene()?.time.dt;
    let progress = read_progress(&args.dir, &manifest, shard, dt);
    println!(
        "sweep {} (shard {shard}): {}",
        args.dir.join(vesipair::sweep::MANIFEST_FILE).display(),
        count(progress.points, "point", "points")
    );
    print!("{}", progress.report());
    Ok(())
}

/// `vesipair sweep`: creates or reuses the manifest, runs the shard's points (children of
/// `exe`), prints the lattice and the counts. `keep_going` is polled between points.
pub fn execute(
    args: &SweepArgs,
    exe: PathBuf,
    keep_going: &(dyn Fn() -> bool + Sync),
) -> Result<Tally, SweepError> {
    let request = args.request()?;
    let scene = args.scene()?;
    let shard = args.shard()?;
    let (manifest, created) = open_or_create(&args.dir, &request, scene.as_ref())?;
    let counts = manifest.counts();
    let per_region: Vec<String> = counts.iter().map(|(r, n)| format!("{r}: {n}")).collect();
    let s = &manifest.spec;
    let list = |v: &[f64]| v.iter().map(|x| number(*x)).collect::<Vec<_>>().join(", ");
    // the longer passage applies only if the lattice has points that close
    let near = if manifest.points.iter().any(|p| p.y0 <= s.near_y) {
        format!(
            " (±{} a for y0 ≤ {} a)",
            number(s.extent_near),
            number(s.near_y)
        )
    } else {
        String::new()
    };
    eprintln!(
        "{} sweep {}: {} (per region, boundary points in both: {}); Ca {}, ν {}; x from −{} to {} a{near}; shard {shard}",
        if created { "new" } else { "existing" },
        args.dir.join(vesipair::sweep::MANIFEST_FILE).display(),
        count(manifest.points.len(), "point", "points"),
        per_region.join(", "),
        list(&s.capillaries),
        list(&s.reduced_volumes),
        number(s.extent),
        number(s.extent),
    );
    if args.dry_run {
        let dt = manifest.scene()?.time.dt;
        println!(
            "{:<36} {:>7} {:>7} {:>7} {:>6} {:>6} {:>10}  regions (weight a²)",
            "id", "y0", "z0", "|x0|", "Ca", "ν", "steps ≈"
        );
        let mut steps = 0.0;
        for (i, p) in manifest.points.iter().enumerate() {
            if !shard.contains(i) {
                continue;
            }
            let w: Vec<String> = p
                .weights
                .iter()
                .map(|(r, w)| format!("{r} {w:.4}"))
                .collect();
            let n = p.estimated_steps(dt);
            steps += n;
            println!(
                "{:<36} {:>7} {:>7} {:>7} {:>6} {:>6} {:>10.0}  {}",
                p.id,
                p.y0,
                p.z0,
                p.x_end,
                p.capillary,
                p.reduced_volume,
                n,
                w.join(", ")
            );
        }
        println!(
            "about {} steps in this shard at dt = {} η a³/κ (R12.x advancing at Ca·y0; the close passages add more)",
            number(steps.round()),
            number(dt)
        );
        return Ok(Tally::default());
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or(cores).max(1);
    let threads = args.threads.unwrap_or(cores / jobs).max(1);
    let opts = RunOptions {
        exe,
        dir: args.dir.clone(),
        jobs,
        threads,
        cache_dir: args.cache_dir.clone(),
        retry_failed: args.retry_failed,
        shard,
        quiet: args.quiet,
    };
    run_sweep(&manifest, &opts, keep_going)
}
