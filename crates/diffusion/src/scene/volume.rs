//! The 3-D CNN's input: a scene's signed distance on a voxel grid over a task's workspace.

use serde::{Deserialize, Serialize};
use subdiff_sdf::{GridSpec, Scene, VoxelGrid};

use crate::error::{DiffusionError, Result};

/// The grid a scene's distance is sampled on: a box (metres) with `nodes` nodes along its
/// longest side and the same spacing along the others, the distance truncated to
/// ±`truncation` metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VolumeSpec {
    /// The box's lowest corner, metres (a task's workspace).
    pub min: [f64; 3],
    /// Its highest corner.
    pub max: [f64; 3],
    /// Nodes along the longest side (32).
    #[serde(default = "VolumeSpec::default_nodes")]
    pub nodes: usize,
    /// The truncation distance, metres (0.1).
    #[serde(default = "VolumeSpec::default_truncation")]
    pub truncation: f64,
}

impl VolumeSpec {
    /// The most nodes along a side.
    pub const MAX_NODES: usize = 128;

    /// The box `min`…`max` with the default grid (32 nodes along its longest side, 10 cm
    /// truncation).
    pub fn over(min: [f64; 3], max: [f64; 3]) -> Self {
        Self {
            min,
            max,
            nodes: Self::default_nodes(),
            truncation: Self::default_truncation(),
        }
    }

    fn default_nodes() -> usize {
        32
    }

    fn default_truncation() -> f64 {
        0.1
    }

    /// Checks the box and the grid.
    pub fn validate(&self) -> Result<()> {
        let boxed = (0..3).all(|a| {
            self.min[a].is_finite() && self.max[a].is_finite() && self.min[a] < self.max[a]
        });
        let grid = (2..=Self::MAX_NODES).contains(&self.nodes);
        let truncation = self.truncation.is_finite() && self.truncation > 0.0;
        if !(boxed && grid && truncation) {
            return Err(DiffusionError::Config(format!(
                "a scene volume needs a box with min < max, 2..={} nodes and a positive \
                 truncation: {self:?}",
                Self::MAX_NODES
            )));
        }
        Ok(())
    }

    /// The voxel grid.
    fn grid(&self) -> GridSpec {
        let longest = (0..3)
            .map(|a| self.max[a] - self.min[a])
            .fold(0.0, f64::max);
        GridSpec {
            min: self.min,
            max: self.max,
            resolution: longest / (self.nodes - 1) as f64,
        }
    }
}

/// A scene's truncated signed distance on a voxel grid.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneVolume {
    /// Nodes per axis (x, y, z).
    pub dims: [usize; 3],
    /// The values, x-major (`[dims[0], dims[1], dims[2]]`), in [−1, 1]: the distance divided
    /// by the truncation, clamped (far from every solid is 1 everywhere, so the encoder sees
    /// the solids near the workspace and nothing else).
    pub values: Vec<f32>,
}

impl SceneVolume {
    /// The distance of `scene` at the nodes of `spec`'s grid.
    pub fn new(scene: &Scene, spec: &VolumeSpec) -> Result<Self> {
        spec.validate()?;
        let grid = VoxelGrid::from_field(scene, &spec.grid())
            .map_err(|e| DiffusionError::Config(format!("scene volume: {e}")))?;
        let values = grid
            .values()
            .iter()
            .map(|d| (d / spec.truncation).clamp(-1.0, 1.0) as f32)
            .collect();
        Ok(Self {
            dims: grid.dims(),
            values,
        })
    }
}
