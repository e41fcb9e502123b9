//! Helpers shared by the integration tests.
#![allow(dead_code)]
use vesipair::mesh::geometry::Geometry;
use vesipair::mesh::{icosphere, Mesh, Vec3};

/// Unit sphere mesh of `level` with its geometry.
pub fn sphere(level: u32) -> (Mesh, Geometry) {
    let m = icosphere(level).expect("valid level");
    let g = Geometry::new(&m.topology, &m.positions);
    (m, g)
}

/// Observed convergence orders `log2(e_k / e_{k+1})` between successive levels.
pub fn orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// Max-norm of a list of vectors.
pub fn max_norm(v: &[Vec3]) -> f64 {
    v.iter().map(|x| x.norm()).fold(0.0, f64::max)
}

/// A scratch directory under the system temp dir, removed when dropped.
pub struct Dir(pub std::path::PathBuf);

impl Dir {
    /// `vesipair-test-<name>-<pid>`, emptied first.
    pub fn new(name: &str) -> Dir {
        let d = std::env::temp_dir().join(format!("vesipair-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        Dir(d)
    }

    pub fn file(&self, name: &str) -> std::path::PathBuf {
        self.0.join(name)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
