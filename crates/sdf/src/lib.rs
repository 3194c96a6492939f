//! Signed distance functions of a scene, for the collision term of the MPC cost and the scene
//! encoder of the subgoal diffuser. Metres; negative inside a solid, positive outside.
//!
//! - [`Shape`]: exact distance to a plane, sphere, box, capsule or cylinder with a [`Pose`];
//! - [`Scene`]: their union (the minimum), serialisable as TOML;
//! - [`VoxelGrid`]: any [`SignedDistance`] sampled on a grid, with trilinear queries and
//!   analytic gradients, for speed and for networks.
//!
//! ```
//! use subdiff_sdf::{GridSpec, Pose, Scene, Shape, SignedDistance, VoxelGrid};
//!
//! let scene = Scene::new(vec![
//!     Shape::Plane { normal: [0.0, 0.0, 1.0], offset: 0.0 },
//!     Shape::Box { pose: Pose::at([0.5, 0.0, 0.1]), half_extents: [0.1, 0.1, 0.1] },
//! ])?;
//! assert!((scene.distance([0.5, 0.0, 0.3]) - 0.1).abs() < 1e-12); // 10 cm above the box
//! assert!(scene.distance([0.5, 0.0, 0.1]) < 0.0); // inside it
//!
//! let spec = GridSpec { min: [0.0, -0.5, -0.1], max: [1.0, 0.5, 0.5], resolution: 0.02 };
//! let grid = VoxelGrid::from_field(&scene, &spec)?;
//! assert!((grid.distance([0.5, 0.0, 0.3]) - 0.1).abs() < 0.02);
//! # Ok::<(), subdiff_sdf::SdfError>(())
//! ```
#![warn(missing_docs)]

mod error;
mod grid;
mod pose;
mod scene;
mod shape;

pub use error::{Result, SdfError};
pub use grid::{GridSpec, VoxelGrid};
pub use pose::Pose;
pub use scene::Scene;
pub use shape::Shape;

/// Step of the central differences in [`SignedDistance::gradient`]'s default, metres.
pub const GRADIENT_STEP: f64 = 1e-6;

/// Anything with a signed distance at a point (world frame, metres).
pub trait SignedDistance {
    /// The signed distance at `point`: negative inside, positive outside.
    fn distance(&self, point: [f64; 3]) -> f64;

    /// The gradient of the distance at `point` (unit length away from edges and medial
    /// surfaces). The default takes central differences with step [`GRADIENT_STEP`].
    fn gradient(&self, point: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|axis| {
            let mut ahead = point;
            let mut behind = point;
            ahead[axis] += GRADIENT_STEP;
            behind[axis] -= GRADIENT_STEP;
            (self.distance(ahead) - self.distance(behind)) / (2.0 * GRADIENT_STEP)
        })
    }

    /// The distances at many points, into `out` (same length as `points`).
    fn distances(&self, points: &[[f64; 3]], out: &mut [f64]) {
        assert_eq!(points.len(), out.len(), "one output per point");
        for (point, out) in points.iter().zip(out) {
            *out = self.distance(*point);
        }
    }
}

impl<F: Fn([f64; 3]) -> f64> SignedDistance for F {
    fn distance(&self, point: [f64; 3]) -> f64 {
        self(point)
    }
}
