//! What the tension solve's GMRES iterations through a close passage come from (issue
//! 18, item 4): two ellipsoidal membranes (semi-axes 1.2, 1, 0.9 a, offset 0.3 a across
//! the line of centres) at gaps 5 to 0.1 a, one cold solve of `M δ = D u` for the shear
//! `u = (y, 0, 0)` to 1e-8, with the block-diagonal preconditioner and with couplings
//! between the membranes added to it:
//!
//! - the facing patches (the vertices within the near-singular reach of the other
//!   membrane, `Preconditioner::couple`), and every vertex within 0.5, 1 or 2 a of the
//!   other membrane (`Preconditioner::couple_vertices`, Woodbury's identity);
//! - a coarse space of the monomials of degree ≤ 1, 2 or 3 about each membrane's
//!   centroid, applied before the blocks (`r₁ = r − M Q A⁻¹ Qᵀ r`, `A = Qᵀ M Q`);
//! - every vertex: the exact inverse.
//!
//! `cargo run --release --example tension_iterations` (levels 3 and 4, 1 min) writes
//! `docs/results/tension_iterations.csv`.
use anyhow::Result;
use faer::linalg::solvers::Solve;
use faer::Mat;
use std::fmt::Write as _;
use vesipair::krylov::{gmres, KrylovOptions};
use vesipair::membrane::preconditioner::Preconditioner;
use vesipair::membrane::tension::TensionProblem;
use vesipair::mesh::geometry::Geometry;
use vesipair::mesh::{icosphere, Vec3};
use vesipair::stokes::{QuadratureOptions, SingleLayer, SurfaceRef};

const CSV: &str = "docs/results/tension_iterations.csv";
const GAPS: [f64; 4] = [5.0, 1.0, 0.3, 0.1];
const RADII: [f64; 3] = [0.5, 1.0, 2.0];
const DEGREES: [usize; 3] = [1, 2, 3];

fn main() -> Result<()> {
    let mut csv = String::from("level,gap,preconditioner,coupled,iterations\n");
    for level in [3, 4] {
        for gap in GAPS {
            let rows = measure(level, gap)?;
            let line: Vec<String> = rows
                .iter()
                .map(|(name, _, its)| format!("{name} {its}"))
                .collect();
            println!("level {level}, gap {gap} a: {}", line.join(", "));
            for (name, coupled, its) in rows {
                writeln!(csv, "{level},{gap},{name},{coupled},{its}")?;
            }
        }
    }
    std::fs::write(CSV, csv)?;
    println!("wrote {CSV}");
    Ok(())
}

/// `(preconditioner, coupled unknowns, GMRES iterations)` at one gap.
fn measure(level: u32, gap: f64) -> Result<Vec<(String, usize, usize)>> {
    let mesh = icosphere(level)?;
    let left: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|p| Vec3::new(1.2 * p.x, p.y, 0.9 * p.z))
        .collect();
    let right: Vec<Vec3> = left
        .iter()
        .map(|p| p + Vec3::new(2.4 + gap, 0.3, 0.0))
        .collect();
    let (gl, gr) = (
        Geometry::new(&mesh.topology, &left),
        Geometry::new(&mesh.topology, &right),
    );
    let surfaces = [
        SurfaceRef {
            topology: &mesh.topology,
            positions: &left,
            geometry: &gl,
        },
        SurfaceRef {
            topology: &mesh.topology,
            positions: &right,
            geometry: &gr,
        },
    ];
    let op = SingleLayer::new(&surfaces, &QuadratureOptions::default());
    let problem = TensionProblem {
        operator: &op,
        surfaces: &surfaces,
    };
    let n = problem.n();
    let shear: Vec<Vec3> = left
        .iter()
        .chain(&right)
        .map(|p| Vec3::new(p.y, 0.0, 0.0))
        .collect();
    let mut b = vec![0.0; n];
    problem.area_rates(&shear, &mut b);
    let apply = |x: &[f64], out: &mut [f64]| {
        let mut velocity = vec![Vec3::zeros(); n];
        problem.apply(x, &mut velocity, out);
    };
    let options = KrylovOptions {
        tolerance: 1e-8,
        max_iterations: 300,
        restart: 100,
    };
    let iterations = |precondition: &dyn Fn(&[f64], &mut [f64])| -> Result<usize> {
        gmres(apply, precondition, &b, &options)
            .map(|(_, stats)| stats.iterations)
            .map_err(|s| anyhow::anyhow!("GMRES stopped at {:.1e}", s.residual))
    };
    let mut rows = Vec::new();
    let mut pc = Preconditioner::build(&problem, false)?;
    rows.push((
        "block-diagonal".into(),
        0,
        iterations(&|v, o| pc.solve(v, o))?,
    ));
    pc.couple(&problem);
    rows.push((
        "facing patches".into(),
        pc.coupled_vertices(),
        iterations(&|v, o| pc.solve(v, o))?,
    ));
    let positions = [&left, &right];
    for radius in RADII {
        let within: Vec<Vec<usize>> = (0..2)
            .map(|s| {
                let (mine, other) = (positions[s], positions[1 - s]);
                (0..mine.len())
                    .filter(|&i| other.iter().any(|q| (mine[i] - q).norm() < radius))
                    .collect()
            })
            .collect();
        pc.couple_vertices(&problem, &within);
        rows.push((
            format!("within {radius} a"),
            pc.coupled_vertices(),
            iterations(&|v, o| pc.solve(v, o))?,
        ));
    }
    let block = Preconditioner::build(&problem, false)?;
    for degree in DEGREES {
        let coarse = Coarse::new(&problem, [&gl, &gr], &positions, degree);
        rows.push((
            format!("coarse degree {degree}"),
            coarse.q.len(),
            iterations(&|v, o| coarse.solve(&block, v, o))?,
        ));
    }
    let all: Vec<Vec<usize>> = positions.iter().map(|p| (0..p.len()).collect()).collect();
    pc.couple_vertices(&problem, &all);
    rows.push((
        "every vertex".into(),
        pc.coupled_vertices(),
        iterations(&|v, o| pc.solve(v, o))?,
    ));
    Ok(rows)
}

/// A coarse correction before the blocks: `Q` the monomials up to a degree about each
/// membrane's centroid (zero on the other), `MQ` and the LU of `A = Qᵀ M Q`.
struct Coarse {
    q: Vec<Vec<f64>>,
    mq: Vec<Vec<f64>>,
    lu: faer::linalg::solvers::PartialPivLu<f64>,
}

impl Coarse {
    fn new(
        problem: &TensionProblem,
        geoms: [&Geometry; 2],
        positions: &[&Vec<Vec3>; 2],
        degree: usize,
    ) -> Self {
        let n = problem.n();
        let mut q: Vec<Vec<f64>> = Vec::new();
        for s in 0..2 {
            let offset = s * positions[0].len();
            for a in 0..=degree {
                for b in 0..=degree - a {
                    for c in 0..=degree - a - b {
                        let mut v = vec![0.0; n];
                        for (i, p) in positions[s].iter().enumerate() {
                            let r = p - geoms[s].centroid;
                            v[offset + i] =
                                r.x.powi(a as i32) * r.y.powi(b as i32) * r.z.powi(c as i32);
                        }
                        q.push(v);
                    }
                }
            }
        }
        let mq: Vec<Vec<f64>> = q
            .iter()
            .map(|v| {
                let (mut out, mut velocity) = (vec![0.0; n], vec![Vec3::zeros(); n]);
                problem.apply(v, &mut velocity, &mut out);
                out
            })
            .collect();
        let m = q.len();
        let lu = Mat::<f64>::from_fn(m, m, |k, l| dot(&q[k], &mq[l])).partial_piv_lu();
        Self { q, mq, lu }
    }

    /// `out = Q y + B⁻¹ (r − M Q y)`, `y = A⁻¹ Qᵀ r`.
    fn solve(&self, block: &Preconditioner, r: &[f64], out: &mut [f64]) {
        let y = self.lu.solve(Mat::<f64>::from_fn(self.q.len(), 1, |k, _| {
            dot(&self.q[k], r)
        }));
        let mut rest = r.to_vec();
        for (k, mq) in self.mq.iter().enumerate() {
            rest.iter_mut()
                .zip(mq)
                .for_each(|(x, m)| *x -= m * y[(k, 0)]);
        }
        block.solve(&rest, out);
        for (k, q) in self.q.iter().enumerate() {
            out.iter_mut().zip(q).for_each(|(o, x)| *o += x * y[(k, 0)]);
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
