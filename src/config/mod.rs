//! Scene description: every physical and numerical parameter of a run, read from TOML.
//!
//! Units everywhere: length `a` (volume-equivalent radius), time `η a³/κ`, velocity
//! `κ/(η a²)`. The capillary number is `Ca = η γ̇ a³/κ`, so the shear rate in solver
//! units is `γ̇ = Ca`. Flow is along x, the shear gradient along y and the vorticity
//! along z: `v∞ = γ̇ y e_x`.
//!
//! A scene is read from a TOML document (every table and key optional, defaults are the
//! typical case of Gires et al. 2014, see `scenes/default.toml`), then `--set key=value`
//! overrides are applied to the parsed document, the result is deserialised and finally
//! [`Scene::validate`] checks every range. See `docs/scene.md` for the full key table.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::mesh;

/// Smallest icosphere level accepted for a run (level 1 is too coarse for the solver).
pub const MIN_RUN_LEVEL: u32 = 2;
/// Largest icosphere level accepted for a run.
pub const MAX_RUN_LEVEL: u32 = mesh::MAX_LEVEL;

/// The default `time.tolerance` (a).
pub const DEFAULT_STEP_TOLERANCE: f64 = 1e-4;

const _: () = assert!(MIN_RUN_LEVEL >= mesh::MIN_LEVEL && MIN_RUN_LEVEL <= MAX_RUN_LEVEL);

/// Errors produced while reading, overriding or validating a scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The scene file could not be read.
    #[error("cannot read scene file `{}`: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax error or a value of the wrong type. `message` is toml's report
    /// (with line and column when the error lies in the file, with the dotted key
    /// otherwise).
    #[error("cannot parse {origin}: {message}")]
    Parse { origin: String, message: String },
    /// A key that the scene format does not know.
    #[error("unknown key `{key}` in {origin}; {}allowed keys {}: {}", did_you_mean(key, allowed), table_label(key), allowed.join(", "))]
    UnknownKey {
        /// Full dotted path of the offending key, e.g. `flow.capilary`.
        key: String,
        /// Keys allowed in the table that contains it.
        allowed: Vec<String>,
        /// Where the key came from: the file or a `--set` override.
        origin: String,
    },
    /// A malformed `--set key=value` override.
    #[error("bad override `{text}`: {reason}")]
    BadOverride { text: String, reason: String },
    /// A value outside its allowed range.
    #[error("invalid value for `{field}`: {value} (allowed: {allowed})")]
    Invalid {
        field: String,
        value: String,
        allowed: String,
    },
    /// The pair would need more than twice the steps `time.max_steps` allows to reach
    /// `x_end` ([`Scene::estimated_steps`]).
    #[error(
        "the pair needs about {} steps to go from pair.x0 to pair.x_end (R12.x advancing at Ca·y0 at steps of time.dt; measured passages take 0.6 to 1 times this at fixed steps, up to 2 times under the step control), more than twice time.max_steps = {max_steps}: raise time.max_steps, or shorten the passage (pair.x0, pair.x_end), or increase pair.y0 or time.dt",
        round_count(*estimate)
    )]
    TooManySteps { estimate: f64, max_steps: u64 },
    /// The initial vesicles certainly overlap, whatever their orientation.
    #[error(
        "initial vesicles overlap: |R12| = {distance} (from pair.x0, pair.y0, pair.z0) is less than \
         {required}, the sum of the short semi-axes of the two vesicles"
    )]
    Overlap { distance: f64, required: f64 },
}

/// serde's messages with the Rust type names a scene author does not know put in words
/// (`expected f64` → `expected a number`).
fn plain_types(message: &str) -> String {
    let mut text = message.to_string();
    for (rust, words) in [
        ("f64", "a number"),
        ("f32", "a number"),
        ("u64", "a whole number >= 0"),
        ("u32", "a whole number >= 0"),
        ("u16", "a whole number >= 0"),
        ("u8", "a whole number >= 0"),
        ("usize", "a whole number >= 0"),
        ("i64", "a whole number"),
        ("i32", "a whole number"),
    ] {
        text = text.replace(&format!("expected {rust}"), &format!("expected {words}"));
    }
    text
}

/// The `allowed` key nearest to `key` by edit distance, if it is near enough to be a
/// likely misspelling (about a third of its letters differ at most: one in `yo`, three
/// in `capilary`).
pub(crate) fn nearest_key<'a>(key: &str, allowed: &'a [String]) -> Option<&'a str> {
    fn distance(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut diagonal = row[0];
            row[0] = i + 1;
            for (j, &cb) in b.iter().enumerate() {
                let substitution = diagonal + usize::from(ca != cb);
                diagonal = row[j + 1];
                row[j + 1] = substitution.min(row[j] + 1).min(row[j + 1] + 1);
            }
        }
        row[b.len()]
    }
    let leaf = key.rsplit('.').next().unwrap_or(key);
    allowed
        .iter()
        .map(|k| (distance(leaf, k), k.as_str()))
        .filter(|(d, k)| *d > 0 && 3 * d <= k.chars().count().max(leaf.chars().count()) + 2)
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

fn did_you_mean(key: &str, allowed: &[String]) -> String {
    match (nearest_key(key, allowed), key.rsplit_once('.')) {
        (Some(k), Some((table, _))) => format!("did you mean `{table}.{k}`? "),
        (Some(k), None) => format!("did you mean `{k}`? "),
        (None, _) => String::new(),
    }
}

fn table_label(key: &str) -> String {
    match key.rsplit_once('.') {
        Some((table, _)) => format!("in [{table}]"),
        None => "at top level".to_string(),
    }
}

/// Parameters of one vesicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VesicleParams {
    /// Reduced volume ν = 6√π V / A^{3/2}, in (0, 1].
    pub reduced_volume: f64,
    /// Volume-equivalent radius in units of a, > 0.
    pub radius: f64,
    /// Icosphere subdivision level, `MIN_RUN_LEVEL..=MAX_RUN_LEVEL`.
    pub mesh_level: u32,
}

impl Default for VesicleParams {
    fn default() -> Self {
        VesicleParams {
            reduced_volume: 0.95,
            radius: 1.0,
            mesh_level: 3,
        }
    }
}

/// Per-vesicle overrides of [`VesicleParams`]; `None` keeps the `[vesicle]` value.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VesicleOverride {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reduced_volume: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh_level: Option<u32>,
}

impl VesicleOverride {
    fn apply(&self, base: &VesicleParams) -> VesicleParams {
        VesicleParams {
            reduced_volume: self.reduced_volume.unwrap_or(base.reduced_volume),
            radius: self.radius.unwrap_or(base.radius),
            mesh_level: self.mesh_level.unwrap_or(base.mesh_level),
        }
    }
}

/// Initial separation and end of the pair stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Pair {
    /// Initial x component of R12 = C2 − C1 (a).
    pub x0: f64,
    /// Initial y component of R12 (a).
    pub y0: f64,
    /// Initial z component of R12 (a).
    pub z0: f64,
    /// The run ends when the x component of R12 reaches this value (a); > x0.
    pub x_end: f64,
    /// Levels of local refinement of each membrane where it faces the other during the
    /// passage, 0..=2 (0: none); `vesicle.mesh_level` plus this is at most 5.
    pub refine_levels: u32,
    /// Angular half-width of the refined band about the path of the other membrane's
    /// direction (degrees), in (0, 90]; each further level narrows it by two of its
    /// coarser edges.
    pub refine_width: f64,
}

impl Default for Pair {
    fn default() -> Self {
        Pair {
            x0: -10.0,
            y0: 0.5,
            z0: 0.0,
            x_end: 10.0,
            refine_levels: 0,
            refine_width: 40.0,
        }
    }
}

/// Time stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Time {
    /// Largest time step (η a³/κ), > 0; the step control (`tolerance`) shortens the steps
    /// where the motion is fast. Strain per step is `Ca · dt`.
    pub dt: f64,
    /// Hard cap on the number of pair-stage steps, > 0.
    pub max_steps: u64,
    /// Time integrator: `sbdf2` (the default: semi-implicit BDF2 in the membrane forces,
    /// second order, no bending step limit; one linear solve per step), `ab2`
    /// (Adams–Bashforth, second order) or `euler` (first order).
    pub integrator: IntegratorName,
    /// Time step while the two membranes are within 3 mean edge lengths of each other
    /// (η a³/κ), ≥ 0; the step there is `min(dt, contact_dt)`, 0 keeps `dt`. A large-step
    /// integrator (`sbdf2`) needs it at a close passage, where the membranes slide past
    /// each other by about `Ca · |y| · dt` per step and that must stay well below an edge.
    pub contact_dt: f64,
    /// Tolerance of the step control (a), ≥ 0: each step's local error is estimated as
    /// `(dt/2) maxᵢ |wᵢⁿ⁺¹ − wᵢⁿ|` (w: the vertices' step velocity), and the next step is
    /// shortened below `dt` (or `contact_dt`) to keep it near this, and lengthened back
    /// once it is below. 0 keeps every step at `dt`. The default keeps the default run's
    /// Δy within 0.05 % of its dt → 0 value (docs/speed-accuracy.md).
    pub tolerance: f64,
}

impl Default for Time {
    fn default() -> Self {
        Time {
            dt: 2.6e-3,
            max_steps: 2_000_000,
            integrator: IntegratorName::Sbdf2,
            contact_dt: 0.0,
            tolerance: DEFAULT_STEP_TOLERANCE,
        }
    }
}

/// Single-vesicle relaxation to steady tank-treading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Relax {
    /// Give up (error) after this strain γ̇ t, > 0.
    pub max_strain: f64,
    /// Steadiness is judged over this strain window, in (0, max_strain].
    pub window_strain: f64,
    /// Steady when the inclination ψ changes by less than this (rad) over the window, > 0.
    pub angle_tolerance: f64,
    /// ...and the relative change of the inertia eigenvalues over the window is below this, > 0.
    pub shape_tolerance: f64,
    /// Initial inclination of the long axis from the flow direction (rad), in (−π/2, π/2).
    pub initial_inclination: f64,
    /// Integrator of the relaxation (same names as `time.integrator`), at `time.dt`. Only
    /// the steady state counts here, and `sbdf2` (the default) reaches it at any ν: the
    /// explicit integrators' step limit falls with a near-sphere's large tension.
    pub integrator: IntegratorName,
}

impl Default for Relax {
    fn default() -> Self {
        Relax {
            max_strain: 60.0,
            window_strain: 2.0,
            angle_tolerance: 1e-3,
            shape_tolerance: 1e-3,
            initial_inclination: std::f64::consts::FRAC_PI_4,
            integrator: IntegratorName::Sbdf2,
        }
    }
}

/// Name of the discrete bending-force scheme (the implementation lives elsewhere).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BendingSchemeName {
    /// Willmore energy of the cotangent area gradient (see docs/bending.md).
    #[default]
    Cotangent,
    /// Jülicher's edge-based discretisation.
    Julicher,
    /// The cotangent scheme with mixed Voronoi dual areas (for locally refined meshes).
    VoronoiCotangent,
}

impl BendingSchemeName {
    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            BendingSchemeName::Cotangent => "cotangent",
            BendingSchemeName::Julicher => "julicher",
            BendingSchemeName::VoronoiCotangent => "voronoi_cotangent",
        }
    }
}

/// Arithmetic of the direct Stokeslet point sum (the implementation lives in `stokes`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelPrecisionName {
    /// Every pair in double precision.
    F64,
    /// Pairs in single precision about per-membrane origins, sums in double precision
    /// (the default: about 1e-7 relative error per sum, far below the discretisation
    /// error, for half the cost; docs/speed-accuracy.md).
    #[default]
    Mixed,
}

impl KernelPrecisionName {
    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            KernelPrecisionName::F64 => "f64",
            KernelPrecisionName::Mixed => "mixed",
        }
    }
}

/// Where the point rule between different membranes places the nodal forces (the
/// implementation lives in `stokes`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CouplingPointsName {
    /// At the vertices (the default).
    #[default]
    Vertex,
    /// At each vertex's hat centroid on the smooth surface (docs/solver-core.md).
    HatCentroid,
}

impl CouplingPointsName {
    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            CouplingPointsName::Vertex => "vertex",
            CouplingPointsName::HatCentroid => "hat_centroid",
        }
    }
}

/// Numerical parameters of the boundary-integral solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Solver {
    /// Bending-force discretisation.
    pub bending_scheme: BendingSchemeName,
    /// Arithmetic of the direct point sum: `mixed` (f32 pairs, f64 sums; the default) or
    /// `f64`.
    pub kernel_precision: KernelPrecisionName,
    /// Where the point rule between different membranes places each nodal force:
    /// `vertex` (the default) or `hat_centroid`. A single membrane is unaffected.
    pub coupling_points: CouplingPointsName,
    /// Relative residual of the iterative tension solve, in (0, 1).
    pub tension_tolerance: f64,
    /// Iteration cap of the tension solve, > 0.
    pub tension_max_iterations: u32,
    /// Residual of the linear solve of the `sbdf2` integrator relative to the explicit
    /// velocity's norm, in (0, 1).
    pub implicit_tolerance: f64,
    /// Iteration cap (single-layer applications per step) of that solve, > 0.
    pub implicit_max_iterations: u32,
    /// Relaxation time τ of the global area-drift correction (η a³/κ), > 0.
    pub area_relaxation_time: f64,
    /// Strength of tangential mesh smoothing relative to the shear rate, ≥ 0.
    pub mesh_regularization: f64,
    /// Near-singular quadrature within this many mean edge lengths of the other membrane, ≥ 0.
    pub near_field_edges: f64,
    /// Radius of the quadrature corrections' smooth window, in mean edges, 0 or [1, 8]
    /// ([`crate::stokes::QuadratureOptions::window_edges`]); 0 cuts sharply. Left out of the serialised
    /// scene when 0, so that scenes without it hash as before it existed.
    #[serde(skip_serializing_if = "flow::is_zero")]
    pub quadrature_window: f64,
    /// The near-singular quadrature splits a source triangle until each piece is this many
    /// times its size (centroid to farthest corner) away from the target, in [1, 16]: its
    /// error falls with it at an observed order of 2 to 5, its cost grows (more pieces).
    pub near_subdivision_ratio: f64,
    /// Most halvings of a triangle by that subdivision, 0..=12: pieces down to
    /// `2^-depth` of an edge, so the rule is resolved for gaps down to about
    /// `ratio · 2^-depth` mean edges.
    pub near_subdivision_depth: u32,
    /// Error budget of the cheaper coupling between distant membranes (their coarser mesh
    /// levels): it is used while its estimated largest error in the velocity one membrane
    /// induces on the other stays below this fraction of `max(Ca, 1)` (the imposed flow's
    /// velocity 1 a off the axis, κ/(η a²)), in [0, 1); 0 always couples at full resolution.
    pub far_tolerance: f64,
    /// Range of the numerical contact repulsion between membranes, in mean edge lengths
    /// (vertex pairs closer than this repel), ≥ 0; 0 disables it.
    pub contact_range: f64,
    /// Strength of the contact repulsion relative to the shear stress `Ca` (κ/a³), ≥ 0.
    pub contact_strength: f64,
    /// Contact range in a at any level (gaps to curved patches), [0, 1); 0: `contact_range`.
    pub contact_distance: f64,
    /// Steps between rebuilds of the tension preconditioner, > 0.
    pub preconditioner_refresh: u32,
    /// Start each tension solve from the linear extrapolation of the last two steps'
    /// tensions (fewer iterations); `false` starts from the last tension.
    pub tension_extrapolation: bool,
    /// What `vesicle.reduced_volume` prescribes of the mesh ([`MeshReducedVolume`]).
    pub mesh_reduced_volume: MeshReducedVolume,
    /// Subtract the `∫ G·n = 0` identity across membranes too (docs/near-contact.md).
    pub cross_normal_subtraction: bool,
    /// Rayon threads; 0 = all cores.
    pub threads: usize,
}

impl Default for Solver {
    fn default() -> Self {
        Solver {
            bending_scheme: BendingSchemeName::Julicher,
            kernel_precision: KernelPrecisionName::Mixed,
            coupling_points: CouplingPointsName::Vertex,
            tension_tolerance: 1e-8,
            tension_max_iterations: 100,
            implicit_tolerance: 1e-4,
            implicit_max_iterations: 60,
            area_relaxation_time: 0.05,
            mesh_regularization: 0.0,
            near_field_edges: 3.0,
            quadrature_window: 0.0,
            near_subdivision_ratio: 2.0,
            near_subdivision_depth: 5,
            far_tolerance: 1e-5,
            contact_range: 1.0,
            contact_strength: 50.0,
            contact_distance: 0.0,
            preconditioner_refresh: 100,
            tension_extrapolation: true,
            mesh_reduced_volume: MeshReducedVolume::Relative,
            cross_normal_subtraction: false,
            threads: 0,
        }
    }
}

/// Blow-up detection and stopping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Guard {
    /// The run fails when the largest membrane speed relative to the imposed flow, max|u − v∞|, exceeds
    /// `max_velocity · (1 + Ca)` (velocity unit κ/(η a²)); > 0.
    pub max_velocity: f64,
    /// The run fails when any triangle angle falls below this (degrees); in [0, 60).
    pub min_angle_degrees: f64,
    /// The run stops when the gap between the membranes falls below this (a); ≥ 0.
    pub min_gap: f64,
    /// The run fails when the vertex velocities reverse direction and grow in this many
    /// consecutive steps (an explicit integrator past its stability limit); 0 disables.
    pub oscillation_steps: u32,
    /// What a pair run does when the gap between the membranes falls below one mean edge
    /// length (the meshes no longer resolve it; Δy then depends on the contact
    /// regularisation): `warn` (finish, flag the summary, warn) or `error` (stop).
    pub unresolved_contact: ContactPolicy,
}

/// See [`Guard::unresolved_contact`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactPolicy {
    /// Finish the run; the summary's `contact_resolved` is false and a warning is printed.
    #[default]
    Warn,
    /// Stop the run with an error (the log stays readable).
    Error,
}

impl Guard {}

impl Default for Guard {
    fn default() -> Self {
        Guard {
            max_velocity: 1000.0,
            min_angle_degrees: 5.0,
            min_gap: 0.0,
            oscillation_steps: 8,
            unresolved_contact: ContactPolicy::Warn,
        }
    }
}

/// How the run log's chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogCompression {
    /// zstd at `record.compression_level`.
    Zstd,
    /// LZ4 frames (fast mode): less CPU than zstd, larger files.
    #[default]
    Lz4,
    /// Uncompressed chunks.
    None,
}

impl LogCompression {
    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            LogCompression::Zstd => "zstd",
            LogCompression::Lz4 => "lz4",
            LogCompression::None => "none",
        }
    }
}

/// What the run log records and how often (see docs/log-format.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Record {
    /// Per-vesicle states every this many steps (1: every step), ≥ 1. The small pair and
    /// solver messages are recorded every step whatever this is.
    pub every: u64,
    /// Viewer topics (Foxglove scene, point clouds) every this many steps, ≥ 1.
    pub viz_every: u64,
    /// Solver caches are reset, and the state recorded, every this many steps: the points
    /// a run can be resumed from bitwise, ≥ 1.
    pub checkpoint_every: u64,
    /// Complete chunks reach the disk at least this often (s of wall time), > 0.
    pub flush_seconds: f64,
    /// Compression of the log's chunks: zstd, lz4 or none.
    pub compression: LogCompression,
    /// zstd level of the log's chunks, 1..=19 (unused by lz4 and none).
    pub compression_level: u32,
}

impl Default for Record {
    fn default() -> Self {
        Record {
            every: 1,
            viz_every: 10,
            checkpoint_every: 200,
            flush_seconds: 2.0,
            compression: LogCompression::Lz4,
            compression_level: 1,
        }
    }
}

/// A complete scene.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    pub flow: Flow,
    /// A no-slip plane wall normal to y; none in free space.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall: Option<WallParams>,
    /// Defaults for both vesicles.
    pub vesicle: VesicleParams,
    /// Overrides for vesicle 1 (index 0).
    pub vesicle1: VesicleOverride,
    /// Overrides for vesicle 2 (index 1).
    pub vesicle2: VesicleOverride,
    pub pair: Pair,
    pub time: Time,
    pub relax: Relax,
    pub solver: Solver,
    pub guard: Guard,
    pub record: Record,
}

impl Scene {
    /// The default scene file, every key present and commented.
    pub const DEFAULT_TOML: &'static str = include_str!("../../scenes/default.toml");

    /// Parses a scene from TOML text, applies `key=value` overrides, then validates.
    pub fn from_toml_str(text: &str, overrides: &[String]) -> Result<Scene, SceneError> {
        Self::parse_with_origin(text, overrides, "scene TOML")
    }

    /// Reads, parses, overrides and validates a scene file.
    pub fn from_file(path: &Path, overrides: &[String]) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse_with_origin(
            &text,
            overrides,
            &format!("scene file `{}`", path.display()),
        )
    }

    fn parse_with_origin(
        text: &str,
        overrides: &[String],
        origin: &str,
    ) -> Result<Scene, SceneError> {
        let parse_error = |e: toml::de::Error| SceneError::Parse {
            origin: origin.to_string(),
            message: plain_types(e.to_string().trim_end()),
        };
        let mut table: toml::Table = text.parse().map_err(parse_error)?;
        let schema = schema();
        check_keys(&table, &schema, "", origin)?;

        let scene = if overrides.is_empty() {
            // Deserialise from the text itself so that type errors carry line and column.
            toml::from_str::<Scene>(text).map_err(parse_error)?
        } else {
            for item in overrides {
                apply_override(&mut table, &schema, item)?;
            }
            match toml::Value::Table(table).try_into::<Scene>() {
                Ok(scene) => scene,
                Err(merged) => {
                    // Blame the file (with line/column) if it is already wrong on its own.
                    if let Err(e) = toml::from_str::<Scene>(text) {
                        return Err(parse_error(e));
                    }
                    return Err(SceneError::Parse {
                        origin: format!("{origin} with --set overrides"),
                        message: plain_types(
                            &merged.to_string().trim_end().replace("\nin `", " in `"),
                        ),
                    });
                }
            }
        };
        scene.validate()?;
        Ok(scene)
    }

    /// The default scene; equal to parsing [`Scene::DEFAULT_TOML`].
    pub fn default_scene() -> Scene {
        Scene::default()
    }

    /// Parameters of vesicle `index` (0 or 1): `[vesicle]` with `[vesicle1]` or
    /// `[vesicle2]` overrides applied.
    ///
    /// # Panics
    /// If `index > 1`.
    pub fn vesicle(&self, index: usize) -> VesicleParams {
        match index {
            0 => self.vesicle1.apply(&self.vesicle),
            1 => self.vesicle2.apply(&self.vesicle),
            _ => panic!("vesicle index must be 0 or 1, got {index}"),
        }
    }

    /// Semi-axes `(long, short)` of the prolate spheroid of vesicle `index` (0 or 1).
    pub fn semi_axes(&self, index: usize) -> (f64, f64) {
        let v = self.vesicle(index);
        mesh::prolate_semi_axes(v.reduced_volume, v.radius)
    }

    /// The full resolved scene as TOML (parses back to an equal scene).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a Scene always serialises to TOML")
    }
}

mod flow;
pub use flow::{Flow, FlowProfile, WallParams};
mod integrator;
pub use integrator::{measured_limit, IntegratorName};
mod mesh_volume;
pub use mesh_volume::MeshReducedVolume;
mod overrides;
pub use overrides::key_is_given;
use overrides::{apply_override, check_keys, schema};
mod params;
pub use params::{
    imposed_flow, relax_params, relax_settings, step_params, PRECONDITIONER_ITERATIONS,
    QUADRATURE_DRIFT, RELAX_KEY_VERSION, VOLUME_CORRECTION,
};
mod validate;
pub use validate::{estimated_pair_steps, MAX_THREADS};
mod physics;
pub use physics::{differing_keys, passage_keys, physics_keys, scene_keys, OFFSET_KEYS};

/// A count of steps for people: whole below ten million (`2000`), two significant digits
/// above (`4.0e10`).
fn round_count(n: f64) -> String {
    if n < 1e7 {
        format!("{n:.0}")
    } else {
        format!("{n:.1e}")
    }
}

#[cfg(test)]
mod tests;
