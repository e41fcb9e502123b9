//! A no-slip plane wall: Blake's (1971) image system for the Stokeslet.
//!
//! With the wall at `y = p` and a point force `F` (κ/a) at `x₀` in the fluid, a height
//! `h = |x₀,y − p|` from the wall, the velocity at `x` (κ/(η a²), η = 1) is the free
//! Stokeslet plus the image part
//!
//! ```text
//! u_i = (1/8π) F_j [ S_ij(r) − S_ij(R) + 2h M_jk ∂_{R_k} Φ_i(R) ],
//! S_ij(r) = δ_ij/r + r_i r_j/r³,   Φ_i(R) = h R_i/R³ − δ_in/R − R_i R_n/R³,
//! ```
//!
//! with `r = x − x₀`, `R = x − x₀*` from the mirror image `x₀*` of the source in the wall,
//! `n` the wall normal's axis (measured into the fluid) and `M = diag(1, −1, 1)` in the
//! wall's frame (parallel components kept, the normal one reversed). The image part
//! (the image Stokeslet, the Stokeslet doublet and the source dipole) cancels the free
//! Stokeslet on the wall, so the velocity vanishes there, and it is smooth wherever the
//! source and the target are away from the wall.

use super::kernel::PREFACTOR;
use crate::mesh::Vec3;
use crate::wall::Wall;
use rayon::prelude::*;

/// Targets per rayon work item (fixed, so results do not depend on the thread count).
const TARGET_CHUNK: usize = 32;

/// The image part of the velocity at `target` of the point force `force` at `source`
/// (κ/(η a²)); add the free Stokeslet for the whole velocity.
pub fn image_velocity(wall: &Wall, target: &Vec3, source: &Vec3, force: &Vec3) -> Vec3 {
    let (x, y, f) = (
        wall.local(target),
        wall.local(source),
        wall.reflect_normal(force),
    );
    wall.reflect_normal(&image_in_frame(&x, &y, &f))
}

/// Independent accumulators per target: the lanes LLVM vectorises the source loop over.
const LANES: usize = 8;

/// `u_i += Σ_j image(targets_i, sources_j) forces_j` for every target: the image part
/// of the point sum, in a fixed source order and lane split per target (results do not
/// depend on the thread count).
pub fn add_image_sum(
    wall: &Wall,
    targets: &[Vec3],
    sources: &[Vec3],
    forces: &[Vec3],
    u: &mut [Vec3],
) {
    assert_eq!(sources.len(), forces.len());
    assert_eq!(targets.len(), u.len());
    let framed = FramedSources::new(wall, sources, forces);
    u.par_chunks_mut(TARGET_CHUNK)
        .zip(targets.par_chunks(TARGET_CHUNK))
        .for_each(|(u_chunk, t_chunk)| {
            for (ui, t) in u_chunk.iter_mut().zip(t_chunk) {
                *ui += wall.reflect_normal(&framed.sum_at(&wall.local(t)));
            }
        });
}

/// Sources and forces in the wall's frame, as arrays padded to whole lanes with zero
/// forces (at height 1, which keeps every distance to a target in the fluid nonzero).
struct FramedSources {
    position: [Vec<f64>; 3],
    force: [Vec<f64>; 3],
}

impl FramedSources {
    fn new(wall: &Wall, sources: &[Vec3], forces: &[Vec3]) -> Self {
        let padded = sources.len().div_ceil(LANES) * LANES;
        let mut position = [vec![0.0; padded], vec![1.0; padded], vec![0.0; padded]];
        let mut force = [vec![0.0; padded], vec![0.0; padded], vec![0.0; padded]];
        for (j, (s, f)) in sources.iter().zip(forces).enumerate() {
            let (y, g) = (wall.local(s), wall.reflect_normal(f));
            for k in 0..3 {
                position[k][j] = y[k];
                force[k][j] = g[k];
            }
        }
        Self { position, force }
    }

    /// `Σ_j` of the image velocity at `x` (wall frame) over every source, [`LANES`]
    /// sources at a time in straight-line lane arithmetic (what LLVM turns into SIMD).
    fn sum_at(&self, x: &Vec3) -> Vec3 {
        type Lanes = [f64; LANES];
        let lanes =
            |c: &[f64], j: usize| -> Lanes { c[j..j + LANES].try_into().expect("whole lanes") };
        let mut acc = [[0.0; LANES]; 3];
        for j in (0..self.position[0].len()).step_by(LANES) {
            let [yx, yy, yz] = [0, 1, 2].map(|k| lanes(&self.position[k], j));
            let [fx, fy, fz] = [0, 1, 2].map(|k| lanes(&self.force[k], j));
            for l in 0..LANES {
                let u = image_components(
                    [x.x, x.y, x.z],
                    [yx[l], yy[l], yz[l]],
                    [fx[l], fy[l], fz[l]],
                );
                acc[0][l] += u[0];
                acc[1][l] += u[1];
                acc[2][l] += u[2];
            }
        }
        Vec3::from(acc.map(|a| a.iter().sum::<f64>()))
    }
}

/// The coarsest level `d ≤ depth` of the membranes' hierarchies on which the images may
/// be summed ([`crate::stokes::SingleLayer::use_wall`]) for a largest error of about
/// `tolerance` relative to the largest image velocity; 0 (every vertex) if none.
///
/// Restricting the forces and interpolating the velocities `d` levels down, where the
/// mean edge is `2^d h`, errs by about `((2^d h)/D)²` with `D = 2 z_min` the smallest
/// distance from a vertex to an image source, `z_min` the lowest vertex height (a):
/// measured on a level-3 sphere (test `coarse_images_converge_with_the_height_above_the_wall`)
/// the error is 1.1–1.3 times the model at a centre height of 6 a and far below it
/// nearer the wall (23–27× at 1.5 a), so the choice errs on the side of accuracy.
pub fn image_level(mean_edge: f64, min_height: f64, depth: usize, tolerance: f64) -> usize {
    let distance = 2.0 * min_height.max(0.0);
    (1..=depth)
        .rev()
        .find(|&d| {
            let edge = mean_edge * 2f64.powi(d as i32);
            (edge / distance).powi(2) <= tolerance
        })
        .unwrap_or(0)
}

/// The image part in the wall's frame (wall `y = 0`, fluid at `y > 0`, source height
/// `h = y.y`): `(1/8π)[−S(R) f + 2h T(R) M f]` with `T_ik = ∂_k Φ_i`.
fn image_in_frame(x: &Vec3, y: &Vec3, f: &Vec3) -> Vec3 {
    let u = image_components([x.x, x.y, x.z], [y.x, y.y, y.z], [f.x, f.y, f.z]);
    Vec3::new(u[0], u[1], u[2])
}

/// [`image_in_frame`] on plain arrays (what the lanes of [`FramedSources::sum_at`] run).
#[inline(always)]
fn image_components(x: [f64; 3], y: [f64; 3], f: [f64; 3]) -> [f64; 3] {
    let h = y[1];
    let r = [x[0] - y[0], x[1] + h, x[2] - y[2]];
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let inv = 1.0 / r2.sqrt();
    let inv3 = inv * inv * inv;
    let inv5 = inv3 * inv * inv;
    // g = M f, the force with its normal component reversed
    let rf = r[0] * f[0] + r[1] * f[1] + r[2] * f[2];
    let rg = rf - 2.0 * r[1] * f[1];
    let rn = r[1];
    // −S(R) f + 2h T(R) g with
    // T g = h (g/R³ − 3 R (R·g)/R⁵) + e_n (R·g)/R³ − (g R_n + R g_n)/R³ + 3 R R_n (R·g)/R⁵:
    // per component, c_r multiplies R_k, c_g multiplies g_k
    let c_r = -rf * inv3 + 2.0 * h * (-3.0 * h * rg * inv5 + f[1] * inv3 + 3.0 * rn * rg * inv5);
    let c_g = 2.0 * h * (h * inv3 - rn * inv3);
    let normal = 2.0 * h * rg * inv3;
    [
        (-f[0] * inv + c_r * r[0] + c_g * f[0]) * PREFACTOR,
        (-f[1] * inv + c_r * r[1] - c_g * f[1] + normal) * PREFACTOR,
        (-f[2] * inv + c_r * r[2] + c_g * f[2]) * PREFACTOR,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stokes::stokeslet;
    use crate::wall::Wall;

    fn free(x: &Vec3, y: &Vec3, f: &Vec3) -> Vec3 {
        stokeslet(x - y) * f
    }

    fn blake(wall: &Wall, x: &Vec3, y: &Vec3, f: &Vec3) -> Vec3 {
        free(x, y, f) + image_velocity(wall, x, y, f)
    }

    const FORCES: [Vec3; 3] = [
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.3, -0.7, 0.4),
    ];

    #[test]
    fn the_velocity_vanishes_on_the_wall() {
        for wall in [Wall::new(-1.5, true), Wall::new(2.0, false)] {
            let source = Vec3::new(0.2, wall.position + wall.fluid_side * 0.8, -0.3);
            let mut worst: f64 = 0.0;
            for f in &FORCES {
                for k in 0..50 {
                    let s = k as f64 * 0.37;
                    let x = Vec3::new(3.0 * s.sin(), wall.position, 2.0 * (1.3 * s).cos());
                    let u = blake(&wall, &x, &source, f);
                    worst = worst.max(u.norm() / free(&x, &source, f).norm());
                }
            }
            println!(
                "wall at {}: largest |u| on the wall / free-space |u|: {worst:.1e}",
                wall.position
            );
            assert!(worst < 1e-13, "{worst}");
        }
    }

    #[test]
    fn the_image_at_the_source_gives_a_far_spheres_leading_mobility_corrections() {
        // Faxén: a sphere of radius a at height h moves at F/(6π a) (1 + 6π a G_image(x₀, x₀))
        // to leading order in a/h: 1 − (9/16) a/h parallel, 1 − (9/8) a/h normal
        let wall = Wall::new(0.0, true);
        for h in [5.0, 10.0, 20.0] {
            let x0 = Vec3::new(0.4, h, -1.0);
            let six_pi = 6.0 * std::f64::consts::PI;
            let parallel = six_pi * image_velocity(&wall, &x0, &x0, &Vec3::new(1.0, 0.0, 0.0)).x;
            let normal = six_pi * image_velocity(&wall, &x0, &x0, &Vec3::new(0.0, 1.0, 0.0)).y;
            println!("h = {h}: 6πa G_image = {parallel:.6} (parallel), {normal:.6} (normal)");
            assert!((parallel + 9.0 / 16.0 / h).abs() < 1e-14);
            assert!((normal + 9.0 / 8.0 / h).abs() < 1e-14);
        }
    }

    #[test]
    fn the_wall_tensor_is_symmetric_and_divergence_free() {
        let wall = Wall::new(0.5, true);
        let (x, y) = (Vec3::new(0.3, 1.7, 0.2), Vec3::new(-0.4, 1.1, 0.9));
        // reciprocity: G_ij(x, y) = G_ji(y, x)
        for (i, ei) in FORCES[..2]
            .iter()
            .chain([Vec3::new(0.0, 0.0, 1.0)].iter())
            .enumerate()
        {
            for (j, ej) in FORCES[..2]
                .iter()
                .chain([Vec3::new(0.0, 0.0, 1.0)].iter())
                .enumerate()
            {
                let gij = blake(&wall, &x, &y, ej).dot(ei);
                let gji = blake(&wall, &y, &x, ei).dot(ej);
                assert!((gij - gji).abs() < 1e-14, "G_{i}{j}: {gij} against {gji}");
            }
        }
        // ∇·u = 0 by central differences (error O(δ²))
        let delta = 1e-4;
        for f in &FORCES {
            let div: f64 = (0..3)
                .map(|k| {
                    let mut e = Vec3::zeros();
                    e[k] = delta;
                    (image_velocity(&wall, &(x + e), &y, f)
                        - image_velocity(&wall, &(x - e), &y, f))[k]
                        / (2.0 * delta)
                })
                .sum();
            assert!(div.abs() < 1e-8, "{div}");
        }
    }

    #[test]
    fn the_sum_adds_one_image_per_source() {
        let wall = Wall::new(-2.0, true);
        let sources: Vec<Vec3> = (0..40)
            .map(|k| Vec3::new(k as f64 * 0.1, 0.5, 0.0))
            .collect();
        let forces: Vec<Vec3> = (0..40).map(|k| FORCES[k % 3]).collect();
        let targets: Vec<Vec3> = (0..70)
            .map(|k| Vec3::new(0.0, k as f64 * 0.05, 1.0))
            .collect();
        let mut u = vec![Vec3::new(1.0, 2.0, 3.0); targets.len()];
        add_image_sum(&wall, &targets, &sources, &forces, &mut u);
        for (t, ui) in targets.iter().zip(&u) {
            let direct = sources
                .iter()
                .zip(&forces)
                .fold(Vec3::new(1.0, 2.0, 3.0), |a, (s, f)| {
                    a + image_velocity(&wall, t, s, f)
                });
            assert!((ui - direct).norm() < 1e-13 * direct.norm());
        }
    }
}

#[cfg(test)]
mod level_tests {
    use super::*;
    use crate::mesh::icosphere;
    use crate::stokes::far::Hierarchy;
    use crate::wall::Wall;

    /// The images of a smooth force on a level-3 unit sphere, summed between the
    /// vertices one and two levels down, against the sum over every vertex pair: the
    /// largest error relative to the largest image velocity, for centre heights z, is
    /// within 1.5 times the model of [`image_level`].
    #[test]
    fn coarse_images_converge_with_the_height_above_the_wall() {
        let mesh = icosphere(3).unwrap();
        let edge = crate::mesh::geometry::Geometry::new(&mesh.topology, &mesh.positions).mean_edge;
        let h = Hierarchy::new(&mesh.topology, 2).unwrap();
        let wall = Wall::new(0.0, true);
        for z in [1.5, 2.0, 3.0, 4.0, 6.0] {
            let points: Vec<Vec3> = mesh
                .positions
                .iter()
                .map(|p| p + Vec3::new(0.0, z, 0.0))
                .collect();
            let forces: Vec<Vec3> = mesh
                .positions
                .iter()
                .map(|p| Vec3::new(1.0 + p.y, 0.5 * p.x, p.z * p.x) / points.len() as f64)
                .collect();
            let mut full = vec![Vec3::zeros(); points.len()];
            add_image_sum(&wall, &points, &points, &forces, &mut full);
            let scale = full.iter().map(|u| u.norm()).fold(0.0, f64::max);
            let mut errors = Vec::new();
            for d in 1..=2 {
                let (sources, f) = h.restricted(d, &points, &forces);
                let targets = &points[..h.vertices(d)];
                let mut u = vec![Vec3::zeros(); targets.len()];
                add_image_sum(&wall, targets, &sources, &f, &mut u);
                let fine = h.prolong(d, &u);
                let e = fine
                    .iter()
                    .zip(&full)
                    .map(|(a, b)| (a - b).norm())
                    .fold(0.0, f64::max);
                let model = (edge * 2f64.powi(d as i32) / (2.0 * (z - 1.0))).powi(2);
                errors.push((e / scale, model));
                assert!(
                    e / scale < 1.5 * model,
                    "z = {z}, d = {d}: {} against {model}",
                    e / scale
                );
            }
            println!(
                "z = {z}: relative error one level down {:.2e} (model {:.2e}), two levels down {:.2e} (model {:.2e})",
                errors[0].0, errors[0].1, errors[1].0, errors[1].1
            );
        }
    }
}
