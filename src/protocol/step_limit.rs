//! The explicit integrators' measured stability limits (`cargo run --release --example
//! stability_map`, docs/speed-accuracy.md), whose table is compiled in: a pair run whose
//! `time.dt` is above the limit at its mesh level is warned before any work, rather than
//! stopped by the guard a few steps into its pair stage.

use crate::config::{IntegratorName, Scene};

/// The study's table: `integrator,level,vertices,mean_edge_a,dt_max,…` per row.
const STUDY: &str = include_str!("../../docs/results/stability_map.csv");

/// The largest stable step (η a³/κ) measured for `integrator` at mesh `level` (one relaxing
/// ν = 0.95 vesicle at Ca = 50), if measured.
pub fn measured_limit(integrator: IntegratorName, level: u32) -> Option<f64> {
    STUDY.lines().skip(1).find_map(|line| {
        let f: Vec<&str> = line.split(',').collect();
        let matches = f.len() > 4 && f[0] == integrator.as_str() && f[1].parse() == Ok(level);
        matches.then(|| f[4].parse().ok()).flatten()
    })
}

/// The warning for a pair stage whose explicit step is above the measured limit at the
/// finer of its meshes, if it is.
pub fn step_warning(scene: &Scene) -> Option<String> {
    let integrator = scene.time.integrator;
    let level = (0..2).map(|k| scene.vesicle(k).mesh_level).max()?;
    let limit = measured_limit(integrator, level)?;
    (scene.time.dt > limit).then(|| {
        format!(
            "time.dt = {:.1e} is above {}'s measured stability limit at mesh level {level}, {limit:.2e} η a³/κ (docs/speed-accuracy.md): the pair stage will most likely stop within its first steps. Take time.integrator = \"sbdf2\" (a level-4 run of the typical case takes about 4 min at dt = 4e-4) or time.dt ≤ {:.1e}",
            scene.time.dt,
            integrator.as_str(),
            0.9 * limit
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_step_is_within_the_limit_at_level_3_but_not_at_level_4() {
        let ab2 = |level| measured_limit(IntegratorName::Ab2, level);
        assert!(ab2(3).is_some_and(|l| l > 4e-4) && ab2(4).is_some_and(|l| l < 1e-4));
        assert_eq!(measured_limit(IntegratorName::Sbdf2, 3), None);
        let scene = |items: &[&str]| {
            let set: Vec<String> = items.iter().map(|s| s.to_string()).collect();
            Scene::from_toml_str("", &set).expect("valid scene")
        };
        assert!(step_warning(&scene(&[])).is_none());
        let warning = step_warning(&scene(&["vesicle.mesh_level=4"])).expect("warned");
        println!("{warning}");
        assert!(warning.contains("sbdf2") && warning.contains("level 4"));
        assert!(step_warning(&scene(&["vesicle.mesh_level=4", "time.integrator=sbdf2"])).is_none());
    }
}
