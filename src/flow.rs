//! The imposed flow far from the membranes: simple shear `v∞(x) = Ca · y e_x`
//! (κ/(η a²)), flow along x, gradient along y, vorticity along −z; the shear rate in
//! solver units is the capillary number `Ca = η γ̇ a³/κ`.

use crate::mesh::Vec3;

/// `v∞(x) = Ca · y e_x` (κ/(η a²)) at `x` (a).
pub fn shear_velocity(capillary: f64, x: &Vec3) -> Vec3 {
    Vec3::new(capillary * x.y, 0.0, 0.0)
}

/// Adds the imposed flow at `positions` (a) to the velocities `u` (κ/(η a²)): only the
/// x components change, so every other component keeps its bits.
pub fn add_shear(capillary: f64, positions: &[Vec3], u: &mut [Vec3]) {
    for (ui, x) in u.iter_mut().zip(positions) {
        ui.x += capillary * x.y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shear_is_along_x_and_grows_with_y() {
        let x = Vec3::new(3.0, -2.0, 5.0);
        assert_eq!(shear_velocity(50.0, &x), Vec3::new(-100.0, 0.0, 0.0));
        let mut u = vec![Vec3::new(1.0, 2.0, 3.0)];
        add_shear(50.0, &[x], &mut u);
        assert_eq!(u[0], Vec3::new(-99.0, 2.0, 3.0));
    }
}
