//! The checks of a dataset file's values once its tensors are read: finiteness, obstacle rows
//! against their counts, scenes, and unique non-negative ids.

use subdiff_sdf::Scene;

use crate::dataset::Dataset;
use crate::obstacle::{self, OBSTACLE_COLUMNS};

impl Dataset {
    /// Checks finiteness, obstacle rows and ids of freshly read tensors.
    pub(crate) fn validate_values(&mut self) -> Result<(), String> {
        for (name, values) in [
            ("keypoints", &self.keypoints),
            ("gripper", &self.gripper),
            ("actions", &self.actions),
            ("obstacles", &self.obstacles),
        ] {
            if let Some(at) = values.iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "{name} holds a non-finite value at flat index {at}"
                ));
            }
        }
        let row_len = self.max_obstacles * OBSTACLE_COLUMNS;
        for (i, &count) in self.obstacle_count.iter().enumerate() {
            if count < 0 || count as usize > self.max_obstacles {
                return Err(format!(
                    "trajectory {i} has obstacle_count {count}, outside 0..={}",
                    self.max_obstacles
                ));
            }
            let rows = &self.obstacles[i * row_len..(i + 1) * row_len];
            let mut shapes = Vec::new();
            for (j, row) in rows.chunks_exact(OBSTACLE_COLUMNS).enumerate() {
                let decoded = obstacle::decode(row)
                    .map_err(|e| format!("trajectory {i}, obstacle row {j}: {e}"))?;
                match (decoded, j < count as usize) {
                    (Some(shape), true) => shapes.push(shape),
                    (None, false) => {}
                    _ => {
                        return Err(format!(
                            "trajectory {i}: obstacle row {j} disagrees with obstacle_count {count}"
                        ));
                    }
                }
            }
            Scene::new(shapes).map_err(|e| format!("trajectory {i}: {e}"))?;
        }
        if self.ids.iter().any(|&id| id < 0) {
            return Err("trajectory ids must be non-negative".into());
        }
        self.sort_by_id().map_err(|e| e.to_string())
    }
}
