//! Sweeps over the initial offset (y0, z0) of a vesicle pair, for the self-diffusion
//! integral of physics.md §4 (the paper's Table 1):
//!
//! ```text
//! f_α = (3/2π) ∫∫_{[0,∞)²} Δ_l,α² y0 dy0 dz0,   Δ_l = Δ/2,   α = y, z   (lengths in a)
//! ```
//!
//! This module is pure: the lattice of initial offsets over the paper's regions
//! A = [0,2]², B = [0,4]² \ A, C = [0,8]² \ [0,4]², the trapezoid weights of each lattice
//! node, the manifest that describes a sweep (serde), shards, and what to do with a point
//! given the state of its log. The `vesipair sweep` command runs the points as child
//! processes, and `vesipair-diffusion`
//! integrates the recorded displacements (`analysis::diffusion`).
//!
//! ## Lattice
//!
//! Each region is a union of axis-aligned rectangles (y0 range × z0 range):
//! A = [0,2]×[0,2]; B = [2,4]×[0,4] ∪ [0,2]×[2,4]; C = [4,8]×[0,8] ∪ [0,4]×[4,8].
//! Each rectangle carries a tensor lattice of spacing h (the region's spacing, which must
//! divide the rectangle's sides), plus the extra y0 nodes `refine_y` (default 0.1, the
//! paper's smallest offset) in every rectangle whose y0 range contains them strictly.
//! The trapezoid rule on a rectangle with sorted 1D nodes t_0 < … < t_n gives node k the
//! weight `w_k = (t_{k+1} − t_{k−1})/2` (one-sided at the ends), and the 2D weight of a
//! node is `w_y · w_z` (a²). Nodes shared by two rectangles (on their common edge) are one
//! point with one weight per region. Nodes with y0 = 0 are not run: the integrand
//! `Δ² y0` vanishes there whatever Δ is (and at y0 = 0 the vesicles do not pass each
//! other), so they contribute exactly zero.
//!
//! Each point runs from x0 = −X to x_end = +X with X = `extent` (40a), or
//! `extent_near` (80a) for y0 ≤ `near_y` (0.1a) where the interaction lasts longer: the
//! paper's choices.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::config::{Scene, SceneError};
pub use crate::lattice::{Rect, Region};

impl From<crate::lattice::UnknownRegion> for SweepError {
    fn from(e: crate::lattice::UnknownRegion) -> Self {
        SweepError::UnknownRegion(e.0)
    }
}

/// Version tag of the manifest format written by this code.
pub const MANIFEST_FORMAT: &str = "vesipair-sweep/1";
/// File name of the manifest inside a sweep directory.
pub const MANIFEST_FILE: &str = "sweep.json";
/// File name of the base scene (resolved TOML) inside a sweep directory.
pub const SCENE_FILE: &str = "scene.toml";
/// Directory (inside a sweep directory) of the per-point logs and summaries.
pub const POINTS_DIR: &str = "points";

/// Coordinates are compared after rounding to this many units per a (1e-9 a).
const COORD_SCALE: f64 = 1e9;

/// Errors of sweep set-up and bookkeeping.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    #[error("unknown region `{0}` (allowed: A, B, C)")]
    UnknownRegion(String),
    #[error("bad spacing `{text}`: {reason} (expected e.g. A=0.5,B=1,C=2, lengths in a)")]
    BadSpacing { text: String, reason: String },
    #[error("bad list `{text}`: {reason}")]
    BadList { text: String, reason: String },
    #[error("bad shard `{text}`: {reason} (expected K/N with 1 ≤ K ≤ N, e.g. --shard 1/4)")]
    BadShard { text: String, reason: String },
    #[error("invalid sweep parameter `{field}`: {value} (allowed: {allowed})")]
    Invalid {
        field: String,
        value: String,
        allowed: String,
    },
    #[error("point {id}: {source}")]
    PointScene {
        id: String,
        #[source]
        source: SceneError,
    },
    #[error("the base scene of the sweep: {0}")]
    BaseScene(#[source] SceneError),
    #[error("cannot read the sweep manifest {}: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{} is not a valid sweep manifest: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("{} has format `{found}`; this program reads `{MANIFEST_FORMAT}`", path.display())]
    Format { path: PathBuf, found: String },
    #[error("no sweep manifest in {} (expected {}): create one with `vesipair sweep {}`", dir.display(), dir.join(MANIFEST_FILE).display(), dir.display())]
    NoManifest { dir: PathBuf },
    #[error("cannot start {what}: {source}")]
    Spawn {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("relaxing the vesicle for point {id} failed: {message}")]
    Relax { id: String, message: String },
    #[error("the sweep in {} was created with other parameters; they differ in: {}. Use another directory, or drop the differing options to reuse the existing sweep", dir.display(), differences.join("; "))]
    Mismatch {
        dir: PathBuf,
        differences: Vec<String>,
    },
}

/// Parses `A,B` into regions (sorted, without repeats).
pub fn parse_regions(text: &str) -> Result<Vec<Region>, SweepError> {
    let mut out: Vec<Region> = text
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(Region::from_str)
        .collect::<Result<_, _>>()?;
    out.sort();
    out.dedup();
    if out.is_empty() {
        return Err(SweepError::UnknownRegion(text.to_string()));
    }
    Ok(out)
}

/// Parses `A=0.5,B=1` into spacings (a) per region; regions not named are absent.
pub fn parse_spacing(text: &str) -> Result<BTreeMap<Region, f64>, SweepError> {
    let bad = |reason: &str| SweepError::BadSpacing {
        text: text.to_string(),
        reason: reason.to_string(),
    };
    let mut out = BTreeMap::new();
    for item in text.split(',').filter(|s| !s.trim().is_empty()) {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| bad(&format!("`{item}` has no `=`")))?;
        let region = Region::from_str(k)?;
        let h: f64 = v
            .trim()
            .parse()
            .map_err(|_| bad(&format!("`{}` is not a number", v.trim())))?;
        out.insert(region, h);
    }
    if out.is_empty() {
        return Err(bad("empty"));
    }
    Ok(out)
}

/// Parses a comma-separated list of numbers (`10,50,100`).
pub fn parse_list(text: &str) -> Result<Vec<f64>, SweepError> {
    text.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| {
            s.trim().parse::<f64>().map_err(|_| SweepError::BadList {
                text: text.to_string(),
                reason: format!("`{}` is not a number", s.trim()),
            })
        })
        .collect()
}

/// Everything that defines a sweep's lattice (lengths in a).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatticeSpec {
    /// Regions covered, sorted.
    pub regions: Vec<Region>,
    /// Lattice spacing per region (a); must divide the region's rectangle sides (2 for
    /// A and B, 4 for C).
    pub spacing: BTreeMap<Region, f64>,
    /// Extra y0 nodes (a) inserted in every rectangle whose y0 range holds them strictly.
    pub refine_y: Vec<f64>,
    /// |x0| = |x_end| (a) of a point.
    pub extent: f64,
    /// |x0| = |x_end| (a) of points with y0 ≤ `near_y`.
    pub extent_near: f64,
    /// Offset (a) at or below which `extent_near` applies.
    pub near_y: f64,
    /// Capillary numbers Ca (dimensionless) crossed with the lattice.
    pub capillaries: Vec<f64>,
    /// Reduced volumes ν crossed with the lattice (sets `vesicle.reduced_volume`).
    pub reduced_volumes: Vec<f64>,
}

impl LatticeSpec {
    /// The paper's set-up for the given regions, with Ca and ν of `scene`.
    pub fn paper(regions: Vec<Region>, scene: &Scene) -> LatticeSpec {
        LatticeSpec {
            spacing: regions.iter().map(|&r| (r, r.default_spacing())).collect(),
            regions,
            refine_y: vec![0.1],
            extent: 40.0,
            extent_near: 80.0,
            near_y: 0.1,
            capillaries: vec![scene.flow.capillary],
            reduced_volumes: vec![scene.vesicle.reduced_volume],
        }
    }

    /// Checks ranges: positive finite spacings dividing the rectangles, extents > 0,
    /// refinement nodes inside (0, 8), Ca ≥ 0, ν in (0, 1], lists not empty.
    pub fn validate(&self) -> Result<(), SweepError> {
        let invalid = |field: &str, value: String, allowed: &str| SweepError::Invalid {
            field: field.to_string(),
            value,
            allowed: allowed.to_string(),
        };
        if self.regions.is_empty() {
            return Err(invalid(
                "regions",
                "(none)".into(),
                "one or more of A, B, C",
            ));
        }
        for r in &self.regions {
            let h = self.spacing_of(*r);
            if !(h.is_finite() && h > 0.0) {
                return Err(invalid(&format!("spacing {r}"), h.to_string(), "> 0 (a)"));
            }
            for rect in r.rects() {
                for side in [rect.y.1 - rect.y.0, rect.z.1 - rect.z.0] {
                    let n = side / h;
                    if (n - n.round()).abs() > 1e-9 || n.round() < 1.0 {
                        return Err(invalid(
                            &format!("spacing {r}"),
                            h.to_string(),
                            &format!(
                                "a divisor of {side} a (e.g. {}, {}, {})",
                                side / 2.0,
                                side / 4.0,
                                side / 8.0
                            ),
                        ));
                    }
                }
            }
        }
        for &y in &self.refine_y {
            if !(y > 0.0 && y < 8.0) {
                return Err(invalid("refine_y", y.to_string(), "in (0, 8) a"));
            }
        }
        for (field, v) in [("extent", self.extent), ("extent_near", self.extent_near)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, v.to_string(), "> 0 (a)"));
            }
        }
        if !(self.near_y.is_finite() && self.near_y >= 0.0) {
            return Err(invalid("near_y", self.near_y.to_string(), "≥ 0 (a)"));
        }
        if self.capillaries.is_empty()
            || self
                .capillaries
                .iter()
                .any(|c| !(c.is_finite() && *c > 0.0))
        {
            return Err(invalid(
                "capillary",
                format!("{:?}", self.capillaries),
                "one or more finite Ca > 0",
            ));
        }
        if self.reduced_volumes.is_empty()
            || self
                .reduced_volumes
                .iter()
                .any(|v| !(*v > 0.0 && *v <= 1.0))
        {
            return Err(invalid(
                "reduced_volume",
                format!("{:?}", self.reduced_volumes),
                "one or more ν in (0, 1]",
            ));
        }
        Ok(())
    }

    /// The spacing of `region` (a): the given one, else the default.
    pub fn spacing_of(&self, region: Region) -> f64 {
        self.spacing
            .get(&region)
            .copied()
            .unwrap_or_else(|| region.default_spacing())
    }

    /// The lattice nodes with y0 > 0 and their trapezoid weights per region (a²), sorted
    /// by (y0, z0). Nodes at y0 = 0 are left out (their integrand is zero).
    pub fn nodes(&self) -> Vec<Node> {
        let key = |v: f64| (v * COORD_SCALE).round() as i64;
        let mut map: BTreeMap<(i64, i64), Node> = BTreeMap::new();
        for &region in &self.regions {
            let h = self.spacing_of(region);
            for rect in region.rects() {
                let mut ys = uniform(rect.y, h);
                ys.extend(
                    self.refine_y
                        .iter()
                        .copied()
                        .filter(|&y| y > rect.y.0 && y < rect.y.1),
                );
                let ys = sorted_unique(ys);
                let zs = sorted_unique(uniform(rect.z, h));
                let wy = trapezoid_weights(&ys);
                let wz = trapezoid_weights(&zs);
                for (y, wy) in ys.iter().zip(&wy) {
                    if key(*y) == 0 {
                        continue;
                    }
                    for (z, wz) in zs.iter().zip(&wz) {
                        let node = map.entry((key(*y), key(*z))).or_insert_with(|| Node {
                            y0: *y,
                            z0: *z,
                            weights: BTreeMap::new(),
                        });
                        *node.weights.entry(region).or_insert(0.0) += wy * wz;
                    }
                }
            }
        }
        map.into_values().collect()
    }
}

/// A lattice node: an initial offset and its trapezoid weight (a²) in each region whose
/// rule uses it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    pub y0: f64,
    pub z0: f64,
    pub weights: BTreeMap<Region, f64>,
}

/// `lo, lo + h, …, hi` (h divides hi − lo).
fn uniform((lo, hi): (f64, f64), h: f64) -> Vec<f64> {
    let n = ((hi - lo) / h).round() as usize;
    (0..=n)
        .map(|k| lo + (hi - lo) * k as f64 / n as f64)
        .collect()
}

fn sorted_unique(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1.0 / COORD_SCALE);
    v
}

/// Weights of the composite trapezoid rule on sorted nodes `t`:
/// `w_k = (t_{k+1} − t_{k−1})/2`, `w_0 = (t_1 − t_0)/2`, `w_n = (t_n − t_{n−1})/2`.
pub fn trapezoid_weights(t: &[f64]) -> Vec<f64> {
    let n = t.len();
    (0..n)
        .map(|k| {
            let left = if k > 0 { t[k] - t[k - 1] } else { 0.0 };
            let right = if k + 1 < n { t[k + 1] - t[k] } else { 0.0 };
            0.5 * (left + right)
        })
        .collect()
}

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
    /// Rough number of time steps of the point: R12.x advances at about γ̇ y0 = Ca·y0 in
    /// the far field, so `(x_end − x0) / (Ca · y0 · dt)` for the time step `dt` (η a³/κ).
    /// A rough figure: y grows by Δy during the passage, which speeds R12.x up (level-2
    /// runs at |x| = 3a: 946–1152 steps against 1200 at y0 = 1a, 581–593 against 600 at
    /// y0 = 2a).
    pub fn estimated_steps(&self, dt: f64) -> f64 {
        (self.x_end - self.x0) / (self.capillary * self.y0 * dt)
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

/// What the user asked for on the command line; `None` where nothing was given.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SpecRequest {
    pub regions: Option<Vec<Region>>,
    pub spacing: Option<BTreeMap<Region, f64>>,
    pub refine_y: Option<Vec<f64>>,
    pub extent: Option<f64>,
    pub extent_near: Option<f64>,
    pub near_y: Option<f64>,
    pub capillaries: Option<Vec<f64>>,
    pub reduced_volumes: Option<Vec<f64>>,
}

impl SpecRequest {
    /// The spec this request makes over `scene`: the paper's defaults where not given.
    pub fn resolve(&self, scene: &Scene) -> LatticeSpec {
        let regions = self.regions.clone().unwrap_or_else(|| Region::ALL.to_vec());
        let mut spec = LatticeSpec::paper(regions, scene);
        if let Some(s) = &self.spacing {
            for (r, h) in s {
                spec.spacing.insert(*r, *h);
            }
            let regions = spec.regions.clone();
            spec.spacing.retain(|r, _| regions.contains(r));
        }
        if let Some(v) = &self.refine_y {
            spec.refine_y = v.clone();
        }
        if let Some(v) = self.extent {
            spec.extent = v;
        }
        if let Some(v) = self.extent_near {
            spec.extent_near = v;
        }
        if let Some(v) = self.near_y {
            spec.near_y = v;
        }
        if let Some(v) = &self.capillaries {
            spec.capillaries = v.clone();
        }
        if let Some(v) = &self.reduced_volumes {
            spec.reduced_volumes = v.clone();
        }
        spec
    }

    /// The fields given here that differ from `spec` (empty: compatible).
    pub fn differences(&self, spec: &LatticeSpec) -> Vec<String> {
        let mut out = Vec::new();
        let mut cmp = |name: &str, given: Option<String>, have: String| {
            if let Some(g) = given {
                if g != have {
                    out.push(format!("{name}: given {g}, manifest {have}"));
                }
            }
        };
        cmp(
            "regions",
            self.regions.as_ref().map(|v| format!("{v:?}")),
            format!("{:?}", spec.regions),
        );
        if let Some(s) = &self.spacing {
            for (r, h) in s {
                cmp(
                    &format!("spacing {r}"),
                    Some(h.to_string()),
                    spec.spacing_of(*r).to_string(),
                );
            }
        }
        cmp(
            "refine-y",
            self.refine_y.as_ref().map(|v| format!("{v:?}")),
            format!("{:?}", spec.refine_y),
        );
        cmp(
            "extent",
            self.extent.map(|v| v.to_string()),
            spec.extent.to_string(),
        );
        cmp(
            "extent-near",
            self.extent_near.map(|v| v.to_string()),
            spec.extent_near.to_string(),
        );
        cmp(
            "near-y",
            self.near_y.map(|v| v.to_string()),
            spec.near_y.to_string(),
        );
        cmp(
            "capillary",
            self.capillaries.as_ref().map(|v| format!("{v:?}")),
            format!("{:?}", spec.capillaries),
        );
        cmp(
            "reduced-volume",
            self.reduced_volumes.as_ref().map(|v| format!("{v:?}")),
            format!("{:?}", spec.reduced_volumes),
        );
        out
    }
}

/// The manifest to use for `dir`: the existing one if the request (and `scene`, if given)
/// agrees with it, else a new one. Returns whether it was created.
pub fn open_or_create(
    dir: &Path,
    request: &SpecRequest,
    scene: Option<&Scene>,
) -> Result<(Manifest, bool), SweepError> {
    match Manifest::load(dir) {
        Ok(existing) => {
            let mut differences = request.differences(&existing.spec);
            if let Some(s) = scene {
                if s.to_toml_string() != existing.base_scene {
                    let have = existing.scene()?;
                    differences.push(scene_difference(s, &have));
                }
            }
            if !differences.is_empty() {
                return Err(SweepError::Mismatch {
                    dir: dir.to_path_buf(),
                    differences,
                });
            }
            Ok((existing, false))
        }
        Err(SweepError::NoManifest { .. }) => {
            let base = match scene {
                Some(s) => s.clone(),
                None => {
                    Scene::from_toml_str(Scene::DEFAULT_TOML, &[]).map_err(SweepError::BaseScene)?
                }
            };
            let m = Manifest::new(request.resolve(&base), &base)?;
            m.save(dir)?;
            Ok((m, true))
        }
        Err(e) => Err(e),
    }
}

/// The scene keys whose values differ between two scenes, as text.
fn scene_difference(given: &Scene, have: &Scene) -> String {
    let flat = |s: &Scene| -> BTreeMap<String, String> {
        let mut out = BTreeMap::new();
        if let Ok(toml::Value::Table(t)) = toml::Value::try_from(s) {
            for (table, v) in t {
                if let toml::Value::Table(inner) = v {
                    for (k, v) in inner {
                        out.insert(format!("{table}.{k}"), v.to_string());
                    }
                }
            }
        }
        out
    };
    let (g, h) = (flat(given), flat(have));
    let keys: Vec<String> = g
        .iter()
        .filter(|(k, v)| h.get(*k) != Some(*v))
        .map(|(k, v)| {
            format!(
                "{k} = {v} (manifest: {})",
                h.get(k).map_or("unset", String::as_str)
            )
        })
        .collect();
    if keys.is_empty() {
        "the base scene".into()
    } else {
        format!("scene {}", keys.join(", "))
    }
}

/// A shard of a sweep: the points `i` with `i mod count == index` (`index` 0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether point number `i` (0-based, manifest order) belongs to this shard.
    pub fn contains(&self, i: usize) -> bool {
        i % self.count == self.index
    }

    /// Parses `K/N`, K 1-based: `--shard 1/2` and `--shard 2/2` together make the sweep.
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = |reason: &str| SweepError::BadShard {
            text: text.to_string(),
            reason: reason.to_string(),
        };
        let (k, n) = text.split_once('/').ok_or_else(|| bad("no `/`"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a whole number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if n == 0 {
            return Err(bad("N must be at least 1"));
        }
        if k == 0 || k > n {
            return Err(bad(&format!("K must be in 1..={n} (K is 1-based)")));
        }
        Ok(Shard {
            index: k - 1,
            count: n,
        })
    }

    /// The shard of a SLURM array task: index `SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN`
    /// (MIN taken as 0 if unset), count `SLURM_ARRAY_TASK_COUNT` or `count` if given.
    /// `None` when `SLURM_ARRAY_TASK_ID` is unset. `var` reads an environment variable.
    pub fn from_slurm(
        var: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> Result<Option<Shard>, SweepError> {
        let Some(id) = var("SLURM_ARRAY_TASK_ID") else {
            return Ok(None);
        };
        let bad = |reason: String| SweepError::BadShard {
            text: format!("SLURM_ARRAY_TASK_ID={id}"),
            reason,
        };
        let num = |name: &str, v: &str| -> Result<usize, SweepError> {
            v.trim()
                .parse()
                .map_err(|_| bad(format!("{name} = `{v}` is not a whole number")))
        };
        let id_n = num("SLURM_ARRAY_TASK_ID", &id)?;
        let min = match var("SLURM_ARRAY_TASK_MIN") {
            Some(v) => num("SLURM_ARRAY_TASK_MIN", &v)?,
            None => 0,
        };
        let count = match count {
            Some(c) => c,
            None => match var("SLURM_ARRAY_TASK_COUNT") {
                Some(v) => num("SLURM_ARRAY_TASK_COUNT", &v)?,
                None => {
                    return Err(bad(
                        "SLURM_ARRAY_TASK_COUNT is unset: give --shard-count N".into()
                    ))
                }
            },
        };
        if count == 0 {
            return Err(bad("the shard count must be at least 1".into()));
        }
        let index = id_n
            .checked_sub(min)
            .filter(|i| *i < count)
            .ok_or_else(|| bad(format!("task {id_n} − min {min} is not in 0..{count}")))?;
        Ok(Some(Shard { index, count }))
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index + 1, self.count)
    }
}

/// What a point's files say about it.
#[derive(Debug, Clone, PartialEq)]
pub enum PointState {
    /// No log.
    Missing,
    /// A log that cannot be read (e.g. killed before its header reached the disk).
    Unreadable(String),
    /// The log's summary status is `complete`.
    Complete,
    /// The run failed (log summary `failed`, or a failure marker without a log).
    Failed(String),
    /// A log without a `complete` summary: interrupted or killed.
    Interrupted,
}

/// What to do with a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Already complete.
    Skip,
    /// Start a fresh run (replacing any unusable log).
    Run,
    /// Continue an interrupted log with `vesipair resume`.
    Resume,
    /// Failed before; left alone (reported) unless retried.
    LeaveFailed,
}

/// The action for a point in `state`; failed points are re-run only if `retry_failed`.
pub fn action(state: &PointState, retry_failed: bool) -> Action {
    match state {
        PointState::Complete => Action::Skip,
        PointState::Missing | PointState::Unreadable(_) => Action::Run,
        PointState::Interrupted => Action::Resume,
        PointState::Failed(_) if retry_failed => Action::Run,
        PointState::Failed(_) => Action::LeaveFailed,
    }
}

#[cfg(test)]
mod tests;
