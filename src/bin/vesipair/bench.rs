//! `vesipair bench`: the time of a step and of its parts, one full point sum, and what
//! recording costs.

use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;
use vesipair::config::{step_params, KernelPrecisionName, Scene};
use vesipair::log::proto::v1;
use vesipair::log::reader::Log;
use vesipair::log::writer::{Recorder, TensionColors};
use vesipair::mesh::Vec3;
use vesipair::protocol::cache;
use vesipair::protocol::{initial_vesicle, start_pair};
use vesipair::sim::{Observer, Simulation, StepTimings};
use vesipair::stokes::kernel::{stokeslet_sum, Soa};
use vesipair::stokes::mixed::stokeslet_sum_mixed;

use crate::{init_threads, load_scene, SceneArgs};
use vesipair::cli::check_optional_output;

/// The timed steps of a bench run.
struct StepBench {
    /// Sums of the steps' wall-time parts (s).
    timings: StepTimings,
    tension_iterations: usize,
    steps: u64,
    /// Wall time per step (s).
    wall: f64,
    whole_stage: bool,
}

impl StepBench {
    /// `(steps, wall time per step, summed timings, tension iterations)`.
    fn figures(&self) -> (u64, f64, &StepTimings, usize) {
        (
            self.steps,
            self.wall,
            &self.timings,
            self.tension_iterations,
        )
    }
}

/// Everything `vesipair bench` measured, for printing and for JSON.
struct BenchResult {
    /// Vertices of the pair and solver threads.
    n: usize,
    threads: usize,
    bench: StepBench,
    kernel: KernelBench,
    rec: RecordingBench,
}

/// One full point sum over all vertex pairs (s), in f64 and in mixed precision.
struct KernelBench {
    sum_f64: f64,
    sum_mixed: f64,
}

pub(crate) fn cmd_bench(
    args: &SceneArgs,
    cache_dir: Option<&Path>,
    steps: u64,
    json: Option<&Path>,
) -> Result<()> {
    let scene = load_scene(args)?;
    check_optional_output("--json", json)?;
    init_threads(scene.solver.threads)?;
    let threads = rayon::current_num_threads();
    // Unrelaxed prolate shapes suffice for timing; use the cached relaxed one if present.
    let dir = cache_dir.map_or_else(cache::default_dir, Path::to_path_buf);
    let v = match cache::load(&dir, &scene.relax_key(0), scene.vesicle(0).mesh_level) {
        Some(o) => o.vesicle,
        None => initial_vesicle(&scene, 0)?,
    };
    let state = start_pair(&scene, &v, &v)?.state;
    let n = state
        .vesicles
        .iter()
        .map(|v| v.mesh.n_vertices())
        .sum::<usize>();
    let mut sim = Simulation::new(state, step_params(&scene));
    let bench = time_steps(&mut sim, steps, scene.pair.x_end)?;
    let kernel = time_kernels(&sim);
    let rec = bench_recording(&scene, &mut sim, bench.steps)?;
    let result = BenchResult {
        n,
        threads,
        bench,
        kernel,
        rec,
    };
    print_bench(&scene, &result);
    if let Some(path) = json {
        let v = bench_json(&scene, &result);
        std::fs::write(path, serde_json::to_string_pretty(&v)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// Times `steps` steps after 3 warm-up steps (0: until `R12.x ≥ x_end`).
fn time_steps(sim: &mut Simulation, steps: u64, x_end: f64) -> Result<StepBench> {
    for _ in 0..3 {
        sim.step()?;
    }
    let mut t = StepTimings::default();
    let mut iterations = 0;
    let whole_stage = steps == 0;
    let mut taken = 0;
    let start = Instant::now();
    while if whole_stage {
        sim.state.r12().x < x_end
    } else {
        taken < steps
    } {
        let r = sim.step()?;
        t.stokes += r.timings.stokes;
        t.tension += r.timings.tension;
        t.forces += r.timings.forces;
        t.other += r.timings.other;
        iterations += r.tension_iterations;
        taken += 1;
    }
    let steps = taken.max(1);
    Ok(StepBench {
        timings: t,
        tension_iterations: iterations,
        steps,
        wall: start.elapsed().as_secs_f64() / steps as f64,
        whole_stage,
    })
}

/// Times one full Stokeslet sum over all the state's vertices, both precisions.
fn time_kernels(sim: &Simulation) -> KernelBench {
    let pts: Vec<Vec3> = sim
        .state
        .vesicles
        .iter()
        .flat_map(|v| v.mesh.positions.iter().copied())
        .collect();
    let n = pts.len();
    let p = Soa::from_vec3(&pts);
    let f = Soa::from_vec3(&pts.iter().map(|x| x * 0.3).collect::<Vec<_>>());
    let mut u = Soa::zeros(n);
    let reps = 20;
    let k0 = Instant::now();
    for _ in 0..reps {
        stokeslet_sum(&p, &p, &f, &mut u);
    }
    let sum_f64 = k0.elapsed().as_secs_f64() / reps as f64;
    let groups: Vec<std::ops::Range<usize>> = {
        let mut start = 0;
        sim.state
            .vesicles
            .iter()
            .map(|v| {
                start += v.mesh.n_vertices();
                start - v.mesh.n_vertices()..start
            })
            .collect()
    };
    let k1 = Instant::now();
    for _ in 0..reps {
        stokeslet_sum_mixed(&p, &p, &f, &groups, &mut u);
    }
    KernelBench {
        sum_f64,
        sum_mixed: k1.elapsed().as_secs_f64() / reps as f64,
    }
}

/// The point sum in the arithmetic the steps use (s) and its name: the floor of a step.
fn floor_sum(scene: &Scene, kernel: &KernelBench) -> (f64, &'static str) {
    match scene.solver.kernel_precision {
        KernelPrecisionName::Mixed => (kernel.sum_mixed, "mixed"),
        KernelPrecisionName::F64 => (kernel.sum_f64, "f64"),
    }
}

fn print_bench(scene: &Scene, r: &BenchResult) {
    let BenchResult {
        n,
        threads,
        bench,
        kernel,
        rec,
    } = r;
    let (n, threads) = (*n, *threads);
    let (steps, wall, t, iterations) = bench.figures();
    let (sum_s, precision) = floor_sum(scene, kernel);
    let (sum_f64, sum_mixed) = (kernel.sum_f64, kernel.sum_mixed);
    let per = |x: f64| 1e3 * x / steps as f64;
    println!(
        "vesipair bench: {n} vertices (2 × {}), {threads} threads, {steps} steps",
        n / 2
    );
    println!(
        "  step total      {:8.2} ms  ({:.1} full {precision} point sums)",
        1e3 * wall,
        wall / sum_s
    );
    println!(
        "  stokes          {:8.2} ms  (operator set-up, bending/shear velocity)",
        per(t.stokes)
    );
    println!(
        "  tension solve   {:8.2} ms  ({:.2} GMRES iterations/step)",
        per(t.tension),
        iterations as f64 / steps as f64
    );
    println!(
        "  forces          {:8.2} ms  (geometry, bending)",
        per(t.forces)
    );
    println!(
        "  rest            {:8.2} ms  (vertex update, corrections, guard)",
        per(t.other)
    );
    println!(
        "  kernel: one full Stokeslet sum {:.3} ms in f64 ({:.3e} interactions/s), {:.3} ms mixed ({:.3e}/s)",
        sum_f64 * 1e3,
        (n * n) as f64 / sum_f64,
        sum_mixed * 1e3,
        (n * n) as f64 / sum_mixed
    );
    println!(
        "  recording: {:.2} ms/step plain, {:.2} ms/step recorded (every step; viewer topics every {}) = {:+.1} % overhead",
        rec.plain_ms, rec.recorded_ms, scene.record.viz_every, rec.overhead_percent
    );
    println!(
        "    {} pairs of identical {}-step blocks: median {:+.1} %, range {:+.1} .. {:+.1} %",
        rec.pairs,
        BENCH_BLOCK,
        rec.overhead_median_percent,
        rec.overhead_range_percent.0,
        rec.overhead_range_percent.1
    );
    println!(
        "  log: {:.1} kB/step on disk ({:.1} kB/step of messages, {}); writer thread busy {:.2} ms/step, {:.0} MB/s of messages",
        rec.file_bytes_per_step / 1e3,
        rec.payload_bytes_per_step / 1e3,
        match scene.record.compression {
            vesipair::config::LogCompression::Zstd =>
                format!("zstd level {}", scene.record.compression_level),
            other => other.as_str().to_string(),
        },
        rec.writer_busy_ms_per_step,
        rec.writer_mb_per_s
    );
    println!(
        "  recorder CPU per step: {:.3} ms on the solver's thread + {:.3} ms on the writer thread = {:.1} % of {} cores over a plain step",
        rec.observe_cpu_ms,
        rec.writer_cpu_ms,
        100.0 * (rec.observe_cpu_ms + rec.writer_cpu_ms) / (threads as f64 * rec.plain_ms),
        threads
    );
    println!(
        "  recorder wall time on the solver's thread: {:.3} ms/step building and queueing messages; final wait for the writer {:.1} ms",
        rec.observe_ms, rec.finish_ms
    );
    for (topic, kb, count) in &rec.topics {
        println!("    {topic:<20} {kb:8.2} kB/message  × {count}");
    }
}

fn bench_json(scene: &Scene, r: &BenchResult) -> serde_json::Value {
    let BenchResult {
        n,
        threads,
        bench,
        kernel,
        rec,
    } = r;
    let (n, threads) = (*n, *threads);
    let (steps, wall, t, iterations) = bench.figures();
    let whole_stage = bench.whole_stage;
    let (sum_s, precision) = floor_sum(scene, kernel);
    let (sum_f64, sum_mixed) = (kernel.sum_f64, kernel.sum_mixed);
    let per = |x: f64| 1e3 * x / steps as f64;
    serde_json::json!({
            "vertices": n, "threads": threads, "steps": steps, "whole_pair_stage": whole_stage,
            "step_ms": 1e3 * wall, "stokes_ms": per(t.stokes), "tension_ms": per(t.tension),
            "forces_ms": per(t.forces), "rest_ms": per(t.other),
            "tension_iterations_mean": iterations as f64 / steps as f64,
            "kernel_sum_ms": sum_s * 1e3, "kernel_precision": precision,
            "kernel_interactions_per_s": (n * n) as f64 / sum_s,
            "kernel_sum_f64_ms": sum_f64 * 1e3, "kernel_sum_mixed_ms": sum_mixed * 1e3,
            "recording": {
                "plain_step_ms": rec.plain_ms, "recorded_step_ms": rec.recorded_ms,
                "overhead_percent": rec.overhead_percent,
                "overhead_median_percent": rec.overhead_median_percent,
                "overhead_range_percent": [rec.overhead_range_percent.0, rec.overhead_range_percent.1],
                "block_pairs": rec.pairs, "block_steps": BENCH_BLOCK,
                "writer_cpu_ms_per_step": rec.writer_cpu_ms,
                "observe_cpu_ms_per_step": rec.observe_cpu_ms,
                "file_bytes_per_step": rec.file_bytes_per_step,
                "payload_bytes_per_step": rec.payload_bytes_per_step,
                "writer_busy_ms_per_step": rec.writer_busy_ms_per_step,
                "writer_mb_per_s": rec.writer_mb_per_s,
                "observe_ms_per_step": rec.observe_ms, "finish_ms": rec.finish_ms,
                "viz_every": scene.record.viz_every,
                "compression": scene.record.compression.as_str(),
                "compression_level": scene.record.compression_level,
                "kb_per_message": rec.topics.iter().map(|(t, kb, _)| (t.clone(), *kb)).collect::<BTreeMap<_, _>>(),
            },
    })
}

/// What recording costs, measured in one process by pairs of blocks of [`BENCH_BLOCK`]
/// steps that do exactly the same work: both blocks of a pair start from the same state
/// with the solver caches reset (as at a checkpoint), so they take bitwise the same steps,
/// preconditioner and quadrature rebuilds included; one is plain, one recorded
/// (alternating which comes first). A recorded block ends only when the writer thread has
/// taken in all its messages, so none of its work spills into the next block; finishing
/// the file is timed apart.
pub(crate) struct RecordingBench {
    plain_ms: f64,
    recorded_ms: f64,
    /// `Σ recorded / Σ plain − 1` over all pairs (%), and the median, smallest and largest
    /// of the pairs' own ratios.
    overhead_percent: f64,
    overhead_median_percent: f64,
    overhead_range_percent: (f64, f64),
    pairs: usize,
    file_bytes_per_step: f64,
    payload_bytes_per_step: f64,
    writer_busy_ms_per_step: f64,
    writer_mb_per_s: f64,
    /// CPU time per recorded step of the writer thread and of the recorder on the
    /// solver's thread (ms); 0 where thread CPU clocks are unavailable.
    writer_cpu_ms: f64,
    observe_cpu_ms: f64,
    /// Wall time in the recorder per recorded step on the solver's thread (building and
    /// queueing messages), and the final wait for the writer (ms).
    observe_ms: f64,
    finish_ms: f64,
    /// Topic, uncompressed kB per message, messages.
    topics: Vec<(String, f64, u64)>,
}

/// Steps per block of the recording benchmark.
pub(crate) const BENCH_BLOCK: u64 = 50;

pub(crate) fn bench_recording(
    scene: &Scene,
    sim: &mut Simulation,
    steps: u64,
) -> Result<RecordingBench> {
    use vesipair::log::writer::thread_cpu_seconds;
    let path = std::env::temp_dir().join(format!("vesipair-bench-{}.mcap", std::process::id()));
    let mut recorder = Recorder::create(
        &path,
        scene,
        sim.state.vesicles.len(),
        TensionColors::for_state(&sim.state),
    )?;
    recorder.begin(&v1::RunInfo::default(), &sim.state)?;
    recorder.drain()?;
    let pairs = (steps / BENCH_BLOCK).max(1) as usize;
    let (mut plain_s, mut recorded_s) = (0.0, 0.0);
    let (mut observe_s, mut observe_cpu_s) = (0.0, 0.0);
    let mut ratios = Vec::with_capacity(pairs);
    for pair in 0..pairs {
        let mut times = [0.0; 2];
        let order = if pair % 2 == 0 {
            [false, true]
        } else {
            [true, false]
        };
        let start = sim.state.clone();
        for record in order {
            sim.state = start.clone();
            sim.reset_caches();
            let t0 = Instant::now();
            for _ in 0..BENCH_BLOCK {
                let report = sim.step()?;
                if record {
                    let (t, c) = (Instant::now(), thread_cpu_seconds());
                    recorder.observe(&sim.state, &report)?;
                    observe_s += t.elapsed().as_secs_f64();
                    observe_cpu_s += thread_cpu_seconds().zip(c).map_or(0.0, |(b, a)| b - a);
                }
            }
            if record {
                recorder.drain()?;
            }
            times[usize::from(record)] = t0.elapsed().as_secs_f64();
        }
        plain_s += times[0];
        recorded_s += times[1];
        ratios.push(times[1] / times[0] - 1.0);
    }
    let t = Instant::now();
    let stats = recorder.finish(None, BTreeMap::new())?;
    let finish_s = t.elapsed().as_secs_f64();
    let log = Log::open(&path)?;
    let topics = log
        .topics()?
        .into_iter()
        .map(|t| {
            (
                t.topic,
                t.bytes as f64 / 1e3 / t.messages.max(1) as f64,
                t.messages,
            )
        })
        .collect();
    drop(log);
    let _ = std::fs::remove_file(&path);
    ratios.sort_by(f64::total_cmp);
    let recorded_steps = (pairs as u64 * BENCH_BLOCK) as f64;
    Ok(RecordingBench {
        plain_ms: 1e3 * plain_s / recorded_steps,
        recorded_ms: 1e3 * recorded_s / recorded_steps,
        overhead_percent: 100.0 * (recorded_s / plain_s - 1.0),
        overhead_median_percent: 100.0 * ratios[pairs / 2],
        overhead_range_percent: (100.0 * ratios[0], 100.0 * ratios[pairs - 1]),
        pairs,
        file_bytes_per_step: stats.file_bytes as f64 / recorded_steps,
        payload_bytes_per_step: stats.payload_bytes as f64 / recorded_steps,
        writer_busy_ms_per_step: 1e3 * stats.busy_seconds / recorded_steps,
        writer_mb_per_s: stats.payload_bytes as f64 / 1e6 / stats.busy_seconds.max(1e-9),
        writer_cpu_ms: 1e3 * stats.cpu_seconds / recorded_steps,
        observe_cpu_ms: 1e3 * observe_cpu_s / recorded_steps,
        observe_ms: 1e3 * observe_s / recorded_steps,
        finish_ms: 1e3 * finish_s,
        topics,
    })
}
