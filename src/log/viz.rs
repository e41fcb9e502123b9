//! Viewer messages in Foxglove's own schema types: `foxglove.SceneUpdate` (each membrane
//! as a triangle list coloured by tension, an arrow for R12, the wall if there is one as
//! a thin translucent slab) and `foxglove.PointCloud`
//! (x, y, z, tension per vertex, as float32; rerun shows these as 3D points).

use crate::membrane::Vesicle;
use crate::mesh::geometry::Moments;
use crate::mesh::Vec3;
use crate::sim::State;
use crate::wall::Wall;
use foxglove::messages::{
    packed_element_field::NumericType, ArrowPrimitive, Color, CubePrimitive, KeyValuePair,
    PackedElementField, Point3, PointCloud, Pose, Quaternion, SceneEntity, SceneUpdate, Timestamp,
    TriangleListPrimitive, Vector3,
};

/// Frame of every viewer message: the lab frame of the simulation.
pub const FRAME: &str = "world";

/// Linear colour scale of the tension ζ (κ/a²): blue at `min`, white at the middle, red
/// at `max`; values outside are clamped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionColors {
    pub min: f64,
    pub max: f64,
}

impl TensionColors {
    /// A scale spanning the tensions of `state` widened by half their range on each side
    /// (tensions grow during the interaction), never narrower than ±1 κ/a².
    pub fn for_state(state: &State) -> Self {
        let (lo, hi) = state
            .vesicles
            .iter()
            .flat_map(|v| v.tension.iter().copied())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
                (a.min(z), b.max(z))
            });
        if !(lo.is_finite() && hi.is_finite()) {
            return TensionColors {
                min: -1.0,
                max: 1.0,
            };
        }
        let pad = 0.5 * (hi - lo);
        TensionColors {
            min: (lo - pad).min(-1.0),
            max: (hi + pad).max(1.0),
        }
    }

    /// Colour of tension `z`.
    pub fn color(&self, z: f64) -> Color {
        let s = ((z - self.min) / (self.max - self.min)).clamp(0.0, 1.0);
        // blue (0.23, 0.30, 0.75) → white → red (0.71, 0.02, 0.15): a diverging map
        let (a, b, u) = if s < 0.5 {
            ([0.23, 0.30, 0.75], [0.87, 0.87, 0.87], 2.0 * s)
        } else {
            ([0.87, 0.87, 0.87], [0.71, 0.02, 0.15], 2.0 * s - 1.0)
        };
        let mix = |k: usize| a[k] + (b[k] - a[k]) * u;
        Color {
            r: mix(0),
            g: mix(1),
            b: mix(2),
            a: 1.0,
        }
    }
}

/// Simulation time `t` (η a³/κ, shown as seconds) as a Foxglove timestamp.
pub fn timestamp(t: f64) -> Timestamp {
    let ns = super::format::log_time(t);
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn identity_pose(position: Vec3) -> Pose {
    Pose {
        position: Some(Vector3 {
            x: position.x,
            y: position.y,
            z: position.z,
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

/// The rotation taking +x onto the unit vector `d`, as a quaternion (x, y, z, w).
pub fn rotation_from_x(d: Vec3) -> [f64; 4] {
    // q = (x̂ × d, 1 + x̂·d) normalised; x̂ × d = (0, −d_z, d_y)
    let w = 1.0 + d.x;
    if w < 1e-12 {
        return [0.0, 0.0, 1.0, 0.0]; // d = −x̂: half a turn about z
    }
    let n = (w * w + d.y * d.y + d.z * d.z).sqrt();
    [0.0, -d.z / n, d.y / n, w / n]
}

/// One entity per membrane (`vesicle/<i>`, a triangle list coloured by tension), one
/// (`r12`) holding an arrow from C1 to C2, and with a wall one more (`wall`).
/// `moments` are those of `state`'s membranes (for the centroids).
pub fn scene_update(
    state: &State,
    moments: &[Moments],
    colors: &TensionColors,
    wall: Option<&Wall>,
) -> SceneUpdate {
    let stamp = timestamp(state.time);
    let range = vec![
        KeyValuePair {
            key: "tension_min".into(),
            value: format!("{}", colors.min),
        },
        KeyValuePair {
            key: "tension_max".into(),
            value: format!("{}", colors.max),
        },
        KeyValuePair {
            key: "step".into(),
            value: state.step.to_string(),
        },
    ];
    let mut entities: Vec<SceneEntity> = state
        .vesicles
        .iter()
        .enumerate()
        .map(|(i, v)| SceneEntity {
            timestamp: Some(stamp),
            frame_id: FRAME.into(),
            id: format!("vesicle/{i}"),
            metadata: range.clone(),
            triangles: vec![TriangleListPrimitive {
                pose: Some(identity_pose(Vec3::zeros())),
                points: v
                    .mesh
                    .positions
                    .iter()
                    .map(|p| Point3 {
                        x: p.x,
                        y: p.y,
                        z: p.z,
                    })
                    .collect(),
                color: None,
                colors: v.tension.iter().map(|&z| colors.color(z)).collect(),
                indices: v
                    .mesh
                    .topology
                    .faces
                    .iter()
                    .flat_map(|f| f.map(|k| k as u32))
                    .collect(),
            }],
            ..Default::default()
        })
        .collect();
    if let [first, second] = moments {
        let c1 = first.centroid;
        let r = second.centroid - c1;
        let length = r.norm();
        if length > 0.0 {
            let q = rotation_from_x(r / length);
            let head = (0.2 * length).min(0.4);
            entities.push(SceneEntity {
                timestamp: Some(stamp),
                frame_id: FRAME.into(),
                id: "r12".into(),
                arrows: vec![ArrowPrimitive {
                    pose: Some(Pose {
                        position: Some(Vector3 {
                            x: c1.x,
                            y: c1.y,
                            z: c1.z,
                        }),
                        orientation: Some(Quaternion {
                            x: q[0],
                            y: q[1],
                            z: q[2],
                            w: q[3],
                        }),
                    }),
                    shaft_length: length - head,
                    shaft_diameter: 0.05,
                    head_length: head,
                    head_diameter: 0.15,
                    color: Some(Color {
                        r: 0.1,
                        g: 0.6,
                        b: 0.2,
                        a: 1.0,
                    }),
                }],
                ..Default::default()
            });
        }
    }
    if let Some(wall) = wall {
        entities.push(wall_entity(wall, moments, stamp));
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// Side of the square of wall drawn under the membranes (a).
const WALL_EXTENT: f64 = 24.0;
/// Thickness of the drawn wall (a), on the solid side of the plane.
const WALL_THICKNESS: f64 = 0.05;

/// The wall as a thin grey slab under the membranes' mean centroid (it follows the pair
/// along the flow), its face on the plane.
fn wall_entity(wall: &Wall, moments: &[Moments], stamp: Timestamp) -> SceneEntity {
    let n = moments.len().max(1) as f64;
    let centre = moments.iter().map(|m| m.centroid).sum::<Vec3>() / n;
    let y = wall.position - 0.5 * WALL_THICKNESS * wall.fluid_side;
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: FRAME.into(),
        id: "wall".into(),
        cubes: vec![CubePrimitive {
            pose: Some(identity_pose(Vec3::new(centre.x, y, centre.z))),
            size: Some(Vector3 {
                x: WALL_EXTENT,
                y: WALL_THICKNESS,
                z: WALL_EXTENT,
            }),
            color: Some(Color {
                r: 0.55,
                g: 0.55,
                b: 0.6,
                a: 0.6,
            }),
        }],
        ..Default::default()
    }
}

/// Vertex positions and tensions of one membrane as float32 `x, y, z, tension`, then the
/// tension colour as uint8 `red, green, blue, alpha` (20 bytes per point, little-endian):
/// Foxglove can colour by either field, rerun shows the colours.
pub fn point_cloud(v: &Vesicle, time: f64, colors: &TensionColors) -> PointCloud {
    const STRIDE: usize = 20;
    let mut data = Vec::with_capacity(STRIDE * v.mesh.positions.len());
    for (p, &z) in v.mesh.positions.iter().zip(&v.tension) {
        for x in [p.x, p.y, p.z, z] {
            data.extend_from_slice(&(x as f32).to_le_bytes());
        }
        let c = colors.color(z);
        for channel in [c.r, c.g, c.b, c.a] {
            data.push((channel * 255.0).round().clamp(0.0, 255.0) as u8);
        }
    }
    let field = |name: &str, offset: u32, numeric: NumericType| PackedElementField {
        name: name.into(),
        offset,
        r#type: numeric as i32,
    };
    PointCloud {
        timestamp: Some(timestamp(time)),
        frame_id: FRAME.into(),
        pose: Some(identity_pose(Vec3::zeros())),
        point_stride: STRIDE as u32,
        fields: vec![
            field("x", 0, NumericType::Float32),
            field("y", 4, NumericType::Float32),
            field("z", 8, NumericType::Float32),
            field("tension", 12, NumericType::Float32),
            field("red", 16, NumericType::Uint8),
            field("green", 17, NumericType::Uint8),
            field("blue", 18, NumericType::Uint8),
            field("alpha", 19, NumericType::Uint8),
        ],
        data: data.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrow_rotation_takes_x_onto_the_direction() {
        for d in [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(-0.3, 0.5, 0.8).normalize(),
            Vec3::new(-1.0, 0.0, 0.0),
        ] {
            let [x, y, z, w] = rotation_from_x(d);
            let q =
                nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            let image = q * Vec3::x();
            assert!((image - d).norm() < 1e-12, "{d:?} → {image:?}");
        }
    }

    #[test]
    fn colour_scale_is_blue_white_red_and_clamped() {
        let c = TensionColors {
            min: -2.0,
            max: 2.0,
        };
        assert!(c.color(-5.0).b > 0.7 && c.color(-5.0).r < 0.3);
        assert!((c.color(0.0).r - 0.87).abs() < 1e-12);
        assert!(c.color(9.0).r > 0.7 && c.color(9.0).b < 0.2);
    }
}
