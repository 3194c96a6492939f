//! A test pair: the scripted gripper motion that leads from the model's initial state to the
//! start, the scripted motion that led from the start to the goal (so that every goal is
//! physically reachable, within the episode limit), the goal keypoints it produced, and
//! where the episode's obstacles stand.

use serde::{Deserialize, Serialize};
use subdiff_dynamics::Simulator;

use crate::error::Result;
use crate::script::Script;

/// One start/goal pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestPair {
    /// A short name (the shape, for the rope).
    pub name: String,
    /// The seed the pair was generated from (it also seeds the episode's obstacles).
    pub seed: u64,
    /// From the model's initial state to the start.
    pub start: Script,
    /// From the start to the goal (the proof of reachability).
    pub goal_script: Script,
    /// The goal keypoints, K × 3 values, metres.
    pub goal: Vec<f64>,
    /// Where the episode's mocap obstacles stand, if the pair fixes them (else the task
    /// places them from the seed); an empty list is not written, so sets made before the
    /// field existed read and write the same.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstaclePose>,
}

/// A mocap obstacle's pose, fixed by a test pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstaclePose {
    /// The mocap body's name in the task's model.
    pub body: String,
    /// Its position, metres.
    pub position: [f64; 3],
    /// Its orientation, a quaternion (w, x, y, z), normalised when placed.
    pub orientation: [f64; 4],
}

impl TestPair {
    /// The seed of the pair's episode at run seed `seed` (what `eval --seeds` and the table's
    /// seeds give): the pair's own seed plus it, so that seed 0 is the pair's own episode.
    pub fn episode_seed(&self, seed: u64) -> u64 {
        self.seed.wrapping_add(seed)
    }

    /// Places the pair's obstacles (if it fixes them) in `sim`.
    pub fn place_obstacles(&self, sim: &mut Simulator) -> Result<()> {
        for obstacle in &self.obstacles {
            sim.set_mocap_pose(&obstacle.body, obstacle.position, obstacle.orientation)?;
        }
        Ok(())
    }
}
