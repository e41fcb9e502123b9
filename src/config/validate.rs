//! Range checks of every scene field: the first problem found names the field, the
//! value and what is allowed.

use super::{
    FlowProfile, MeshReducedVolume, Scene, SceneError, VesicleParams, MAX_RUN_LEVEL, MIN_RUN_LEVEL,
};
use crate::mesh;

/// The most solver threads a scene may ask for: far above any core count the solver
/// can use, far below the count whose creation exhausts a machine.
pub const MAX_THREADS: usize = 1024;

/// Rough number of time steps of a pair run from `x0` to `x_end` (a) at offset `y0` (a),
/// capillary number `capillary` and step `dt` (η a³/κ): R12.x advances at about
/// γ̇·y0 = Ca·y0 in the far field, so `(x_end − x0) / (Ca · y0 · dt)`. An upper figure
/// for most passages: y grows by Δy during the passage, which speeds R12.x up (level-2
/// runs at |x| = 3 a: 946–1152 steps against 1200 at y0 = 1 a); steps at
/// `time.contact_dt` in a close passage add to it.
pub fn estimated_pair_steps(x0: f64, x_end: f64, capillary: f64, y0: f64, dt: f64) -> f64 {
    (x_end - x0) / (capillary * y0 * dt)
}

impl Scene {
    /// Checks every field against its allowed range, and that the initial vesicles do
    /// not certainly overlap. Returns the first problem found.
    pub fn validate(&self) -> Result<(), SceneError> {
        self.validate_flow_and_vesicles()?;
        self.validate_pair_and_time()?;
        self.validate_relax()?;
        self.validate_solver()?;
        self.validate_guard_and_record()?;
        self.validate_separation()?;
        self.validate_wall()
    }

    fn validate_flow_and_vesicles(&self) -> Result<(), SceneError> {
        let f = &self.flow;
        finite(
            "flow.capillary",
            f.capillary,
            "> 0 (without shear nothing moves: the relaxation and the pair need flow)",
            |v| v > 0.0,
        )?;
        finite(
            "flow.viscosity_ratio",
            f.viscosity_ratio,
            "1.0 (only viscosity ratio 1 is supported)",
            |v| v == 1.0,
        )?;

        validate_vesicle("vesicle", &self.vesicle, self.solver.mesh_reduced_volume)?;
        for (name, o) in [("vesicle1", &self.vesicle1), ("vesicle2", &self.vesicle2)] {
            validate_vesicle(
                name,
                &o.apply(&self.vesicle),
                self.solver.mesh_reduced_volume,
            )?;
        }

        Ok(())
    }

    fn validate_pair_and_time(&self) -> Result<(), SceneError> {
        let p = &self.pair;
        let any = |_: f64| true;
        finite("pair.x0", p.x0, "any finite number", any)?;
        // R12.x advances at Ca·y0 in the shear flow v∞ = Ca·y e_x: only a pair with
        // y0 > 0 moves from x0 towards x_end > x0 (at y0 = 0 it stays, below it recedes)
        finite(
            "pair.y0",
            p.y0,
            "> 0 (R12.x moves at Ca·y0: at y0 <= 0 the pair never reaches pair.x_end)",
            |v| v > 0.0,
        )?;
        finite("pair.z0", p.z0, "any finite number", any)?;
        finite(
            "pair.x_end",
            p.x_end,
            &format!("> pair.x0 = {}", p.x0),
            |v| v > p.x0,
        )?;

        let finest = self.vesicle(0).mesh_level.max(self.vesicle(1).mesh_level);
        int(
            "pair.refine_levels",
            p.refine_levels.into(),
            &format!(
                "0..=2 with vesicle.mesh_level + pair.refine_levels <= {MAX_RUN_LEVEL}: at most {} at mesh level {finest}",
                MAX_RUN_LEVEL.saturating_sub(finest).min(2)
            ),
            |v| v <= 2 && finest + v as u32 <= MAX_RUN_LEVEL,
        )?;
        finite(
            "pair.refine_width",
            p.refine_width,
            "(0, 90] degrees",
            |v| v > 0.0 && v <= 90.0,
        )?;

        finite("time.dt", self.time.dt, "> 0", |v| v > 0.0)?;
        finite("time.contact_dt", self.time.contact_dt, ">= 0", |v| {
            v >= 0.0
        })?;
        finite(
            "time.tolerance",
            self.time.tolerance,
            ">= 0 (0: fixed steps)",
            |v| v >= 0.0,
        )?;
        int("time.max_steps", self.time.max_steps, "> 0", |v| v > 0)?;
        // refused only when even the fastest measured passage (0.6 of the estimate) would
        // hit the limit: a run near it may still finish, and is resumable if it does not
        let estimate = self.estimated_steps();
        if estimate > 2.0 * self.time.max_steps as f64 {
            return Err(SceneError::TooManySteps {
                estimate,
                max_steps: self.time.max_steps,
            });
        }

        Ok(())
    }

    fn validate_relax(&self) -> Result<(), SceneError> {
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

        Ok(())
    }

    fn validate_solver(&self) -> Result<(), SceneError> {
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
            "solver.quadrature_window",
            s.quadrature_window,
            "0 or [1, 8]",
            |v| v == 0.0 || (1.0..=8.0).contains(&v),
        )?;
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
        finite(
            "solver.contact_distance",
            s.contact_distance,
            "in [0, 1) (a)",
            |v| (0.0..1.0).contains(&v),
        )?;
        int(
            "solver.threads",
            s.threads as u64,
            &format!("0 (all cores) to {MAX_THREADS}"),
            |v| v <= MAX_THREADS as u64,
        )?;
        int(
            "solver.preconditioner_refresh",
            s.preconditioner_refresh.into(),
            "> 0",
            |v| v > 0,
        )?;

        Ok(())
    }

    fn validate_guard_and_record(&self) -> Result<(), SceneError> {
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

        Ok(())
    }

    /// [`estimated_pair_steps`] of the scene's pair.
    pub fn estimated_steps(&self) -> f64 {
        let p = &self.pair;
        estimated_pair_steps(p.x0, p.x_end, self.flow.capillary, p.y0, self.time.dt)
    }

    /// The initial centre of vesicle `index` (0 or 1): `∓R12/2` (a).
    fn initial_centre(&self, index: usize) -> [f64; 3] {
        let p = &self.pair;
        let sign = if index == 0 { -0.5 } else { 0.5 };
        [sign * p.x0, sign * p.y0, sign * p.z0]
    }

    /// The flow profile against the wall, and the wall against the vesicles: both start
    /// on one side of it, farther from it than their short semi-axis (the exact check
    /// on the placed meshes is `protocol::start_pair`'s), and inside the channel.
    fn validate_wall(&self) -> Result<(), SceneError> {
        let f = &self.flow;
        let quadratic = f.profile == FlowProfile::Quadratic;
        let Some(wall) = &self.wall else {
            if quadratic {
                return Err(invalid(
                    "flow.profile",
                    "quadratic".into(),
                    "shear without a [wall] (the quadratic profile is measured from the wall: add [wall] position)",
                ));
            }
            return finite(
                "flow.channel_width",
                f.channel_width,
                "0 without a [wall]",
                |v| v == 0.0,
            );
        };
        finite("wall.position", wall.position, "any finite number", |_| {
            true
        })?;
        let heights: Vec<(f64, f64, f64)> = (0..2)
            .map(|i| {
                let (long, short) = self.semi_axes(i);
                (self.initial_centre(i)[1] - wall.position, long, short)
            })
            .collect();
        let side = heights[0].0.signum();
        for (h, _, short) in &heights {
            if h.signum() != side || h.abs() < *short {
                return Err(invalid(
                    "wall.position",
                    wall.position.to_string(),
                    &format!(
                        "a plane with both vesicles on one side of it, each centre farther from it than its short semi-axis (centres at y = {} and {} a)",
                        self.initial_centre(0)[1],
                        self.initial_centre(1)[1]
                    ),
                ));
            }
        }
        if !quadratic {
            return finite(
                "flow.channel_width",
                f.channel_width,
                "0 with the shear profile",
                |v| v == 0.0,
            );
        }
        let needed = heights
            .iter()
            .map(|(h, long, _)| h.abs() + long)
            .fold(0.0, f64::max);
        finite(
            "flow.channel_width",
            f.channel_width,
            &format!("> {needed:.3} a with the quadratic profile: wider than the vesicles' heights above the wall plus their long semi-axes"),
            |v| v > needed,
        )
    }

    /// Certain overlap: closer than the sum of the short semi-axes.
    fn validate_separation(&self) -> Result<(), SceneError> {
        let p = &self.pair;
        let (_, short1) = self.semi_axes(0);
        let (_, short2) = self.semi_axes(1);
        let distance = (p.x0 * p.x0 + p.y0 * p.y0 + p.z0 * p.z0).sqrt();
        let required = short1 + short2;
        if distance < required {
            return Err(SceneError::Overlap { distance, required });
        }
        Ok(())
    }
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

fn validate_vesicle(
    prefix: &str,
    v: &VesicleParams,
    reference: MeshReducedVolume,
) -> Result<(), SceneError> {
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
    if reference == MeshReducedVolume::Flat {
        let round = mesh::icosphere_reduced_volume(v.mesh_level).map_err(|e| {
            invalid(
                &format!("{prefix}.mesh_level"),
                v.mesh_level.to_string(),
                &e.to_string(),
            )
        })?;
        if v.reduced_volume > round {
            return Err(invalid(
                &format!("{prefix}.reduced_volume"),
                v.reduced_volume.to_string(),
                &format!("(0, {round:.5}] at mesh level {}: the ν of that level's icosphere, about the most its flat triangles can enclose; set solver.mesh_reduced_volume = \"relative\" (the mesh's excess area over its own round shape is then the continuum's) or a finer vesicle.mesh_level", v.mesh_level),
            ));
        }
    }
    Ok(())
}
