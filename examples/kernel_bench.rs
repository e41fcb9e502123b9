//! Benchmark of the Stokeslet sum paths.
//!
//! `cargo run --release --example kernel_bench`
//!
//! For N = 1284 and N = 5124 (targets = sources, uniform random points in a box of side 4,
//! random forces), times every available [`KernelPath`] with 1 and 2 rayon threads (best of
//! several repetitions) and prints ms per sum, pairs per second (N²/time) and the speed
//! ratio to `Scalar` at the same thread count. Also times `stokeslet_sum2` (two densities
//! in one pass) on the best path, and the mixed-precision sum
//! (`vesipair::stokes::mixed`, two source groups of N/2 as two membranes would be).

use std::time::Instant;
use vesipair::stokes::kernel::{
    best_path, stokeslet_sum2_with, stokeslet_sum_with, KernelPath, Soa,
};
use vesipair::stokes::mixed::stokeslet_sum_mixed;

/// SplitMix64, so the example needs no extra dependencies.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn soa(&mut self, n: usize, half: f64) -> Soa {
        let mut s = Soa::zeros(n);
        for i in 0..n {
            s.x[i] = self.uniform(-half, half);
            s.y[i] = self.uniform(-half, half);
            s.z[i] = self.uniform(-half, half);
        }
        s
    }
}

/// Best wall time of `reps` runs (after one warm-up), in seconds.
fn best_of(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    println!("best path on this CPU: {:?}", best_path());
    println!(
        "{:>6} {:>7} {:>10} {:>10} {:>14} {:>9}",
        "N", "threads", "path", "ms/sum", "pairs/s", "vs Scalar"
    );
    let mut rng = Rng(2024);
    for n in [1284usize, 5124] {
        let pts = rng.soa(n, 2.0);
        let fa = rng.soa(n, 1.0);
        let fb = rng.soa(n, 1.0);
        let pairs = (n * n) as f64;
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let reps = if n < 2000 { 10 } else { 5 };
            let mut scalar_t = f64::NAN;
            let mut rows: Vec<(String, f64)> = Vec::new();
            for path in KernelPath::ALL.into_iter().filter(|p| p.is_available()) {
                let mut out = Soa::zeros(n);
                let t = pool.install(|| {
                    best_of(reps, || stokeslet_sum_with(path, &pts, &pts, &fa, &mut out))
                });
                if path == KernelPath::Scalar {
                    scalar_t = t;
                }
                rows.push((format!("{path:?}"), t));
            }
            let (mut a, mut b) = (Soa::zeros(n), Soa::zeros(n));
            let t2 = pool.install(|| {
                best_of(reps, || {
                    stokeslet_sum2_with(best_path(), &pts, &pts, &fa, &fb, &mut a, &mut b)
                })
            });
            rows.push((format!("{:?} sum2", best_path()), t2));
            let groups = [0..n / 2, n / 2..n];
            let mut m = Soa::zeros(n);
            let tm = pool.install(|| {
                best_of(reps, || {
                    stokeslet_sum_mixed(&pts, &pts, &fa, &groups, &mut m)
                })
            });
            rows.push(("mixed".to_string(), tm));
            for (name, t) in rows {
                println!(
                    "{:>6} {:>7} {:>10} {:>10.3} {:>14.3e} {:>8.2}x",
                    n,
                    threads,
                    name,
                    t * 1e3,
                    pairs / t,
                    scalar_t / t
                );
            }
        }
    }
    println!("(sum2 evaluates two force densities per pair; its pairs/s counts N² pairs once)");
}
