//! The time integrator's name, and the explicit integrators' measured stability limits
//! (`cargo run --release --example stability_map`, docs/speed-accuracy.md), whose table
//! is compiled in.

use serde::{Deserialize, Serialize};

/// The study's table: `integrator,level,vertices,mean_edge_a,dt_max,…` per row.
const STUDY: &str = include_str!("../../docs/results/stability_map.csv");

/// Name of the time integrator (the implementation lives in `sim`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorName {
    /// Forward Euler.
    Euler,
    /// Second-order Adams–Bashforth.
    Ab2,
    /// Semi-implicit BDF2, linearised in the membrane forces (the default).
    #[default]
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

/// The largest stable step (η a³/κ) measured for `integrator` at mesh `level` (one relaxing
/// ν = 0.95 vesicle at Ca = 50), if measured.
pub fn measured_limit(integrator: IntegratorName, level: u32) -> Option<f64> {
    STUDY.lines().skip(1).find_map(|line| {
        let f: Vec<&str> = line.split(',').collect();
        let matches = f.len() > 4 && f[0] == integrator.as_str() && f[1].parse() == Ok(level);
        matches.then(|| f[4].parse().ok()).flatten()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limits_are_read_from_the_study() {
        let ab2 = |level| measured_limit(IntegratorName::Ab2, level);
        assert!(ab2(3).is_some_and(|l| l > 4e-4) && ab2(4).is_some_and(|l| l < 1e-4));
        assert_eq!(ab2(5), None);
        assert_eq!(measured_limit(IntegratorName::Sbdf2, 3), None);
    }
}
