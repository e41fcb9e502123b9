//! The scene keys that change the physics of a run: what two recorded runs must share to
//! be points of one interaction curve or one joint far-field fit.
//!
//! The keys are the scene flattened to dotted names (`time.dt`, `solver.contact_range`,
//! `pair.x_end`, …), with the vesicles resolved: `vesicle1.K` and `vesicle2.K` are the
//! parameters each vesicle ran with (`[vesicle]` with its `[vesicle1]`/`[vesicle2]`
//! override applied), so two scenes that spell the same vesicles differently compare
//! equal. Left out are the keys that cannot change a run's trajectory: what is recorded
//! and how often (`record.*`), the thread count, the caps that only decide whether a run
//! fails (`time.max_steps`, `relax.max_strain`) and the guards that stop or fail a run
//! without moving it (`guard.*`). Every other key counts, new ones included: a key added
//! to the scene is physics until it is listed here as not.

use std::collections::BTreeMap;

use super::Scene;

/// Keys (a trailing `.` names a whole table) that cannot change a run's trajectory.
const NOT_PHYSICS: [&str; 5] = [
    "record.",
    "guard.",
    "solver.threads",
    "time.max_steps",
    "relax.max_strain",
];

/// The initial offsets of R12 across the shear plane (a): what an interaction curve or a
/// self-diffusion sweep varies, and a joint far-field fit fits per log.
pub const OFFSET_KEYS: [&str; 2] = ["pair.y0", "pair.z0"];

/// Every key of `scene` that can change the trajectory of its run, with its value as
/// written in TOML (`0.0004`, `"ab2"` without quotes, `true`); see the module docs.
pub fn physics_keys(scene: &Scene) -> BTreeMap<String, String> {
    let mut out = scene_keys(scene);
    out.retain(|key, _| {
        let vesicle_table = ["vesicle.", "vesicle1.", "vesicle2."]
            .iter()
            .any(|t| key.starts_with(t));
        !vesicle_table && !NOT_PHYSICS.iter().any(|p| matches(key, p))
    });
    for i in 0..2 {
        flatten(
            &format!("vesicle{}", i + 1),
            &toml_value(&scene.vesicle(i)),
            &mut out,
        );
    }
    out
}

/// Every key of `scene` flattened to its dotted name (`time.dt`, `vesicle1.mesh_level`
/// for a set override), with its value as written in TOML (`0.0004`, `ab2` without
/// quotes, `true`): the run-parameters record of a log.
pub fn scene_keys(scene: &Scene) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    flatten("", &toml_value(scene), &mut out);
    out
}

/// [`physics_keys`] without the initial offsets [`OFFSET_KEYS`]: what runs must share to
/// lie on one interaction curve, or to be fitted jointly by the far-field law.
pub fn passage_keys(scene: &Scene) -> BTreeMap<String, String> {
    let mut keys = physics_keys(scene);
    keys.retain(|k, _| !OFFSET_KEYS.contains(&k.as_str()));
    keys
}

/// The keys whose values are not the same in all of `sets` (a key missing from a set
/// differs from any value), in key order.
pub fn differing_keys<'a>(
    sets: impl IntoIterator<Item = &'a BTreeMap<String, String>>,
) -> Vec<String> {
    let sets: Vec<&BTreeMap<String, String>> = sets.into_iter().collect();
    let mut keys: Vec<&String> = sets.iter().flat_map(|s| s.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter(|k| sets.windows(2).any(|w| w[0].get(*k) != w[1].get(*k)))
        .cloned()
        .collect()
}

fn matches(key: &str, pattern: &str) -> bool {
    if pattern.ends_with('.') {
        key.starts_with(pattern)
    } else {
        key == pattern
    }
}

fn toml_value<T: serde::Serialize>(value: &T) -> toml::Value {
    // The scene's types are plain numbers, strings, booleans and tables of them (no
    // `None` outside a skipped field, no non-string map keys), which TOML always holds.
    toml::Value::try_from(value).expect("a scene always serialises to TOML")
}

/// `x` exactly, in its shortest form and without a `.0`: `50`, `0.0004`, `1e-8` (what a
/// person would write in the scene file, and equal texts for equal values).
fn float_text(x: f64) -> String {
    let text = format!("{x:?}");
    match text.strip_suffix(".0") {
        Some(whole) => whole.to_string(),
        None => text,
    }
}

fn flatten(prefix: &str, value: &toml::Value, out: &mut BTreeMap<String, String>) {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        toml::Value::String(s) => {
            out.insert(prefix.to_string(), s.clone());
        }
        toml::Value::Float(x) => {
            out.insert(prefix.to_string(), float_text(*x));
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(overrides: &[&str]) -> Scene {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Scene::from_toml_str("", &o).expect("valid scene")
    }

    #[test]
    fn physics_keys_hold_what_changes_a_trajectory_and_nothing_else() {
        let keys = physics_keys(&scene(&[]));
        for key in [
            "time.dt",
            "time.integrator",
            "time.contact_dt",
            "solver.contact_range",
            "pair.x0",
            "pair.x_end",
            "pair.y0",
            "flow.capillary",
            "vesicle1.reduced_volume",
            "vesicle2.mesh_level",
            "relax.angle_tolerance",
        ] {
            assert!(keys.contains_key(key), "{key} missing from {keys:?}");
        }
        for key in keys.keys() {
            assert!(
                !key.starts_with("record.")
                    && !key.starts_with("guard.")
                    && !key.starts_with("vesicle.")
                    && key != "solver.threads"
                    && key != "time.max_steps",
                "{key} cannot change a trajectory"
            );
        }
        assert_eq!(keys["time.dt"], "0.0026");
        assert_eq!(keys["flow.capillary"], "50");
        assert_eq!(keys["solver.tension_tolerance"], "1e-8");
        assert_eq!(keys["time.integrator"], "sbdf2");

        // recording, threads, caps and guards change no key; physics does
        let base = passage_keys(&scene(&[]));
        let same = scene(&[
            "record.every=5",
            "solver.threads=1",
            "time.max_steps=100000",
            "guard.min_gap=0.1",
            "pair.y0=2",
            "pair.z0=1",
        ]);
        assert_eq!(passage_keys(&same), base);
        assert_ne!(physics_keys(&same), physics_keys(&scene(&[])), "offsets");
        let other = passage_keys(&scene(&["time.dt=2e-4", "solver.contact_range=2"]));
        assert_eq!(
            differing_keys([&base, &other, &base]),
            ["solver.contact_range", "time.dt"]
        );
        assert!(differing_keys([&base, &base]).is_empty());

        // the vesicles are compared as they ran, however the scene spells them
        let a = physics_keys(&scene(&["vesicle.reduced_volume=0.9"]));
        let b = physics_keys(&scene(&[
            "vesicle1.reduced_volume=0.9",
            "vesicle2.reduced_volume=0.9",
        ]));
        assert_eq!(a, b);
        assert_eq!(a["vesicle2.reduced_volume"], "0.9");
    }
}
