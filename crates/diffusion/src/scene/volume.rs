//! The 3-D CNN's input: a scene's signed distance on a voxel grid over a task's workspace.

use subdiff_sdf::{GridSpec, Scene, VoxelGrid};

use crate::error::{DiffusionError, Result};

/// A scene's truncated signed distance on a voxel grid.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneVolume {
    /// Nodes per axis (x, y, z).
    pub dims: [usize; 3],
    /// The values, x-major (`[dims[0], dims[1], dims[2]]`), in [−1, 1]: the distance divided
    /// by the truncation, clamped.
    pub values: Vec<f32>,
}

impl SceneVolume {
    /// The distance of `scene` at the nodes of a grid over the box `min`…`max` (metres) with
    /// `nodes` nodes along its longest side and the same spacing along the others, truncated
    /// to ±`truncation` metres and divided by it (far from every solid is 1 everywhere, so
    /// the encoder sees the solids near the workspace and nothing else).
    pub fn new(
        scene: &Scene,
        min: [f64; 3],
        max: [f64; 3],
        nodes: usize,
        truncation: f64,
    ) -> Result<Self> {
        let longest = (0..3).map(|a| max[a] - min[a]).fold(0.0, f64::max);
        if nodes < 2 || !(truncation.is_finite() && truncation > 0.0) {
            return Err(DiffusionError::Config(format!(
                "a scene volume needs at least 2 nodes and a positive truncation, got {nodes} \
                 and {truncation}"
            )));
        }
        let spec = GridSpec {
            min,
            max,
            resolution: longest / (nodes - 1) as f64,
        };
        let grid = VoxelGrid::from_field(scene, &spec)
            .map_err(|e| DiffusionError::Config(format!("scene volume: {e}")))?;
        let values = grid
            .values()
            .iter()
            .map(|d| (d / truncation).clamp(-1.0, 1.0) as f32)
            .collect();
        Ok(Self {
            dims: grid.dims(),
            values,
        })
    }
}
