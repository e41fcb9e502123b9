//! On-disk cache of relaxed single vesicles, keyed by everything the relaxation depends
//! on (`Scene::relax_key`). One JSON file per key; a corrupt or mismatched entry is
//! treated as absent and recomputed.

use crate::config::Scene;
use crate::config::{relax_params, relax_settings};
use crate::membrane::Vesicle;
use crate::mesh::{icosphere, MeshError, Vec3};
use crate::protocol::{initial_vesicle, start_pair, OverlapError, PairStart};
use crate::sim::relax::{relax, RelaxError, RelaxOutcome};
use crate::sim::{Observer, Silent};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Cache errors (writing, or computing a missing entry: reading failures mean "not
/// cached").
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CacheError {
    #[error("cannot write the relaxation cache {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("initial shape of vesicle {vesicle}: {source}")]
    Mesh { vesicle: usize, source: MeshError },
    #[error("relaxing vesicle {vesicle}: {source}{hint}")]
    Relax {
        vesicle: usize,
        source: RelaxError,
        /// What to try, for the failures whose cause is known (else empty).
        hint: String,
    },
    #[error(transparent)]
    Overlap(#[from] OverlapError),
}

/// Where [`load_or_relax`] found its result.
#[derive(Debug, Clone, PartialEq)]
pub enum Provenance {
    /// Read from this cache file.
    Cached(PathBuf),
    /// Computed now and stored in this cache file.
    Computed(PathBuf),
}

/// The steady single vesicle `index` (0 or 1) of `scene`: from the cache in `dir` unless
/// `force`, else relaxed (every step shown to `observer`) and stored.
pub fn load_or_relax(
    dir: &Path,
    scene: &Scene,
    index: usize,
    force: bool,
    observer: &mut dyn Observer,
) -> Result<(RelaxOutcome, Provenance), CacheError> {
    let key = scene.relax_key(index);
    let level = scene.vesicle(index).mesh_level;
    if !force {
        if let Some(hit) = load(dir, &key, level) {
            return Ok((hit, Provenance::Cached(path(dir, &key))));
        }
    }
    let vesicle = index + 1;
    let initial =
        initial_vesicle(scene, index).map_err(|source| CacheError::Mesh { vesicle, source })?;
    let outcome = relax(
        initial,
        relax_params(scene),
        &relax_settings(scene),
        observer,
    )
    .map_err(|source| CacheError::Relax {
        vesicle,
        source,
        hint: relax_hint(scene, index),
    })?;
    let stored = save(dir, &key, level, &outcome)?;
    Ok((outcome, Provenance::Computed(stored)))
}

/// Deflated vesicles started far from their steady inclination can tangle their mesh
/// while they turn (vertices move only along the normal): at level 3 and Ca = 10,
/// ν = 0.8 from the default 45° blows up at a strain of about 1.4 whatever the step, and
/// relaxes from 0.4 rad. Below this ν a failed relaxation names that remedy.
const TURNING_HINT_BELOW_NU: f64 = 0.9;

fn relax_hint(scene: &Scene, index: usize) -> String {
    if scene.vesicle(index).reduced_volume >= TURNING_HINT_BELOW_NU {
        return String::new();
    }
    format!(
        "; a deflated vesicle started at relax.initial_inclination = {:.3} rad can tangle its mesh while it turns to its steady inclination: start it near that (measured ψ at level 3, Ca = 10: 0.49 rad at ν = 0.9, 0.43 at 0.85, 0.37 at 0.8, which relaxes from 0.4)",
        scene.relax.initial_inclination
    )
}

#[derive(Serialize, Deserialize)]
struct Entry {
    key: String,
    level: u32,
    positions: Vec<[f64; 3]>,
    tension: Vec<f64>,
    reference_area: f64,
    reference_volume: f64,
    inclination: f64,
    period: f64,
    cross_section_radius: f64,
    strain: f64,
    steps: u64,
}

/// The scene's pair at its `[pair]` start with both vesicles relaxed through the cache in
/// `dir` (one relaxation when the two vesicles share a key), without progress output.
pub fn relaxed_pair(dir: &Path, scene: &Scene) -> Result<PairStart, CacheError> {
    let (first, _) = load_or_relax(dir, scene, 0, false, &mut Silent)?;
    let second = if scene.relax_key(1) == scene.relax_key(0) {
        first.vesicle.clone()
    } else {
        load_or_relax(dir, scene, 1, false, &mut Silent)?.0.vesicle
    };
    Ok(start_pair(scene, &first.vesicle, &second)?)
}

/// Default cache directory: `$VESIPAIR_CACHE`, else `$XDG_CACHE_HOME/vesipair`, else
/// `~/.cache/vesipair`, else `.vesipair-cache`.
pub fn default_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("VESIPAIR_CACHE") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("vesipair");
    }
    if let Some(h) = std::env::var_os("HOME") {
        return PathBuf::from(h).join(".cache").join("vesipair");
    }
    PathBuf::from(".vesipair-cache")
}

fn path(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("relax-{key}.json"))
}

/// The cached relaxation for `key` on an icosphere of `level`, if present and valid.
pub fn load(dir: &Path, key: &str, level: u32) -> Option<RelaxOutcome> {
    let text = std::fs::read_to_string(path(dir, key)).ok()?;
    let e: Entry = serde_json::from_str(&text).ok()?;
    let mut mesh = icosphere(level).ok()?;
    if e.key != key
        || e.level != level
        || e.positions.len() != mesh.n_vertices()
        || e.tension.len() != mesh.n_vertices()
    {
        return None;
    }
    mesh.positions = e
        .positions
        .iter()
        .map(|p| Vec3::new(p[0], p[1], p[2]))
        .collect();
    if !mesh
        .positions
        .iter()
        .all(|p| p.iter().all(|c| c.is_finite()))
    {
        return None;
    }
    Some(RelaxOutcome {
        vesicle: Vesicle {
            mesh,
            tension: e.tension,
            reference_area: e.reference_area,
            reference_volume: e.reference_volume,
        },
        inclination: e.inclination,
        period: e.period,
        cross_section_radius: e.cross_section_radius,
        strain: e.strain,
        steps: e.steps,
    })
}

/// Stores a relaxation under `key` (atomically: written to a temporary file, renamed).
pub fn save(
    dir: &Path,
    key: &str,
    level: u32,
    outcome: &RelaxOutcome,
) -> Result<PathBuf, CacheError> {
    let v = &outcome.vesicle;
    let e = Entry {
        key: key.to_string(),
        level,
        positions: v.mesh.positions.iter().map(|p| [p.x, p.y, p.z]).collect(),
        tension: v.tension.clone(),
        reference_area: v.reference_area,
        reference_volume: v.reference_volume,
        inclination: outcome.inclination,
        period: outcome.period,
        cross_section_radius: outcome.cross_section_radius,
        strain: outcome.strain,
        steps: outcome.steps,
    };
    let target = path(dir, key);
    let write = || -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let tmp = target.with_extension("json.tmp");
        std::fs::write(
            &tmp,
            serde_json::to_string(&e).map_err(std::io::Error::other)?,
        )?;
        std::fs::rename(&tmp, &target)
    };
    write().map_err(|source| CacheError::Write {
        path: target.clone(),
        source,
    })?;
    Ok(target)
}
