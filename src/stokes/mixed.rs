//! Mixed-precision Stokeslet sum: pair arithmetic in `f32`, sums in `f64`.
//!
//! The same sum as [`super::kernel`],
//!
//! ```text
//! u_i = (1/8π) Σ_j [ F_j / r + (r·F_j) r / r³ ],   r = x_i − y_j,
//! ```
//!
//! with each pair evaluated in single precision (8 lanes per AVX2 instruction instead of
//! 4, and `f32` square roots and divides, which are cheaper than `f64` ones). On this
//! project's 2-core Zen 1 (AVX2) machine it is 1.8× faster than the `f64` AVX2 path at
//! N = 1284 with 2 threads, 1.9× with one (examples/kernel_bench). What keeps the error near `f32` rounding (≈ 1e-7 relative) rather than growing
//! with the problem:
//!
//! * **Local origins.** Sources come in groups (one per membrane); each group is stored
//!   relative to its own centre `o_g`, and a target is shifted by the same centre in
//!   `f64` before rounding, so `r = (x_i − o_g) − (y_j − o_g)` loses only
//!   `ε_f32 · |x_i − o_g|` absolute: small next to `r` for sources on the target's own
//!   membrane (|x − o| ≈ 1 a) and for far membranes (`r` large).
//! * **Blocked accumulation.** Each lane accumulates at most [`FLUSH_SOURCES`]`/8`
//!   terms in `f32` before the partial sums are added to `f64` accumulators.
//!
//! Results are bitwise independent of the thread count (fixed per-target order), like
//! the `f64` paths. A pair with `r² == 0` exactly contributes zero.
//!
//! Units: positions in `a`, forces in `κ/a`, velocities in `κ/(η a²)` (`η = 1`).

use super::kernel::{avx2_detected, Soa, PREFACTOR};
use rayon::prelude::*;
use std::ops::Range;

/// Lanes of one `f32` block.
const LANES: usize = 8;

/// Sources per lane-block flush to `f64` (a multiple of [`LANES`]).
pub const FLUSH_SOURCES: usize = 64;

/// Targets per rayon work item (fixed, so work splitting never changes the arithmetic).
const TARGET_CHUNK: usize = 32;

/// One source group in `f32`, relative to its centre, padded to a multiple of
/// [`LANES`] with zero forces at the centre.
struct Group {
    origin: [f64; 3],
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    f: [Vec<f32>; 3],
}

impl Group {
    fn new(sources: &Soa, forces: &Soa, range: Range<usize>) -> Self {
        let n = range.len();
        let mean = |c: &[f64]| c[range.clone()].iter().sum::<f64>() / n.max(1) as f64;
        let origin = [mean(&sources.x), mean(&sources.y), mean(&sources.z)];
        let padded = n.div_ceil(LANES) * LANES;
        let rel = |c: &[f64], o: f64| {
            let mut v: Vec<f32> = c[range.clone()].iter().map(|p| (p - o) as f32).collect();
            v.resize(padded, 0.0);
            v
        };
        let force = |c: &[f64]| {
            let mut v: Vec<f32> = c[range.clone()].iter().map(|&p| p as f32).collect();
            v.resize(padded, 0.0);
            v
        };
        Group {
            origin,
            x: rel(&sources.x, origin[0]),
            y: rel(&sources.y, origin[1]),
            z: rel(&sources.z, origin[2]),
            f: [force(&forces.x), force(&forces.y), force(&forces.z)],
        }
    }
}

/// Mixed-precision Stokeslet sum over all targets. `groups` partitions the sources into
/// contiguous ranges that each get their own origin (pass one range per membrane; the
/// ranges must cover `0..sources.len()` in order). `out` is overwritten.
///
/// # Panics
/// On length mismatches or if `groups` does not partition the sources.
pub fn stokeslet_sum_mixed(
    targets: &Soa,
    sources: &Soa,
    forces: &Soa,
    groups: &[Range<usize>],
    out: &mut Soa,
) {
    assert_eq!(
        forces.len(),
        sources.len(),
        "forces and sources differ in length"
    );
    assert_eq!(
        out.len(),
        targets.len(),
        "output and targets differ in length"
    );
    let mut next = 0;
    for g in groups {
        assert_eq!(
            g.start, next,
            "source groups must be contiguous and in order"
        );
        next = g.end;
    }
    assert_eq!(next, sources.len(), "source groups must cover every source");
    let groups: Vec<Group> = groups
        .iter()
        .map(|g| Group::new(sources, forces, g.clone()))
        .collect();
    let avx2 = avx2_detected();
    let mut buf = vec![[0.0f64; 3]; targets.len()];
    buf.par_chunks_mut(TARGET_CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (k, slot) in chunk.iter_mut().enumerate() {
                let i = c * TARGET_CHUNK + k;
                let t = [targets.x[i], targets.y[i], targets.z[i]];
                let mut acc = [0.0f64; 3];
                for g in &groups {
                    let local = [
                        (t[0] - g.origin[0]) as f32,
                        (t[1] - g.origin[1]) as f32,
                        (t[2] - g.origin[2]) as f32,
                    ];
                    let u = if avx2 {
                        #[cfg(target_arch = "x86_64")]
                        // SAFETY: AVX2 and FMA were detected at run time.
                        unsafe {
                            avx2::group_sum(local, g)
                        }
                        #[cfg(not(target_arch = "x86_64"))]
                        unreachable!("AVX2 is never detected off x86_64")
                    } else {
                        portable_group_sum(local, g)
                    };
                    for (a, v) in acc.iter_mut().zip(u) {
                        *a += v;
                    }
                }
                *slot = acc;
            }
        });
    for (i, v) in buf.iter().enumerate() {
        out.x[i] = v[0] * PREFACTOR;
        out.y[i] = v[1] * PREFACTOR;
        out.z[i] = v[2] * PREFACTOR;
    }
}

/// Unscaled sum over one group for one target: plain `f32` lanes (exact `1/√r²`),
/// flushed to `f64` every [`FLUSH_SOURCES`] sources. The fallback without AVX2.
fn portable_group_sum(t: [f32; 3], g: &Group) -> [f64; 3] {
    let mut total = [0.0f64; 3];
    for block in (0..g.x.len()).step_by(FLUSH_SOURCES) {
        let end = (block + FLUSH_SOURCES).min(g.x.len());
        let mut acc = [[0.0f32; LANES]; 3];
        for j0 in (block..end).step_by(LANES) {
            for l in 0..LANES {
                let j = j0 + l;
                let (dx, dy, dz) = (t[0] - g.x[j], t[1] - g.y[j], t[2] - g.z[j]);
                let r2 = dx * dx + dy * dy + dz * dz;
                let inv_r = if r2 == 0.0 { 0.0 } else { 1.0 / r2.sqrt() };
                let inv_r3 = inv_r * inv_r * inv_r;
                let (fx, fy, fz) = (g.f[0][j], g.f[1][j], g.f[2][j]);
                let s = (dx * fx + dy * fy + dz * fz) * inv_r3;
                acc[0][l] += fx * inv_r + s * dx;
                acc[1][l] += fy * inv_r + s * dy;
                acc[2][l] += fz * inv_r + s * dz;
            }
        }
        for (tc, a) in total.iter_mut().zip(&acc) {
            *tc += a.iter().map(|&v| f64::from(v)).sum::<f64>();
        }
    }
    total
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Group, FLUSH_SOURCES, LANES};
    use crate::stokes::kernel::avx2::hsum;
    use std::arch::x86_64::*;

    /// Adds the 8 `f32` lanes of `v` to the 4 `f64` lanes of `acc` (two halves).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn flush(v: __m256, acc: __m256d) -> __m256d {
        let lo = _mm256_cvtps_pd(_mm256_castps256_ps128(v));
        let hi = _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(v));
        _mm256_add_pd(acc, _mm256_add_pd(lo, hi))
    }

    /// Unscaled sum over one group for one target, 8 sources per step.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn group_sum(t: [f32; 3], g: &Group) -> [f64; 3] {
        let n = g.x.len();
        debug_assert_eq!(n % LANES, 0);
        let tx = _mm256_set1_ps(t[0]);
        let ty = _mm256_set1_ps(t[1]);
        let tz = _mm256_set1_ps(t[2]);
        let zero = _mm256_setzero_ps();
        let mut total = [_mm256_setzero_pd(); 3];
        let mut block = 0;
        while block < n {
            let end = (block + FLUSH_SOURCES).min(n);
            let mut acc = [_mm256_setzero_ps(); 3];
            let mut j = block;
            while j < end {
                // SAFETY: j + 8 <= n for every (padded) slice of the group.
                let dx = _mm256_sub_ps(tx, _mm256_loadu_ps(g.x.as_ptr().add(j)));
                let dy = _mm256_sub_ps(ty, _mm256_loadu_ps(g.y.as_ptr().add(j)));
                let dz = _mm256_sub_ps(tz, _mm256_loadu_ps(g.z.as_ptr().add(j)));
                let r2 = _mm256_fmadd_ps(dz, dz, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dx, dx)));
                // √r²/r²: on Zen 1 as fast as rsqrt + one Newton step (measured with
                // examples/kernel_bench), and correctly rounded. r² == 0 gives 0/0 = NaN,
                // which the mask clears.
                let y1 = _mm256_div_ps(_mm256_sqrt_ps(r2), r2);
                let inv_r = _mm256_and_ps(y1, _mm256_cmp_ps::<_CMP_NEQ_OQ>(r2, zero));
                let inv_r3 = _mm256_mul_ps(_mm256_mul_ps(inv_r, inv_r), inv_r);
                let fx = _mm256_loadu_ps(g.f[0].as_ptr().add(j));
                let fy = _mm256_loadu_ps(g.f[1].as_ptr().add(j));
                let fz = _mm256_loadu_ps(g.f[2].as_ptr().add(j));
                let rf = _mm256_fmadd_ps(dz, fz, _mm256_fmadd_ps(dy, fy, _mm256_mul_ps(dx, fx)));
                let s = _mm256_mul_ps(rf, inv_r3);
                acc[0] = _mm256_fmadd_ps(s, dx, _mm256_fmadd_ps(fx, inv_r, acc[0]));
                acc[1] = _mm256_fmadd_ps(s, dy, _mm256_fmadd_ps(fy, inv_r, acc[1]));
                acc[2] = _mm256_fmadd_ps(s, dz, _mm256_fmadd_ps(fz, inv_r, acc[2]));
                j += LANES;
            }
            for c in 0..3 {
                total[c] = flush(acc[c], total[c]);
            }
            block = end;
        }
        [hsum(total[0]), hsum(total[1]), hsum(total[2])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stokes::kernel::stokeslet_sum_reference;
    use crate::stokes::kernel::tests::rel_err;
    use nalgebra::Vector3;

    /// Deterministic pseudo-random points on two unit spheres `separation` apart, and
    /// forces of order one.
    fn two_spheres(n: usize, separation: f64) -> (Soa, Soa) {
        let mut p = Soa::zeros(2 * n);
        let mut f = Soa::zeros(2 * n);
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for k in 0..2 * n {
            let i = k % n;
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            let shift = if k < n { 0.0 } else { separation };
            p.set(k, Vector3::new(rho * phi.cos() + shift, rho * phi.sin(), z));
            f.set(
                k,
                Vector3::new((3.0 * phi).sin(), z, (k as f64 * 0.37).cos()),
            );
        }
        (p, f)
    }

    /// Against the `f64` reference on two membranes, near (gap 0.1 a) and far (18 a):
    /// max error relative to max |u| stays at single-precision rounding (measured 7e-8 to 1.1e-7), ≤ 5e-7.
    #[test]
    fn mixed_sum_matches_the_f64_reference() {
        for (n, sep) in [(642, 2.1), (642, 20.0), (101, 2.5)] {
            let (p, f) = two_spheres(n, sep);
            let mut exact = Soa::zeros(2 * n);
            stokeslet_sum_reference(&p, &p, &f, &mut exact);
            let mut mixed = Soa::zeros(2 * n);
            stokeslet_sum_mixed(&p, &p, &f, &[0..n, n..2 * n], &mut mixed);
            let err = rel_err(&mixed, &exact);
            println!("n = {n}, separation {sep}: max relative error {err:.2e}");
            assert!(err < 5e-7, "n = {n}, separation {sep}: error {err:.2e}");
            let mut portable = Soa::zeros(2 * n);
            let groups: Vec<Group> = [0..n, n..2 * n]
                .iter()
                .map(|g| Group::new(&p, &f, g.clone()))
                .collect();
            for i in 0..2 * n {
                let t = p.get(i);
                let mut acc = [0.0; 3];
                for g in &groups {
                    let local = [
                        (t.x - g.origin[0]) as f32,
                        (t.y - g.origin[1]) as f32,
                        (t.z - g.origin[2]) as f32,
                    ];
                    let u = portable_group_sum(local, g);
                    (0..3).for_each(|c| acc[c] += u[c]);
                }
                portable.set(i, Vector3::new(acc[0], acc[1], acc[2]) * PREFACTOR);
            }
            let err_p = rel_err(&portable, &exact);
            assert!(err_p < 5e-7, "portable path: error {err_p:.2e}");
        }
    }

    #[test]
    fn self_pairs_and_padding_contribute_nothing() {
        // one source at the target itself, plus padding lanes at the group centre
        let p = Soa::from_vec3(&[Vector3::new(0.3, -0.2, 0.1)]);
        let f = Soa::from_vec3(&[Vector3::new(1.0, 2.0, 3.0)]);
        let mut u = Soa::zeros(1);
        let one_group = std::slice::from_ref(&(0..1));
        stokeslet_sum_mixed(&p, &p, &f, one_group, &mut u);
        assert_eq!(u.get(0), Vector3::zeros());
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let (p, f) = two_spheres(300, 2.2);
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool");
            let mut u = Soa::zeros(p.len());
            pool.install(|| stokeslet_sum_mixed(&p, &p, &f, &[0..300, 300..600], &mut u));
            u
        };
        assert_eq!(run(1), run(2));
    }
}
