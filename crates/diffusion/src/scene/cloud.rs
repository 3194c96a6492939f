//! The local encoder's input (Method 4.1): a point cloud of the object built from its
//! keypoints, each point with its signed distance to the scene. Built from keypoints alone,
//! the cloud is the same in training (the dataset stores keypoints) and in planning.

use serde::{Deserialize, Serialize};
use subdiff_sdf::{Scene, SignedDistance};

use crate::error::{DiffusionError, Result};

/// How an object's surface is spanned by its keypoints: segments between two keypoints (a
/// rope's links) and quadrilaterals of four (a notebook cover's rectangle, corners in order
/// around it), sampled evenly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CloudSpec {
    /// Keypoint pairs, each sampled at `per_segment` points from the first to the second.
    pub segments: Vec<[usize; 2]>,
    /// Keypoint quadruples (corners in order around the quadrilateral), each sampled on a
    /// `per_side` × `per_side` grid.
    pub quads: Vec<[usize; 4]>,
    /// Points per segment, ends included (at least 2).
    pub per_segment: usize,
    /// Grid points per side of a quadrilateral, corners included (at least 2).
    pub per_side: usize,
}

impl Default for CloudSpec {
    fn default() -> Self {
        Self {
            segments: Vec::new(),
            quads: Vec::new(),
            per_segment: 5,
            per_side: 5,
        }
    }
}

impl CloudSpec {
    /// A chain of `keypoints` keypoints, each consecutive pair a segment (the rope).
    pub fn chain(keypoints: usize, per_segment: usize) -> Self {
        Self {
            segments: (1..keypoints).map(|i| [i - 1, i]).collect(),
            per_segment,
            ..Self::default()
        }
    }

    /// The number of points of a cloud.
    pub fn len(&self) -> usize {
        self.segments.len() * self.per_segment + self.quads.len() * self.per_side * self.per_side
    }

    /// Whether the spec spans nothing.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks the spec against objects of `keypoints` keypoints.
    pub fn validate(&self, keypoints: usize) -> Result<()> {
        let indices = self
            .segments
            .iter()
            .flatten()
            .chain(self.quads.iter().flatten());
        if let Some(i) = indices.copied().find(|&i| i >= keypoints) {
            return Err(DiffusionError::Config(format!(
                "point cloud: keypoint {i} of an object of {keypoints}"
            )));
        }
        if self.is_empty() || self.per_segment < 2 || self.per_side < 2 || self.len() > 1 << 16 {
            return Err(DiffusionError::Config(format!(
                "point cloud: {} segments and {} quads of {} and {} × {} points: need some, at \
                 least 2 a side, at most 65,536 points",
                self.segments.len(),
                self.quads.len(),
                self.per_segment,
                self.per_side,
                self.per_side
            )));
        }
        Ok(())
    }

    /// The cloud of the object whose stacked keypoints (`[K·3]`, metres) are `keypoints`:
    /// the segments' points, then the quadrilaterals' (bilinear in their corners).
    pub fn points(&self, keypoints: &[f32]) -> Vec<[f32; 3]> {
        let at = |i: usize| -> [f32; 3] { std::array::from_fn(|c| keypoints[3 * i + c]) };
        let mix = |a: [f32; 3], b: [f32; 3], t: f32| -> [f32; 3] {
            std::array::from_fn(|c| a[c] + t * (b[c] - a[c]))
        };
        let step = |n: usize| 1.0 / (n - 1) as f32;
        let mut points = Vec::with_capacity(self.len());
        for &[a, b] in &self.segments {
            for i in 0..self.per_segment {
                points.push(mix(at(a), at(b), i as f32 * step(self.per_segment)));
            }
        }
        for &[p, q, r, s] in &self.quads {
            for i in 0..self.per_side {
                let u = i as f32 * step(self.per_side);
                let (near, far) = (mix(at(p), at(q), u), mix(at(s), at(r), u));
                for j in 0..self.per_side {
                    points.push(mix(near, far, j as f32 * step(self.per_side)));
                }
            }
        }
        points
    }
}

/// Each point's signed distance to `scene`, metres.
pub fn point_distances(points: &[[f32; 3]], scene: &Scene) -> Vec<f32> {
    points
        .iter()
        .map(|p| scene.distance(p.map(f64::from)) as f32)
        .collect()
}
