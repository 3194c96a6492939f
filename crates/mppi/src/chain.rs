//! `SubgoalChain`: the subgoals still ahead, from the next one to the final goal, and the
//! [`ReachRule`] by which they leave it.
//!
//! Reaching a subgoal (the observed object state within `threshold` of it, as the norm of the
//! stacked K × 3 difference) removes it and every subgoal before it, which the goal-set cost
//! let MPPI skip; indices renumber from 0. With `skip_beaten`, a subgoal also leaves once a
//! later one is nearer the observed state than it and every subgoal before it. The final
//! goal is never removed: reaching it leaves it alone in the chain. The paper says only that
//! "a subgoal will be removed from the goal chain once it is reached"; the rule is this
//! implementation's choice.

use serde::{Deserialize, Serialize};

use crate::error::{MppiError, Result};

/// The default reach threshold: a stacked distance of 3 cm.
pub const DEFAULT_REACH_THRESHOLD: f64 = 0.03;

/// When a subgoal counts as reached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachRule {
    /// A subgoal is reached within this stacked distance of the observed state, metres
    /// (default 0.03). Raising it lets the chain advance past subgoals tracked loosely.
    pub threshold: f64,
    /// Also drop the subgoals before the one nearest the observed state (a later subgoal
    /// that now beats them): the chain cannot stall on a subgoal it has gone around.
    pub skip_beaten: bool,
}

impl Default for ReachRule {
    fn default() -> Self {
        Self {
            threshold: DEFAULT_REACH_THRESHOLD,
            skip_beaten: false,
        }
    }
}

impl ReachRule {
    /// A rule of `threshold` metres alone.
    pub fn within(threshold: f64) -> Self {
        Self {
            threshold,
            skip_beaten: false,
        }
    }

    /// Checks the threshold.
    pub fn validate(&self) -> Result<()> {
        if !(self.threshold.is_finite() && self.threshold >= 0.0) {
            return Err(MppiError::Chain(format!(
                "reach threshold must be non-negative, got {}",
                self.threshold
            )));
        }
        Ok(())
    }
}

/// The remaining subgoals of an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct SubgoalChain {
    subgoals: Vec<Vec<f64>>,
    rule: ReachRule,
}

impl SubgoalChain {
    /// A chain of `subgoals` (final goal last; all of one length), reached by `rule`.
    pub fn new(subgoals: Vec<Vec<f64>>, rule: ReachRule) -> Result<Self> {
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
        rule.validate()?;
        Ok(Self { subgoals, rule })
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
        let distances: Vec<f64> = self
            .subgoals
            .iter()
            .map(|goal| stacked_distance(observed, goal))
            .collect();
        let reached = distances
            .iter()
            .rposition(|&d| d <= self.rule.threshold)
            .map_or(0, |i| i + 1);
        let beaten = if self.rule.skip_beaten {
            // The first index of the smallest distance: the subgoals before it are beaten.
            (0..distances.len()).fold(0, |best, i| {
                if distances[i] < distances[best] {
                    i
                } else {
                    best
                }
            })
        } else {
            0
        };
        let removed = reached.max(beaten).min(self.subgoals.len() - 1);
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
