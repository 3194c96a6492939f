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

/// An axis-aligned box, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// The lower corner.
    pub min: [f64; 3],
    /// The upper corner.
    pub max: [f64; 3],
}

/// How far beyond its task's workspace (the random policy's box) a script's waypoints may go,
/// metres: valid pairs may reach past the random policy, never across the room.
pub const REACH_MARGIN: f64 = 0.5;

/// The most control steps a start script may take (40 s of motion at 20 ms a step).
pub const MAX_START_STEPS: usize = 2_000;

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
    /// most `max_delta`; refuses non-finite positions and scripts of more than `limit` steps
    /// (before making them).
    pub fn controls(
        &self,
        from: [f64; 3],
        max_delta: f64,
        limit: usize,
    ) -> Result<Vec<[f64; 3]>, String> {
        let finite = |p: &[f64; 3]| p.iter().all(|x| x.is_finite());
        if !(finite(&from) && self.waypoints.iter().all(finite)) {
            return Err("a waypoint (or the gripper) is not finite".into());
        }
        if !(max_delta.is_finite() && max_delta > 0.0) {
            return Err(format!("the step bound {max_delta} is not positive"));
        }
        let too_long = || format!("more than the limit of {limit} control steps");
        if self.settle > limit {
            return Err(too_long());
        }
        let mut at = from;
        let mut controls = Vec::new();
        for waypoint in &self.waypoints {
            loop {
                let d: [f64; 3] = std::array::from_fn(|c| waypoint[c] - at[c]);
                let norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
                if norm < 1e-9 {
                    break;
                }
                if controls.len() + self.settle >= limit {
                    return Err(too_long());
                }
                let scale = (max_delta / norm).min(1.0);
                let u = d.map(|x| x * scale);
                at = std::array::from_fn(|c| at[c] + u[c]);
                controls.push(u);
            }
        }
        controls.extend(std::iter::repeat_n([0.0; 3], self.settle));
        Ok(controls)
    }

    /// Where the gripper ends when the script is played from `from`: its last waypoint.
    pub fn end(&self, from: [f64; 3]) -> [f64; 3] {
        self.waypoints.last().copied().unwrap_or(from)
    }

    /// Checks that every waypoint is finite and lies in `reach`.
    pub fn check_reach(&self, reach: &Aabb) -> Result<(), String> {
        if let Some(w) = self
            .waypoints
            .iter()
            .find(|w| !w.iter().all(|x| x.is_finite()))
        {
            return Err(format!("the waypoint {w:?} is not finite"));
        }
        let outside = self
            .waypoints
            .iter()
            .find(|w| (0..3).any(|c| !(reach.min[c] <= w[c] && w[c] <= reach.max[c])));
        match outside {
            Some(w) => Err(format!(
                "the waypoint {w:?} is outside the task's reach {:?} to {:?}",
                reach.min, reach.max
            )),
            None => Ok(()),
        }
    }

    /// Plays the script on `sim`, refusing one longer than `limit` control steps; returns the
    /// number of steps played.
    pub fn play(&self, name: &str, sim: &mut Simulator, limit: usize) -> Result<usize> {
        self.play_watching(name, sim, limit, &mut |_| {})
    }

    /// [`play`](Self::play), calling `watch` after every control step.
    pub fn play_watching(
        &self,
        name: &str,
        sim: &mut Simulator,
        limit: usize,
        watch: &mut dyn FnMut(&Simulator),
    ) -> Result<usize> {
        let controls = self
            .controls(
                sim.observe().gripper,
                sim.model().control().max_delta,
                limit,
            )
            .map_err(|problem| TaskError::Script {
                name: name.to_string(),
                problem,
            })?;
        for u in &controls {
            sim.step(*u)?;
            watch(sim);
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
