//! A no-slip plane wall normal to y: where it is, which side holds the fluid, and the
//! wall's frame (the wall at `y = 0`, the fluid at `y > 0`) in which the wall-bounded
//! flows and Green's functions are written. Lengths in a.

// the same type as `mesh::Vec3`, named here so that this layer-0 module needs no other
type Vec3 = nalgebra::Vector3<f64>;

/// A no-slip plane normal to y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    /// The plane `y = position` (a).
    pub position: f64,
    /// `+1` when the fluid is at `y > position`, `−1` when it is below.
    pub fluid_side: f64,
}

impl Wall {
    /// The wall `y = position` with the fluid on the side of `fluid_above`.
    pub fn new(position: f64, fluid_above: bool) -> Self {
        Self {
            position,
            fluid_side: if fluid_above { 1.0 } else { -1.0 },
        }
    }

    /// Signed distance of `x` from the wall (a), positive in the fluid.
    pub fn height(&self, x: &Vec3) -> f64 {
        self.fluid_side * (x.y - self.position)
    }

    /// `x` in the wall's frame (the wall `y = 0`, the fluid at `y > 0`): the normal
    /// coordinate becomes the height.
    pub fn local(&self, x: &Vec3) -> Vec3 {
        Vec3::new(x.x, self.height(x), x.z)
    }

    /// A vector into (or out of) the wall's frame: the normal component flips when the
    /// fluid is below the wall (the frame is a translation and at most a reflection).
    pub fn reflect_normal(&self, v: &Vec3) -> Vec3 {
        Vec3::new(v.x, self.fluid_side * v.y, v.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_and_the_frame_are_measured_into_the_fluid() {
        let x = Vec3::new(1.0, 0.5, -2.0);
        let below = Wall::new(-1.0, true);
        assert_eq!(below.height(&x), 1.5);
        assert_eq!(below.local(&x), Vec3::new(1.0, 1.5, -2.0));
        let above = Wall::new(3.0, false);
        assert_eq!(above.height(&x), 2.5);
        assert_eq!(
            above.reflect_normal(&Vec3::new(1.0, 2.0, 3.0)),
            Vec3::new(1.0, -2.0, 3.0)
        );
    }
}
