//! The imposed flow far from the membranes, along x with its gradient along y (κ/(η a²)):
//! simple shear `v∞ = Ca · y e_x` in free space; with a no-slip wall, the shear
//! `Ca · (y − y_w) e_x` or the channel profile `Ca · (y − y_w)(1 − h/L_y) e_x` (h the
//! height above the wall), both zero on the wall. In every case the shear rate at the
//! wall (or everywhere, in free space) is the capillary number `Ca = η γ̇ a³/κ`.

use crate::mesh::Vec3;
use crate::wall::Wall;

/// The imposed flow of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ImposedFlow {
    /// `v∞ = Ca · y e_x`; the vorticity is along −z.
    Shear { capillary: f64 },
    /// `v∞ = Ca · (y − y_w) e_x`: the shear that vanishes on the wall.
    WallShear { capillary: f64, wall: Wall },
    /// `v∞ = Ca · (y − y_w)(1 − h/L) e_x` with `h` the height above the wall and `L` the
    /// channel width (a): the paper's quadratic profile, shear rate `Ca` at the wall.
    Channel {
        capillary: f64,
        wall: Wall,
        width: f64,
    },
}

impl ImposedFlow {
    /// The shear rate `Ca` (at the wall, if there is one), in solver units.
    pub fn capillary(&self) -> f64 {
        match *self {
            ImposedFlow::Shear { capillary }
            | ImposedFlow::WallShear { capillary, .. }
            | ImposedFlow::Channel { capillary, .. } => capillary,
        }
    }

    /// The wall, if the flow has one.
    pub fn wall(&self) -> Option<Wall> {
        match *self {
            ImposedFlow::Shear { .. } => None,
            ImposedFlow::WallShear { wall, .. } | ImposedFlow::Channel { wall, .. } => Some(wall),
        }
    }

    /// The same shear rate in free space.
    pub fn free_space(&self) -> ImposedFlow {
        ImposedFlow::Shear {
            capillary: self.capillary(),
        }
    }

    /// `v∞_x` at `x` (κ/(η a²)).
    fn speed(&self, x: &Vec3) -> f64 {
        match *self {
            ImposedFlow::Shear { capillary } => capillary * x.y,
            ImposedFlow::WallShear { capillary, wall } => capillary * (x.y - wall.position),
            ImposedFlow::Channel {
                capillary,
                wall,
                width,
            } => capillary * (x.y - wall.position) * (1.0 - wall.height(x) / width),
        }
    }

    /// `v∞(x)` (κ/(η a²)) at `x` (a).
    pub fn velocity(&self, x: &Vec3) -> Vec3 {
        Vec3::new(self.speed(x), 0.0, 0.0)
    }

    /// Adds the imposed flow at `positions` (a) to the velocities `u` (κ/(η a²)): only the
    /// x components change, so every other component keeps its bits.
    pub fn add_to(&self, positions: &[Vec3], u: &mut [Vec3]) {
        for (ui, x) in u.iter_mut().zip(positions) {
            ui.x += self.speed(x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shear_is_along_x_and_grows_with_y() {
        let x = Vec3::new(3.0, -2.0, 5.0);
        let shear = ImposedFlow::Shear { capillary: 50.0 };
        assert_eq!(shear.velocity(&x), Vec3::new(-100.0, 0.0, 0.0));
        let mut u = vec![Vec3::new(1.0, 2.0, 3.0)];
        shear.add_to(&[x], &mut u);
        assert_eq!(u[0], Vec3::new(-99.0, 2.0, 3.0));
    }

    #[test]
    fn wall_flows_vanish_on_the_wall_with_the_shear_rate_ca_there() {
        for wall in [Wall::new(-3.0, true), Wall::new(4.0, false)] {
            let flows = [
                ImposedFlow::WallShear {
                    capillary: 10.0,
                    wall,
                },
                ImposedFlow::Channel {
                    capillary: 10.0,
                    wall,
                    width: 20.0,
                },
            ];
            for flow in flows {
                let on = Vec3::new(1.0, wall.position, 2.0);
                assert_eq!(flow.velocity(&on), Vec3::zeros());
                let dy = 1e-6;
                let rate = flow.velocity(&(on + Vec3::new(0.0, dy, 0.0))).x / dy;
                assert!((rate - 10.0).abs() < 1e-4, "{rate}");
            }
        }
        // the channel's profile peaks at mid-width and vanishes at h = L
        let wall = Wall::new(0.0, true);
        let channel = ImposedFlow::Channel {
            capillary: 4.0,
            wall,
            width: 10.0,
        };
        assert_eq!(channel.velocity(&Vec3::new(0.0, 5.0, 0.0)).x, 10.0);
        assert_eq!(channel.velocity(&Vec3::new(0.0, 10.0, 0.0)).x, 0.0);
    }
}
