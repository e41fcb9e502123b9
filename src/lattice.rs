//! The paper's integration regions of initial offsets (y0, z0) for the self-diffusion
//! integral: A = [0,2]², B = [0,4]² \ A, C = [0,8]² \ [0,4]² (lengths in a), each a
//! union of axis-aligned rectangles. Shared by the sweep that runs the points and the
//! analysis that integrates them.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A region name that is none of A, B, C.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown region `{0}` (allowed: A, B, C)")]
pub struct UnknownRegion(pub String);

/// One of the paper's integration regions (lengths in a).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Region {
    /// [0,2]².
    A,
    /// [0,4]² \ [0,2]².
    B,
    /// [0,8]² \ [0,4]².
    C,
}

/// An axis-aligned rectangle `[y_lo, y_hi] × [z_lo, z_hi]` of initial offsets (a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub y: (f64, f64),
    pub z: (f64, f64),
}

impl Region {
    pub const ALL: [Region; 3] = [Region::A, Region::B, Region::C];

    /// The rectangles whose union is the region.
    pub fn rects(self) -> Vec<Rect> {
        let r = |y0, y1, z0, z1| Rect {
            y: (y0, y1),
            z: (z0, z1),
        };
        match self {
            Region::A => vec![r(0.0, 2.0, 0.0, 2.0)],
            Region::B => vec![r(2.0, 4.0, 0.0, 4.0), r(0.0, 2.0, 2.0, 4.0)],
            Region::C => vec![r(4.0, 8.0, 0.0, 8.0), r(0.0, 4.0, 4.0, 8.0)],
        }
    }

    /// The region's area (a²): 4, 12, 48.
    pub fn area(self) -> f64 {
        self.rects()
            .iter()
            .map(|r| (r.y.1 - r.y.0) * (r.z.1 - r.z.0))
            .sum()
    }

    /// The paper's Table 1 values `(f_y, f_z)` for the region (ν = 0.95, Ca = 50).
    pub fn paper_values(self) -> (f64, f64) {
        match self {
            Region::A => (0.028, 0.002),
            Region::B => (0.003, 0.004),
            Region::C => (0.001, 0.005),
        }
    }

    /// Default lattice spacing (a).
    pub fn default_spacing(self) -> f64 {
        match self {
            Region::A => 0.5,
            Region::B => 1.0,
            Region::C => 2.0,
        }
    }

    /// Whether `(y, z)` lies in the closed region.
    pub fn contains(self, y: f64, z: f64) -> bool {
        self.rects()
            .iter()
            .any(|r| y >= r.y.0 && y <= r.y.1 && z >= r.z.0 && z <= r.z.1)
    }
}

impl fmt::Display for Region {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Region::A => "A",
            Region::B => "B",
            Region::C => "C",
        })
    }
}

impl FromStr for Region {
    type Err = UnknownRegion;
    fn from_str(s: &str) -> Result<Region, UnknownRegion> {
        match s.trim() {
            "A" | "a" => Ok(Region::A),
            "B" | "b" => Ok(Region::B),
            "C" | "c" => Ok(Region::C),
            other => Err(UnknownRegion(other.to_string())),
        }
    }
}
