//! The tension solve's preconditioner, an approximate inverse of `M = D S_h Dᵀ`
//! ([`super::tension`]): the exact LU factorisation of each membrane's self block `B_s`,
//! assembled in O(N²) and reused for many steps while shapes change slowly.
//!
//! It can also couple chosen vertices of different membranes, adding `M`'s entries `C`
//! between them by the Woodbury identity:
//!
//! ```text
//! (B + E C Eᵀ)⁻¹ r = y − X (I + C W)⁻¹ C Eᵀ y,   y = B⁻¹ r,  X = B⁻¹ E,  W = Eᵀ X,
//! ```
//!
//! with `E` the columns of the coupled vertices. The simulation does not use it:
//! measured (`examples/tension_iterations`, docs/near-contact.md), coupling the facing
//! patches leaves the iterations of a close passage as they are, because what raises
//! them is the whole membranes' coupling, already there 1 a apart.

use super::tension::{TensionError, TensionProblem};
use crate::mesh::geometry::Geometry;
use crate::mesh::{Topology, Vec3};
use crate::stokes::{SelfColumns, SurfaceRef};
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::Mat;
use rayon::prelude::*;
use std::collections::HashMap;

/// Block-diagonal preconditioner (LU of each membrane's self block of M), with the
/// coupling of [`Preconditioner::couple`] or [`Preconditioner::couple_vertices`] if set.
pub struct Preconditioner {
    blocks: Vec<PartialPivLu<f64>>,
    ranges: Vec<std::ops::Range<usize>>,
    /// Columns `B_s⁻¹ e_k` computed so far, per membrane by local vertex `k`: the
    /// coupled vertices move slowly along the membranes, so most are reused.
    inverse_columns: Vec<HashMap<usize, Vec<f64>>>,
    coupling: Option<Coupling>,
}

/// A coupling between membranes (see the module documentation).
struct Coupling {
    /// The coupled vertices, `(membrane, local index)`, in the matrices' order.
    members: Vec<(usize, usize)>,
    /// `C`: M's entries between coupled vertices of different membranes.
    cross: Mat<f64>,
    /// LU of `I + C W`.
    capacitance: PartialPivLu<f64>,
}

impl Preconditioner {
    /// Assembles each self block column by column (`Dᵀ e_k` touches one ring, so a column
    /// costs O(N)) and factorises it. With `pin_mean` a rank-one term `c·11ᵀ` makes the
    /// block invertible on a sphere. No coupling until [`Preconditioner::couple`].
    pub fn build(problem: &TensionProblem, pin_mean: bool) -> Result<Self, TensionError> {
        let mut matrices = Vec::new();
        let mut ranges = Vec::new();
        for (s, surf) in problem.surfaces.iter().enumerate() {
            let n = surf.positions.len();
            let self_block = problem.operator.self_columns(s);
            let columns: Vec<Vec<f64>> = (0..n)
                .into_par_iter()
                .map(|k| self_block_column(&self_block, surf, k))
                .collect();
            let scale = columns
                .iter()
                .enumerate()
                .map(|(k, c)| c[k].abs())
                .fold(0.0, f64::max);
            let shift = if pin_mean { scale / n as f64 } else { 0.0 };
            matrices.push(Mat::<f64>::from_fn(n, n, |i, j| columns[j][i] + shift));
            ranges.push(problem.operator.range(s));
        }
        // one sequential factorisation per membrane, the membranes in parallel:
        // bitwise the same whatever the thread count
        let blocks: Vec<_> = matrices
            .into_par_iter()
            .map(|m| m.partial_piv_lu())
            .collect();
        for (s, lu) in blocks.iter().enumerate() {
            let n = ranges[s].len();
            let probe = lu.solve(Mat::<f64>::from_fn(n, 1, |_, _| 1.0));
            if !(0..n).all(|i| probe[(i, 0)].is_finite()) {
                return Err(TensionError::SingularPreconditioner { membrane: s });
            }
        }
        Ok(Self {
            inverse_columns: vec![HashMap::new(); blocks.len()],
            blocks,
            ranges,
            coupling: None,
        })
    }

    /// Couples the facing patches of `problem`'s operator: the vertices with
    /// near-singular corrections from another membrane, with `M`'s entries between them
    /// (the point rule and those corrections, by [`crate::stokes::CrossColumns`]). No
    /// coupling when no membranes are that close. The cached columns of `B⁻¹` serve
    /// later calls with the same blocks, as the patches slide along the membranes.
    pub fn couple(&mut self, problem: &TensionProblem) {
        let surfaces = problem.surfaces;
        let mut coupled: Vec<Vec<usize>> = vec![Vec::new(); surfaces.len()];
        for (s, list) in coupled.iter_mut().enumerate() {
            for t in (0..surfaces.len()).filter(|&t| t != s) {
                list.extend(problem.operator.cross_columns(s, t).near_targets());
            }
            list.sort_unstable();
            list.dedup();
        }
        self.couple_vertices(problem, &coupled);
    }

    /// [`Preconditioner::couple`] with the coupled vertices given, per membrane (sorted
    /// local indices); entries beyond the near-singular reach are the point rule's. With
    /// every vertex coupled the preconditioner is `M`'s exact inverse (less the wall's
    /// images and the cross `S[n]` subtraction).
    pub fn couple_vertices(&mut self, problem: &TensionProblem, coupled: &[Vec<usize>]) {
        self.coupling = None;
        let members: Vec<(usize, usize)> = coupled
            .iter()
            .enumerate()
            .flat_map(|(s, list)| list.iter().map(move |&i| (s, i)))
            .collect();
        if members.is_empty() {
            return;
        }
        self.compute_inverse_columns(coupled);
        let cross = cross_entries(problem, coupled, &members);
        let m = members.len();
        // W = Eᵀ B⁻¹ E: within each membrane, the inverse's entries between its coupled vertices
        let w = Mat::<f64>::from_fn(m, m, |k, l| {
            let ((s, i), (t, j)) = (members[k], members[l]);
            if s == t {
                self.inverse_columns[t][&j][i]
            } else {
                0.0
            }
        });
        let capacitance = (Mat::<f64>::identity(m, m) + &cross * &w).partial_piv_lu();
        self.coupling = Some(Coupling {
            members,
            cross,
            capacitance,
        });
    }

    /// Number of coupled vertices of the last [`Preconditioner::couple`] (0: block-diagonal).
    pub fn coupled_vertices(&self) -> usize {
        self.coupling.as_ref().map_or(0, |c| c.members.len())
    }

    /// Adds the columns `B_s⁻¹ e_i` not yet cached for the coupled vertices, one batched
    /// solve per membrane.
    fn compute_inverse_columns(&mut self, coupled: &[Vec<usize>]) {
        for (s, list) in coupled.iter().enumerate() {
            let missing: Vec<usize> = list
                .iter()
                .copied()
                .filter(|i| !self.inverse_columns[s].contains_key(i))
                .collect();
            if missing.is_empty() {
                continue;
            }
            let n = self.ranges[s].len();
            let units =
                Mat::<f64>::from_fn(
                    n,
                    missing.len(),
                    |r, c| {
                        if r == missing[c] {
                            1.0
                        } else {
                            0.0
                        }
                    },
                );
            let solved = self.blocks[s].solve(units);
            for (c, &i) in missing.iter().enumerate() {
                let column = (0..n).map(|r| solved[(r, c)]).collect();
                self.inverse_columns[s].insert(i, column);
            }
        }
    }

    /// `out ≈ M⁻¹ r`: membrane by membrane (in parallel), then the coupling's correction.
    pub fn solve(&self, r: &[f64], out: &mut [f64]) {
        let parts: Vec<Mat<f64>> = self
            .blocks
            .par_iter()
            .zip(&self.ranges)
            .map(|(lu, range)| {
                lu.solve(Mat::<f64>::from_fn(range.len(), 1, |i, _| {
                    r[range.start + i]
                }))
            })
            .collect();
        for (x, range) in parts.iter().zip(&self.ranges) {
            for i in 0..range.len() {
                out[range.start + i] = x[(i, 0)];
            }
        }
        let Some(c) = &self.coupling else {
            return;
        };
        let at = |&(s, i): &(usize, usize)| self.ranges[s].start + i;
        let y = Mat::<f64>::from_fn(c.members.len(), 1, |k, _| out[at(&c.members[k])]);
        let correction = c.capacitance.solve(&c.cross * &y);
        for (k, &(s, i)) in c.members.iter().enumerate() {
            let column = &self.inverse_columns[s][&i];
            let weight = correction[(k, 0)];
            let range = self.ranges[s].clone();
            for (o, x) in out[range].iter_mut().zip(column) {
                *o -= weight * x;
            }
        }
    }
}

/// `C`: M's entries `(D_s S_st D_tᵀ)_{ij}` between the coupled vertices `i` of `s` and
/// `j` of `t ≠ s`, in the order of `members`; zero within a membrane.
fn cross_entries(
    problem: &TensionProblem,
    coupled: &[Vec<usize>],
    members: &[(usize, usize)],
) -> Mat<f64> {
    let surfaces = problem.surfaces;
    let index: HashMap<(usize, usize), usize> =
        members.iter().enumerate().map(|(k, &m)| (m, k)).collect();
    let mut entries: Vec<(usize, usize, f64)> = Vec::new();
    for (s, rows) in coupled.iter().enumerate() {
        // the velocities each row's area rate needs: its vertex and one ring
        let mut needed: Vec<usize> = rows
            .iter()
            .flat_map(|&i| {
                std::iter::once(i).chain(surfaces[s].topology.neighbors(i).iter().copied())
            })
            .collect();
        needed.sort_unstable();
        needed.dedup();
        let mut slot = vec![usize::MAX; surfaces[s].positions.len()];
        for (k, &i) in needed.iter().enumerate() {
            slot[i] = k;
        }
        for (t, columns) in coupled.iter().enumerate().filter(|(t, _)| *t != s) {
            let block = problem.operator.cross_columns(s, t);
            let found: Vec<Vec<(usize, usize, f64)>> = columns
                .par_iter()
                .map(|&j| {
                    let support =
                        tension_force_support(surfaces[t].topology, surfaces[t].geometry, j);
                    let u: Vec<Vec3> = needed
                        .iter()
                        .map(|&i| block.velocity_at(&support, i))
                        .collect();
                    rows.iter()
                        .map(|&i| {
                            let rate =
                                area_rate_at(surfaces[s].topology, surfaces[s].geometry, i, |v| {
                                    u[slot[v]]
                                });
                            (index[&(s, i)], index[&(t, j)], rate)
                        })
                        .collect()
                })
                .collect();
            entries.extend(found.into_iter().flatten());
        }
    }
    let mut c = Mat::<f64>::zeros(members.len(), members.len());
    for (k, l, x) in entries {
        c[(k, l)] = x;
    }
    c
}

/// `Dᵀ e_k` on one membrane: the nodal forces (per unit tension) of vertex `k`'s dual
/// area, on its one ring `(local vertex, force)`.
fn tension_force_support(topology: &Topology, geometry: &Geometry, k: usize) -> Vec<(usize, Vec3)> {
    let mut support: Vec<(usize, Vec3)> = Vec::with_capacity(8);
    for &f in topology.vertex_faces(k) {
        let face = topology.faces[f];
        for c in 0..3 {
            let g = geometry.face_area_gradients[f][c] / 3.0;
            match support.iter_mut().find(|e| e.0 == face[c]) {
                Some(e) => e.1 += g,
                None => support.push((face[c], g)),
            }
        }
    }
    support
}

/// `(D u)_i`, the rate of vertex `i`'s dual area, from the velocities `u(v)` of its ring.
fn area_rate_at(
    topology: &Topology,
    geometry: &Geometry,
    i: usize,
    u: impl Fn(usize) -> Vec3,
) -> f64 {
    topology
        .vertex_faces(i)
        .iter()
        .map(|&f| {
            let face = topology.faces[f];
            let grads = &geometry.face_area_gradients[f];
            (0..3).map(|k| grads[k].dot(&u(face[k]))).sum::<f64>() / 3.0
        })
        .sum()
}

/// Column `k` of a membrane's self block of M: `D S Dᵀ e_k`.
fn self_block_column(self_block: &SelfColumns, surf: &SurfaceRef, k: usize) -> Vec<f64> {
    let support = tension_force_support(surf.topology, surf.geometry, k);
    let mut u = vec![Vec3::zeros(); surf.positions.len()];
    self_block.apply_sparse(&support, &mut u);
    let mut col = vec![0.0; u.len()];
    surf.geometry.area_rates(surf.topology, &u, &mut col);
    col
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::membrane::tension::{solve_increment, TensionOptions};
    use crate::mesh::icosphere;
    use crate::stokes::{QuadratureOptions, SingleLayer};

    #[test]
    fn coupling_entries_are_those_of_m_and_coupling_everything_inverts_m() {
        let mesh = icosphere(2).expect("icosphere");
        let left = mesh.positions.clone();
        let right: Vec<Vec3> = left.iter().map(|p| p + Vec3::new(2.1, 0.0, 0.0)).collect();
        let gl = Geometry::new(&mesh.topology, &left);
        let gr = Geometry::new(&mesh.topology, &right);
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
        let mut pc = Preconditioner::build(&problem, true).expect("builds");
        pc.couple(&problem);
        let c = pc.coupling.as_ref().expect("coupled");
        println!("{} coupled vertices", c.members.len());
        let n = problem.n();
        let mut worst = 0.0f64;
        let mut scale = 0.0f64;
        for (l, &(t, j)) in c.members.iter().enumerate() {
            let mut e = vec![0.0; n];
            e[pc.ranges[t].start + j] = 1.0;
            let mut vel = vec![Vec3::zeros(); n];
            let mut col = vec![0.0; n];
            problem.apply(&e, &mut vel, &mut col);
            for (k, &(s, i)) in c.members.iter().enumerate() {
                if s != t {
                    let exact = col[pc.ranges[s].start + i];
                    worst = worst.max((c.cross[(k, l)] - exact).abs());
                    scale = scale.max(exact.abs());
                }
            }
        }
        println!("largest entry {scale:.3e}, largest difference {worst:.3e}");
        assert!(worst < 1e-10 * scale.max(1.0), "{worst:e}");
        // every vertex coupled: GMRES converges at once
        let all: Vec<Vec<usize>> = surfaces
            .iter()
            .map(|s| (0..s.positions.len()).collect())
            .collect();
        let iterations = |pc: &Preconditioner| {
            let u0: Vec<Vec3> = left
                .iter()
                .chain(&right)
                .map(|p| Vec3::new(p.y, 0.0, 0.0))
                .collect();
            let options = TensionOptions {
                pin_mean: true,
                ..TensionOptions::default()
            };
            let (_, _, stats) =
                solve_increment(&problem, pc, &u0, &vec![0.0; n], 0.0, &options).expect("solves");
            stats.iterations
        };
        let near = iterations(&pc);
        pc.couple_vertices(&problem, &all);
        let exact = iterations(&pc);
        println!(
            "GMRES iterations: {near} with the facing patches coupled, {exact} with every vertex"
        );
        assert!(exact <= 2, "{exact}");
    }
}
