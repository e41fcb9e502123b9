//! TEMPORARY scalar kernel (replaced by the SIMD module).
use nalgebra::Vector3;
use rayon::prelude::*;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Soa {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}
impl Soa {
    pub fn zeros(n: usize) -> Self {
        Self { x: vec![0.0; n], y: vec![0.0; n], z: vec![0.0; n] }
    }
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    pub fn from_vec3(v: &[Vector3<f64>]) -> Self {
        Self { x: v.iter().map(|p| p.x).collect(), y: v.iter().map(|p| p.y).collect(), z: v.iter().map(|p| p.z).collect() }
    }
    pub fn to_vec3(&self) -> Vec<Vector3<f64>> {
        (0..self.len()).map(|i| self.get(i)).collect()
    }
    pub fn get(&self, i: usize) -> Vector3<f64> {
        Vector3::new(self.x[i], self.y[i], self.z[i])
    }
    pub fn set(&mut self, i: usize, v: Vector3<f64>) {
        self.x[i] = v.x;
        self.y[i] = v.y;
        self.z[i] = v.z;
    }
}

pub fn stokeslet_sum(t: &Soa, s: &Soa, f: &Soa, out: &mut Soa) {
    let c = 1.0 / (8.0 * std::f64::consts::PI);
    let res: Vec<[f64; 3]> = (0..t.len())
        .into_par_iter()
        .map(|i| {
            let (mut ux, mut uy, mut uz) = (0.0, 0.0, 0.0);
            for j in 0..s.len() {
                let (dx, dy, dz) = (t.x[i] - s.x[j], t.y[i] - s.y[j], t.z[i] - s.z[j]);
                let r2 = dx * dx + dy * dy + dz * dz;
                if r2 == 0.0 {
                    continue;
                }
                let ir = 1.0 / r2.sqrt();
                let ir3 = ir * ir * ir;
                let d = (dx * f.x[j] + dy * f.y[j] + dz * f.z[j]) * ir3;
                ux += f.x[j] * ir + d * dx;
                uy += f.y[j] * ir + d * dy;
                uz += f.z[j] * ir + d * dz;
            }
            [ux * c, uy * c, uz * c]
        })
        .collect();
    for (i, r) in res.into_iter().enumerate() {
        out.x[i] = r[0];
        out.y[i] = r[1];
        out.z[i] = r[2];
    }
}
