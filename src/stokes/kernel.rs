//! Free-space Stokeslet sums: the O(N²) core of the boundary-integral solver.
//!
//! With viscosity `η = 1` the velocity induced at target `x_i` by nodal point forces
//! `F_j` at sources `y_j` is
//!
//! ```text
//! u_i = (1/8π) Σ_j [ F_j / r + (r·F_j) r / r³ ],   r = x_i − y_j,  r = |r|
//! ```
//!
//! Units: positions in `a` (volume-equivalent radius), forces in `κ/a` (bending modulus
//! over length), velocities in `κ/(η a²)`. A pair with `r² == 0` exactly (a target that
//! coincides with a source, e.g. the self term when targets and sources are the same
//! array) contributes zero; it never produces NaN.
//!
//! Three implementations ([`KernelPath`]) compute the same sum:
//!
//! * [`KernelPath::Scalar`]: one pair at a time, `1/√r²` in `f64`.
//! * [`KernelPath::Portable`]: fixed-width lane arrays ([`PORTABLE_LANES`] independent
//!   accumulators) written so LLVM vectorises it for whatever the compile target offers;
//!   the fallback on non-x86 CPUs or without AVX2.
//! * [`KernelPath::Avx2`]: hand-written `std::arch` AVX2+FMA, 4 sources per step, masked
//!   loads for the source tail (only compiled on `x86_64`, chosen at run time).
//!
//! All paths are parallel (rayon) over fixed-size chunks of targets. Each target's sum is
//! computed by one thread, in a fixed source order with a fixed horizontal reduction, so
//! results are bitwise independent of the number of threads.

use crate::mesh::Vec3;
use nalgebra::Vector3;
use rayon::prelude::*;
use std::sync::OnceLock;

/// `1/(8π)`: the Stokeslet prefactor for `η = 1`.
pub const PREFACTOR: f64 = 1.0 / (8.0 * std::f64::consts::PI);

/// Targets per rayon work item (fixed, so work splitting never changes the arithmetic).
const TARGET_CHUNK: usize = 32;

/// Lane width of the [`KernelPath::Portable`] implementation.
pub const PORTABLE_LANES: usize = 8;

/// Structure-of-arrays 3-vectors.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Soa {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

impl Soa {
    /// `n` zero vectors.
    pub fn zeros(n: usize) -> Self {
        Soa {
            x: vec![0.0; n],
            y: vec![0.0; n],
            z: vec![0.0; n],
        }
    }

    /// Number of vectors (length of `x`; the components must have equal lengths).
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no vectors.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Converts from array-of-structures.
    pub fn from_vec3(v: &[Vector3<f64>]) -> Self {
        Soa {
            x: v.iter().map(|p| p.x).collect(),
            y: v.iter().map(|p| p.y).collect(),
            z: v.iter().map(|p| p.z).collect(),
        }
    }

    /// Converts to array-of-structures.
    pub fn to_vec3(&self) -> Vec<Vector3<f64>> {
        self.assert_consistent();
        (0..self.len()).map(|i| self.get(i)).collect()
    }

    /// Vector `i`.
    pub fn get(&self, i: usize) -> Vector3<f64> {
        Vector3::new(self.x[i], self.y[i], self.z[i])
    }

    /// Sets vector `i`.
    pub fn set(&mut self, i: usize, v: Vector3<f64>) {
        self.x[i] = v.x;
        self.y[i] = v.y;
        self.z[i] = v.z;
    }

    fn assert_consistent(&self) {
        assert!(
            self.x.len() == self.y.len() && self.x.len() == self.z.len(),
            "Soa components have different lengths: {} {} {}",
            self.x.len(),
            self.y.len(),
            self.z.len()
        );
    }
}

/// Which implementation a sum uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelPath {
    /// Plain scalar loop (parallel over targets).
    Scalar,
    /// Fixed-width lane arrays that LLVM auto-vectorises.
    Portable,
    /// Hand-written AVX2+FMA intrinsics (x86_64 only, needs run-time support).
    Avx2,
}

impl KernelPath {
    /// All paths, slowest first.
    pub const ALL: [KernelPath; 3] = [KernelPath::Scalar, KernelPath::Portable, KernelPath::Avx2];

    /// Whether this path can run on the current CPU.
    pub fn is_available(self) -> bool {
        match self {
            KernelPath::Scalar | KernelPath::Portable => true,
            KernelPath::Avx2 => avx2_detected(),
        }
    }
}

/// Whether AVX2 and FMA are available at run time (also used by `stokes::mixed`).
#[cfg(target_arch = "x86_64")]
pub(super) fn avx2_detected() -> bool {
    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
}

/// Whether AVX2 and FMA are available at run time: never off x86_64.
#[cfg(not(target_arch = "x86_64"))]
pub(super) fn avx2_detected() -> bool {
    false
}

/// Fastest path this CPU supports (run-time detection, cached after the first call).
pub fn best_path() -> KernelPath {
    static BEST: OnceLock<KernelPath> = OnceLock::new();
    *BEST.get_or_init(|| {
        if avx2_detected() {
            KernelPath::Avx2
        } else {
            KernelPath::Portable
        }
    })
}

/// The point rule's velocity `Σ_j G(x − y_j) F_j` at one target from forces on a few
/// sources (`support`: index into `sources`, force κ/a), skipping a source at the
/// target; κ/(η a²).
pub fn stokeslet_sum_sparse(x: Vec3, sources: &[Vec3], support: &[(usize, Vec3)]) -> Vec3 {
    let mut v = Vec3::zeros();
    for &(j, f) in support {
        let r = x - sources[j];
        let r2 = r.norm_squared();
        if r2 > 0.0 {
            let inv = 1.0 / r2.sqrt();
            v += (f + r * (r.dot(&f) * inv * inv)) * inv;
        }
    }
    v * PREFACTOR
}

/// Stokeslet sum `u_i = (1/8π) Σ_j [F_j/r + (r·F_j) r/r³]` over all targets, with the
/// fastest available path. `out` is overwritten (not accumulated) and must have
/// `targets.len()` entries; `forces` must match `sources` in length.
///
/// Units: positions in `a`, forces in `κ/a`, velocities in `κ/(η a²)` (`η = 1`).
pub fn stokeslet_sum(targets: &Soa, sources: &Soa, forces: &Soa, out: &mut Soa) {
    stokeslet_sum_with(best_path(), targets, sources, forces, out);
}

/// Two force densities over the same points in one pass, sharing `r`, `1/r` and `1/r³`:
/// `out_a` is the sum for `forces_a`, `out_b` for `forces_b`. Bitwise equal to two calls
/// of [`stokeslet_sum`].
pub fn stokeslet_sum2(
    targets: &Soa,
    sources: &Soa,
    forces_a: &Soa,
    forces_b: &Soa,
    out_a: &mut Soa,
    out_b: &mut Soa,
) {
    stokeslet_sum2_with(
        best_path(),
        targets,
        sources,
        forces_a,
        forces_b,
        out_a,
        out_b,
    );
}

/// [`stokeslet_sum`] with an explicit path (for tests and benchmarks).
///
/// # Panics
/// If `path` is not available on this CPU ([`KernelPath::is_available`]), or on
/// length mismatches.
pub fn stokeslet_sum_with(
    path: KernelPath,
    targets: &Soa,
    sources: &Soa,
    forces: &Soa,
    out: &mut Soa,
) {
    let [o] = run::<1>(path, targets, sources, [forces], [out.len()]);
    write_out(o, out);
}

/// [`stokeslet_sum2`] with an explicit path.
///
/// # Panics
/// As [`stokeslet_sum_with`].
#[allow(clippy::too_many_arguments)]
pub fn stokeslet_sum2_with(
    path: KernelPath,
    targets: &Soa,
    sources: &Soa,
    forces_a: &Soa,
    forces_b: &Soa,
    out_a: &mut Soa,
    out_b: &mut Soa,
) {
    let [a, b] = run::<2>(
        path,
        targets,
        sources,
        [forces_a, forces_b],
        [out_a.len(), out_b.len()],
    );
    write_out(a, out_a);
    write_out(b, out_b);
}

/// Plain, obviously-correct serial double loop: the reference for tests.
pub fn stokeslet_sum_reference(targets: &Soa, sources: &Soa, forces: &Soa, out: &mut Soa) {
    check_lengths(targets, sources, &[forces], &[out.len()]);
    for i in 0..targets.len() {
        let x = targets.get(i);
        let mut u = Vector3::zeros();
        for j in 0..sources.len() {
            let r = x - sources.get(j);
            let r2 = r.norm_squared();
            if r2 == 0.0 {
                continue;
            }
            let f = forces.get(j);
            let rn = r2.sqrt();
            u += f / rn + r * (r.dot(&f) / (rn * rn * rn));
        }
        out.set(i, u * PREFACTOR);
    }
}

// ---------------------------------------------------------------------------------------
// Driver
// ---------------------------------------------------------------------------------------

/// Source positions and `NF` force densities as plain slices.
struct Sources<'a, const NF: usize> {
    x: &'a [f64],
    y: &'a [f64],
    z: &'a [f64],
    f: [[&'a [f64]; 3]; NF],
}

type Vel<const NF: usize> = [[f64; 3]; NF];

fn check_lengths(targets: &Soa, sources: &Soa, forces: &[&Soa], outs: &[usize]) {
    targets.assert_consistent();
    sources.assert_consistent();
    for f in forces {
        f.assert_consistent();
        assert_eq!(
            f.len(),
            sources.len(),
            "forces and sources differ in length"
        );
    }
    for &o in outs {
        assert_eq!(o, targets.len(), "output and targets differ in length");
    }
}

fn write_out(v: Soa, out: &mut Soa) {
    out.assert_consistent();
    out.x.copy_from_slice(&v.x);
    out.y.copy_from_slice(&v.y);
    out.z.copy_from_slice(&v.z);
}

fn run<const NF: usize>(
    path: KernelPath,
    targets: &Soa,
    sources: &Soa,
    forces: [&Soa; NF],
    out_lens: [usize; NF],
) -> [Soa; NF] {
    check_lengths(targets, sources, &forces, &out_lens);
    assert!(
        path.is_available(),
        "kernel path {path:?} is not available on this CPU"
    );
    let src = Sources {
        x: &sources.x,
        y: &sources.y,
        z: &sources.z,
        f: forces.map(|f| [&f.x[..], &f.y[..], &f.z[..]]),
    };
    let vel = match path {
        KernelPath::Scalar => drive(targets, |t| scalar::target_sum(t, &src)),
        KernelPath::Portable => drive(targets, |t| portable::target_sum(t, &src)),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `run` asserted above that AVX2 and FMA are available.
        KernelPath::Avx2 => drive(targets, |t| unsafe {
            avx2::target_sum::<NF, { avx2::RSQRT_MODE }>(t, &src)
        }),
        #[cfg(not(target_arch = "x86_64"))]
        KernelPath::Avx2 => unreachable!("AVX2 is never available off x86_64"),
    };
    let n = targets.len();
    let mut outs: [Soa; NF] = std::array::from_fn(|_| Soa::zeros(n));
    for (i, v) in vel.iter().enumerate() {
        for (o, vk) in outs.iter_mut().zip(v) {
            o.x[i] = vk[0] * PREFACTOR;
            o.y[i] = vk[1] * PREFACTOR;
            o.z[i] = vk[2] * PREFACTOR;
        }
    }
    outs
}

/// Evaluates `kernel` for every target, parallel over fixed chunks of targets.
fn drive<const NF: usize, K>(targets: &Soa, kernel: K) -> Vec<Vel<NF>>
where
    K: Fn([f64; 3]) -> Vel<NF> + Sync,
{
    let mut buf = vec![[[0.0; 3]; NF]; targets.len()];
    buf.par_chunks_mut(TARGET_CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (k, slot) in chunk.iter_mut().enumerate() {
                let i = c * TARGET_CHUNK + k;
                *slot = kernel([targets.x[i], targets.y[i], targets.z[i]]);
            }
        });
    buf
}

// ---------------------------------------------------------------------------------------
// Scalar
// ---------------------------------------------------------------------------------------

mod scalar {
    use super::{Sources, Vel};

    /// Unscaled sum `Σ_j [F_j/r + (r·F_j) r/r³]` for one target, pair by pair.
    pub(super) fn target_sum<const NF: usize>(t: [f64; 3], s: &Sources<'_, NF>) -> Vel<NF> {
        let mut acc = [[0.0; 3]; NF];
        for j in 0..s.x.len() {
            let dx = t[0] - s.x[j];
            let dy = t[1] - s.y[j];
            let dz = t[2] - s.z[j];
            let r2 = dx * dx + dy * dy + dz * dz;
            if r2 == 0.0 {
                continue;
            }
            let inv_r = 1.0 / r2.sqrt();
            let inv_r3 = inv_r * inv_r * inv_r;
            for (a, f) in acc.iter_mut().zip(&s.f) {
                let (fx, fy, fz) = (f[0][j], f[1][j], f[2][j]);
                let rf = (dx * fx + dy * fy + dz * fz) * inv_r3;
                a[0] += fx * inv_r + rf * dx;
                a[1] += fy * inv_r + rf * dy;
                a[2] += fz * inv_r + rf * dz;
            }
        }
        acc
    }
}

// ---------------------------------------------------------------------------------------
// Portable (auto-vectorised)
// ---------------------------------------------------------------------------------------

mod portable {
    use super::{Sources, Vel, PORTABLE_LANES as W};

    type Lanes = [f64; W];

    /// One block of `W` sources: independent per-lane work LLVM turns into SIMD.
    #[inline(always)]
    fn block<const NF: usize>(
        t: [f64; 3],
        sx: &Lanes,
        sy: &Lanes,
        sz: &Lanes,
        f: &[[&Lanes; 3]; NF],
        acc: &mut [[Lanes; 3]; NF],
    ) {
        let mut dx = [0.0; W];
        let mut dy = [0.0; W];
        let mut dz = [0.0; W];
        let mut inv_r = [0.0; W];
        let mut inv_r3 = [0.0; W];
        for l in 0..W {
            dx[l] = t[0] - sx[l];
            dy[l] = t[1] - sy[l];
            dz[l] = t[2] - sz[l];
            let r2 = dx[l] * dx[l] + dy[l] * dy[l] + dz[l] * dz[l];
            let ir = 1.0 / r2.sqrt();
            // Self-pair mask: r² == 0 contributes nothing (select, no branch).
            inv_r[l] = if r2 == 0.0 { 0.0 } else { ir };
            inv_r3[l] = inv_r[l] * inv_r[l] * inv_r[l];
        }
        for (a, fk) in acc.iter_mut().zip(f) {
            for l in 0..W {
                let (fx, fy, fz) = (fk[0][l], fk[1][l], fk[2][l]);
                let rf = (dx[l] * fx + dy[l] * fy + dz[l] * fz) * inv_r3[l];
                a[0][l] += fx * inv_r[l] + rf * dx[l];
                a[1][l] += fy * inv_r[l] + rf * dy[l];
                a[2][l] += fz * inv_r[l] + rf * dz[l];
            }
        }
    }

    /// Fixed pairwise tree reduction of the lanes.
    #[inline(always)]
    fn reduce(v: &Lanes) -> f64 {
        let mut w = *v;
        let mut n = W;
        while n > 1 {
            n /= 2;
            for l in 0..n {
                w[l] += w[l + n];
            }
        }
        w[0]
    }

    fn lanes(s: &[f64], j: usize) -> &Lanes {
        s[j..j + W].try_into().expect("block of W lanes")
    }

    /// Unscaled sum for one target, `W` sources at a time; the tail is a zero-padded block
    /// (zero force contributes zero; a zero position coinciding with the target is masked).
    pub(super) fn target_sum<const NF: usize>(t: [f64; 3], s: &Sources<'_, NF>) -> Vel<NF> {
        let n = s.x.len();
        let mut acc = [[[0.0; W]; 3]; NF];
        let full = n - n % W;
        for j in (0..full).step_by(W) {
            let f = s.f.map(|fk| fk.map(|c| lanes(c, j)));
            block(t, lanes(s.x, j), lanes(s.y, j), lanes(s.z, j), &f, &mut acc);
        }
        if full < n {
            let pad = |c: &[f64]| {
                let mut p = [0.0; W];
                p[..n - full].copy_from_slice(&c[full..]);
                p
            };
            let (px, py, pz) = (pad(s.x), pad(s.y), pad(s.z));
            let pf = s.f.map(|fk| fk.map(pad));
            let f = std::array::from_fn(|k| [&pf[k][0], &pf[k][1], &pf[k][2]]);
            block(t, &px, &py, &pz, &f, &mut acc);
        }
        acc.map(|a| a.map(|c| reduce(&c)))
    }
}

// ---------------------------------------------------------------------------------------
// AVX2 + FMA
// ---------------------------------------------------------------------------------------

#[cfg(target_arch = "x86_64")]
pub(super) mod avx2 {
    use super::{Sources, Vel};
    use std::arch::x86_64::*;

    /// How `1/r` is computed: 0 = `√r²/r²` in f64 (`vsqrtpd` + `vdivpd`); `k > 0` =
    /// `_mm_rsqrt_ps` on the f32 conversion refined by `k` Newton steps in f64.
    /// Chosen by measurement on Zen1 (the ignored `avx2_rsqrt_variants` test, N = 2000,
    /// release): √r²/r² 11.0 ms, rsqrt + 2 Newton 14.4 ms, rsqrt + 3 Newton 17.2 ms, all
    /// with errors ≈ 4e-15 relative to max |u|. The rsqrt modes are kept for that test.
    pub(super) const RSQRT_MODE: u8 = 0;

    /// `1/√r²` for 4 lanes, zero where `r² == 0`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn inv_sqrt<const MODE: u8>(r2: __m256d) -> __m256d {
        let nonzero = _mm256_cmp_pd::<_CMP_NEQ_OQ>(r2, _mm256_setzero_pd());
        let y = if MODE == 0 {
            // √r² / r² rather than 1 / √r²: same two roundings, but no constant 1.0 to keep
            // in a register (with it LLVM spilled and shuffled registers in the 2-density
            // loop). r² == 0 gives 0/0 = NaN, cleared by the mask below.
            _mm256_div_pd(_mm256_sqrt_pd(r2), r2)
        } else {
            // ~12-bit estimate, each Newton step y ← y (3/2 − r²/2 · y²) doubles the bits.
            // Only valid for r² inside the normal f32 range (≈1e-38 .. 3e38).
            let mut y = _mm256_cvtps_pd(_mm_rsqrt_ps(_mm256_cvtpd_ps(r2)));
            let half_r2 = _mm256_mul_pd(_mm256_set1_pd(0.5), r2);
            let three_halves = _mm256_set1_pd(1.5);
            for _ in 0..MODE {
                let yy = _mm256_mul_pd(y, y);
                y = _mm256_mul_pd(y, _mm256_fnmadd_pd(half_r2, yy, three_halves));
            }
            y
        };
        // r² == 0 gives NaN (0/0, or inf·0 in the Newton steps); the mask clears it to +0.
        _mm256_and_pd(y, nonzero)
    }

    /// One step over 4 sources (`f[k]` = force components, `acc[k]` = x,y,z accumulators).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn step<const NF: usize, const MODE: u8>(
        tx: __m256d,
        ty: __m256d,
        tz: __m256d,
        sx: __m256d,
        sy: __m256d,
        sz: __m256d,
        f: &[[__m256d; 3]; NF],
        acc: &mut [[__m256d; 3]; NF],
    ) {
        let dx = _mm256_sub_pd(tx, sx);
        let dy = _mm256_sub_pd(ty, sy);
        let dz = _mm256_sub_pd(tz, sz);
        let r2 = _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dy, dy, _mm256_mul_pd(dx, dx)));
        let inv_r = inv_sqrt::<MODE>(r2);
        let inv_r3 = _mm256_mul_pd(_mm256_mul_pd(inv_r, inv_r), inv_r);
        for k in 0..NF {
            let [fx, fy, fz] = f[k];
            let rf = _mm256_fmadd_pd(dz, fz, _mm256_fmadd_pd(dy, fy, _mm256_mul_pd(dx, fx)));
            let s = _mm256_mul_pd(rf, inv_r3);
            let a = &mut acc[k];
            a[0] = _mm256_fmadd_pd(s, dx, _mm256_fmadd_pd(fx, inv_r, a[0]));
            a[1] = _mm256_fmadd_pd(s, dy, _mm256_fmadd_pd(fy, inv_r, a[1]));
            a[2] = _mm256_fmadd_pd(s, dz, _mm256_fmadd_pd(fz, inv_r, a[2]));
        }
    }

    /// Fixed horizontal reduction `(l0 + l1) + (l2 + l3)` (also used by `stokes::mixed`).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(in crate::stokes) unsafe fn hsum(v: __m256d) -> f64 {
        let lo = _mm256_castpd256_pd128(v);
        let hi = _mm256_extractf128_pd::<1>(v);
        let l01 = _mm_add_sd(lo, _mm_unpackhi_pd(lo, lo));
        let l23 = _mm_add_sd(hi, _mm_unpackhi_pd(hi, hi));
        _mm_cvtsd_f64(_mm_add_sd(l01, l23))
    }

    /// Unscaled sum for one target, 4 sources per step; the 1–3 tail sources are read with
    /// masked loads (masked lanes load 0: zero force, and a zero position that coincides
    /// with the target is caught by the `r² == 0` mask).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn target_sum<const NF: usize, const MODE: u8>(
        t: [f64; 3],
        s: &Sources<'_, NF>,
    ) -> Vel<NF> {
        let n = s.x.len();
        let tx = _mm256_set1_pd(t[0]);
        let ty = _mm256_set1_pd(t[1]);
        let tz = _mm256_set1_pd(t[2]);
        let mut acc = [[_mm256_setzero_pd(); 3]; NF];
        let full = n - n % 4;
        let mut j = 0;
        while j < full {
            // SAFETY: j + 4 <= n for every slice (all have length n, checked by the driver).
            // Plain loops, not closures/`map`: those would not inherit the target features
            // and end up as out-of-line calls.
            let mut f = [[_mm256_setzero_pd(); 3]; NF];
            for (fk, sk) in f.iter_mut().zip(&s.f) {
                for (fc, src) in fk.iter_mut().zip(sk) {
                    *fc = _mm256_loadu_pd(src.as_ptr().add(j));
                }
            }
            let sx = _mm256_loadu_pd(s.x.as_ptr().add(j));
            let sy = _mm256_loadu_pd(s.y.as_ptr().add(j));
            let sz = _mm256_loadu_pd(s.z.as_ptr().add(j));
            step::<NF, MODE>(tx, ty, tz, sx, sy, sz, &f, &mut acc);
            j += 4;
        }
        if full < n {
            let rem = (n - full) as i64;
            let mask = _mm256_setr_epi64x(
                -1,
                if rem > 1 { -1 } else { 0 },
                if rem > 2 { -1 } else { 0 },
                0,
            );
            // SAFETY: masked-off lanes are not accessed; lanes < rem are in bounds.
            let mut f = [[_mm256_setzero_pd(); 3]; NF];
            for (fk, sk) in f.iter_mut().zip(&s.f) {
                for (fc, src) in fk.iter_mut().zip(sk) {
                    *fc = _mm256_maskload_pd(src.as_ptr().add(full), mask);
                }
            }
            let sx = _mm256_maskload_pd(s.x.as_ptr().add(full), mask);
            let sy = _mm256_maskload_pd(s.y.as_ptr().add(full), mask);
            let sz = _mm256_maskload_pd(s.z.as_ptr().add(full), mask);
            step::<NF, MODE>(tx, ty, tz, sx, sy, sz, &f, &mut acc);
        }
        let mut out = [[0.0; 3]; NF];
        for (o, a) in out.iter_mut().zip(&acc) {
            for c in 0..3 {
                o[c] = hsum(a[c]);
            }
        }
        out
    }

    /// Test hook: the AVX2 single-density sum with an explicit `1/r` mode (unscaled rows).
    #[cfg(test)]
    pub(super) fn sum_mode<const MODE: u8>(
        targets: &super::Soa,
        sources: &super::Soa,
        forces: &super::Soa,
    ) -> Vec<Vel<1>> {
        assert!(super::avx2_detected());
        let src = Sources {
            x: &sources.x,
            y: &sources.y,
            z: &sources.z,
            f: [[&forces.x[..], &forces.y[..], &forces.z[..]]],
        };
        // SAFETY: AVX2 and FMA are available (asserted).
        super::drive(targets, |t| unsafe { target_sum::<1, MODE>(t, &src) })
    }
}

// ---------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// SplitMix64: tiny deterministic generator for test data.
    struct Rng(u64);
    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [lo, hi).
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
        }
        fn soa(&mut self, n: usize, half: f64) -> Soa {
            let mut s = Soa::zeros(n);
            for i in 0..n {
                s.set(
                    i,
                    Vector3::new(
                        self.uniform(-half, half),
                        self.uniform(-half, half),
                        self.uniform(-half, half),
                    ),
                );
            }
            s
        }
    }

    /// max_i,c |u − u_ref| / max_i,c |u_ref| (also used by `stokes::mixed`'s tests).
    pub(in crate::stokes) fn rel_err(u: &Soa, r: &Soa) -> f64 {
        let comps = |s: &Soa| {
            s.x.iter()
                .chain(&s.y)
                .chain(&s.z)
                .copied()
                .collect::<Vec<_>>()
        };
        let (a, b) = (comps(u), comps(r));
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = a
            .iter()
            .zip(&b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(a.iter().all(|v| v.is_finite()), "non-finite velocity");
        if scale == 0.0 {
            diff
        } else {
            diff / scale
        }
    }

    fn bits(s: &Soa) -> Vec<u64> {
        s.x.iter()
            .chain(&s.y)
            .chain(&s.z)
            .map(|v| v.to_bits())
            .collect()
    }

    const SIZES: [usize; 14] = [1, 2, 3, 4, 5, 7, 8, 9, 13, 31, 64, 127, 509, 1000];

    fn available_paths() -> Vec<KernelPath> {
        KernelPath::ALL
            .into_iter()
            .filter(|p| p.is_available())
            .collect()
    }

    #[test]
    fn paths_match_reference() {
        let mut rng = Rng(42);
        for path in available_paths() {
            let mut worst = 0.0f64;
            for &n in &SIZES {
                // Targets == sources: exercises the self mask.
                let pts = rng.soa(n, 2.0);
                let f = rng.soa(n, 1.0);
                let (mut u, mut r) = (Soa::zeros(n), Soa::zeros(n));
                stokeslet_sum_with(path, &pts, &pts, &f, &mut u);
                stokeslet_sum_reference(&pts, &pts, &f, &mut r);
                let e_self = rel_err(&u, &r);
                // Separate targets (different count, a few coincident with sources).
                let m = n / 2 + 3;
                let mut tg = rng.soa(m, 2.5);
                for i in 0..m.min(n) / 3 {
                    tg.set(i, pts.get(i * 2 % n));
                }
                let (mut v, mut q) = (Soa::zeros(m), Soa::zeros(m));
                stokeslet_sum_with(path, &tg, &pts, &f, &mut v);
                stokeslet_sum_reference(&tg, &pts, &f, &mut q);
                let e_sep = rel_err(&v, &q);
                worst = worst.max(e_self).max(e_sep);
                assert!(
                    e_self <= 1e-12 && e_sep <= 1e-12,
                    "{path:?} n={n}: {e_self:e} {e_sep:e}"
                );
            }
            println!("{path:?}: max relative error vs reference over N in {SIZES:?}: {worst:.3e}");
            if path == KernelPath::Avx2 {
                assert!(worst <= 1e-13, "AVX2 error {worst:e} above 1e-13");
            }
        }
    }

    #[test]
    fn self_pair_only_is_zero_not_nan() {
        let p = Soa::from_vec3(&[Vector3::new(0.3, -0.1, 0.7)]);
        let f = Soa::from_vec3(&[Vector3::new(1.0, 2.0, 3.0)]);
        for path in available_paths() {
            let mut u = Soa::zeros(1);
            u.set(0, Vector3::new(9.0, 9.0, 9.0));
            stokeslet_sum_with(path, &p, &p, &f, &mut u);
            assert_eq!(u.get(0), Vector3::zeros(), "{path:?}");
        }
        // Origin coincides with the zero-padded tail lanes: still exactly zero.
        let p = Soa::from_vec3(&[Vector3::zeros()]);
        for path in available_paths() {
            let mut u = Soa::zeros(1);
            stokeslet_sum_with(path, &p, &p, &f, &mut u);
            assert_eq!(u.get(0), Vector3::zeros(), "{path:?}");
        }
    }

    #[test]
    fn empty_inputs() {
        let e = Soa::default();
        let p = Soa::from_vec3(&[Vector3::new(1.0, 0.0, 0.0)]);
        for path in available_paths() {
            let mut u = Soa::zeros(1);
            u.set(0, Vector3::new(1.0, 1.0, 1.0));
            stokeslet_sum_with(path, &p, &e, &e, &mut u);
            assert_eq!(u.get(0), Vector3::zeros());
            let mut none = Soa::default();
            stokeslet_sum_with(path, &e, &p, &p, &mut none);
            assert!(none.is_empty());
        }
    }

    #[test]
    fn single_pair_analytic() {
        // Target at (2,0,0), unit force along x at origin: u = (1/8π)(1/2 + 4/8) x̂ = x̂/8π.
        let t = Soa::from_vec3(&[Vector3::new(2.0, 0.0, 0.0)]);
        let s = Soa::from_vec3(&[Vector3::zeros()]);
        let f = Soa::from_vec3(&[Vector3::new(1.0, 0.0, 0.0)]);
        for path in available_paths() {
            let mut u = Soa::zeros(1);
            stokeslet_sum_with(path, &t, &s, &f, &mut u);
            assert!(
                (u.get(0) - Vector3::new(PREFACTOR, 0.0, 0.0)).norm() < 1e-15,
                "{path:?}"
            );
        }
    }

    #[test]
    fn sum2_equals_two_single_sums() {
        let mut rng = Rng(7);
        for path in available_paths() {
            for &n in &[1usize, 6, 33, 257] {
                let pts = rng.soa(n, 2.0);
                let (fa, fb) = (rng.soa(n, 1.0), rng.soa(n, 1.0));
                let (mut a, mut b, mut a1, mut b1) =
                    (Soa::zeros(n), Soa::zeros(n), Soa::zeros(n), Soa::zeros(n));
                stokeslet_sum2_with(path, &pts, &pts, &fa, &fb, &mut a, &mut b);
                stokeslet_sum_with(path, &pts, &pts, &fa, &mut a1);
                stokeslet_sum_with(path, &pts, &pts, &fb, &mut b1);
                assert_eq!(bits(&a), bits(&a1), "{path:?} n={n} (a)");
                assert_eq!(bits(&b), bits(&b1), "{path:?} n={n} (b)");
            }
        }
        let pts = rng.soa(50, 2.0);
        let (fa, fb) = (rng.soa(50, 1.0), rng.soa(50, 1.0));
        let (mut a, mut b, mut a1) = (Soa::zeros(50), Soa::zeros(50), Soa::zeros(50));
        stokeslet_sum2(&pts, &pts, &fa, &fb, &mut a, &mut b);
        stokeslet_sum(&pts, &pts, &fa, &mut a1);
        assert_eq!(bits(&a), bits(&a1));
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let mut rng = Rng(99);
        let n = 1001;
        let pts = rng.soa(n, 2.0);
        let (fa, fb) = (rng.soa(n, 1.0), rng.soa(n, 1.0));
        let run_in = |threads: usize, path: KernelPath| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let (mut u, mut a, mut b) = (Soa::zeros(n), Soa::zeros(n), Soa::zeros(n));
                stokeslet_sum_with(path, &pts, &pts, &fa, &mut u);
                stokeslet_sum2_with(path, &pts, &pts, &fa, &fb, &mut a, &mut b);
                (bits(&u), bits(&a), bits(&b))
            })
        };
        for path in available_paths() {
            assert!(
                run_in(1, path) == run_in(2, path),
                "{path:?} depends on the thread count"
            );
        }
    }

    #[test]
    fn soa_roundtrip() {
        let v = vec![Vector3::new(1.0, 2.0, 3.0), Vector3::new(-4.0, 5.0, 6.5)];
        let s = Soa::from_vec3(&v);
        assert_eq!(s.len(), 2);
        assert!(!s.is_empty());
        assert_eq!(s.to_vec3(), v);
        assert_eq!(s.get(1), v[1]);
    }

    /// Uniform traction `f` on a sphere of radius `a` (translating rigid sphere) gives
    /// `u = (2a/3) f` everywhere on the surface. With nodal forces `F_j = f A_j` (vertex
    /// area = a third of the adjacent faces) and the self term dropped, the discrete sum
    /// approaches it with an O(h) error.
    #[test]
    fn sphere_uniform_traction_translates() {
        let mesh = crate::mesh::icosphere(4).unwrap();
        let n = mesh.n_vertices();
        let mut area = vec![0.0; n];
        for &[i, j, k] in &mesh.topology.faces {
            let (p, q, r) = (mesh.positions[i], mesh.positions[j], mesh.positions[k]);
            let a = 0.5 * (q - p).cross(&(r - p)).norm();
            for v in [i, j, k] {
                area[v] += a / 3.0;
            }
        }
        let traction = Vector3::new(0.3, -1.0, 0.5);
        let pts = Soa::from_vec3(&mesh.positions);
        let forces = Soa::from_vec3(&area.iter().map(|&a| traction * a).collect::<Vec<_>>());
        let mut u = Soa::zeros(n);
        stokeslet_sum(&pts, &pts, &forces, &mut u);
        let exact = traction * (2.0 / 3.0);
        let worst = (0..n)
            .map(|i| (u.get(i) - exact).norm() / exact.norm())
            .fold(0.0, f64::max);
        println!("sphere L4 ({n} vertices): max relative deviation from 2a f/3: {worst:.3e}");
        assert!(worst < 0.05, "{worst}");
    }

    /// Measures the `1/r` variants of the AVX2 path (accuracy and speed); informs
    /// `avx2::RSQRT_MODE`. Run with `cargo test --lib stokes -- --ignored --nocapture`.
    #[cfg(target_arch = "x86_64")]
    #[test]
    #[ignore]
    fn avx2_rsqrt_variants() {
        if !avx2_detected() {
            return;
        }
        let mut rng = Rng(5);
        let n = 2000;
        let pts = rng.soa(n, 2.0);
        let f = rng.soa(n, 1.0);
        let mut r = Soa::zeros(n);
        stokeslet_sum_reference(&pts, &pts, &f, &mut r);
        fn time_it(mut g: impl FnMut() -> Vec<Vel<1>>) -> (f64, Vec<Vel<1>>) {
            let mut best = f64::INFINITY;
            let mut out = g();
            for _ in 0..5 {
                let t0 = std::time::Instant::now();
                out = g();
                best = best.min(t0.elapsed().as_secs_f64());
            }
            (best, out)
        }
        let report = |name: &str, (t, v): (f64, Vec<Vel<1>>)| {
            let mut u = Soa::zeros(n);
            for (i, w) in v.iter().enumerate() {
                u.set(i, Vector3::new(w[0][0], w[0][1], w[0][2]) * PREFACTOR);
            }
            println!(
                "{name:>22}: {:.3} ms, rel err {:.3e}",
                t * 1e3,
                rel_err(&u, &r)
            );
        };
        report(
            "sqrt(r2)/r2",
            time_it(|| avx2::sum_mode::<0>(&pts, &pts, &f)),
        );
        report(
            "rsqrt_ps + 2 Newton",
            time_it(|| avx2::sum_mode::<2>(&pts, &pts, &f)),
        );
        report(
            "rsqrt_ps + 3 Newton",
            time_it(|| avx2::sum_mode::<3>(&pts, &pts, &f)),
        );
        for path in [KernelPath::Scalar, KernelPath::Portable] {
            let src = Sources {
                x: &pts.x,
                y: &pts.y,
                z: &pts.z,
                f: [[&f.x[..], &f.y[..], &f.z[..]]],
            };
            let g = || match path {
                KernelPath::Scalar => drive(&pts, |t| scalar::target_sum(t, &src)),
                _ => drive(&pts, |t| portable::target_sum(t, &src)),
            };
            report(&format!("{path:?}"), time_it(g));
        }
    }
}
