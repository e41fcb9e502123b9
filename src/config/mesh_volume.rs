//! What a scene's reduced volume prescribes of the triangulated mesh.

use serde::{Deserialize, Serialize};

/// What `vesicle.reduced_volume` prescribes of the triangulated mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshReducedVolume {
    /// The mesh's own ν (of its flat triangles) is `vesicle.reduced_volume`.
    Flat,
    /// The mesh's ν is `vesicle.reduced_volume` times its icosphere's (0.99852 at level
    /// 3): its excess area over its own round shape is the continuum vesicle's (the
    /// default: ψ converges from level 3 with a 2.6–7.5× smaller error, docs/near-sphere.md).
    #[default]
    Relative,
}

impl MeshReducedVolume {
    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            MeshReducedVolume::Flat => "flat",
            MeshReducedVolume::Relative => "relative",
        }
    }
}
