//! The global constraints of a membrane: projection back onto its reference area and
//! volume (a², a³).

use super::Vesicle;
use crate::mesh::geometry::Geometry;
use crate::mesh::Vec3;

/// Moves the vertices of `v` by `α ∇V + β ∇A` (β = 0 unless `fix_area`), with α, β
/// from the linearised conditions `A = A⁰`, `V = V⁰`; three Newton iterations bring both
/// relative errors to round-off. Explicit steps with tangential mesh motion change the
/// discrete area and volume slightly every step; this keeps them from accumulating.
pub fn restore_area_and_volume(v: &mut Vesicle, fix_area: bool) {
    let topo = v.mesh.topology.clone();
    for _ in 0..3 {
        let g = Geometry::new(&topo, &v.mesh.positions);
        let da = if fix_area {
            v.reference_area - g.area
        } else {
            0.0
        };
        let dv = v.reference_volume - g.volume;
        if da.abs() < 1e-14 * v.reference_area && dv.abs() < 1e-14 * v.reference_volume {
            break;
        }
        let n = v.mesh.n_vertices();
        let mut grad_a = vec![Vec3::zeros(); n];
        let mut grad_v = vec![Vec3::zeros(); n];
        for (f, face) in topo.faces.iter().enumerate() {
            for k in 0..3 {
                grad_a[face[k]] += g.face_area_gradients[f][k];
                grad_v[face[k]] += g.face_normals[f] * (g.face_areas[f] / 3.0);
            }
        }
        let dot = |a: &[Vec3], b: &[Vec3]| a.iter().zip(b).map(|(x, y)| x.dot(y)).sum::<f64>();
        let (vv, va, aa) = (
            dot(&grad_v, &grad_v),
            dot(&grad_v, &grad_a),
            dot(&grad_a, &grad_a),
        );
        let det = vv * aa - va * va;
        if !fix_area || det.abs() < 1e-14 * vv * aa {
            // a sphere: ∇A ∥ ∇V, fix the volume only
            let alpha = dv / vv;
            v.mesh
                .positions
                .iter_mut()
                .zip(&grad_v)
                .for_each(|(x, g)| *x += g * alpha);
            continue;
        }
        let alpha = (dv * aa - da * va) / det;
        let beta = (da * vv - dv * va) / det;
        v.mesh
            .positions
            .iter_mut()
            .zip(grad_v.iter().zip(&grad_a))
            .for_each(|(x, (gv, ga))| *x += gv * alpha + ga * beta);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::prolate_vesicle;

    #[test]
    fn the_projection_restores_area_and_volume_to_round_off() {
        let mut v = Vesicle::new(prolate_vesicle(3, 0.95, 1.0, 0.3).unwrap());
        // a smooth perturbation that changes both by about 1 %
        for p in &mut v.mesh.positions {
            *p = Vec3::new(1.01 * p.x, p.y + 0.01 * p.x * p.z, 0.995 * p.z);
        }
        for fix_area in [true, false] {
            let mut w = v.clone();
            let before = w.geometry();
            restore_area_and_volume(&mut w, fix_area);
            let g = w.geometry();
            let (da, dv) = (
                g.area / w.reference_area - 1.0,
                g.volume / w.reference_volume - 1.0,
            );
            println!(
                "fix_area {fix_area}: area {:.1e} → {da:.1e}, volume {:.1e} → {dv:.1e}",
                before.area / w.reference_area - 1.0,
                before.volume / w.reference_volume - 1.0
            );
            assert!(dv.abs() < 1e-12);
            if fix_area {
                assert!(da.abs() < 1e-12);
            } else {
                assert!(da.abs() > 1e-4, "the area is left free: {da}");
            }
        }
    }
}
