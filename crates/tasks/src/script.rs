//! Scripted gripper motions: the way test goals are produced, by simulation, never by placing
//! keypoints by hand.
//!
//! A script is a list of waypoints (metres). Played from the current state, the gripper moves
//! straight towards each waypoint in turn by at most `max_delta` per control step, then holds
//! still for `settle` steps so that the object comes to rest.

use rand::RngExt;
use serde::{Deserialize, Serialize};
use subdiff_dynamics::Simulator;

use crate::error::{Result, TaskError};

/// Waypoints of the gripper, then a pause.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Script {
    /// Gripper positions to visit in order, metres.
    pub waypoints: Vec<[f64; 3]>,
    /// Control steps of u = 0 at the end.
    #[serde(default)]
    pub settle: usize,
}

impl Script {
    /// The controls that play the script from the gripper position `from`, each of length at
    /// most `max_delta`.
    pub fn controls(&self, from: [f64; 3], max_delta: f64) -> Vec<[f64; 3]> {
        let mut at = from;
        let mut controls = Vec::new();
        for waypoint in &self.waypoints {
            loop {
                let d: [f64; 3] = std::array::from_fn(|c| waypoint[c] - at[c]);
                let norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
                if norm < 1e-9 {
                    break;
                }
                let scale = (max_delta / norm).min(1.0);
                let u = d.map(|x| x * scale);
                at = std::array::from_fn(|c| at[c] + u[c]);
                controls.push(u);
            }
        }
        controls.extend(std::iter::repeat_n([0.0; 3], self.settle));
        controls
    }

    /// Plays the script on `sim`, refusing one longer than `limit` control steps; returns the
    /// number of steps played.
    pub fn play(&self, name: &str, sim: &mut Simulator, limit: usize) -> Result<usize> {
        let controls = self.controls(sim.observe().gripper, sim.model().control().max_delta);
        if controls.len() > limit {
            return Err(TaskError::Script {
                name: name.to_string(),
                problem: format!(
                    "{} control steps, more than the limit of {limit}",
                    controls.len()
                ),
            });
        }
        for u in &controls {
            sim.step(*u)?;
        }
        Ok(controls.len())
    }
}

/// `waypoints` moved by up to `amplitude` metres along x and y, drawn from `rng`.
pub fn jitter(waypoints: &[[f64; 3]], amplitude: f64, rng: &mut impl rand::Rng) -> Vec<[f64; 3]> {
    waypoints
        .iter()
        .map(|&[x, y, z]| {
            [
                x + rng.random_range(-amplitude..=amplitude),
                y + rng.random_range(-amplitude..=amplitude),
                z,
            ]
        })
        .collect()
}
