//! What the user asks for on the command line: the option values' parsers, the requested
//! lattice spec ([`SpecRequest`]), and matching a request against an existing sweep.

use std::collections::BTreeMap;
use std::path::Path;
use std::str::FromStr;

use super::{LatticeSpec, Manifest, Region, SweepError};
use crate::config::{key_is_given, Scene};

/// The recording keys a sweep thins unless the base scene gives them.
pub const THINNED_RECORDING_KEYS: [&str; 2] = ["record.every", "record.viz_every"];

/// Thins the recording of a sweep's points: the per-vesicle states and the viewer topics
/// every `record.checkpoint_every` steps (the checkpoints a run resumes from, so resuming
/// stays bitwise) instead of every step and every 10 steps, for the keys of
/// [`THINNED_RECORDING_KEYS`] that `given` says the user did not set. `/pair` and
/// `/solver`, which the offline tools integrate, stay every step. A level-3 state is
/// about 73 kB a step; thinned, a y0 = 0.1 a point from |x| = 80 a is about 1 kB a step.
pub fn thin_recording(scene: &mut Scene, given: impl Fn(&str) -> bool) {
    let every = scene.record.checkpoint_every;
    if !given(THINNED_RECORDING_KEYS[0]) {
        scene.record.every = every;
    }
    if !given(THINNED_RECORDING_KEYS[1]) {
        scene.record.viz_every = every;
    }
}

/// The base scene of a sweep: the scene file `path` (or the default scene) with
/// `overrides`, its recording thinned ([`thin_recording`]) where neither gives the keys.
pub fn base_scene(path: Option<&Path>, overrides: &[String]) -> Result<Scene, SweepError> {
    let (mut scene, text) = match path {
        Some(p) => {
            let scene = Scene::from_file(p, overrides).map_err(SweepError::BaseScene)?;
            // read again only to see which keys it gives (from_file has read it once)
            (scene, std::fs::read_to_string(p).ok())
        }
        None => (
            Scene::from_toml_str(Scene::DEFAULT_TOML, overrides).map_err(SweepError::BaseScene)?,
            None,
        ),
    };
    thin_recording(&mut scene, |key| {
        key_is_given(key, text.as_deref(), overrides)
    });
    Ok(scene)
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
                None => base_scene(None, &[])?,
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
