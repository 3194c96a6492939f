//! `RecedingHorizon`: chains over the episode's time, from a diffuser trained with a
//! history ([`DiffuserConfig::history`]). A level of M slots spreads them evenly over the
//! episode's limit T (slot j at step j·T/(M − 1)); the states observed at the past slots are
//! the chain's history, o_cur takes the next slot and the goal the last, and the diffuser fills
//! the slots between. As the history grows, the chain's horizon shrinks.
//!
//! Over the hierarchy (2, 17) this is the paper's ablation "fixed number of subgoals + receding
//! horizon": one sample at the finest level. Over a longer hierarchy the levels run coarse to
//! fine, each conditioned on the previous level's whole chain (its history included, at even
//! positions: the slots are fixed in time, so nothing is redistributed), and the loop stops as
//! [`Resolution`] says from level 1 on, d̂ measured from o_cur to the goal.
//!
//! [`DiffuserConfig::history`]: subdiff_diffusion::DiffuserConfig::history

use std::sync::Arc;
use std::time::Instant;

use subdiff_diffusion::{LevelQuery, Sampler, SceneContext, SubgoalDiffuser, even_positions};
use subdiff_tasks::{Episode, Generation};

use crate::chain::{Generated, to_f32};
use crate::error::{Error, Result};
use crate::reach::{Reachability, largest, segment_distances};
use crate::resolution::Resolution;
use crate::source::SubgoalSource;
use crate::stream::stream;

/// Chains over the episode's time from a diffuser trained with a history.
pub struct RecedingHorizon {
    diffuser: Arc<SubgoalDiffuser>,
    reach: Arc<dyn Reachability>,
    sampler: Sampler,
    resolution: Resolution,
    threshold: f64,
    goal: Vec<f64>,
    limit: usize,
    scene: Option<SceneContext>,
    /// The states observed so far, each with its step (ascending).
    observed: Vec<(usize, Vec<f32>)>,
    /// The latest step observed.
    step: usize,
}

impl RecedingHorizon {
    /// Chains from `diffuser`'s levels, sampled by `sampler`, the loop stopping as
    /// `resolution` says with the largest d̂ below `threshold` (H); `reach` measures them.
    pub fn new(
        diffuser: Arc<SubgoalDiffuser>,
        reach: Arc<dyn Reachability>,
        sampler: Sampler,
        resolution: Resolution,
        threshold: f64,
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
            resolution,
            threshold,
            goal: Vec::new(),
            limit: 1,
            scene: None,
            observed: Vec::new(),
            step: 0,
        })
    }

    /// The states observed at the slots of an `m`-slot chain before the latest step: slot
    /// j's is the first observed at or after step j·T/(m − 1).
    fn passed(&self, m: usize) -> Vec<Vec<f32>> {
        (0..m)
            .map(|j| {
                let at = j as f64 * self.limit as f64 / (m - 1) as f64;
                self.observed
                    .partition_point(|(step, _)| (*step as f64) < at)
            })
            .map_while(|i| self.observed.get(i).filter(|(step, _)| *step < self.step))
            .map(|(_, state)| state.clone())
            .collect()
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
        self.observed.clear();
        self.step = 0;
        Ok(())
    }

    fn observe(&mut self, observed: &[f64], step: usize) {
        self.step = step;
        self.observed.push((step, to_f32(observed)));
    }

    fn generate(&mut self, observed: &[f64], seed: u64) -> Result<Generation> {
        let began = Instant::now();
        let o_cur = to_f32(observed);
        let goal = to_f32(&self.goal);
        let hierarchy = &self.diffuser.config().hierarchy;
        let finest = hierarchy.len() - 1;
        // Level 0: the episode's first state (o_cur at its start) and the goal.
        let first = self.passed(2).into_iter().next();
        let mut whole = vec![first.unwrap_or_else(|| o_cur.clone()), goal.clone()];
        let (mut ahead, mut segments, mut level) = (Vec::new(), Vec::new(), 0);
        for (l, &m) in hierarchy.iter().enumerate().skip(1) {
            level = l;
            let history = self.passed(m);
            ahead = if history.len() + 2 >= m {
                // Every slot but the goal's has passed.
                vec![o_cur.clone(), goal.clone()]
            } else {
                let query = LevelQuery {
                    o_cur: &o_cur,
                    o_goal: &goal,
                    previous: &whole,
                    positions: &even_positions(whole.len()),
                    length: m,
                    scene: self.scene.as_ref(),
                    history: &history,
                };
                // Level 1 draws `seed` itself; each finer level a stream of its own.
                let level_seed = stream(seed, (l - 1) as u64);
                let mut chains = self
                    .diffuser
                    .sample_level(&query, 1, self.sampler, level_seed)?;
                chains.swap_remove(0)
            };
            segments = segment_distances(self.reach.as_ref(), std::slice::from_ref(&ahead))?
                .swap_remove(0);
            whole = history;
            whole.extend(ahead.iter().cloned());
            if self
                .resolution
                .stops(l, largest(&segments), self.threshold, 0..=finest)
            {
                break;
            }
        }
        let generated = Generated {
            chain: ahead,
            level,
            segments,
        };
        Ok(generated.generation(&self.goal, began.elapsed().as_secs_f64()))
    }
}
