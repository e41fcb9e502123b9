//! Tests of the bending module: exact gradients, invariances, analytic references and the
//! accuracy/convergence comparison of the two schemes (`cargo test --lib bending -- --nocapture`).

use super::*;
use crate::mesh::{ellipsoid, icosphere, Mesh};
use std::f64::consts::PI;

const SCHEMES: [BendingScheme; 3] = [
    BendingScheme::Cotangent,
    BendingScheme::Julicher,
    BendingScheme::VoronoiCotangent,
];
const ELL_AXES: [f64; 3] = [1.4, 1.0, 0.8];
const SPHEROID_AXES: [f64; 3] = [1.3575, 0.8583, 0.8583];

/// xorshift64* in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (r >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn dual_areas(m: &Mesh) -> Vec<f64> {
    let mut a = vec![0.0; m.n_vertices()];
    for &[i, j, k] in &m.topology.faces {
        let x = &m.positions;
        let af = 0.5 * (x[j] - x[i]).cross(&(x[k] - x[i])).norm();
        for v in [i, j, k] {
            a[v] += af / 3.0;
        }
    }
    a
}

// ---------------------------------------------------------------------------------------
// Exact gradient and invariances
// ---------------------------------------------------------------------------------------

fn fd_check(scheme: BendingScheme, mut m: Mesh, seed: u64) -> f64 {
    let mut rng = Rng(seed);
    for p in &mut m.positions {
        *p += 0.03 * Vec3::new(rng.next(), rng.next(), rng.next());
    }
    let b = Bending::new(scheme, &m.topology);
    let kappa = 1.7;
    let mut f = vec![Vec3::zeros(); m.n_vertices()];
    let e = b.energy_and_forces(&m.positions, kappa, &mut f);
    assert!((e - kappa * b.energy(&m.positions)).abs() < 1e-12 * e);
    let h = 1e-5;
    let mut x = m.positions.clone();
    let (mut err, mut fmax) = (0.0f64, 0.0f64);
    for i in 0..x.len() {
        for d in 0..3 {
            let x0 = x[i][d];
            x[i][d] = x0 + h;
            let ep = b.energy(&x);
            x[i][d] = x0 - h;
            let em = b.energy(&x);
            x[i][d] = x0;
            let fd = -kappa * (ep - em) / (2.0 * h);
            err = err.max((fd - f[i][d]).abs());
            fmax = fmax.max(f[i][d].abs());
        }
    }
    err / fmax
}

#[test]
fn bending_forces_are_exact_gradients() {
    for scheme in SCHEMES {
        let e1 = fd_check(scheme, icosphere(2).unwrap(), 7);
        let e2 = fd_check(scheme, ellipsoid(2, ELL_AXES).unwrap(), 11);
        println!("{scheme:?}: FD relative error sphere {e1:.2e}, ellipsoid {e2:.2e}");
        assert!(e1 < 1e-6 && e2 < 1e-6, "{scheme:?}: {e1:e} {e2:e}");
    }
}

#[test]
fn bending_invariances() {
    // E is invariant under translation, rotation and scaling: Σ F = 0, Σ x × F = 0,
    // Σ x · F = 0. Also the force is linear in κ and the energy is κ·E.
    let mut m = ellipsoid(3, ELL_AXES).unwrap();
    let mut rng = Rng(3);
    for p in &mut m.positions {
        *p += 0.01 * Vec3::new(rng.next(), rng.next(), rng.next());
    }
    for scheme in SCHEMES {
        let b = Bending::new(scheme, &m.topology);
        assert_eq!(b.scheme(), scheme);
        let mut f = vec![Vec3::new(1.0, 2.0, 3.0); m.n_vertices()]; // overwritten
        let e = b.energy_and_forces(&m.positions, 2.0, &mut f);
        assert!((e - 2.0 * b.energy(&m.positions)).abs() < 1e-12 * e);
        let fmax = f.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let sum: Vec3 = f.iter().sum();
        let torque: Vec3 = m.positions.iter().zip(&f).map(|(x, f)| x.cross(f)).sum();
        let virial: f64 = m.positions.iter().zip(&f).map(|(x, f)| x.dot(f)).sum();
        assert!(sum.norm() < 1e-10 * fmax, "{scheme:?} net force {sum}");
        assert!(
            torque.norm() < 1e-10 * fmax,
            "{scheme:?} net torque {torque}"
        );
        assert!(virial.abs() < 1e-10 * fmax, "{scheme:?} virial {virial}");
        let scaled: Vec<Vec3> = m.positions.iter().map(|x| 1.7 * x).collect();
        assert!((b.energy(&scaled) - b.energy(&m.positions)).abs() < 1e-12 * e);
    }
}

#[test]
fn bending_scheme_serde_names() {
    let s = serde_json::to_string(&BendingScheme::Julicher).unwrap();
    assert_eq!(s, "\"julicher\"");
    let c: BendingScheme = serde_json::from_str("\"cotangent\"").unwrap();
    assert_eq!(c, BendingScheme::Cotangent);
}

// ---------------------------------------------------------------------------------------
// Analytic references on the ellipsoid
// ---------------------------------------------------------------------------------------

/// Gauss–Legendre nodes and weights on [-1, 1] (from the rule on [0, 1]).
fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    crate::stokes::quadrature::gauss_legendre_unit(n)
        .into_iter()
        .map(|(u, w)| (2.0 * u - 1.0, 2.0 * w))
        .unzip()
}

/// Ellipsoid `Σ (x_d / a_d)² = 1` with closed-form curvatures. `h(p)`, `mean(p)` and
/// `gauss(p)` are smooth functions of the 3D point, exact on the surface.
struct Ellipsoid {
    a: [f64; 3],
}

impl Ellipsoid {
    fn grad_f(&self, p: &Vec3) -> Vec3 {
        Vec3::new(
            p.x / self.a[0].powi(2),
            p.y / self.a[1].powi(2),
            p.z / self.a[2].powi(2),
        )
    }
    fn normal(&self, p: &Vec3) -> Vec3 {
        self.grad_f(p).normalize()
    }
    fn abc2(&self) -> f64 {
        (self.a[0] * self.a[1] * self.a[2]).powi(2)
    }
    /// Mean curvature (H = 1/R on a sphere of radius R).
    fn mean(&self, p: &Vec3) -> f64 {
        let h = self.grad_f(p).norm();
        let s: f64 = self.a.iter().map(|a| a * a).sum();
        (s - p.norm_squared()) / (2.0 * self.abc2() * h.powi(3))
    }
    fn gauss(&self, p: &Vec3) -> f64 {
        1.0 / (self.abc2() * self.grad_f(p).norm().powi(4))
    }
    /// Laplace–Beltrami of the mean curvature, via the ambient formula
    /// `Δ_s f = tr(P ∇∇f) − 2H (n·∇f)`, valid for any smooth extension `f`.
    fn lap_mean(&self, p: &Vec3) -> f64 {
        let n = self.normal(p);
        surface_laplacian(|q| self.mean(&q), p, &n, 2.0 * self.mean(p))
    }
    /// Analytic normal force density `f_n = −δE/δψ = 2κ[Δ_s H + 2H(H² − K)]` (κ = 1).
    fn force_density(&self, p: &Vec3) -> f64 {
        let h = self.mean(p);
        2.0 * (self.lap_mean(p) + 2.0 * h * (h * h - self.gauss(p)))
    }
    fn point(&self, u: &Vec3) -> Vec3 {
        Vec3::new(self.a[0] * u.x, self.a[1] * u.y, self.a[2] * u.z)
    }
    /// `Σ g(x) dA` over the (θ, φ) parametrisation: Gauss–Legendre in cos θ... applied in θ
    /// directly (smooth, dA ∝ sin θ), trapezoid in φ.
    fn integrate(&self, nt: usize, np: usize, g: impl Fn(&Vec3, &Vec3) -> f64) -> f64 {
        let (xs, ws) = gauss_legendre(nt);
        let mut sum = 0.0;
        for (xg, wg) in xs.iter().zip(&ws) {
            let th = 0.5 * PI * (xg + 1.0);
            let (st, ct) = th.sin_cos();
            for k in 0..np {
                let ph = 2.0 * PI * k as f64 / np as f64;
                let (sp, cp) = ph.sin_cos();
                let [a, b, c] = self.a;
                let xt = Vec3::new(a * ct * cp, b * ct * sp, -c * st);
                let xp = Vec3::new(-a * st * sp, b * st * cp, 0.0);
                let u = Vec3::new(st * cp, st * sp, ct);
                let da = xt.cross(&xp).norm();
                sum += wg * 0.5 * PI * (2.0 * PI / np as f64) * da * g(&self.point(&u), &u);
            }
        }
        sum
    }
    /// Continuum energy `(1/2) ∫ (2H)² dA` (κ = 1).
    fn energy(&self) -> f64 {
        self.integrate(200, 400, |p, _| 2.0 * self.mean(p).powi(2))
    }
}

/// 4th-order central differences for ∇f and ∇∇f, then `tr(P∇∇f) − two_h (n·∇f)`.
fn surface_laplacian(f: impl Fn(Vec3) -> f64, p: &Vec3, n: &Vec3, two_h: f64) -> f64 {
    let h = 2e-3;
    let c1 = [
        (-2.0, 1.0 / 12.0),
        (-1.0, -8.0 / 12.0),
        (1.0, 8.0 / 12.0),
        (2.0, -1.0 / 12.0),
    ];
    let e = [Vec3::x(), Vec3::y(), Vec3::z()];
    let f0 = f(*p);
    let mut grad = Vec3::zeros();
    let mut hess = nalgebra::Matrix3::<f64>::zeros();
    for i in 0..3 {
        let fi = |s: f64| f(p + s * h * e[i]);
        grad[i] = c1.iter().map(|&(s, w)| w * fi(s)).sum::<f64>() / h;
        hess[(i, i)] =
            (-fi(2.0) + 16.0 * fi(1.0) - 30.0 * f0 + 16.0 * fi(-1.0) - fi(-2.0)) / (12.0 * h * h);
        for j in 0..i {
            let mut s = 0.0;
            for &(si, wi) in &c1 {
                for &(sj, wj) in &c1 {
                    s += wi * wj * f(p + si * h * e[i] + sj * h * e[j]);
                }
            }
            hess[(i, j)] = s / (h * h);
            hess[(j, i)] = hess[(i, j)];
        }
    }
    hess.trace() - n.dot(&(hess * n)) - two_h * n.dot(&grad)
}

#[test]
fn bending_analytic_references_are_consistent() {
    let ell = Ellipsoid { a: ELL_AXES };
    // Gauss–Bonnet checks the closed-form K and the quadrature.
    let gb = ell.integrate(200, 400, |p, _| ell.gauss(p));
    assert!((gb / (4.0 * PI) - 1.0).abs() < 1e-12, "Gauss-Bonnet {gb}");
    // Closed-form H against 2H = ∇·n (4th-order FD of the unit normal field).
    let mut rng = Rng(5);
    for _ in 0..20 {
        let u = Vec3::new(rng.next(), rng.next(), rng.next()).normalize();
        let p = ell.point(&u);
        let h = 1e-3;
        let mut div = 0.0;
        for d in 0..3 {
            let mut e = Vec3::zeros();
            e[d] = h;
            let nd = |s: f64| ell.normal(&(p + s * e))[d];
            div += (-nd(2.0) + 8.0 * nd(1.0) - 8.0 * nd(-1.0) + nd(-2.0)) / (12.0 * h);
        }
        assert!((div - 2.0 * ell.mean(&p)).abs() < 1e-9, "H mismatch at {p}");
    }
    // Surface Laplacian of harmonics on the unit sphere, with a non-trivial radial
    // extension (homogeneous harmonic polynomials r^l Y_l): Δ_s Y_l = −l(l+1) Y_l.
    let y2 = |q: Vec3| 1.5 * q.z * q.z - 0.5 * q.norm_squared();
    let y3 = |q: Vec3| q.x * q.y * q.z;
    for _ in 0..10 {
        let u = Vec3::new(rng.next(), rng.next(), rng.next()).normalize();
        let l2 = surface_laplacian(y2, &u, &u, 2.0);
        let l3 = surface_laplacian(y3, &u, &u, 2.0);
        assert!((l2 + 6.0 * y2(u)).abs() < 1e-8, "{l2} vs {}", -6.0 * y2(u));
        assert!(
            (l3 + 12.0 * y3(u)).abs() < 1e-8,
            "{l3} vs {}",
            -12.0 * y3(u)
        );
    }
    // Unit sphere: E = 8π, and f_n = 0 though the extension of H is not constant.
    let sph = Ellipsoid { a: [1.0; 3] };
    assert!((sph.energy() / (8.0 * PI) - 1.0).abs() < 1e-13);
    let u = Vec3::new(0.3, -0.5, 0.8).normalize();
    assert!(sph.force_density(&u).abs() < 1e-8);
    // Force density against the variation of the quadrature energy: stretching axis d by
    // (1 + δ) moves x by δ a_d u_d e_d, so −dE/dδ = ∫ f_n (a_d u_d n_d) dA.
    for d in 0..3 {
        let de = 1e-4;
        let e_at = |s: f64| {
            let mut a = ELL_AXES;
            a[d] *= 1.0 + s * de;
            Ellipsoid { a }.energy()
        };
        let de_dd = (-e_at(2.0) + 8.0 * e_at(1.0) - 8.0 * e_at(-1.0) + e_at(-2.0)) / (12.0 * de);
        let work = ell.integrate(64, 128, |p, u| {
            ell.force_density(p) * ell.a[d] * u[d] * ell.normal(p)[d]
        });
        println!(
            "axis {d}: -dE/dδ = {:.10}, ∫ f_n δx·n dA = {work:.10}",
            -de_dd
        );
        assert!(
            (work + de_dd).abs() < 1e-6 * de_dd.abs().max(1.0),
            "axis {d}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Accuracy and convergence comparison
// ---------------------------------------------------------------------------------------

fn perturbed_sphere(level: u32, eps: f64, y: impl Fn(&Vec3) -> f64) -> Mesh {
    let mut m = icosphere(level).unwrap();
    for p in &mut m.positions {
        *p *= 1.0 + eps * y(p);
    }
    m
}

/// Nodal force densities `f_i = F_i / A_i` (κ = 1).
fn force_density(b: &Bending, m: &Mesh) -> Vec<Vec3> {
    let mut f = vec![Vec3::zeros(); m.n_vertices()];
    b.energy_and_forces(&m.positions, 1.0, &mut f);
    let a = dual_areas(m);
    f.iter().zip(&a).map(|(f, a)| f / *a).collect()
}

#[derive(Debug, Default, Clone, Copy)]
struct ModeErr {
    amp: f64,
    amp_c: f64,
    rms: f64,
    rms_lin: f64,
}

/// Response of a unit icosphere perturbed by `r = 1 + ε Y_l` against
/// `f_n = −ε (l−1) l (l+1) (l+2) Y_l`, with `n` taken radial:
/// * `amp`: relative error of the mode amplitude of `f(+ε)·n` (projection onto `Y_l` with the
///   dual areas of the unit icosphere);
/// * `amp_c`: the same for `(f(+ε) − f(−ε))/2`, which removes the O(ε²) terms of the
///   continuum response (for l = 2 these project onto `Y_2`, a relative O(ε) bias);
/// * `rms`: rms over vertices of `f(+ε)·n − f_n`, relative to max |f_n|;
/// * `rms_lin`: the same with the unperturbed-icosphere force subtracted.
fn mode_error(scheme: BendingScheme, level: u32, l: usize, y: &dyn Fn(&Vec3) -> f64) -> ModeErr {
    let eps = 1e-3;
    let m0 = icosphere(level).unwrap();
    let b = Bending::new(scheme, &m0.topology);
    let fp = force_density(&b, &perturbed_sphere(level, eps, y));
    let fm = force_density(&b, &perturbed_sphere(level, -eps, y));
    let f0 = force_density(&b, &m0);
    let a = dual_areas(&m0);
    let lf = ((l - 1) * l * (l + 1) * (l + 2)) as f64;
    let (mut num, mut num_c, mut den) = (0.0, 0.0, 0.0);
    let (mut se, mut se_lin, mut fmax) = (0.0, 0.0, 0.0f64);
    for (i, u) in m0.positions.iter().enumerate() {
        let yi = y(u);
        let fi = fp[i].dot(u);
        let exact = -eps * lf * yi;
        num += a[i] * fi * yi;
        num_c += a[i] * 0.5 * (fi - fm[i].dot(u)) * yi;
        den += a[i] * yi * yi;
        se += (fi - exact).powi(2);
        se_lin += (fi - f0[i].dot(u) - exact).powi(2);
        fmax = fmax.max(exact.abs());
    }
    let n = m0.n_vertices() as f64;
    ModeErr {
        amp: (num / den / (-eps * lf) - 1.0).abs(),
        amp_c: (num_c / den / (-eps * lf) - 1.0).abs(),
        rms: (se / n).sqrt() / fmax,
        rms_lin: (se_lin / n).sqrt() / fmax,
    }
}

#[derive(Debug, Default, Clone, Copy)]
struct Row {
    e_sphere: f64,
    e_ell: f64,
    e_spheroid: f64,
    f_rms: f64,
    f_max: f64,
    f_tan: f64,
    f_weak: f64,
    l2: ModeErr,
    l3: ModeErr,
    micros: f64,
}

fn measure(scheme: BendingScheme, level: u32, refs: &References) -> Row {
    let sphere = icosphere(level).unwrap();
    let ell_mesh = ellipsoid(level, ELL_AXES).unwrap();
    let spheroid = ellipsoid(level, SPHEROID_AXES).unwrap();
    let b = Bending::new(scheme, &sphere.topology);
    let rel = |e: f64, r: f64| (e - r).abs() / r;
    let mut row = Row {
        e_sphere: rel(b.energy(&sphere.positions), 8.0 * PI),
        e_ell: rel(b.energy(&ell_mesh.positions), refs.e_ell),
        e_spheroid: rel(b.energy(&spheroid.positions), refs.e_spheroid),
        ..Row::default()
    };
    let ell = Ellipsoid { a: ELL_AXES };
    let f = force_density(&b, &ell_mesh);
    let exact = &refs.fn_ell[(level - 2) as usize];
    let fmax = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (mut s2, mut t2) = (0.0, 0.0);
    for ((x, fi), fe) in ell_mesh.positions.iter().zip(&f).zip(exact) {
        let n = ell.normal(x);
        let fnrm = fi.dot(&n);
        let d = (fnrm - fe).abs() / fmax;
        s2 += d * d;
        row.f_max = row.f_max.max(d);
        t2 += ((fi - fnrm * n).norm() / fmax).powi(2);
    }
    let nv = ell_mesh.n_vertices() as f64;
    row.f_rms = (s2 / nv).sqrt();
    row.f_tan = (t2 / nv).sqrt();
    // Weak form: Σ_i F_i · v(x_i) against ∫ f_n v·n dA for the axis stretches v = x_d e_d.
    let mut forces = vec![Vec3::zeros(); ell_mesh.n_vertices()];
    b.energy_and_forces(&ell_mesh.positions, 1.0, &mut forces);
    let wmax = refs.work.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    for (d, w) in refs.work.iter().enumerate() {
        let wh: f64 = ell_mesh
            .positions
            .iter()
            .zip(&forces)
            .map(|(x, f)| x[d] * f[d])
            .sum();
        row.f_weak = row.f_weak.max((wh - w).abs() / wmax);
    }
    row.l2 = mode_error(scheme, level, 2, &|u| 1.5 * u.z * u.z - 0.5);
    row.l3 = mode_error(scheme, level, 3, &|u| u.x * u.y * u.z);
    // Cost per energy_and_forces call on the ellipsoid.
    let mut out = vec![Vec3::zeros(); ell_mesh.n_vertices()];
    let reps = (2_000_000 / ell_mesh.n_vertices()).max(5);
    let t0 = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..reps {
        acc += b.energy_and_forces(&ell_mesh.positions, 1.0, &mut out);
    }
    row.micros = t0.elapsed().as_secs_f64() * 1e6 / reps as f64;
    assert!(acc.is_finite());
    row
}

struct References {
    e_ell: f64,
    e_spheroid: f64,
    /// Analytic normal force density at the ellipsoid mesh vertices, per level 2..
    fn_ell: Vec<Vec<f64>>,
    /// `∫ f_n (x_d n_d) dA` on the ellipsoid for d = x, y, z.
    work: [f64; 3],
}

const LEVELS: [u32; 4] = [2, 3, 4, 5];

#[test]
fn bending_accuracy_table() {
    let t0 = std::time::Instant::now();
    let ell = Ellipsoid { a: ELL_AXES };
    let refs = References {
        e_ell: ell.energy(),
        e_spheroid: Ellipsoid { a: SPHEROID_AXES }.energy(),
        fn_ell: LEVELS
            .iter()
            .map(|&l| {
                let m = ellipsoid(l, ELL_AXES).unwrap();
                m.positions.iter().map(|x| ell.force_density(x)).collect()
            })
            .collect(),
        work: [0, 1, 2].map(|d| {
            ell.integrate(64, 128, |p, _| {
                ell.force_density(p) * p[d] * ell.normal(p)[d]
            })
        }),
    };
    println!(
        "analytic energies: ellipsoid {ELL_AXES:?} E/κ = {:.10}, spheroid {SPHEROID_AXES:?} \
         E/κ = {:.10}",
        refs.e_ell, refs.e_spheroid
    );
    let mut rows = Vec::new();
    for &level in &LEVELS {
        for scheme in SCHEMES {
            rows.push((level, scheme, measure(scheme, level, &refs)));
        }
    }
    let name = |s: BendingScheme| match s {
        BendingScheme::Cotangent => "cotangent",
        BendingScheme::Julicher => "julicher",
        BendingScheme::VoronoiCotangent => "voronoi_cotangent",
    };
    println!("\nRelative energy error |E_h − E|/E and cost of one energy_and_forces call");
    println!("| level | N | scheme | sphere | ellipsoid | spheroid | µs/call |");
    println!("|---|---|---|---|---|---|---|");
    for (level, s, r) in &rows {
        let n = 10 * 4usize.pow(*level) + 2;
        println!(
            "| {level} | {n} | {} | {:.2e} | {:.2e} | {:.2e} | {:.0} |",
            name(*s),
            r.e_sphere,
            r.e_ell,
            r.e_spheroid,
            r.micros
        );
    }
    println!("\nEllipsoid {ELL_AXES:?} force density, errors relative to max|f_n|");
    println!("(weak: max_d |Σ_i F_i·v_d(x_i) − ∫ f_n v_d·n dA| / max_d |…|, v_d = x_d e_d)");
    println!("| level | scheme | rms normal | max normal | rms tangential | weak |");
    println!("|---|---|---|---|---|---|");
    for (level, s, r) in &rows {
        println!(
            "| {level} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
            name(*s),
            r.f_rms,
            r.f_max,
            r.f_tan,
            r.f_weak
        );
    }
    println!("\nPerturbed sphere r = 1 + 1e-3 Y_l: mode amplitude rel. error, rms normal error / max|f_n|");
    println!("(amp ±ε: from (f(+ε) − f(−ε))/2; rms lin: unperturbed-icosphere force subtracted)");
    println!(
        "| level | scheme | l=2 amp | l=2 amp ±ε | l=2 rms | l=2 rms lin \
         | l=3 amp | l=3 amp ±ε | l=3 rms | l=3 rms lin |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (level, s, r) in &rows {
        println!(
            "| {level} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
            name(*s),
            r.l2.amp,
            r.l2.amp_c,
            r.l2.rms,
            r.l2.rms_lin,
            r.l3.amp,
            r.l3.amp_c,
            r.l3.rms,
            r.l3.rms_lin
        );
    }
    println!("\naccuracy table took {:.1} s", t0.elapsed().as_secs_f64());

    let get = |level: u32, scheme: BendingScheme| {
        rows.iter()
            .find(|(l, s, _)| *l == level && *s == scheme)
            .unwrap()
            .2
    };
    for scheme in SCHEMES {
        for w in LEVELS.windows(2) {
            let (c, f) = (get(w[0], scheme), get(w[1], scheme));
            // Both energies converge at second order (factor ≈ 4 per level measured).
            for (ec, ef, what) in [
                (c.e_sphere, f.e_sphere, "sphere"),
                (c.e_ell, f.e_ell, "ellipsoid"),
                (c.e_spheroid, f.e_spheroid, "spheroid"),
            ] {
                assert!(
                    ef < ec / 3.0,
                    "{scheme:?} {what} energy not converging: {ec} -> {ef}"
                );
            }
            // Weak force error and the l = 3 mode amplitude converge (≈ 4× per level).
            assert!(
                f.f_weak < c.f_weak / 2.5,
                "{scheme:?} weak force {} -> {}",
                c.f_weak,
                f.f_weak
            );
            assert!(
                f.l3.amp_c < c.l3.amp_c / 3.0,
                "{scheme:?} l=3 {} -> {}",
                c.l3.amp_c,
                f.l3.amp_c
            );
        }
        assert!(
            get(5, scheme).e_sphere < 5e-4,
            "{scheme:?}: E_sphere not → 8π"
        );
        for &level in &LEVELS {
            assert!(
                get(level, scheme).f_tan < 1e-2,
                "{scheme:?} tangential force at L{level}"
            );
        }
    }
    // The default (Jülicher) scheme: energy more accurate than the cotangent scheme on the
    // ellipsoid and spheroid at every level, and the l = 2 mode amplitude at level 3
    // (measured 4.4e-4 raw, 5.6e-4 with ±ε) below 2e-3.
    let default = BendingScheme::default();
    assert_eq!(default, BendingScheme::Julicher);
    for &level in &LEVELS {
        let (j, c) = (get(level, default), get(level, BendingScheme::Cotangent));
        assert!(j.e_ell < c.e_ell && j.e_spheroid < c.e_spheroid, "L{level}");
    }
    let l3 = get(3, default).l2;
    assert!(
        l3.amp < 2e-3 && l3.amp_c < 2e-3,
        "l=2 amplitude error at L3: {l3:?}"
    );
}
