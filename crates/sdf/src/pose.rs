//! Rigid poses: a position and a unit quaternion (w, x, y, z), MuJoCo's convention.

use serde::{Deserialize, Serialize};

/// Where a shape's local frame sits in the world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// The frame's origin, metres.
    #[serde(default)]
    pub position: [f64; 3],
    /// The frame's orientation, a quaternion (w, x, y, z); normalised by the scene.
    #[serde(default = "identity_quaternion")]
    pub orientation: [f64; 4],
}

fn identity_quaternion() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

impl Default for Pose {
    fn default() -> Self {
        Self {
            position: [0.0; 3],
            orientation: identity_quaternion(),
        }
    }
}

impl Pose {
    /// A pose at `position` with the identity orientation.
    pub fn at(position: [f64; 3]) -> Self {
        Self {
            position,
            ..Self::default()
        }
    }

    /// The pose with its quaternion scaled to unit length; `None` if it is zero or not finite.
    pub fn normalized(self) -> Option<Self> {
        let norm = self.orientation.iter().map(|q| q * q).sum::<f64>().sqrt();
        let finite = self
            .position
            .iter()
            .chain(&self.orientation)
            .all(|x| x.is_finite());
        (finite && norm > 1e-12).then(|| Self {
            orientation: self.orientation.map(|q| q / norm),
            ..self
        })
    }

    /// `point` (world frame) in this pose's local frame: R⁻¹ (point − position).
    pub fn to_local(&self, point: [f64; 3]) -> [f64; 3] {
        let d = sub(point, self.position);
        let [w, x, y, z] = self.orientation;
        rotate([w, -x, -y, -z], d)
    }

    /// `point` (local frame) in the world frame: R point + position.
    pub fn to_world(&self, point: [f64; 3]) -> [f64; 3] {
        add(rotate(self.orientation, point), self.position)
    }
}

/// Rotates `v` by the unit quaternion `q`: v + 2w (u × v) + 2 u × (u × v), with u = (x, y, z).
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let u = [x, y, z];
    let t = cross(u, v).map(|c| 2.0 * c);
    add(add(v, t.map(|c| w * c)), cross(u, t))
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
