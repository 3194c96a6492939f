//! `RecedingHorizon`: the chains of the paper's ablation "fixed number of subgoals + receding
//! horizon". The finest level's M slots are spread evenly over the episode's limit T (slot j
//! at step j·T/(M − 1)); the states observed at the past slots are the chain's history, o_cur
//! takes the next slot and the goal the last, and the diffuser (trained with
//! [`DiffuserConfig::history`]) fills the slots between: one sample, no level loop and no
//! adaptive resolution. As the history grows, the chain's horizon shrinks.
//!
//! [`DiffuserConfig::history`]: subdiff_diffusion::DiffuserConfig::history

use std::sync::Arc;
use std::time::Instant;

use subdiff_diffusion::{LevelQuery, Sampler, SceneContext, SubgoalDiffuser};
use subdiff_tasks::{Episode, Generation};

use crate::error::{Error, Result};
use crate::reach::{Reachability, largest, segment_distances};
use crate::source::{SubgoalSource, to_f32};

/// Chains over the episode's time from a diffuser trained with a history.
pub struct RecedingHorizon {
    diffuser: Arc<SubgoalDiffuser>,
    reach: Arc<dyn Reachability>,
    sampler: Sampler,
    goal: Vec<f64>,
    limit: usize,
    scene: Option<SceneContext>,
    /// The states observed at the slots passed so far, with the step each was observed at.
    slots: Vec<(usize, Vec<f32>)>,
    /// The latest step observed.
    step: usize,
}

impl RecedingHorizon {
    /// Chains from `diffuser`'s finest level, sampled by `sampler`; `reach` measures them for
    /// the record.
    pub fn new(
        diffuser: Arc<SubgoalDiffuser>,
        reach: Arc<dyn Reachability>,
        sampler: Sampler,
    ) -> Result<Self> {
        if !diffuser.config().history {
            return Err(Error::Models(
                "a receding horizon needs a diffuser trained with a history \
                 (diffusion.model.history = true)"
                    .into(),
            ));
        }
        Ok(Self {
            diffuser,
            reach,
            sampler,
            goal: Vec::new(),
            limit: 1,
            scene: None,
            slots: Vec::new(),
            step: 0,
        })
    }

    /// M, the slots of a chain.
    fn length(&self) -> usize {
        *self
            .diffuser
            .config()
            .hierarchy
            .last()
            .expect("a hierarchy")
    }

    /// The step of slot `j`.
    fn slot_step(&self, j: usize) -> f64 {
        j as f64 * self.limit as f64 / (self.length() - 1) as f64
    }
}

impl SubgoalSource for RecedingHorizon {
    fn reset(&mut self, episode: &Episode) -> Result<()> {
        self.goal = episode.goal.clone();
        self.limit = episode.limit.max(1);
        self.scene = if self.diffuser.config().scene.is_enabled() {
            Some(self.diffuser.scene_context(&episode.scene)?)
        } else {
            None
        };
        self.slots.clear();
        self.step = 0;
        Ok(())
    }

    fn observe(&mut self, observed: &[f64], step: usize) {
        self.step = step;
        if self.slots.len() < self.length() && step as f64 >= self.slot_step(self.slots.len()) {
            self.slots.push((step, to_f32(observed)));
        }
    }

    fn generate(&mut self, observed: &[f64], seed: u64) -> Result<Generation> {
        let began = Instant::now();
        // The slots observed before this step; o_cur takes the next one.
        let history: Vec<Vec<f32>> = self
            .slots
            .iter()
            .filter(|(step, _)| *step < self.step)
            .map(|(_, state)| state.clone())
            .collect();
        let o_cur = to_f32(observed);
        let goal = to_f32(&self.goal);
        let m = self.length();
        let mut chain = if history.len() + 2 >= m {
            // Every slot but the goal's has passed.
            vec![o_cur.clone(), goal.clone()]
        } else {
            let first = history.first().unwrap_or(&o_cur).clone();
            let previous = vec![first, goal.clone()];
            let query = LevelQuery {
                o_cur: &o_cur,
                o_goal: &goal,
                previous: &previous,
                positions: &[0.0, 1.0],
                length: m,
                scene: self.scene.as_ref(),
                history: &history,
            };
            let mut chains = self.diffuser.sample_level(&query, 1, self.sampler, seed)?;
            chains.swap_remove(0)
        };
        let segments = segment_distances(self.reach.as_ref(), std::slice::from_ref(&chain))?;
        let max_distance = largest(&segments[0]);
        chain.remove(0);
        let mut chain: Vec<Vec<f64>> = chain
            .iter()
            .map(|s| s.iter().map(|&v| f64::from(v)).collect())
            .collect();
        // The goal exactly, not its round trip through f32.
        *chain.last_mut().expect("the goal") = self.goal.clone();
        Ok(Generation {
            chain,
            level: 1,
            max_distance,
            seconds: began.elapsed().as_secs_f64(),
        })
    }
}
