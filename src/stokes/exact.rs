//! Exact Stokes flows the quadrature is tested against (viscosity 1, lengths a).

use crate::mesh::Vec3;

/// The flow outside a sphere of radius `radius` at the origin that carries the uniform
/// traction `traction` (κ/a³), i.e. the translating rigid sphere's:
/// `u = (1/8π)[(F/r + x (x·F)/r³) + (R²/3)(F/r³ − 3x (x·F)/r⁵)]`, `F = 4πR² f`
/// (a Stokeslet and a degenerate quadrupole). On the sphere it is `(2R/3) f`.
pub fn uniform_traction_sphere_flow(traction: Vec3, radius: f64, x: Vec3) -> Vec3 {
    let pi = std::f64::consts::PI;
    let force = traction * (4.0 * pi * radius * radius);
    let r = x.norm();
    let xf = x.dot(&force);
    let stokeslet = force / r + x * (xf / r.powi(3));
    let quadrupole = (force / r.powi(3) - x * (3.0 * xf / r.powi(5))) * (radius * radius / 3.0);
    (stokeslet + quadrupole) / (8.0 * pi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_the_sphere_the_flow_is_the_rigid_translation() {
        let f = Vec3::new(0.3, -1.0, 0.5);
        for x in [Vec3::new(2.0, 0.0, 0.0), Vec3::new(-0.4, 1.2, 1.5)] {
            let on = x.normalize() * 2.0;
            let u = uniform_traction_sphere_flow(f, 2.0, on);
            assert!((u - f * (4.0 / 3.0)).norm() < 1e-14, "{u:?}");
        }
    }
}
