//! Exact signed distance of the primitives: negative inside, positive outside, metres.
//!
//! Boxes, capsules and cylinders are given in their local frame (a [`Pose`]); capsules and
//! cylinders have their axis along local z, sized as in MuJoCo (radius, half-length).

use serde::{Deserialize, Serialize};

use crate::error::{Result, SdfError};
use crate::pose::{Pose, dot, norm};

/// One solid primitive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// The half-space `normal · p ≤ offset` (a floor: normal (0, 0, 1), offset 0).
    Plane {
        /// Outward normal; normalised by the scene.
        normal: [f64; 3],
        /// Signed offset of the boundary along the normal, metres.
        offset: f64,
    },
    /// A ball.
    Sphere {
        /// Centre, metres.
        center: [f64; 3],
        /// Radius, metres.
        radius: f64,
    },
    /// A box centred on its pose.
    Box {
        /// Local frame.
        #[serde(default)]
        pose: Pose,
        /// Half the edge lengths along local x, y, z, metres.
        half_extents: [f64; 3],
    },
    /// A segment of half-length `half_length` along local z, swept by a ball of `radius`.
    Capsule {
        /// Local frame.
        #[serde(default)]
        pose: Pose,
        /// Radius, metres.
        radius: f64,
        /// Half the length of the axis segment (without the caps), metres.
        half_length: f64,
    },
    /// A solid cylinder along local z, centred on its pose.
    Cylinder {
        /// Local frame.
        #[serde(default)]
        pose: Pose,
        /// Radius, metres.
        radius: f64,
        /// Half the height, metres.
        half_height: f64,
    },
}

impl Shape {
    /// The kind's name, as in TOML.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Plane { .. } => "plane",
            Self::Sphere { .. } => "sphere",
            Self::Box { .. } => "box",
            Self::Capsule { .. } => "capsule",
            Self::Cylinder { .. } => "cylinder",
        }
    }

    /// The shape with unit normal and quaternion, or why its parameters are impossible.
    pub(crate) fn validated(&self, index: usize) -> Result<Self> {
        let invalid = |problem: &str| SdfError::Invalid {
            what: format!("shape {index} ({})", self.kind()),
            problem: problem.to_string(),
        };
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let pose = |pose: &Pose| {
            pose.normalized()
                .ok_or_else(|| invalid("the pose is not finite or its quaternion is zero"))
        };
        Ok(match self {
            Self::Plane { normal, offset } => {
                let length = norm(*normal);
                if !(length.is_finite() && length > 1e-12 && offset.is_finite()) {
                    return Err(invalid("the normal must be non-zero and the offset finite"));
                }
                Self::Plane {
                    normal: normal.map(|n| n / length),
                    offset: *offset,
                }
            }
            Self::Sphere { center, radius } => {
                if !positive(*radius) || !center.iter().all(|c| c.is_finite()) {
                    return Err(invalid("the radius must be positive and the centre finite"));
                }
                self.clone()
            }
            Self::Box {
                pose: p,
                half_extents,
            } => {
                if !half_extents.iter().all(|&h| positive(h)) {
                    return Err(invalid("half extents must be positive"));
                }
                Self::Box {
                    pose: pose(p)?,
                    half_extents: *half_extents,
                }
            }
            Self::Capsule {
                pose: p,
                radius,
                half_length,
            } => {
                if !(positive(*radius) && half_length.is_finite() && *half_length >= 0.0) {
                    return Err(invalid(
                        "the radius must be positive and the half-length non-negative",
                    ));
                }
                Self::Capsule {
                    pose: pose(p)?,
                    radius: *radius,
                    half_length: *half_length,
                }
            }
            Self::Cylinder {
                pose: p,
                radius,
                half_height,
            } => {
                if !positive(*radius) || !positive(*half_height) {
                    return Err(invalid("the radius and half-height must be positive"));
                }
                Self::Cylinder {
                    pose: pose(p)?,
                    radius: *radius,
                    half_height: *half_height,
                }
            }
        })
    }

    /// Signed distance from `point` (world frame) to the surface. Assumes a validated shape.
    pub fn distance(&self, point: [f64; 3]) -> f64 {
        match self {
            Self::Plane { normal, offset } => dot(*normal, point) - offset,
            Self::Sphere { center, radius } => norm(crate::pose::sub(point, *center)) - radius,
            Self::Box { pose, half_extents } => box_distance(pose.to_local(point), *half_extents),
            Self::Capsule {
                pose,
                radius,
                half_length,
            } => {
                let [x, y, z] = pose.to_local(point);
                let axis = z.clamp(-half_length, *half_length);
                norm([x, y, z - axis]) - radius
            }
            Self::Cylinder {
                pose,
                radius,
                half_height,
            } => {
                let [x, y, z] = pose.to_local(point);
                let radial = x.hypot(y) - radius;
                let axial = z.abs() - half_height;
                radial.max(axial).min(0.0) + radial.max(0.0).hypot(axial.max(0.0))
            }
        }
    }
}

/// Box of half extents `h` at the origin: the distance to the nearest face from inside, to the
/// nearest point of the surface from outside.
fn box_distance(p: [f64; 3], h: [f64; 3]) -> f64 {
    let q = [p[0].abs() - h[0], p[1].abs() - h[1], p[2].abs() - h[2]];
    let outside = norm(q.map(|c| c.max(0.0)));
    let inside = q[0].max(q[1]).max(q[2]).min(0.0);
    outside + inside
}
