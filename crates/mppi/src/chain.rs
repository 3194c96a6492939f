//! `SubgoalChain`: the subgoals still ahead, from the next one to the final goal.
//!
//! Reaching a subgoal (the observed object state within `reach_threshold` of it, as the norm
//! of the stacked K × 3 difference) removes it and every subgoal before it, which the goal-set
//! cost let MPPI skip; indices renumber from 0. The final goal is never removed: reaching it
//! leaves it alone in the chain.

use crate::error::{MppiError, Result};

/// The default reach threshold: a stacked distance of 3 cm.
pub const DEFAULT_REACH_THRESHOLD: f64 = 0.03;

/// The remaining subgoals of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct SubgoalChain {
    subgoals: Vec<Vec<f64>>,
    reach_threshold: f64,
}

impl SubgoalChain {
    /// A chain of `subgoals` (final goal last; all of one length), reached within
    /// `reach_threshold` metres.
    pub fn new(subgoals: Vec<Vec<f64>>, reach_threshold: f64) -> Result<Self> {
        let Some(last) = subgoals.last() else {
            return Err(MppiError::Chain(
                "a chain needs at least the final goal".into(),
            ));
        };
        let dim = last.len();
        if let Some(i) = subgoals.iter().position(|g| g.len() != dim) {
            return Err(MppiError::Chain(format!(
                "subgoal {i} has {} values, the goal {dim}",
                subgoals[i].len()
            )));
        }
        if subgoals.iter().flatten().any(|x| !x.is_finite()) {
            return Err(MppiError::Chain("subgoals must be finite".into()));
        }
        if !(reach_threshold.is_finite() && reach_threshold >= 0.0) {
            return Err(MppiError::Chain(format!(
                "reach threshold must be non-negative, got {reach_threshold}"
            )));
        }
        Ok(Self {
            subgoals,
            reach_threshold,
        })
    }

    /// The remaining subgoals, the final goal last.
    pub fn remaining(&self) -> &[Vec<f64>] {
        &self.subgoals
    }

    /// The final goal.
    pub fn final_goal(&self) -> &[f64] {
        self.subgoals.last().expect("never empty")
    }

    /// Removes the subgoals reached by `observed` (K × 3 values) and those before them
    /// (reaching the final goal removes every other); returns how many were removed.
    pub fn update(&mut self, observed: &[f64]) -> usize {
        let reached = self
            .subgoals
            .iter()
            .rposition(|goal| stacked_distance(observed, goal) <= self.reach_threshold);
        let removed = reached.map_or(0, |i| (i + 1).min(self.subgoals.len() - 1));
        self.subgoals.drain(..removed);
        removed
    }
}

/// The norm of the stacked difference of two object states.
pub fn stacked_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}
