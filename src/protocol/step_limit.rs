//! The warning for a pair run whose explicit step is above the integrator's measured
//! stability limit at its mesh level ([`crate::config::measured_limit`]): given before any
//! work, rather than the guard's stop a few steps into its pair stage.

use crate::config::{measured_limit, Scene};

/// The warning for a pair stage whose explicit step is above the measured limit at the
/// finer of its meshes, if it is.
pub fn step_warning(scene: &Scene) -> Option<String> {
    let integrator = scene.time.integrator;
    let level = (0..2).map(|k| scene.vesicle(k).mesh_level).max()?;
    let limit = measured_limit(integrator, level)?;
    (scene.time.dt > limit).then(|| {
        format!(
            "time.dt = {:.1e} is above {}'s measured stability limit at mesh level {level}, {limit:.2e} η a³/κ (docs/speed-accuracy.md): the pair stage will most likely stop within its first steps. Take time.integrator = \"sbdf2\" with the step control (the defaults: a level-4 run of the typical case takes about 2.5 min) or time.dt ≤ {:.1e}",
            scene.time.dt,
            integrator.as_str(),
            0.9 * limit
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::IntegratorName;

    #[test]
    fn an_explicit_step_above_the_limit_is_warned_and_the_default_is_not() {
        let scene = |items: &[&str]| {
            let set: Vec<String> = items.iter().map(|s| s.to_string()).collect();
            Scene::from_toml_str("", &set).expect("valid scene")
        };
        assert!(step_warning(&scene(&[])).is_none());
        assert!(step_warning(&scene(&["vesicle.mesh_level=4"])).is_none());
        let ab2 = ["time.integrator=ab2", "time.dt=4e-4", "time.tolerance=0"];
        assert!(step_warning(&scene(&ab2)).is_none());
        let level4 = [&ab2[..], &["vesicle.mesh_level=4"]].concat();
        let warning = step_warning(&scene(&level4)).expect("warned");
        println!("{warning}");
        assert!(warning.contains("sbdf2") && warning.contains("level 4"));
        assert_eq!(IntegratorName::default(), IntegratorName::Sbdf2);
    }
}
