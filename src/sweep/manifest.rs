//! The manifest that describes a sweep (`SWEEP_DIR/sweep.json`, serde) and its points:
//! the runs of the lattice nodes crossed with Ca and ν (lengths in a), and the layout of
//! a sweep directory.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::spec::COORD_SCALE;
use super::{LatticeSpec, Region, SweepError};
use crate::config::Scene;

/// Version tag of the manifest format written by this code.
pub const MANIFEST_FORMAT: &str = "vesipair-sweep/1";
/// File name of the manifest inside a sweep directory.
pub const MANIFEST_FILE: &str = "sweep.json";
/// File name of the base scene (resolved TOML) inside a sweep directory.
pub const SCENE_FILE: &str = "scene.toml";
/// Directory (inside a sweep directory) of the per-point logs and summaries.
pub const POINTS_DIR: &str = "points";

/// One run of a sweep (lengths in a).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Unique, file-name safe: `ca<Ca>-nu<ν>-y<y0>-z<z0>`.
    pub id: String,
    pub y0: f64,
    pub z0: f64,
    /// Initial and final R12.x (a): x0 = −X, x_end = +X.
    pub x0: f64,
    pub x_end: f64,
    pub capillary: f64,
    pub reduced_volume: f64,
    /// Trapezoid weight (a²) of this node in each region's rule.
    pub weights: BTreeMap<Region, f64>,
    /// The log and the summary JSON, relative to the sweep directory.
    pub log: String,
    pub summary: String,
}

impl SweepPoint {
    /// The `--set` overrides that turn the base scene into this point's scene.
    pub fn overrides(&self) -> Vec<String> {
        vec![
            format!("pair.x0={}", self.x0),
            format!("pair.x_end={}", self.x_end),
            format!("pair.y0={}", self.y0),
            format!("pair.z0={}", self.z0),
            format!("flow.capillary={}", self.capillary),
            format!("vesicle.reduced_volume={}", self.reduced_volume),
        ]
    }
}

impl SweepPoint {
    /// Rough number of time steps of the point at the time step `dt` (η a³/κ):
    /// [`crate::config::estimated_pair_steps`].
    pub fn estimated_steps(&self, dt: f64) -> f64 {
        crate::config::estimated_pair_steps(self.x0, self.x_end, self.capillary, self.y0, dt)
    }
}

/// The description of a sweep, stored as `SWEEP_DIR/sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    pub spec: LatticeSpec,
    /// The resolved base scene (TOML); each point overrides pair.*, flow.capillary and
    /// vesicle.reduced_volume. Also written to `SWEEP_DIR/scene.toml`.
    pub base_scene: String,
    /// Every point, in run order (group by Ca, then ν, then y0, then z0).
    pub points: Vec<SweepPoint>,
}

/// A number written for a file name: shortest form, `.` kept, `-` for minus.
fn id_number(v: f64) -> String {
    format!("{v}")
}

impl Manifest {
    /// Builds the manifest of `spec` over `base` (checks the spec and every point's scene).
    pub fn new(spec: LatticeSpec, base: &Scene) -> Result<Manifest, SweepError> {
        spec.validate()?;
        let base_scene = base.to_toml_string();
        let nodes = spec.nodes();
        let mut points = Vec::new();
        for &ca in &spec.capillaries {
            for &nu in &spec.reduced_volumes {
                for n in &nodes {
                    let x = if n.y0 <= spec.near_y + 1.0 / COORD_SCALE {
                        spec.extent_near
                    } else {
                        spec.extent
                    };
                    let id = format!(
                        "ca{}-nu{}-y{}-z{}",
                        id_number(ca),
                        id_number(nu),
                        id_number(n.y0),
                        id_number(n.z0)
                    );
                    let p = SweepPoint {
                        log: format!("{POINTS_DIR}/{id}.mcap"),
                        summary: format!("{POINTS_DIR}/{id}.json"),
                        id,
                        y0: n.y0,
                        z0: n.z0,
                        x0: -x,
                        x_end: x,
                        capillary: ca,
                        reduced_volume: nu,
                        weights: n.weights.clone(),
                    };
                    Scene::from_toml_str(&base_scene, &p.overrides()).map_err(|source| {
                        SweepError::PointScene {
                            id: p.id.clone(),
                            source,
                        }
                    })?;
                    points.push(p);
                }
            }
        }
        Ok(Manifest {
            format: MANIFEST_FORMAT.to_string(),
            spec,
            base_scene,
            points,
        })
    }

    /// The scene of `point`.
    pub fn point_scene(&self, point: &SweepPoint) -> Result<Scene, SweepError> {
        Scene::from_toml_str(&self.base_scene, &point.overrides()).map_err(|source| {
            SweepError::PointScene {
                id: point.id.clone(),
                source,
            }
        })
    }

    /// The base scene.
    pub fn scene(&self) -> Result<Scene, SweepError> {
        Scene::from_toml_str(&self.base_scene, &[]).map_err(SweepError::BaseScene)
    }

    /// Parses a manifest from JSON text (`path` names it in errors).
    pub fn from_json(text: &str, path: &Path) -> Result<Manifest, SweepError> {
        let m: Manifest = serde_json::from_str(text).map_err(|e| SweepError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        if m.format != MANIFEST_FORMAT {
            return Err(SweepError::Format {
                path: path.to_path_buf(),
                found: m.format,
            });
        }
        Ok(m)
    }

    /// The manifest as pretty JSON.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        Ok(serde_json::to_string_pretty(self)? + "\n")
    }

    /// Reads `dir/sweep.json`; [`SweepError::NoManifest`] if it does not exist.
    pub fn load(dir: &Path) -> Result<Manifest, SweepError> {
        let path = dir.join(MANIFEST_FILE);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(SweepError::NoManifest {
                    dir: dir.to_path_buf(),
                })
            }
            Err(source) => return Err(SweepError::Read { path, source }),
        };
        Manifest::from_json(&text, &path)
    }

    /// Writes `dir/sweep.json` (atomically) and `dir/scene.toml`, creating `dir/points`.
    pub fn save(&self, dir: &Path) -> Result<(), SweepError> {
        let write = |path: PathBuf, text: &str| -> Result<(), SweepError> {
            let tmp = path.with_extension("tmp");
            std::fs::write(&tmp, text)
                .and_then(|()| std::fs::rename(&tmp, &path))
                .map_err(|source| SweepError::Write { path, source })
        };
        let points = dir.join(POINTS_DIR);
        std::fs::create_dir_all(&points).map_err(|source| SweepError::Write {
            path: points,
            source,
        })?;
        write(dir.join(SCENE_FILE), &self.base_scene)?;
        let path = dir.join(MANIFEST_FILE);
        let json = self.to_json().map_err(|e| SweepError::Write {
            path: path.clone(),
            source: std::io::Error::other(e),
        })?;
        write(path, &json)
    }

    /// Number of points per region (a point on a region boundary counts in each).
    pub fn counts(&self) -> BTreeMap<Region, usize> {
        let mut out = BTreeMap::new();
        for p in &self.points {
            for r in p.weights.keys() {
                *out.entry(*r).or_insert(0) += 1;
            }
        }
        out
    }
}
