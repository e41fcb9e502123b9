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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::mesh;

/// Smallest icosphere level accepted for a run (level 1 is too coarse for the solver).
pub const MIN_RUN_LEVEL: u32 = 2;
/// Largest icosphere level accepted for a run.
pub const MAX_RUN_LEVEL: u32 = mesh::MAX_LEVEL;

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
    #[error("unknown key `{key}` in {origin}; allowed keys {}: {}", table_label(key), allowed.join(", "))]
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
    /// The initial vesicles certainly overlap, whatever their orientation.
    #[error(
        "initial vesicles overlap: |R12| = {distance} (from pair.x0, pair.y0, pair.z0) is less than \
         {required}, the sum of the short semi-axes of the two vesicles"
    )]
    Overlap { distance: f64, required: f64 },
}

fn table_label(key: &str) -> String {
    match key.rsplit_once('.') {
        Some((table, _)) => format!("in [{table}]"),
        None => "at top level".to_string(),
    }
}

/// Imposed flow.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Flow {
    /// Capillary number `Ca = η γ̇ a³/κ` (= shear rate in solver units), ≥ 0.
    pub capillary: f64,
    /// Viscosity ratio λ (inner/outer); only 1 is supported.
    pub viscosity_ratio: f64,
}

impl Default for Flow {
    fn default() -> Self {
        Flow {
            capillary: 50.0,
            viscosity_ratio: 1.0,
        }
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
}

impl Default for Pair {
    fn default() -> Self {
        Pair {
            x0: -10.0,
            y0: 0.5,
            z0: 0.0,
            x_end: 10.0,
        }
    }
}

/// Time stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Time {
    /// Time step (η a³/κ), > 0. Strain per step is `Ca · dt`.
    pub dt: f64,
    /// Hard cap on the number of pair-stage steps, > 0.
    pub max_steps: u64,
    /// Time integrator: `euler` (first order), `ab2` (Adams–Bashforth, second order) or
    /// `sbdf2` (semi-implicit BDF2 in the bending force, second order, no bending step
    /// limit; one linear solve per step).
    pub integrator: IntegratorName,
    /// Time step while the two membranes are within 3 mean edge lengths of each other
    /// (η a³/κ), ≥ 0; the step there is `min(dt, contact_dt)`, 0 keeps `dt`. A large-step
    /// integrator (`sbdf2`) needs it at a close passage, where the membranes slide past
    /// each other by about `Ca · |y| · dt` per step and that must stay well below an edge.
    pub contact_dt: f64,
}

/// Name of the time integrator (the implementation lives in `sim`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorName {
    /// Forward Euler.
    Euler,
    /// Second-order Adams–Bashforth (the default).
    #[default]
    Ab2,
    /// Semi-implicit BDF2, linearised in the bending force.
    Sbdf2,
}

impl IntegratorName {
    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            IntegratorName::Euler => "euler",
            IntegratorName::Ab2 => "ab2",
            IntegratorName::Sbdf2 => "sbdf2",
        }
    }
}

impl Default for Time {
    fn default() -> Self {
        Time {
            dt: 4e-4,
            max_steps: 2_000_000,
            integrator: IntegratorName::Ab2,
            contact_dt: 0.0,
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
}

impl Default for Relax {
    fn default() -> Self {
        Relax {
            max_strain: 60.0,
            window_strain: 2.0,
            angle_tolerance: 1e-3,
            shape_tolerance: 1e-3,
            initial_inclination: std::f64::consts::FRAC_PI_4,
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
}

impl BendingSchemeName {
    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            BendingSchemeName::Cotangent => "cotangent",
            BendingSchemeName::Julicher => "julicher",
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
    /// Relative residual of the linear solve of the `sbdf2` integrator, in (0, 1).
    pub implicit_tolerance: f64,
    /// Iteration cap (single-layer applications per step) of that solve, > 0.
    pub implicit_max_iterations: u32,
    /// Relaxation time τ of the global area-drift correction (η a³/κ), > 0.
    pub area_relaxation_time: f64,
    /// Strength of tangential mesh smoothing relative to the shear rate, ≥ 0.
    pub mesh_regularization: f64,
    /// Near-singular quadrature within this many mean edge lengths of the other membrane, ≥ 0.
    pub near_field_edges: f64,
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
    /// Steps between rebuilds of the tension preconditioner, > 0.
    pub preconditioner_refresh: u32,
    /// Start each tension solve from the linear extrapolation of the last two steps'
    /// tensions (fewer iterations); `false` starts from the last tension.
    pub tension_extrapolation: bool,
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
            near_subdivision_ratio: 2.0,
            near_subdivision_depth: 5,
            far_tolerance: 1e-5,
            contact_range: 1.0,
            contact_strength: 50.0,
            preconditioner_refresh: 100,
            tension_extrapolation: true,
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

/// What the run log records and how often (see README, "The log").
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
            message: e.to_string().trim_end().to_string(),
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
                        message: merged.to_string().trim_end().replace("\nin `", " in `"),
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

    /// Checks every field against its allowed range, and that the initial vesicles do
    /// not certainly overlap. Returns the first problem found.
    pub fn validate(&self) -> Result<(), SceneError> {
        let f = &self.flow;
        finite("flow.capillary", f.capillary, ">= 0", |v| v >= 0.0)?;
        finite(
            "flow.viscosity_ratio",
            f.viscosity_ratio,
            "1.0 (only viscosity ratio 1 is supported)",
            |v| v == 1.0,
        )?;

        validate_vesicle("vesicle", &self.vesicle)?;
        for (name, o) in [("vesicle1", &self.vesicle1), ("vesicle2", &self.vesicle2)] {
            validate_vesicle(name, &o.apply(&self.vesicle))?;
        }

        let p = &self.pair;
        let any = |_: f64| true;
        finite("pair.x0", p.x0, "any finite number", any)?;
        finite("pair.y0", p.y0, "any finite number", any)?;
        finite("pair.z0", p.z0, "any finite number", any)?;
        finite(
            "pair.x_end",
            p.x_end,
            &format!("> pair.x0 = {}", p.x0),
            |v| v > p.x0,
        )?;

        finite("time.dt", self.time.dt, "> 0", |v| v > 0.0)?;
        finite("time.contact_dt", self.time.contact_dt, ">= 0", |v| {
            v >= 0.0
        })?;
        int("time.max_steps", self.time.max_steps, "> 0", |v| v > 0)?;

        let r = &self.relax;
        finite("relax.max_strain", r.max_strain, "> 0", |v| v > 0.0)?;
        finite(
            "relax.window_strain",
            r.window_strain,
            &format!("> 0 and <= relax.max_strain = {}", r.max_strain),
            |v| v > 0.0 && v <= r.max_strain,
        )?;
        finite("relax.angle_tolerance", r.angle_tolerance, "> 0", |v| {
            v > 0.0
        })?;
        finite("relax.shape_tolerance", r.shape_tolerance, "> 0", |v| {
            v > 0.0
        })?;
        let half_pi = std::f64::consts::FRAC_PI_2;
        finite(
            "relax.initial_inclination",
            r.initial_inclination,
            "(-pi/2, pi/2) radians",
            |v| v.abs() < half_pi,
        )?;

        let s = &self.solver;
        finite(
            "solver.tension_tolerance",
            s.tension_tolerance,
            "(0, 1)",
            |v| v > 0.0 && v < 1.0,
        )?;
        int(
            "solver.tension_max_iterations",
            s.tension_max_iterations.into(),
            "> 0",
            |v| v > 0,
        )?;
        finite(
            "solver.implicit_tolerance",
            s.implicit_tolerance,
            "(0, 1)",
            |v| v > 0.0 && v < 1.0,
        )?;
        int(
            "solver.implicit_max_iterations",
            s.implicit_max_iterations.into(),
            "> 0",
            |v| v > 0,
        )?;
        finite(
            "solver.area_relaxation_time",
            s.area_relaxation_time,
            "> 0",
            |v| v > 0.0,
        )?;
        finite(
            "solver.mesh_regularization",
            s.mesh_regularization,
            ">= 0",
            |v| v >= 0.0,
        )?;
        finite("solver.far_tolerance", s.far_tolerance, "[0, 1)", |v| {
            (0.0..1.0).contains(&v)
        })?;
        finite("solver.near_field_edges", s.near_field_edges, ">= 0", |v| {
            v >= 0.0
        })?;
        finite(
            "solver.near_subdivision_ratio",
            s.near_subdivision_ratio,
            "[1, 16]",
            |v| (1.0..=16.0).contains(&v),
        )?;
        int(
            "solver.near_subdivision_depth",
            s.near_subdivision_depth.into(),
            "0..=12",
            |v| v <= 12,
        )?;
        finite("solver.contact_range", s.contact_range, ">= 0", |v| {
            v >= 0.0
        })?;
        finite("solver.contact_strength", s.contact_strength, ">= 0", |v| {
            v >= 0.0
        })?;
        int(
            "solver.preconditioner_refresh",
            s.preconditioner_refresh.into(),
            "> 0",
            |v| v > 0,
        )?;

        let g = &self.guard;
        finite("guard.max_velocity", g.max_velocity, "> 0", |v| v > 0.0)?;
        finite(
            "guard.min_angle_degrees",
            g.min_angle_degrees,
            "[0, 60) degrees",
            |v| (0.0..60.0).contains(&v),
        )?;
        finite("guard.min_gap", g.min_gap, ">= 0", |v| v >= 0.0)?;

        let rec = &self.record;
        int("record.every", rec.every, ">= 1", |v| v >= 1)?;
        int("record.viz_every", rec.viz_every, ">= 1", |v| v >= 1)?;
        int(
            "record.checkpoint_every",
            rec.checkpoint_every,
            ">= 1",
            |v| v >= 1,
        )?;
        finite("record.flush_seconds", rec.flush_seconds, "> 0", |v| {
            v > 0.0
        })?;
        int(
            "record.compression_level",
            rec.compression_level.into(),
            "1..=19",
            |v| (1..=19).contains(&v),
        )?;

        // Certain overlap: closer than the sum of the short semi-axes.
        let (_, short1) = self.semi_axes(0);
        let (_, short2) = self.semi_axes(1);
        let distance = (p.x0 * p.x0 + p.y0 * p.y0 + p.z0 * p.z0).sqrt();
        let required = short1 + short2;
        if distance < required {
            return Err(SceneError::Overlap { distance, required });
        }
        Ok(())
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

    /// Stable 16-hex-digit key (FNV-1a 64) of everything the single-vesicle relaxation
    /// of vesicle `index` depends on: that vesicle's resolved parameters, `[flow]`,
    /// `time.dt`, `[relax]` and `[solver]` except `threads` (results do not depend on it)
    /// and `coupling_points` (a single membrane has no coupling). Vesicles with identical
    /// parameters share a key.
    pub fn relax_key(&self, index: usize) -> String {
        format!("{:016x}", fnv1a64(self.relax_canonical(index).as_bytes()))
    }

    /// The canonical text hashed by [`Scene::relax_key`] (floats as IEEE-754 bit patterns).
    pub fn relax_canonical(&self, index: usize) -> String {
        let v = self.vesicle(index);
        let (r, s) = (&self.relax, &self.solver);
        // v2: the tension solve starts from an extrapolation (solver.tension_extrapolation)
        // v3: the initial mesh has the prescribed ν and volume as triangulated
        let mut out = String::from("vesipair relax key v3\n");
        let mut float = |k: &str, x: f64| {
            let _ = writeln!(out, "{k}={:016x}", x.to_bits());
        };
        float("vesicle.reduced_volume", v.reduced_volume);
        float("vesicle.radius", v.radius);
        float("flow.capillary", self.flow.capillary);
        float("flow.viscosity_ratio", self.flow.viscosity_ratio);
        float("time.dt", self.time.dt);
        float("relax.max_strain", r.max_strain);
        float("relax.window_strain", r.window_strain);
        float("relax.angle_tolerance", r.angle_tolerance);
        float("relax.shape_tolerance", r.shape_tolerance);
        float("relax.initial_inclination", r.initial_inclination);
        float("solver.tension_tolerance", s.tension_tolerance);
        float("solver.area_relaxation_time", s.area_relaxation_time);
        float("solver.mesh_regularization", s.mesh_regularization);
        float("solver.near_field_edges", s.near_field_edges);
        float("solver.contact_range", s.contact_range);
        float("solver.contact_strength", s.contact_strength);
        let _ = writeln!(out, "vesicle.mesh_level={}", v.mesh_level);
        let _ = writeln!(out, "solver.bending_scheme={}", s.bending_scheme.as_str());
        if self.time.integrator != IntegratorName::Euler {
            // only written when not Euler (the default before AB2), so that existing cache
            // keys of Euler relaxations stay valid
            let _ = writeln!(out, "time.integrator={}", self.time.integrator.as_str());
        }
        if self.time.integrator == IntegratorName::Sbdf2 {
            let _ = writeln!(
                out,
                "solver.implicit_tolerance={:016x}\nsolver.implicit_max_iterations={}",
                s.implicit_tolerance.to_bits(),
                s.implicit_max_iterations
            );
        }
        let quadrature_default = Solver::default();
        if s.near_subdivision_ratio != quadrature_default.near_subdivision_ratio
            || s.near_subdivision_depth != quadrature_default.near_subdivision_depth
        {
            // only written when not the defaults, so that existing cache keys stay valid
            let _ = writeln!(
                out,
                "solver.near_subdivision_ratio={:016x}\nsolver.near_subdivision_depth={}",
                s.near_subdivision_ratio.to_bits(),
                s.near_subdivision_depth
            );
        }
        if s.kernel_precision != KernelPrecisionName::F64 {
            // only written when not f64, so that the cache keys of f64 runs stay valid
            let _ = writeln!(
                out,
                "solver.kernel_precision={}",
                s.kernel_precision.as_str()
            );
        }
        let _ = writeln!(
            out,
            "solver.tension_max_iterations={}",
            s.tension_max_iterations
        );
        let _ = writeln!(
            out,
            "solver.preconditioner_refresh={}",
            s.preconditioner_refresh
        );
        let _ = writeln!(
            out,
            "solver.tension_extrapolation={}",
            s.tension_extrapolation
        );
        out
    }
}

fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn invalid(field: &str, value: String, allowed: &str) -> SceneError {
    SceneError::Invalid {
        field: field.to_string(),
        value,
        allowed: allowed.to_string(),
    }
}

/// `v` must be finite and satisfy `ok`.
fn finite(field: &str, v: f64, allowed: &str, ok: impl Fn(f64) -> bool) -> Result<(), SceneError> {
    if v.is_finite() && ok(v) {
        Ok(())
    } else {
        let allowed = if allowed.contains("finite") {
            allowed.to_string()
        } else {
            format!("finite, {allowed}")
        };
        Err(invalid(field, v.to_string(), &allowed))
    }
}

fn int(field: &str, v: u64, allowed: &str, ok: impl Fn(u64) -> bool) -> Result<(), SceneError> {
    if ok(v) {
        Ok(())
    } else {
        Err(invalid(field, v.to_string(), allowed))
    }
}

fn validate_vesicle(prefix: &str, v: &VesicleParams) -> Result<(), SceneError> {
    finite(
        &format!("{prefix}.reduced_volume"),
        v.reduced_volume,
        "(0, 1]",
        |x| x > 0.0 && x <= 1.0,
    )?;
    finite(&format!("{prefix}.radius"), v.radius, "> 0", |x| x > 0.0)?;
    let levels = MIN_RUN_LEVEL..=MAX_RUN_LEVEL;
    if !levels.contains(&v.mesh_level) {
        return Err(invalid(
            &format!("{prefix}.mesh_level"),
            v.mesh_level.to_string(),
            &format!("integer {MIN_RUN_LEVEL}..={MAX_RUN_LEVEL}"),
        ));
    }
    Ok(())
}

/// The key structure of a scene: the default scene as a TOML table, with the
/// per-vesicle override tables given the keys of `[vesicle]`.
fn schema() -> toml::Table {
    let mut t = toml::Table::try_from(Scene::default()).expect("default scene serialises");
    let vesicle = t["vesicle"].clone();
    t.insert("vesicle1".into(), vesicle.clone());
    t.insert("vesicle2".into(), vesicle);
    t
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// Rejects keys of `table` that `schema` does not have (recursively).
fn check_keys(
    table: &toml::Table,
    schema: &toml::Table,
    prefix: &str,
    origin: &str,
) -> Result<(), SceneError> {
    for (key, value) in table {
        let path = join(prefix, key);
        match schema.get(key) {
            None => {
                return Err(SceneError::UnknownKey {
                    key: path,
                    allowed: schema.keys().cloned().collect(),
                    origin: origin.to_string(),
                })
            }
            Some(toml::Value::Table(sub_schema)) => {
                if let toml::Value::Table(sub) = value {
                    check_keys(sub, sub_schema, &path, origin)?;
                }
                // A non-table here is a type error, reported by deserialisation.
            }
            Some(_) => {}
        }
    }
    Ok(())
}

/// Parses the value of a `--set`: a single TOML value if it is one, else a bare string.
fn parse_override_value(raw: &str) -> toml::Value {
    if let Ok(mut t) = format!("v = {raw}").parse::<toml::Table>() {
        if t.len() == 1 {
            if let Some(v) = t.remove("v") {
                return v;
            }
        }
    }
    toml::Value::String(raw.to_string())
}

/// Applies one `key=value` override to the document.
fn apply_override(
    table: &mut toml::Table,
    schema: &toml::Table,
    text: &str,
) -> Result<(), SceneError> {
    let bad = |reason: String| SceneError::BadOverride {
        text: text.to_string(),
        reason,
    };
    let (key, raw) = text
        .split_once('=')
        .ok_or_else(|| bad("expected `key=value`, e.g. `flow.capillary=10`".into()))?;
    let (key, raw) = (key.trim(), raw.trim());
    if raw.is_empty() {
        return Err(bad("empty value".into()));
    }
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(format!("malformed key `{key}`")));
    }
    let origin = format!("--set `{text}`");

    // Walk the schema to find the leaf and its expected type.
    let mut sch = schema;
    let mut path = String::new();
    for (i, part) in parts.iter().enumerate() {
        path = join(&path, part);
        let last = i + 1 == parts.len();
        match sch.get(*part) {
            None => {
                return Err(SceneError::UnknownKey {
                    key: path,
                    allowed: sch.keys().cloned().collect(),
                    origin,
                })
            }
            Some(toml::Value::Table(sub)) if last => {
                let keys: Vec<String> = sub.keys().map(|k| format!("{path}.{k}")).collect();
                return Err(bad(format!(
                    "`{path}` is a table; set one of its keys: {}",
                    keys.join(", ")
                )));
            }
            Some(toml::Value::Table(sub)) => sch = sub,
            Some(_) if !last => {
                return Err(bad(format!("`{path}` is a value, not a table")));
            }
            Some(_) => {}
        }
    }
    let leaf = parts[parts.len() - 1];
    let expected = &sch[leaf];

    let mut value = parse_override_value(raw);
    match (expected, &value) {
        (toml::Value::Float(_), toml::Value::Integer(i)) => value = toml::Value::Float(*i as f64),
        (toml::Value::String(_), v) if !v.is_str() => value = toml::Value::String(raw.to_string()),
        _ => {}
    }

    // Walk the document, creating tables as needed.
    let mut doc = table;
    let mut path = String::new();
    for part in &parts[..parts.len() - 1] {
        path = join(&path, part);
        let entry = doc
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        doc = match entry {
            toml::Value::Table(t) => t,
            other => {
                return Err(bad(format!(
                    "`{path}` in the scene is a {}, not a table",
                    other.type_str()
                )))
            }
        };
    }
    doc.insert(leaf.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(items: &[&str]) -> Vec<String> {
        items.iter().map(|s| s.to_string()).collect()
    }

    fn err_with(items: &[&str]) -> String {
        Scene::from_toml_str("", &set(items))
            .expect_err("should be rejected")
            .to_string()
    }

    fn assert_invalid(items: &[&str], field: &str, value: &str) {
        let err = Scene::from_toml_str("", &set(items)).expect_err("should be rejected");
        assert!(
            matches!(&err, SceneError::Invalid { field: f, value: v, .. } if f == field && v == value),
            "{items:?}: unexpected error {err:?}"
        );
        let msg = err.to_string();
        assert!(msg.contains(field) && msg.contains(value), "{msg}");
    }

    #[test]
    fn default_file_parses_and_equals_default() {
        let parsed = Scene::from_toml_str(Scene::DEFAULT_TOML, &[]).unwrap();
        assert_eq!(parsed, Scene::default());
        assert_eq!(parsed, Scene::default_scene());
        assert_eq!(Scene::from_toml_str("", &[]).unwrap(), Scene::default());
        Scene::default().validate().unwrap();
    }

    #[test]
    fn default_file_mentions_every_key() {
        let schema = schema();
        let doc: toml::Table = Scene::DEFAULT_TOML.parse().unwrap();
        for (table, keys) in &schema {
            if table == "vesicle1" || table == "vesicle2" {
                continue;
            }
            for key in keys.as_table().unwrap().keys() {
                assert!(
                    doc[table].as_table().unwrap().contains_key(key),
                    "{table}.{key}"
                );
            }
        }
    }

    #[test]
    fn toml_round_trip() {
        let s = Scene::from_toml_str(
            "",
            &set(&["vesicle2.radius=1.1", "solver.bending_scheme=julicher"]),
        )
        .unwrap();
        let back = Scene::from_toml_str(&s.to_toml_string(), &[]).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn overrides_apply() {
        let s = Scene::from_toml_str(
            Scene::DEFAULT_TOML,
            &set(&[
                "flow.capillary=10",
                "vesicle.mesh_level=4",
                "pair.y0=1",
                "pair.x0 = -12.5",
                "vesicle2.radius=1.1",
                "solver.bending_scheme=julicher",
                "solver.threads=2",
                "time.dt=2e-4",
            ]),
        )
        .unwrap();
        assert_eq!(s.flow.capillary, 10.0);
        assert_eq!(s.vesicle.mesh_level, 4);
        assert_eq!(s.pair.y0, 1.0);
        assert_eq!(s.pair.x0, -12.5);
        assert_eq!(s.vesicle2.radius, Some(1.1));
        assert_eq!(s.vesicle1, VesicleOverride::default());
        assert_eq!(s.solver.bending_scheme, BendingSchemeName::Julicher);
        assert_eq!(s.solver.threads, 2);
        assert_eq!(s.time.dt, 2e-4);
        // Quoted strings work too; later overrides win.
        let s = Scene::from_toml_str(
            "",
            &set(&[
                "solver.bending_scheme=\"julicher\"",
                "flow.capillary=1",
                "flow.capillary=2",
            ]),
        )
        .unwrap();
        assert_eq!(s.solver.bending_scheme, BendingSchemeName::Julicher);
        assert_eq!(s.flow.capillary, 2.0);
    }

    #[test]
    fn integers_accepted_for_floats_in_file() {
        let s = Scene::from_toml_str("[flow]\ncapillary = 10\n[pair]\ny0 = 1\n", &[]).unwrap();
        assert_eq!(s.flow.capillary, 10.0);
        assert_eq!(s.pair.y0, 1.0);
    }

    #[test]
    fn vesicle_overrides_resolve() {
        let s = Scene::from_toml_str(
            "[vesicle]\nreduced_volume = 0.9\n[vesicle2]\nradius = 1.2\nmesh_level = 4\n",
            &set(&["vesicle1.reduced_volume=0.8"]),
        )
        .unwrap();
        let v1 = s.vesicle(0);
        let v2 = s.vesicle(1);
        assert_eq!(
            v1,
            VesicleParams {
                reduced_volume: 0.8,
                radius: 1.0,
                mesh_level: 3
            }
        );
        assert_eq!(
            v2,
            VesicleParams {
                reduced_volume: 0.9,
                radius: 1.2,
                mesh_level: 4
            }
        );
    }

    #[test]
    fn invalid_values_name_field_and_value() {
        assert_invalid(&["vesicle.reduced_volume=0"], "vesicle.reduced_volume", "0");
        assert_invalid(
            &["vesicle.reduced_volume=1.2"],
            "vesicle.reduced_volume",
            "1.2",
        );
        assert_invalid(
            &["vesicle2.reduced_volume=-0.5"],
            "vesicle2.reduced_volume",
            "-0.5",
        );
        assert_invalid(&["flow.capillary=-1"], "flow.capillary", "-1");
        assert_invalid(&["flow.capillary=inf"], "flow.capillary", "inf");
        assert_invalid(&["flow.capillary=nan"], "flow.capillary", "NaN");
        assert_invalid(&["flow.viscosity_ratio=2"], "flow.viscosity_ratio", "2");
        assert_invalid(&["time.dt=0"], "time.dt", "0");
        assert_invalid(&["time.dt=-1e-3"], "time.dt", "-0.001");
        assert_invalid(&["time.dt=nan"], "time.dt", "NaN");
        assert_invalid(&["time.contact_dt=-1e-4"], "time.contact_dt", "-0.0001");
        assert_invalid(
            &["solver.implicit_tolerance=0"],
            "solver.implicit_tolerance",
            "0",
        );
        assert_invalid(
            &["solver.implicit_max_iterations=0"],
            "solver.implicit_max_iterations",
            "0",
        );
        assert_invalid(&["time.max_steps=0"], "time.max_steps", "0");
        assert_invalid(&["vesicle.mesh_level=1"], "vesicle.mesh_level", "1");
        assert_invalid(&["vesicle.mesh_level=6"], "vesicle.mesh_level", "6");
        assert_invalid(&["vesicle1.mesh_level=7"], "vesicle1.mesh_level", "7");
        assert_invalid(&["vesicle.radius=0"], "vesicle.radius", "0");
        assert_invalid(&["vesicle2.radius=-1"], "vesicle2.radius", "-1");
        assert_invalid(&["pair.x_end=-20"], "pair.x_end", "-20");
        assert_invalid(&["pair.x_end=-10"], "pair.x_end", "-10");
        assert_invalid(&["pair.y0=nan"], "pair.y0", "NaN");
        assert_invalid(&["relax.max_strain=0"], "relax.max_strain", "0");
        assert_invalid(&["relax.window_strain=-1"], "relax.window_strain", "-1");
        assert_invalid(&["relax.window_strain=100"], "relax.window_strain", "100");
        assert_invalid(&["relax.angle_tolerance=0"], "relax.angle_tolerance", "0");
        assert_invalid(&["relax.shape_tolerance=-1"], "relax.shape_tolerance", "-1");
        assert_invalid(
            &["relax.initial_inclination=2"],
            "relax.initial_inclination",
            "2",
        );
        assert_invalid(
            &["solver.tension_tolerance=1"],
            "solver.tension_tolerance",
            "1",
        );
        assert_invalid(
            &["solver.tension_tolerance=0"],
            "solver.tension_tolerance",
            "0",
        );
        assert_invalid(
            &["solver.far_tolerance=-1e-5"],
            "solver.far_tolerance",
            "-0.00001",
        );
        assert_invalid(&["solver.far_tolerance=1"], "solver.far_tolerance", "1");
        assert_invalid(
            &["solver.near_subdivision_ratio=0.5"],
            "solver.near_subdivision_ratio",
            "0.5",
        );
        assert_invalid(
            &["solver.near_subdivision_depth=13"],
            "solver.near_subdivision_depth",
            "13",
        );
        assert_invalid(
            &["solver.tension_max_iterations=0"],
            "solver.tension_max_iterations",
            "0",
        );
        assert_invalid(
            &["solver.area_relaxation_time=0"],
            "solver.area_relaxation_time",
            "0",
        );
        assert_invalid(
            &["solver.mesh_regularization=-1"],
            "solver.mesh_regularization",
            "-1",
        );
        assert_invalid(
            &["solver.near_field_edges=-1"],
            "solver.near_field_edges",
            "-1",
        );
        assert_invalid(
            &["solver.preconditioner_refresh=0"],
            "solver.preconditioner_refresh",
            "0",
        );
        assert_invalid(&["guard.max_velocity=0"], "guard.max_velocity", "0");
        assert_invalid(
            &["guard.min_angle_degrees=60"],
            "guard.min_angle_degrees",
            "60",
        );
        assert_invalid(&["guard.min_gap=-0.1"], "guard.min_gap", "-0.1");
        assert_invalid(&["record.every=0"], "record.every", "0");
        assert_invalid(&["record.viz_every=0"], "record.viz_every", "0");
        assert_invalid(
            &["record.checkpoint_every=0"],
            "record.checkpoint_every",
            "0",
        );
        assert_invalid(&["record.flush_seconds=0"], "record.flush_seconds", "0");
        assert_invalid(
            &["record.compression_level=20"],
            "record.compression_level",
            "20",
        );
        // Invalid values in a file are caught too.
        let err = Scene::from_toml_str("[time]\ndt = -1.0\n", &[]).unwrap_err();
        assert!(err.to_string().contains("time.dt"), "{err}");
    }

    #[test]
    fn overlap_rejected() {
        let err = Scene::from_toml_str("", &set(&["pair.x0=-1", "pair.y0=0.5"])).unwrap_err();
        assert!(matches!(err, SceneError::Overlap { .. }), "{err:?}");
        assert!(err.to_string().contains("overlap"));
        // Just beyond the sum of the short semi-axes is accepted (orientation decides).
        let s = Scene::default();
        let (_, short) = s.semi_axes(0);
        let x0 = format!("pair.x0={}", -(2.0 * short + 1e-6));
        Scene::from_toml_str("", &set(&[&x0, "pair.y0=0"])).unwrap();
    }

    #[test]
    fn unknown_keys_rejected() {
        let err = Scene::from_toml_str("[flow]\ncapilary = 3\n", &[]).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("flow.capilary"), "{msg}");
        assert!(
            msg.contains("capillary") && msg.contains("viscosity_ratio"),
            "{msg}"
        );

        let err = Scene::from_toml_str("[flw]\ncapillary = 3\n", &[]).unwrap_err();
        assert!(err.to_string().contains("flw"), "{err}");

        let msg = err_with(&["solver.bending=julicher"]);
        assert!(msg.contains("solver.bending"), "{msg}");
        assert!(msg.contains("bending_scheme"), "{msg}");

        let msg = err_with(&["vesicle2.nu=0.9"]);
        assert!(
            msg.contains("vesicle2.nu") && msg.contains("reduced_volume"),
            "{msg}"
        );

        let msg = err_with(&["nosuch.key=1"]);
        assert!(msg.contains("nosuch") && msg.contains("flow"), "{msg}");
    }

    #[test]
    fn bad_overrides_rejected() {
        for items in [
            &["flow.capillary"][..],
            &["flow.capillary="],
            &["=3"],
            &["flow..capillary=3"],
            &["flow=3"],
            &["flow.capillary.x=3"],
        ] {
            let err = Scene::from_toml_str("", &set(items)).unwrap_err();
            assert!(
                matches!(err, SceneError::BadOverride { .. }),
                "{items:?}: {err:?}"
            );
            assert!(err.to_string().contains(items[0]), "{err}");
        }
    }

    #[test]
    fn type_errors_are_parse_errors() {
        let msg = err_with(&["solver.bending_scheme=spline"]);
        assert!(
            msg.contains("spline") && msg.contains("solver.bending_scheme"),
            "{msg}"
        );
        let msg = err_with(&["flow.capillary=fast"]);
        assert!(msg.contains("flow.capillary"), "{msg}");
        let msg = err_with(&["vesicle.mesh_level=3.5"]);
        assert!(msg.contains("vesicle.mesh_level"), "{msg}");
        let err = Scene::from_toml_str("[flow]\ncapillary = \"x\"\n", &[]).unwrap_err();
        assert!(matches!(err, SceneError::Parse { .. }));
        assert!(err.to_string().contains("line 2"), "{err}");
        let err = Scene::from_toml_str("[flow\n", &[]).unwrap_err();
        assert!(err.to_string().contains("line 1"), "{err}");
    }

    #[test]
    fn relax_key_dependencies() {
        let base = Scene::default();
        let key = base.relax_key(0);
        assert_eq!(key.len(), 16);
        assert_eq!(key, Scene::default().relax_key(0));
        assert_eq!(key, base.relax_key(1), "identical vesicles share a key");
        let with = |items: &[&str]| Scene::from_toml_str("", &set(items)).unwrap();
        assert_ne!(with(&["vesicle.reduced_volume=0.9"]).relax_key(0), key);
        assert_ne!(with(&["time.dt=2e-4"]).relax_key(0), key);
        assert_ne!(with(&["flow.capillary=10"]).relax_key(0), key);
        assert_ne!(with(&["solver.bending_scheme=cotangent"]).relax_key(0), key);
        assert_ne!(with(&["solver.kernel_precision=f64"]).relax_key(0), key);
        assert_ne!(with(&["solver.near_subdivision_ratio=4"]).relax_key(0), key);
        assert_ne!(with(&["solver.near_subdivision_depth=8"]).relax_key(0), key);
        // a single membrane has no coupling
        assert_eq!(
            with(&["solver.coupling_points=hat_centroid"]).relax_key(0),
            key
        );
        // the defaults written out keep the key
        assert_eq!(
            with(&[
                "solver.near_subdivision_ratio=2",
                "solver.near_subdivision_depth=5"
            ])
            .relax_key(0),
            key
        );
        assert_ne!(with(&["time.integrator=euler"]).relax_key(0), key);
        let semi = with(&["time.integrator=sbdf2"]).relax_key(0);
        assert_ne!(semi, key);
        assert_ne!(
            with(&["time.integrator=sbdf2", "solver.implicit_tolerance=1e-6"]).relax_key(0),
            semi
        );
        // the close-passage step does not enter a one-vesicle relaxation
        assert_eq!(with(&["time.contact_dt=1e-4"]).relax_key(0), key);
        assert_ne!(with(&["relax.window_strain=3"]).relax_key(0), key);
        assert_eq!(with(&["pair.y0=1.5"]).relax_key(0), key);
        assert_eq!(with(&["solver.threads=4"]).relax_key(0), key);
        assert_eq!(with(&["time.max_steps=10"]).relax_key(0), key);
        let s = with(&["vesicle2.radius=1.1"]);
        assert_eq!(s.relax_key(0), key);
        assert_ne!(s.relax_key(1), key);
    }

    #[test]
    fn from_file_reports_path() {
        let missing = Path::new("/nonexistent/scene.toml");
        let err = Scene::from_file(missing, &[]).unwrap_err();
        assert!(matches!(err, SceneError::Read { .. }));
        assert!(err.to_string().contains("/nonexistent/scene.toml"));
        let path = std::env::temp_dir().join(format!("vesipair-scene-{}.toml", std::process::id()));
        std::fs::write(&path, "[pair]\ny0 = 2.0\n").unwrap();
        let s = Scene::from_file(&path, &set(&["flow.capillary=5"])).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(s.pair.y0, 2.0);
        assert_eq!(s.flow.capillary, 5.0);
    }
}
