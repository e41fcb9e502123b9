//! The scene's imposed flow and its optional wall: `[flow]` and `[wall]`.

use serde::{Deserialize, Serialize};

/// Imposed flow.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Flow {
    /// Capillary number `Ca = η γ̇ a³/κ` (= shear rate in solver units), > 0; with a wall,
    /// the shear rate at the wall.
    pub capillary: f64,
    /// Viscosity ratio λ (inner/outer); only 1 is supported.
    pub viscosity_ratio: f64,
    /// The velocity profile across y. Left out of the serialised scene when it is the
    /// default, so that free-space scenes serialise (and hash) as before it existed.
    #[serde(skip_serializing_if = "FlowProfile::is_shear")]
    pub profile: FlowProfile,
    /// Width `L_y` of the channel for the quadratic profile (a), measured from the wall;
    /// 0 with the shear profile. Left out of the serialised scene when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub channel_width: f64,
}

impl Default for Flow {
    fn default() -> Self {
        Flow {
            capillary: 50.0,
            viscosity_ratio: 1.0,
            profile: FlowProfile::Shear,
            channel_width: 0.0,
        }
    }
}

pub(super) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// The imposed velocity profile `v∞ = v(y) e_x`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlowProfile {
    /// Simple shear `Ca · y`, or `Ca · (y − y_wall)` with a wall.
    #[default]
    Shear,
    /// The paper's channel flow `Ca · h (1 − h/L_y)`, `h` the height above the wall
    /// (needs `[wall]` and `flow.channel_width`).
    Quadratic,
}

impl FlowProfile {
    fn is_shear(&self) -> bool {
        *self == FlowProfile::Shear
    }

    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            FlowProfile::Shear => "shear",
            FlowProfile::Quadratic => "quadratic",
        }
    }
}

/// `[wall]`: a no-slip plane `y = position` (a). The pair's midpoint starts at y = 0, so
/// `position = −4` (the default) puts the wall 4 a below it; the vesicles must start on
/// one side of it, and the fluid is that side. The default pair with the wall 3 a below
/// fails at its passage (docs/wall.md, "Where it fails").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WallParams {
    /// The wall's y (a), finite.
    pub position: f64,
}

impl Default for WallParams {
    fn default() -> Self {
        WallParams { position: -4.0 }
    }
}
