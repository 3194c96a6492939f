//! `SubgoalGenerator`: the level loop of the Subgoal Diffuser (the paper's 4.1 and 4.2).
//!
//! From level 0 = [o_cur, o_G]: if d̂(o_cur, o_G) < H already, the chain is the goal alone.
//! Otherwise, for each next level l of the hierarchy: d̂ between consecutive states of level
//! l − 1 (one batched call), their positions redistributed by cumulative d̂
//! ([`redistributed_positions`]; even without redistribution), level l sampled with o_cur and
//! o_G held fixed (`chains` samples, one kept by [`Selection`]), and the loop stops as
//! [`Resolution`] says: by default at the first level whose largest d̂ is below H (or the
//! config's `threshold`). H is the MPPI horizon, passed in from one place. [`refine`] runs
//! the same loop from a longer chain than level 0 (a warm start from the previous chain).
//!
//! [`refine`]: SubgoalGenerator::refine

use std::sync::Arc;

use serde::{Deserialize, Serialize};
use subdiff_diffusion::{LevelQuery, Sampler, SceneContext, even_positions};
use subdiff_sdf::Scene;

use crate::chain::Generated;
use crate::error::{Error, Result};
use crate::level_sampler::LevelSampler;
use crate::reach::{Reachability, largest, segment_distances};
use crate::redistribution::redistributed_positions;
use crate::resolution::Resolution;
use crate::stream::stream;

/// How one of several sampled chains of a level is kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Selection {
    /// The first sampled.
    First,
    /// The one whose largest d̂ is smallest (every step easiest to follow).
    ShortestSegment,
    /// The one whose total d̂ is smallest (the quickest way to the goal).
    ShortestTotal,
}

/// The level loop's switches (the ablations' too); the defaults are the paper's method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeneratorConfig {
    /// Redistribute the previous level by cumulative d̂ before refining it (off: the "w/o
    /// subgoal redistribution" ablation, even positions).
    pub redistribution: bool,
    /// Where the level loop stops (adaptive: the paper's method).
    pub resolution: Resolution,
    /// The adaptive loop's threshold, control steps: it stops at the first level whose
    /// largest d̂ is below this; `None` (the paper's rule) is H, the MPC horizon. A task whose
    /// d̂ calls states reachable that MPPI does not reach may ask for less. Left out of the
    /// serialised config when `None`, so that the keys of episodes kept before it are unchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threshold: Option<f64>,
    /// Chains sampled per level (a batch); more lets [`Selection`] choose among them.
    pub chains: usize,
    /// Which of the chains is kept.
    pub selection: Selection,
    /// DDIM steps per level; 0 for ancestral DDPM over the schedule's every step.
    pub ddim_steps: usize,
    /// Chains over the episode's time instead of from o_cur to o_G: each level's slots spread
    /// over the episode, the past ones given ([`RecedingHorizon`]; its diffuser is trained
    /// with a history). Over the hierarchy (2, 17), the "fixed number of subgoals + receding
    /// horizon" ablation; over a longer one, the levels run coarse to fine, `resolution` and
    /// `threshold` deciding where they stop (redistribution, `chains` and the warm start do not
    /// apply).
    ///
    /// [`RecedingHorizon`]: crate::RecedingHorizon
    pub receding_horizon: bool,
    /// Each regeneration refines the previous one's chain, from the state on it nearest o_cur
    /// onward, instead of [o_cur, o_G] (off: the paper's, every chain made afresh): the chain
    /// keeps the way it chose while the tracker follows it ([`GeneratorSource`]).
    ///
    /// [`GeneratorSource`]: crate::GeneratorSource
    // Left out of the serialised config when off, so that the keys of episodes kept before
    // the switch existed stay as they were.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub warm_start: bool,
}

impl Default for GeneratorConfig {
    fn default() -> Self {
        Self {
            redistribution: true,
            resolution: Resolution::Adaptive,
            threshold: None,
            chains: 1,
            selection: Selection::ShortestSegment,
            ddim_steps: 10,
            receding_horizon: false,
            warm_start: false,
        }
    }
}

impl GeneratorConfig {
    /// The reverse process `ddim_steps` names.
    pub fn sampler(&self) -> Sampler {
        match self.ddim_steps {
            0 => Sampler::Ddpm,
            n => Sampler::Ddim(n),
        }
    }

    /// The largest d̂ at which the adaptive loop stops, given H (`horizon`): the config's
    /// `threshold`, or H.
    pub fn stop_threshold(&self, horizon: f64) -> f64 {
        self.threshold.unwrap_or(horizon)
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        if self.chains == 0 {
            return Err(Error::Config("generator.chains must be at least 1".into()));
        }
        if let Some(t) = self.threshold
            && !(t.is_finite() && t > 0.0)
        {
            return Err(Error::Config(format!(
                "generator.threshold must be a positive number of steps, got {t}"
            )));
        }
        if self.resolution == Resolution::Fixed(0) {
            return Err(Error::Config(
                "generator.resolution: a fixed level must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// The level loop over a level sampler and a reachability estimate.
pub struct SubgoalGenerator {
    sampler: Box<dyn LevelSampler>,
    reach: Arc<dyn Reachability>,
    config: GeneratorConfig,
    /// The largest d̂ at which the adaptive loop stops: H, or the config's threshold.
    threshold: f64,
}

impl SubgoalGenerator {
    /// The loop over `sampler`'s hierarchy, stopping by d̂ < `horizon` (H, control steps) or
    /// the config's own threshold; `config` and H are checked.
    pub fn new(
        sampler: Box<dyn LevelSampler>,
        reach: Arc<dyn Reachability>,
        config: GeneratorConfig,
        horizon: f64,
    ) -> Result<Self> {
        config.validate()?;
        if !(horizon.is_finite() && horizon > 0.0) {
            return Err(Error::Config(format!("H must be positive, got {horizon}")));
        }
        Ok(Self::checked(sampler, reach, config, horizon))
    }

    /// [`new`](Self::new) with `config` and H checked already (by
    /// [`PlannerConfig::validate`](crate::PlannerConfig::validate)).
    pub(crate) fn checked(
        sampler: Box<dyn LevelSampler>,
        reach: Arc<dyn Reachability>,
        config: GeneratorConfig,
        horizon: f64,
    ) -> Self {
        Self {
            sampler,
            reach,
            threshold: config.stop_threshold(horizon),
            config,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &GeneratorConfig {
        &self.config
    }

    /// An episode's `scene` made ready for [`generate`](Self::generate), if the level sampler
    /// is conditioned on it (`None` otherwise).
    pub fn scene_context(&self, scene: &Scene) -> Result<Option<SceneContext>> {
        self.sampler.scene_context(scene)
    }

    /// A chain from `o_cur` to `o_goal` (D values each, metres); `scene` from
    /// [`scene_context`](Self::scene_context); `seed` seeds every level's sampling.
    pub fn generate(
        &self,
        o_cur: &[f32],
        o_goal: &[f32],
        scene: Option<&SceneContext>,
        seed: u64,
    ) -> Result<Generated> {
        self.generate_at_least(o_cur, o_goal, scene, seed, 0)
    }

    /// [`generate`](Self::generate), not stopping before level `min_level` (nor before the
    /// resolution says so): for a caller that has seen d̂ call reachable what was not reached.
    pub fn generate_at_least(
        &self,
        o_cur: &[f32],
        o_goal: &[f32],
        scene: Option<&SceneContext>,
        seed: u64,
        min_level: usize,
    ) -> Result<Generated> {
        self.refine(&[o_cur.to_vec(), o_goal.to_vec()], scene, seed, min_level)
    }

    /// The level loop from `coarse` (o_cur first, o_G last; `[o_cur, o_G]` is
    /// [`generate_at_least`](Self::generate_at_least)) in place of level 0: it plays the
    /// level before the first whose chains are at least as long, and the loop refines it
    /// from there (a warm start from an earlier chain of this generator).
    pub fn refine(
        &self,
        coarse: &[Vec<f32>],
        scene: Option<&SceneContext>,
        seed: u64,
        min_level: usize,
    ) -> Result<Generated> {
        let [o_cur, .., o_goal] = coarse else {
            return Err(Error::Config(
                "a chain to refine needs o_cur and o_G".into(),
            ));
        };
        let stops = |level: usize, segments: &[f64], finest: usize| {
            let (resolution, threshold) = (self.config.resolution, self.threshold);
            resolution.stops(level, largest(segments), threshold, min_level..=finest)
        };
        let hierarchy = self.sampler.hierarchy();
        let finest = hierarchy.len().saturating_sub(1);
        // The coarse chain stands for the level before the first that can hold it.
        let first = (1..hierarchy.len())
            .find(|&l| hierarchy[l] >= coarse.len())
            .unwrap_or(hierarchy.len());
        let mut level = first - 1;
        let mut chain = coarse.to_vec();
        let mut segments =
            segment_distances(self.reach.as_ref(), std::slice::from_ref(&chain))?.remove(0);
        if stops(level, &segments, finest) {
            return Ok(Generated {
                chain,
                level,
                segments,
            });
        }
        for (l, &length) in hierarchy.iter().enumerate().skip(first) {
            level = l;
            let positions = if self.config.redistribution {
                redistributed_positions(&segments)
            } else {
                even_positions(chain.len())
            };
            let query = LevelQuery {
                o_cur,
                o_goal,
                previous: &chain,
                positions: &positions,
                length,
                scene,
                history: &[],
            };
            // A stream of its own per level.
            let level_seed = stream(seed, level as u64);
            let candidates = self
                .sampler
                .sample_level(&query, self.config.chains, level_seed)?;
            if candidates
                .iter()
                .flatten()
                .flatten()
                .any(|x| !x.is_finite())
            {
                return Err(Error::NonFinite { level });
            }
            let distances = segment_distances(self.reach.as_ref(), &candidates)?;
            let kept = self.select(&distances);
            let (Some(kept_chain), Some(kept_segments)) = (
                candidates.into_iter().nth(kept),
                distances.into_iter().nth(kept),
            ) else {
                return Err(Error::Config(format!(
                    "the level sampler returned no chain for level {level}"
                )));
            };
            (chain, segments) = (kept_chain, kept_segments);
            if stops(level, &segments, finest) {
                break;
            }
        }
        Ok(Generated {
            chain,
            level,
            segments,
        })
    }

    /// The index of the chain kept among candidates with these segment d̂.
    fn select(&self, distances: &[Vec<f64>]) -> usize {
        let score = |segments: &Vec<f64>| match self.config.selection {
            Selection::First => 0.0,
            Selection::ShortestSegment => largest(segments),
            Selection::ShortestTotal => segments.iter().sum(),
        };
        // The first of the best (each score computed once).
        let scores: Vec<f64> = distances.iter().map(score).collect();
        (0..scores.len())
            .min_by(|&a, &b| scores[a].total_cmp(&scores[b]))
            .unwrap_or(0)
    }
}
