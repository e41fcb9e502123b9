//! Single layer on spheres against exact results (physics.md §5).
use crate::common::{max_norm, orders, sphere};
use vesipair::mesh::Vec3;
use vesipair::stokes::{QuadratureOptions, SingleLayer, SurfaceRef};

fn single_layer(
    level: u32,
    options: &QuadratureOptions,
    density: impl Fn(Vec3) -> Vec3,
) -> (Vec<Vec3>, Vec<Vec3>) {
    let (m, g) = sphere(level);
    let op = SingleLayer::new(
        &[SurfaceRef {
            topology: &m.topology,
            positions: &m.positions,
            geometry: &g,
        }],
        options,
    );
    let forces: Vec<Vec3> = m
        .positions
        .iter()
        .zip(&g.vertex_areas)
        .map(|(x, a)| density(*x) * *a)
        .collect();
    let mut u = vec![Vec3::zeros(); forces.len()];
    op.apply(&forces, &mut u);
    (m.positions.clone(), u)
}

/// Relative max-norm and rms errors of `u` against `exact(x)` over the vertices.
fn rel_error(x: &[Vec3], u: &[Vec3], exact: impl Fn(Vec3) -> Vec3) -> (f64, f64) {
    let e: Vec<Vec3> = x.iter().map(|p| exact(*p)).collect();
    let diff: Vec<Vec3> = u.iter().zip(&e).map(|(a, b)| a - b).collect();
    let rms = (diff.iter().map(|d| d.norm_squared()).sum::<f64>()
        / e.iter().map(|d| d.norm_squared()).sum::<f64>())
    .sqrt();
    (max_norm(&diff) / max_norm(&e), rms)
}

fn convergence(
    name: &str,
    options: &QuadratureOptions,
    density: impl Fn(Vec3) -> Vec3 + Copy,
    exact: impl Fn(Vec3) -> Vec3 + Copy,
) -> Vec<f64> {
    let both: Vec<(f64, f64)> = (2..=4)
        .map(|level| {
            let (x, u) = single_layer(level, options, density);
            rel_error(&x, &u, exact)
        })
        .collect();
    let max: Vec<f64> = both.iter().map(|e| e.0).collect();
    let rms: Vec<f64> = both.iter().map(|e| e.1).collect();
    let fmt = |o: Vec<f64>| {
        o.iter()
            .map(|o| format!("{o:.2}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    println!("{name:<26} max L2 {:.2e} L3 {:.2e} L4 {:.2e} (orders {}) | rms L2 {:.2e} L3 {:.2e} L4 {:.2e} (orders {})", max[0], max[1], max[2], fmt(orders(&max)), rms[0], rms[1], rms[2], fmt(orders(&rms)));
    rms
}

#[test]
fn uniform_traction_gives_stokes_drag_velocity() {
    let c = Vec3::new(0.3, -1.0, 0.5);
    let errs = convergence(
        "S[c] = (2/3) c",
        &QuadratureOptions::default(),
        |_| c,
        |_| c * (2.0 / 3.0),
    );
    assert!(errs[1] < 5e-3, "L3 rms error {}", errs[1]);
    let o = orders(&errs);
    assert!(
        o.iter().all(|&o| o > 1.5),
        "second order expected, observed {o:?}"
    );
}

#[test]
fn normal_density_gives_no_flow() {
    // Without the subtraction this measures the raw quadrature error; with it the
    // normal part is removed identically, so check the raw operator converges.
    let raw = QuadratureOptions {
        subtract_normal: false,
        ..Default::default()
    };
    let errs: Vec<f64> = (2..=4)
        .map(|level| {
            let (x, u) = single_layer(level, &raw, |p| p.normalize());
            let _ = x;
            max_norm(&u)
        })
        .collect();
    println!(
        "S[n] = 0 (raw, max |u|)            L2 {:.3e}  L3 {:.3e}  L4 {:.3e}  orders {:?}",
        errs[0],
        errs[1],
        errs[2],
        orders(&errs)
    );
    assert!(errs[2] < errs[1] && errs[1] < errs[0]);
    assert!(errs[1] < 2e-2);
    let (_, u) = single_layer(3, &QuadratureOptions::default(), |p| p.normalize());
    println!("S[n] = 0 (with subtraction, L3)    max |u| {:.3e}  (exact sphere normals, so not zero by construction)", max_norm(&u));
    assert!(max_norm(&u) < 0.3 * errs[1]);
}

#[test]
fn strain_density_gives_strain_flow() {
    // E symmetric traceless: S[E·n] = E·x / 5
    let e = nalgebra::Matrix3::new(0.5, 0.3, 0.0, 0.3, -0.2, 0.1, 0.0, 0.1, -0.3);
    let errs = convergence(
        "S[E·n] = E·x/5",
        &QuadratureOptions::default(),
        |p| e * p.normalize(),
        |p| e * p / 5.0,
    );
    assert!(errs[1] < 1e-2 && errs[2] < 1e-2, "L3/L4 rms error {errs:?}");
    assert!(errs[2] < 0.5 * errs[0]);
}

/// Real spherical harmonic of degree l (zonal, m = 0) as a homogeneous polynomial
/// evaluated on the unit sphere, and its surface gradient.
fn zonal(l: usize, p: Vec3) -> (f64, Vec3) {
    let n = p.normalize();
    let z = n.z;
    let (y, dy) = match l {
        2 => (0.5 * (3.0 * z * z - 1.0), 3.0 * z),
        3 => (
            0.5 * (5.0 * z * z * z - 3.0 * z),
            0.5 * (15.0 * z * z - 3.0),
        ),
        _ => unreachable!("only l = 2, 3"),
    };
    // ∇_s Y = dY/dz · (e_z − n n_z)
    (y, (Vec3::z() - n * z) * dy)
}

#[test]
fn vector_spherical_harmonic_responses() {
    let options = QuadratureOptions::default();
    for l in [2usize, 3] {
        let lf = l as f64;
        let q = (2.0 * lf - 1.0) * (2.0 * lf + 1.0) * (2.0 * lf + 3.0);
        // traction Y_l n: u = 2l(l+1)/Q Y n + 3/Q ∇_s Y
        let errs = convergence(
            &format!("Y_{l} n response"),
            &options,
            |p| p.normalize() * zonal(l, p).0,
            |p| {
                let (y, gs) = zonal(l, p);
                p.normalize() * (2.0 * lf * (lf + 1.0) / q * y) + gs * (3.0 / q)
            },
        );
        assert!(
            errs[2] < 0.5 * errs[0] && errs[1] < 1.5e-2 && errs[2] < 1.5e-2,
            "l = {l}: {errs:?}"
        );
        // traction ∇_s Y_l: u = 3l(l+1)/Q Y n + (2l²+2l+3)/Q ∇_s Y
        let errs = convergence(
            &format!("grad_s Y_{l} response"),
            &options,
            |p| zonal(l, p).1,
            |p| {
                let (y, gs) = zonal(l, p);
                p.normalize() * (3.0 * lf * (lf + 1.0) / q * y)
                    + gs * ((2.0 * lf * lf + 2.0 * lf + 3.0) / q)
            },
        );
        assert!(
            errs[2] < 0.5 * errs[0] && errs[1] < 1.5e-2 && errs[2] < 1.5e-2,
            "l = {l}: {errs:?}"
        );
        // traction n × ∇_s Y_l: u = 1/(2l+1) n × ∇_s Y
        let errs = convergence(
            &format!("n x grad_s Y_{l} response"),
            &options,
            |p| p.normalize().cross(&zonal(l, p).1),
            |p| p.normalize().cross(&zonal(l, p).1) / (2.0 * lf + 1.0),
        );
        assert!(
            errs[2] < 0.5 * errs[0] && errs[1] < 1.5e-2 && errs[2] < 1.5e-2,
            "l = {l}: {errs:?}"
        );
    }
}

/// Velocity on the level-3 unit sphere from a copy of it shifted by `shift`, whose vertex
/// `j` carries the nodal force `force(j, geometry of the copy)`.
fn velocity_from_shifted_sphere(
    shift: Vec3,
    force: impl Fn(usize, &vesipair::mesh::geometry::Geometry) -> Vec3,
    options: &QuadratureOptions,
) -> Vec<Vec3> {
    let (m, g) = sphere(3);
    let n = m.n_vertices();
    let pos_b: Vec<Vec3> = m.positions.iter().map(|p| p + shift).collect();
    let g_b = vesipair::mesh::geometry::Geometry::new(&m.topology, &pos_b);
    let surfaces = [
        SurfaceRef {
            topology: &m.topology,
            positions: &m.positions,
            geometry: &g,
        },
        SurfaceRef {
            topology: &m.topology,
            positions: &pos_b,
            geometry: &g_b,
        },
    ];
    let op = SingleLayer::new(&surfaces, options);
    let mut forces = vec![Vec3::zeros(); 2 * n];
    for j in 0..n {
        forces[n + j] = force(j, &g_b);
    }
    let mut u = vec![Vec3::zeros(); 2 * n];
    op.apply(&forces, &mut u);
    u.truncate(n);
    u
}

#[test]
fn near_singular_rule_recovers_flow_of_nearby_sphere() {
    // Sphere B carries a uniform traction c. Reference: the same polyhedral geometry with
    // every source triangle integrated by the finest subdivided rule. The exact flow of
    // a true sphere (Stokeslet plus degenerate quadrupole) is printed for comparison.
    let c = Vec3::new(0.2, 1.0, -0.4);
    for gap in [0.1, 0.03, 0.01] {
        let shift = Vec3::new(2.0 + gap, 0.0, 0.0);
        let velocity = |options: &QuadratureOptions| {
            velocity_from_shifted_sphere(shift, |j, g_b| c * g_b.vertex_areas[j], options)
        };
        let reference = velocity(&QuadratureOptions {
            near_field_edges: 1e3,
            max_subdivision: 6,
            ..Default::default()
        });
        let scale = max_norm(&reference);
        let err = |u: &[Vec3]| {
            u.iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max)
                / scale
        };
        let point = err(&velocity(&QuadratureOptions {
            near_field_edges: 0.0,
            ..Default::default()
        }));
        let near = err(&velocity(&QuadratureOptions::default()));
        println!("sphere {gap} a away (L3, h = 0.15): point rule error {point:.3e}, near-singular rule {near:.3e}");
        assert!(near < 3e-3, "gap {gap}: near-singular error {near}");
        if gap <= 0.03 {
            assert!(
                near < 0.2 * point,
                "gap {gap}: near-singular rule must beat the point rule by 5x"
            );
        }
    }
}

/// The adaptive near-singular rule against its own refinement, between level-3 spheres
/// at gaps of a tenth and 0.3 % of a mean edge h: the error falls as the subdivision
/// ratio (a piece's distance over its size) grows, and a depth limit shows where the
/// rule stops converging (pieces cannot shrink below `2^-depth` of an edge). Reference:
/// ratio 16, depth 12. The full study is `examples/near_contact_quadrature.rs`.
#[test]
fn the_near_singular_rule_converges_with_its_subdivision_ratio() {
    let (m, g) = sphere(3);
    let h = g.mean_edge;
    let traction = Vec3::new(0.2, 1.0, -0.4);
    let velocity = |gap: f64, ratio: f64, depth: u32| {
        let options = QuadratureOptions {
            subdivision_ratio: ratio,
            max_subdivision: depth,
            ..Default::default()
        };
        let force = |j: usize, g_b: &vesipair::mesh::geometry::Geometry| {
            let cos_theta = m.positions[j].x;
            (traction + g_b.vertex_normals[j] * (3.0 * cos_theta)) * g_b.vertex_areas[j]
        };
        velocity_from_shifted_sphere(Vec3::new(2.0 + gap, 0.0, 0.0), force, &options)
    };
    let error = |u: &[Vec3], reference: &[Vec3]| {
        let diff: Vec<Vec3> = u.iter().zip(reference).map(|(a, b)| a - b).collect();
        max_norm(&diff) / max_norm(reference)
    };
    for gap_edges in [0.1, 0.003] {
        let gap = gap_edges * h;
        let reference = velocity(gap, 16.0, 12);
        let by_ratio: Vec<f64> = [1.0, 2.0, 4.0]
            .iter()
            .map(|&r| error(&velocity(gap, r, 12), &reference))
            .collect();
        let order: Vec<f64> = orders(&by_ratio);
        println!(
            "spheres {gap_edges} h apart: near-singular error at ratio 1, 2, 4 (depth 12): {:.2e} {:.2e} {:.2e}; observed order in the ratio {:.2} {:.2}",
            by_ratio[0], by_ratio[1], by_ratio[2], order[0], order[1]
        );
        assert!(
            by_ratio[0] > by_ratio[1] && by_ratio[1] > by_ratio[2],
            "the error must fall with the ratio: {by_ratio:?}"
        );
        assert!(order.iter().all(|&p| p > 1.5), "observed orders {order:?}");
        assert!(by_ratio[1] < 1e-4, "default ratio: error {}", by_ratio[1]);
        let shallow = error(&velocity(gap, 2.0, 3), &reference);
        let deep = error(&velocity(gap, 2.0, 8), &reference);
        println!("  ratio 2: depth 3 error {shallow:.2e}, depth 8 error {deep:.2e}");
        if gap_edges < 0.01 {
            // pieces of 1/8 edge cannot resolve a gap of 0.003 edges
            assert!(
                shallow > 10.0 * deep,
                "depth 3 {shallow:.2e}, depth 8 {deep:.2e}"
            );
        } else {
            assert!(
                shallow < 2.0 * deep,
                "depth 3 {shallow:.2e}, depth 8 {deep:.2e}"
            );
        }
    }
}

/// The short-range part of the single layer (`SingleLayer::local_part`, the operator of
/// the semi-implicit step) against the full operator on a level-3 sphere: on a normal
/// force varying on the mesh scale (wavelengths 2–6 mean edges) it must be within 60 % rms
/// of the full operator (measured 31–49 %: the quality of a preconditioner, which is all
/// the semi-implicit step needs of it), and several times better than on a smooth force
/// (wavelength 4 a; measured 240 %), where the far field it drops dominates.
#[test]
fn the_local_part_reproduces_the_operator_on_mesh_scale_forces() {
    let (m, g) = sphere(3);
    let op = SingleLayer::new(
        &[SurfaceRef {
            topology: &m.topology,
            positions: &m.positions,
            geometry: &g,
        }],
        &QuadratureOptions::default(),
    );
    let h = g.mean_edge;
    let local = op.local_part(3.0 * h);
    let error = |wavelength: f64| {
        let k = 2.0 * std::f64::consts::PI / wavelength;
        let forces: Vec<Vec3> = m
            .positions
            .iter()
            .zip(&g.vertex_normals)
            .zip(&g.vertex_areas)
            .map(|((x, n), a)| n * ((k * x.x).cos() * (k * x.y).cos() * (k * x.z).cos() * a))
            .collect();
        let (mut full, mut near) = (
            vec![Vec3::zeros(); forces.len()],
            vec![Vec3::zeros(); forces.len()],
        );
        op.apply(&forces, &mut full);
        local.apply(&forces, &mut near);
        let num: f64 = full
            .iter()
            .zip(&near)
            .map(|(a, b)| (a - b).norm_squared())
            .sum();
        let den: f64 = full.iter().map(|a| a.norm_squared()).sum();
        (num / den).sqrt()
    };
    let mut fine: f64 = 0.0;
    for w in [2.0, 3.0, 6.0] {
        let e = error(w * h);
        println!("local part: wavelength {w} h: rms error {e:.3}");
        fine = fine.max(e);
    }
    let smooth = error(4.0);
    println!(
        "local part ({} blocks for {} vertices): rms error at most {fine:.3} at wavelengths 2–6 h, {smooth:.3} at wavelength 4 a",
        local.blocks(),
        m.positions.len()
    );
    assert!(fine < 0.6, "mesh-scale force: rms error {fine:.3}");
    assert!(
        smooth > 3.0 * fine,
        "the local part is as good on smooth forces ({smooth:.3})"
    );
}

/// The far coupling (forces gathered onto the next coarser icosphere level, the first
/// moment restored) against the full vertex rule between two level-3 prolate spheroids
/// (a = 1.2, b = c = 0.9) carrying their bending forces, side by side along x at centre
/// distances 3–20: its error relative to the coupling itself falls off with distance
/// (observed order printed), and the estimate from one and two levels down (what the
/// solver's error budget uses) stays within a factor 3 of the measured error.
#[test]
fn the_far_coupling_and_its_error_estimate_against_the_full_sum() {
    use vesipair::membrane::bending::{Bending, BendingScheme};
    use vesipair::stokes::far::Hierarchy;
    let m = vesipair::mesh::ellipsoid(3, [1.2, 0.9, 0.9]).expect("mesh");
    let n = m.n_vertices();
    let bending = Bending::new(BendingScheme::Julicher, &m.topology);
    let mut f = vec![Vec3::zeros(); n];
    bending.energy_and_forces(&m.positions, 1.0, &mut f);
    let h = Hierarchy::new(&m.topology, 2).expect("icosphere levels");
    let hierarchies = [h.clone(), h];
    let mut relative = Vec::new();
    let distances = [3.0, 4.0, 6.0, 10.0, 20.0];
    for x in distances {
        // the second one rotated by 90° about z, so that the pair is not symmetric
        let pa: Vec<Vec3> = m
            .positions
            .iter()
            .map(|p| p - Vec3::new(x / 2.0, 0.0, 0.0))
            .collect();
        let pb: Vec<Vec3> = m
            .positions
            .iter()
            .map(|p| Vec3::new(-p.y, p.x, p.z) + Vec3::new(x / 2.0, 0.3, 0.0))
            .collect();
        let fb: Vec<Vec3> = f.iter().map(|p| Vec3::new(-p.y, p.x, p.z)).collect();
        let forces: Vec<Vec3> = f.iter().chain(fb.iter()).copied().collect();
        let ga = vesipair::mesh::geometry::Geometry::new(&m.topology, &pa);
        let gb = vesipair::mesh::geometry::Geometry::new(&m.topology, &pb);
        let surfaces = [
            SurfaceRef {
                topology: &m.topology,
                positions: &pa,
                geometry: &ga,
            },
            SurfaceRef {
                topology: &m.topology,
                positions: &pb,
                geometry: &gb,
            },
        ];
        let options = QuadratureOptions::default();
        let full = SingleLayer::new(&surfaces, &options);
        let mut far = SingleLayer::new(&surfaces, &options);
        far.use_far_coupling(&hierarchies);
        let (mut u_full, mut u_far) = (vec![Vec3::zeros(); 2 * n], vec![Vec3::zeros(); 2 * n]);
        full.apply(&forces, &mut u_full);
        far.apply(&forces, &mut u_far);
        // the coupling alone: the full result minus each membrane on its own
        let mut own = Vec::new();
        for s in 0..2 {
            let alone = SingleLayer::new(&surfaces[s..s + 1], &options);
            let mut u = vec![Vec3::zeros(); n];
            alone.apply(&forces[s * n..(s + 1) * n], &mut u);
            own.extend(u);
        }
        let coupling = u_full
            .iter()
            .zip(&own)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        let error = u_full
            .iter()
            .zip(&u_far)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        let estimate = full
            .far_coupling_error(&hierarchies, &forces)
            .expect("levels");
        println!(
            "centres {x:4.1} a apart: coupling {coupling:.3e}, far-coupling error {error:.3e} ({:.2e} of it), estimate {estimate:.3e} ({:.2}× the error)",
            error / coupling,
            estimate / error
        );
        assert!(
            estimate > error / 3.0 && estimate < 3.0 * error,
            "{x} a: estimate {estimate:.3e} against error {error:.3e}"
        );
        relative.push(error / coupling);
    }
    for k in 1..relative.len() {
        let order = (relative[k - 1] / relative[k]).ln() / (distances[k] / distances[k - 1]).ln();
        println!(
            "relative error order {:.2} between {} and {} a",
            order,
            distances[k - 1],
            distances[k]
        );
        assert!(
            relative[k] < relative[k - 1],
            "the relative error must fall with distance"
        );
    }
    assert!(
        relative[3] < 3e-3,
        "at 10 a: {:.3e} of the coupling",
        relative[3]
    );
}

/// The exterior velocity of a unit sphere carrying the traction `E·n` (E symmetric,
/// traceless; η = 1): a stresslet and its Laplacian,
/// `u = −(4π/3) E_jk ∂_k G_ij − (2π/15) E_jk ∂_k ∇²G_ij
///    = force_dipole_velocity(x, 4πE/3) + E x/(5r⁵) − x (xᵀE x)/(2r⁷)`,
/// which is `E·x/5` on the sphere.
fn sphere_strain_exterior(strain: &nalgebra::Matrix3<f64>, x: Vec3) -> Vec3 {
    let r = x.norm();
    let d = strain * (4.0 * std::f64::consts::PI / 3.0);
    vesipair::stokes::far::force_dipole_velocity(x, &d) + strain * x / (5.0 * r.powi(5))
        - x * (x.dot(&(strain * x)) / (2.0 * r.powi(7)))
}

/// Nodal forces `F_j = ∫_S f φ_j dA` of the traction `f` on the unit sphere, through the
/// flat triangles mapped radially onto it (16 sub-triangles per face, 3 points each).
fn galerkin_forces(
    topology: &vesipair::mesh::Topology,
    positions: &[Vec3],
    traction: impl Fn(Vec3) -> Vec3,
) -> Vec<Vec3> {
    let mut forces = vec![Vec3::zeros(); positions.len()];
    let n = 4;
    for face in &topology.faces {
        let c = face.map(|v| positions[v]);
        let normal = (c[1] - c[0]).cross(&(c[2] - c[0]));
        let sub_area = 0.5 * normal.norm() / (n * n) as f64;
        let unit = normal.normalize();
        let mut add = |b: [f64; 3], w: f64| {
            let y = c[0] * b[0] + c[1] * b[1] + c[2] * b[2];
            // radial map onto the sphere: dA_S = (y·n_f)/|y|³ dA
            let jacobian = y.dot(&unit) / y.norm().powi(3);
            let f = traction(y.normalize()) * (w * jacobian);
            for k in 0..3 {
                forces[face[k]] += f * b[k];
            }
        };
        for i in 0..n {
            for j in 0..n - i {
                let corner = |a: f64, b: f64| [a / n as f64, b / n as f64];
                let tris = [
                    [
                        corner(i as f64, j as f64),
                        corner(i as f64 + 1.0, j as f64),
                        corner(i as f64, j as f64 + 1.0),
                    ],
                    [
                        corner(i as f64 + 1.0, j as f64),
                        corner(i as f64 + 1.0, j as f64 + 1.0),
                        corner(i as f64, j as f64 + 1.0),
                    ],
                ];
                let count = if i + j + 1 < n { 2 } else { 1 };
                for t in &tris[..count] {
                    for (p, q) in [
                        (2.0 / 3.0, 1.0 / 6.0),
                        (1.0 / 6.0, 2.0 / 3.0),
                        (1.0 / 6.0, 1.0 / 6.0),
                    ] {
                        let s = t[0][0] + p * (t[1][0] - t[0][0]) + q * (t[2][0] - t[0][0]);
                        let u = t[0][1] + p * (t[1][1] - t[0][1]) + q * (t[2][1] - t[0][1]);
                        add([1.0 - s - u, s, u], sub_area / 3.0);
                    }
                }
            }
        }
    }
    forces
}

/// The velocity one membrane induces on another, through the solver's own coupling
/// (vertex rule beyond `near_field_edges`, adaptive rule within), against the exact
/// exterior field of a sphere: second order for sampled and for Galerkin nodal forces
/// of the traction `E·n`, also on a mesh the flow has carried round (a twist of 1 rad
/// per unit z about z), and for the exact discrete tension force `−∂A/∂x_j` of a unit
/// tension, whose exterior field vanishes. Targets: a level-3 unit sphere 0.64 a away (centre distance 2.64 a).
/// Both placements of the nodal forces ([`CouplingPoints`]) are measured.
#[test]
fn the_coupling_converges_to_the_exterior_field_of_a_sphere() {
    use vesipair::stokes::CouplingPoints;
    let strain = nalgebra::Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    // the formula is the single layer on the sphere itself
    let x = Vec3::new(0.3, -0.5, 0.2).normalize();
    assert!((sphere_strain_exterior(&strain, x) - strain * x / 5.0).norm() < 1e-12);
    let (target, target_geometry) = sphere(3);
    let shift = Vec3::new(2.5, 0.8, 0.3);
    let target_positions: Vec<Vec3> = target.positions.iter().map(|p| p + shift).collect();
    let exact: Vec<Vec3> = target_positions
        .iter()
        .map(|x| sphere_strain_exterior(&strain, *x))
        .collect();
    let n = target_positions.len();
    let cases = [0.0, 1.0].into_iter().flat_map(|twist| {
        ["sampled", "Galerkin", "tension"]
            .into_iter()
            .flat_map(move |kind| {
                [CouplingPoints::Vertex, CouplingPoints::HatCentroid]
                    .into_iter()
                    .map(move |points| (twist, kind, points))
            })
    });
    for (twist, kind, points) in cases {
        let errors: Vec<f64> = (2..=4)
            .map(|level| {
                let (mut source, _) = sphere(level);
                for p in &mut source.positions {
                    let (s, c) = (twist * p.z).sin_cos();
                    *p = Vec3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z);
                }
                let g =
                    vesipair::mesh::geometry::Geometry::new(&source.topology, &source.positions);
                let traction = |y: Vec3| strain * y;
                let mut forces = vec![Vec3::zeros(); n];
                match kind {
                    "sampled" => forces.extend(
                        source
                            .positions
                            .iter()
                            .zip(&g.vertex_areas)
                            .map(|(p, a)| traction(p.normalize()) * *a),
                    ),
                    "Galerkin" => forces.extend(galerkin_forces(
                        &source.topology,
                        &source.positions,
                        traction,
                    )),
                    _ => {
                        forces.resize(n + source.positions.len(), Vec3::zeros());
                        let faces = source.topology.faces.iter().zip(&g.face_area_gradients);
                        for (face, gradients) in faces {
                            for k in 0..3 {
                                forces[n + face[k]] -= gradients[k];
                            }
                        }
                    }
                }
                let op = SingleLayer::new(
                    &[
                        SurfaceRef {
                            topology: &target.topology,
                            positions: &target_positions,
                            geometry: &target_geometry,
                        },
                        SurfaceRef {
                            topology: &source.topology,
                            positions: &source.positions,
                            geometry: &g,
                        },
                    ],
                    &QuadratureOptions {
                        coupling_points: points,
                        ..Default::default()
                    },
                );
                let mut u = vec![Vec3::zeros(); forces.len()];
                op.apply(&forces, &mut u);
                if kind == "tension" {
                    // absolute: the velocity scale of a unit tension on a unit sphere is 1
                    return max_norm(&u[..n]);
                }
                let diff: Vec<Vec3> = u[..n].iter().zip(&exact).map(|(a, b)| a - b).collect();
                max_norm(&diff) / max_norm(&exact)
            })
            .collect();
        let observed = orders(&errors);
        println!(
                "coupling at the {points:?} points, twist {twist} rad, {kind} forces: error at levels 2-4 {}, observed order {observed:.2?}",
                errors.iter().map(|e| format!("{e:.2e}")).collect::<Vec<_>>().join(" / ")
            );
        assert!(
            observed[1] > 1.8,
            "{points:?}, {kind}, twist {twist}: orders {observed:?}"
        );
        let bound = if kind == "tension" { 2e-4 } else { 2.5e-3 };
        assert!(
            errors[2] < bound,
            "{points:?}, {kind}, twist {twist}: level 4 error {:.2e}",
            errors[2]
        );
    }
}

/// The close passage's known answers (examples/two_spheres.rs has levels 3–5 and gaps
/// 0.2–0.01 a): unit spheres 0.1 a and 0.01 a apart, the single layer at one sphere's
/// vertices from the other's traction through the solver's coupling. `S[n]` is exactly
/// 0; a uniform traction gives the translating sphere's exterior field (compared with
/// that of the force the mesh carries, so that the mesh's area deficit is not counted).
/// Both errors are gap-independent and about halve from level 3 to 4: the near field is
/// first order in h (the flat triangles), not limited by the gap.
/// Errors at the vertices of a unit icosphere of `level`, `gap` (a) from a second one,
/// of the velocities the second one's nodal forces make through the coupling:
/// `S[n]` (exact 0, in units of 2/3) and a uniform traction's exterior field (relative
/// max norm).
fn two_sphere_errors(level: u32, gap: f64, options: QuadratureOptions) -> (f64, f64) {
    use vesipair::stokes::exact::uniform_traction_sphere_flow;
    let traction = Vec3::new(1.0, 0.5, -0.3);
    let (m, g) = sphere(level);
    let n = m.n_vertices();
    let shift = Vec3::new(2.0 + gap, 0.0, 0.0);
    let targets: Vec<Vec3> = m.positions.iter().map(|p| p + shift).collect();
    let tg = vesipair::mesh::geometry::Geometry::new(&m.topology, &targets);
    let surfaces = [
        SurfaceRef {
            topology: &m.topology,
            positions: &targets,
            geometry: &tg,
        },
        SurfaceRef {
            topology: &m.topology,
            positions: &m.positions,
            geometry: &g,
        },
    ];
    let op = SingleLayer::new(&surfaces, &options);
    let at_targets = |nodal: &dyn Fn(usize) -> Vec3| {
        let mut forces = vec![Vec3::zeros(); n];
        forces.extend((0..n).map(nodal));
        let mut u = vec![Vec3::zeros(); 2 * n];
        op.apply(&forces, &mut u);
        u.truncate(n);
        u
    };
    let normal = max_norm(&at_targets(&|j| g.vertex_normals[j] * g.vertex_areas[j]));
    let mesh_force = g.area / (4.0 * std::f64::consts::PI);
    let exact: Vec<Vec3> = targets
        .iter()
        .map(|x| uniform_traction_sphere_flow(traction, 1.0, *x) * mesh_force)
        .collect();
    let u = at_targets(&|j| traction * g.vertex_areas[j]);
    let diff: Vec<Vec3> = u.iter().zip(&exact).map(|(a, b)| a - b).collect();
    (normal / (2.0 / 3.0), max_norm(&diff) / max_norm(&exact))
}

#[test]
fn two_spheres_nearly_touching_have_the_exact_single_layer() {
    let errors = two_sphere_errors;
    let subtracted = QuadratureOptions {
        subtract_cross_normal: true,
        ..QuadratureOptions::default()
    };
    for gap in [0.1, 0.01] {
        let (n3, u3) = errors(3, gap, QuadratureOptions::default());
        let (n4, u4) = errors(4, gap, QuadratureOptions::default());
        // the cross-membrane subtraction leaves S[n] the vertex rule's error beyond the
        // near reach, and halves the uniform traction's at least
        let (s3, v3) = errors(3, gap, subtracted.clone());
        println!("gap {gap} a, level 3 with the cross subtraction: S[n] {s3:.1e}, uniform traction {v3:.2e}");
        assert!(s3 < 0.2 * n3 && v3 < 0.5 * u3, "{s3:e} {v3:e}");
        println!(
            "gap {gap} a: S[n] {n3:.2e} (level 3), {n4:.2e} (level 4); uniform traction {u3:.2e}, {u4:.2e}; observed orders {:.2}, {:.2}",
            (n3 / n4).log2(),
            (u3 / u4).log2()
        );
        assert!(n3 < 2e-3 && u3 < 2.5e-3, "level 3: {n3:e} {u3:e}");
        assert!(n4 < 0.7 * n3 && u4 < 0.7 * u3, "level 4: {n4:e} {u4:e}");
    }
}

/// Two rigid spheres pushed head-on (issue 18, which part of the film's error is the
/// quadrature's): the first-kind solve `S_h F = U` through the solver's coupling gives
/// Brenner's exact drag within 1 % down to two thirds of an edge (level 3 measured
/// −0.47 % at 0.2 a, −0.28 % at 0.1 a = 0.66 h), where the membranes of
/// `wall::two_vesicles_pushed_together_drain_their_film_against_brenners_drag` are 5.7 %
/// and 16 % short. Below half an edge the rule no longer resolves the film: at 0.05 a =
/// 0.33 h the drag is 19 % off (docs/near-contact.md).
#[test]
fn two_rigid_spheres_pushed_together_have_brenners_drag_down_to_two_thirds_of_an_edge() {
    use vesipair::protocol::mobility::{free_surface_drag, rigid_pair_drag};
    let error = |gap: f64| {
        let rigid = rigid_pair_drag(3, gap, &QuadratureOptions::default()).expect("solves");
        let exact = free_surface_drag(1.0 + 0.5 * gap);
        println!(
            "level 3, gap {gap} a = {:.2} h: drag {:.4} against Brenner's {exact:.4}, {:+.2} % ({} GMRES iterations)",
            gap / rigid.mean_edge,
            rigid.drag,
            100.0 * (rigid.drag / exact - 1.0),
            rigid.iterations
        );
        rigid.drag / exact - 1.0
    };
    for gap in [0.2, 0.1] {
        let e = error(gap);
        assert!(e.abs() < 0.01, "gap {gap}: {e:+.4}");
    }
    let unresolved = error(0.05);
    assert!(
        unresolved.abs() > 0.05,
        "at a third of an edge the film was not resolved ({unresolved:+.4}); if it is now, update docs/near-contact.md"
    );
}

/// The smooth window (`window_edges`) removes the tangential-traction floor: the sharp
/// cut at the two-ring leaves the point rule an error first order in h beyond it, which
/// stalls the responses to `∇_s Y_l` and `n × ∇_s Y_l` at about 0.5 % from level 3 on;
/// under the window they converge at second order.
#[test]
fn the_quadrature_window_makes_tangential_tractions_converge_at_second_order() {
    let window = QuadratureOptions {
        window_edges: 3.0,
        ..Default::default()
    };
    let sharp = QuadratureOptions::default();
    for l in [2usize, 3] {
        let lf = l as f64;
        let q = (2.0 * lf - 1.0) * (2.0 * lf + 1.0) * (2.0 * lf + 3.0);
        let gradient = move |p: Vec3| zonal(l, p).1;
        let gradient_response = move |p: Vec3| {
            let (y, gs) = zonal(l, p);
            p.normalize() * (3.0 * lf * (lf + 1.0) / q * y)
                + gs * ((2.0 * lf * lf + 2.0 * lf + 3.0) / q)
        };
        let rotational = move |p: Vec3| p.normalize().cross(&zonal(l, p).1);
        let rotational_response = move |p: Vec3| rotational(p) / (2.0 * lf + 1.0);
        let name = |what: &str, cut: &str| format!("{what} Y_{l}, {cut}");
        let g_sharp = convergence(
            &name("grad_s", "sharp"),
            &sharp,
            gradient,
            gradient_response,
        );
        let g = convergence(
            &name("grad_s", "window 3"),
            &window,
            gradient,
            gradient_response,
        );
        let r = convergence(
            &name("n x grad_s", "window 3"),
            &window,
            rotational,
            rotational_response,
        );
        for (what, e) in [("grad_s", &g), ("n x grad_s", &r)] {
            let o = orders(e);
            assert!(o.iter().all(|&o| o > 1.8), "{what} Y_{l}: orders {o:?}");
            assert!(e[2] < 2.5e-3, "{what} Y_{l}: level-4 rms error {}", e[2]);
        }
        assert!(
            g[2] < 0.5 * g_sharp[2],
            "window {} against sharp {}",
            g[2],
            g_sharp[2]
        );
        if l == 2 {
            // level 5: the sharp cut is still at the floor, the window keeps its order
            let level5 = |options: &QuadratureOptions| {
                let (x, u) = single_layer(5, options, gradient);
                rel_error(&x, &u, gradient_response).1
            };
            let (s5, w5) = (level5(&sharp), level5(&window));
            println!(
                "grad_s Y_2 at level 5 (rms): sharp {s5:.2e} (order {:.2} from level 4), window 3 {w5:.2e} (order {:.2})",
                (g_sharp[2] / s5).log2(),
                (g[2] / w5).log2()
            );
            assert!((g[2] / w5).log2() > 1.8, "level 5: {w5:e} after {:e}", g[2]);
        }
    }
}

/// Across a gap of 0.05 a (a third of a level-3 edge) the window also lifts the coupling
/// between two spheres from first order towards second: `S[n]` and a uniform traction's
/// exterior field, levels 3–5.
#[test]
fn the_quadrature_window_converges_the_coupling_across_a_small_gap() {
    let gap = 0.05;
    let window = QuadratureOptions {
        window_edges: 3.0,
        ..Default::default()
    };
    let sharp: Vec<(f64, f64)> = (3..=5)
        .map(|l| two_sphere_errors(l, gap, QuadratureOptions::default()))
        .collect();
    let windowed: Vec<(f64, f64)> = (3..=5)
        .map(|l| two_sphere_errors(l, gap, window.clone()))
        .collect();
    for (name, pick) in [("S[n]", 0usize), ("uniform traction", 1)] {
        let get = |e: &[(f64, f64)]| -> Vec<f64> {
            e.iter()
                .map(|e| if pick == 0 { e.0 } else { e.1 })
                .collect()
        };
        let (s, w) = (get(&sharp), get(&windowed));
        println!(
            "gap {gap} a, {name}: sharp L3-L5 {:.2e} {:.2e} {:.2e} (orders {:.2?}), window {:.2e} {:.2e} {:.2e} (orders {:.2?})",
            s[0], s[1], s[2], orders(&s), w[0], w[1], w[2], orders(&w)
        );
        let o = orders(&w);
        assert!(o.iter().all(|&o| o > 1.4), "{name}: window orders {o:?}");
        assert!(
            w[2] < 0.5 * s[2],
            "{name}: level 5 window {} sharp {}",
            w[2],
            s[2]
        );
    }
}

/// The window across a film thinner than an edge: the rigid spheres' first-kind solve
/// (as above) against Brenner's drag at 0.2, 0.1 and 0.05 a, levels 3 and 4. The sharp
/// cut is within 0.6 % except at level 3 and 0.05 a (+19 %); the window is worse at
/// 0.1 a (level 3: +6.6 %) and better at level 3 and 0.05 a (docs/near-contact.md).
#[test]
fn the_quadrature_window_across_a_thin_film_of_two_rigid_spheres() {
    use vesipair::protocol::mobility::{free_surface_drag, rigid_pair_drag};
    let window = QuadratureOptions {
        window_edges: 3.0,
        ..Default::default()
    };
    let error = |level: u32, gap: f64, options: &QuadratureOptions| {
        let rigid = rigid_pair_drag(level, gap, options).expect("solves");
        rigid.drag / free_surface_drag(1.0 + 0.5 * gap) - 1.0
    };
    for level in [3, 4] {
        for gap in [0.2, 0.1, 0.05] {
            let (s, w) = (
                error(level, gap, &QuadratureOptions::default()),
                error(level, gap, &window),
            );
            println!(
                "level {level}, gap {gap} a: drag against Brenner's {:+.2} % (sharp cut), {:+.2} % (window 3)",
                100.0 * s,
                100.0 * w
            );
            if level == 4 {
                assert!(w.abs() < 0.06, "level 4, gap {gap}: window {w:+.4}");
            }
            if level == 3 && gap == 0.05 {
                assert!(
                    w.abs() < 0.5 * s.abs(),
                    "level 3, 0.05 a: window {w:+.4}, sharp {s:+.4}"
                );
            }
        }
    }
}
