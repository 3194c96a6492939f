//! Merging datasets of one collection run (its shards or chunks) in trajectory-id order.

use crate::dataset::Dataset;
use crate::error::{DatasetError, Result};
use crate::obstacle::OBSTACLE_COLUMNS;

impl Dataset {
    /// Concatenates datasets of one collection run (for example its shards) in id order;
    /// refuses parts of different runs or repeated ids.
    pub fn merge(parts: Vec<Dataset>) -> Result<Self> {
        let mut parts = parts.into_iter();
        let mut merged = parts
            .next()
            .ok_or_else(|| DatasetError::Invalid("nothing to merge".into()))?;
        for part in parts {
            let mut differences = merged.meta.differences(&part.meta);
            for (name, ours, theirs) in [
                ("steps", merged.steps, part.steps),
                ("max_obstacles", merged.max_obstacles, part.max_obstacles),
            ] {
                if ours != theirs {
                    differences.push(format!("{name}: {ours} vs {theirs}"));
                }
            }
            if !differences.is_empty() {
                return Err(DatasetError::Invalid(format!(
                    "cannot merge datasets of different runs: {}",
                    differences.join("; ")
                )));
            }
            merged.ids.extend(part.ids);
            merged.keypoints.extend(part.keypoints);
            merged.gripper.extend(part.gripper);
            merged.actions.extend(part.actions);
            merged.obstacles.extend(part.obstacles);
            merged.obstacle_count.extend(part.obstacle_count);
        }
        merged.sort_by_id()?;
        Ok(merged)
    }

    /// Orders the trajectories by id; fails on a repeated id.
    pub(crate) fn sort_by_id(&mut self) -> Result<()> {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&i| self.ids[i]);
        if let Some(pair) = order.windows(2).find(|w| self.ids[w[0]] == self.ids[w[1]]) {
            return Err(DatasetError::Invalid(format!(
                "trajectory id {} appears twice",
                self.ids[pair[0]]
            )));
        }
        let gather = |data: &[f32], len: usize| {
            order
                .iter()
                .flat_map(|&i| data[i * len..(i + 1) * len].iter().copied())
                .collect()
        };
        let (t, k, b) = (self.steps, self.num_keypoints(), self.max_obstacles);
        self.keypoints = gather(&self.keypoints, (t + 1) * k * 3);
        self.gripper = gather(&self.gripper, (t + 1) * 3);
        self.actions = gather(&self.actions, t * 3);
        self.obstacles = gather(&self.obstacles, b * OBSTACLE_COLUMNS);
        self.obstacle_count = order.iter().map(|&i| self.obstacle_count[i]).collect();
        self.ids = order.iter().map(|&i| self.ids[i]).collect();
        Ok(())
    }
}
