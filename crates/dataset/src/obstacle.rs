//! One row of the `obstacles` tensor: a solid of the episode's scene as 11 numbers. Planes
//! (the floor, a table top) are rows too, so that a trajectory's scene is the whole scene the
//! simulator had (`Simulator::scene`), the same one the planner sees.
//!
//! | column | meaning |
//! |---|---|
//! | 0 | kind: 0 none (padding), 1 box, 2 sphere, 3 capsule, 4 cylinder, 5 plane |
//! | 1–3 | position, metres (a plane: its normal) |
//! | 4–7 | orientation quaternion (w, x, y, z) (a plane: 0) |
//! | 8–10 | sizes, metres: box half extents (x, y, z); sphere (radius, 0, 0); capsule (radius, half-length, 0); cylinder (radius, half-height, 0); plane (offset along the normal, 0, 0) |

use subdiff_sdf::{Pose, Shape};

/// Numbers per obstacle row.
pub const OBSTACLE_COLUMNS: usize = 11;

/// Encodes a shape as a row.
pub fn encode(shape: &Shape) -> Result<[f32; OBSTACLE_COLUMNS], String> {
    let (kind, pose, sizes) = match shape {
        Shape::Plane { normal, offset } => (
            5.0,
            Pose {
                position: *normal,
                orientation: [0.0; 4],
            },
            [*offset, 0.0, 0.0],
        ),
        Shape::Box { pose, half_extents } => (1.0, *pose, *half_extents),
        Shape::Sphere { center, radius } => (2.0, Pose::at(*center), [*radius, 0.0, 0.0]),
        Shape::Capsule {
            pose,
            radius,
            half_length,
        } => (3.0, *pose, [*radius, *half_length, 0.0]),
        Shape::Cylinder {
            pose,
            radius,
            half_height,
        } => (4.0, *pose, [*radius, *half_height, 0.0]),
    };
    let mut row = [0.0; OBSTACLE_COLUMNS];
    row[0] = kind;
    let values = pose.position.iter().chain(&pose.orientation).chain(&sizes);
    for (slot, value) in row[1..].iter_mut().zip(values) {
        *slot = *value as f32;
    }
    Ok(row)
}

/// Decodes a row; `None` for a padding row (kind 0), an error for an unknown kind.
pub fn decode(row: &[f32]) -> Result<Option<Shape>, String> {
    let v: Vec<f64> = row.iter().map(|&x| f64::from(x)).collect();
    let pose = Pose {
        position: [v[1], v[2], v[3]],
        orientation: [v[4], v[5], v[6], v[7]],
    };
    let shape = match row[0] {
        0.0 => {
            return if row.iter().all(|&x| x == 0.0) {
                Ok(None)
            } else {
                Err("a padding row (kind 0) holds non-zero values".into())
            };
        }
        1.0 => Shape::Box {
            pose,
            half_extents: [v[8], v[9], v[10]],
        },
        2.0 => Shape::Sphere {
            center: pose.position,
            radius: v[8],
        },
        3.0 => Shape::Capsule {
            pose,
            radius: v[8],
            half_length: v[9],
        },
        4.0 => Shape::Cylinder {
            pose,
            radius: v[8],
            half_height: v[9],
        },
        5.0 => Shape::Plane {
            normal: pose.position,
            offset: v[8],
        },
        kind => return Err(format!("unknown obstacle kind {kind}")),
    };
    Ok(Some(shape))
}
