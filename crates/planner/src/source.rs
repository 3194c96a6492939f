//! Where a subgoal planner's chains come from: the [`SubgoalGenerator`] (the Subgoal Diffuser,
//! or the straight line through the same level loop) or the [`Oracle`] (the states the pair's
//! own goal script passed through).

use std::time::Instant;

use subdiff_diffusion::{SceneContext, even_indices};
use subdiff_mppi::stacked_distance;
use subdiff_tasks::{Episode, Generation};

use crate::chain::to_f32;
use crate::error::{Error, Result};
use crate::generator::SubgoalGenerator;

/// Makes a subgoal chain from the observed state.
pub trait SubgoalSource {
    /// Prepares an episode.
    fn reset(&mut self, episode: &Episode) -> Result<()>;

    /// Sees the state observed at control step `step` (every step, before any
    /// [`generate`](Self::generate) of that step); most sources need only the latest.
    fn observe(&mut self, observed: &[f64], step: usize) {
        let _ = (observed, step);
    }

    /// A chain from `observed` (K × 3 values) to the episode's goal: o_cur excluded, the goal
    /// last; `seed` seeds any sampling.
    fn generate(&mut self, observed: &[f64], seed: u64) -> Result<Generation>;
}

/// The level loop towards the episode's goal.
///
/// With a positive `stall_progress`, a regeneration that finds the object less than that much
/// nearer the goal (stacked distance, metres) than at the previous one raises, for the rest of
/// the episode, the coarsest level the loop may stop at to one finer than the previous chain's:
/// d̂ called reachable what the tracker did not reach.
///
/// With [`GeneratorConfig::warm_start`], the loop refines the previous chain instead of
/// [o_cur, o_G]: o_cur, then the previous chain's states after the one nearest o_cur.
///
/// [`GeneratorConfig::warm_start`]: crate::GeneratorConfig::warm_start
pub struct GeneratorSource {
    generator: SubgoalGenerator,
    stall_progress: f64,
    goal: Vec<f64>,
    scene: Option<SceneContext>,
    min_level: usize,
    previous: Option<(f64, usize)>,
    /// The previous regeneration's chain, o_cur first (kept with a warm start only).
    last_chain: Vec<Vec<f32>>,
}

impl GeneratorSource {
    /// Chains from `generator`; `stall_progress` (metres, 0 = never) as above.
    pub fn new(generator: SubgoalGenerator, stall_progress: f64) -> Self {
        Self {
            generator,
            stall_progress,
            goal: Vec::new(),
            scene: None,
            min_level: 0,
            previous: None,
            last_chain: Vec::new(),
        }
    }

    /// The chain a regeneration at `o_cur` starts from: o_cur, what follows the previous
    /// chain's state nearest o_cur (none without a warm start), and o_G.
    fn coarse(&self, o_cur: Vec<f32>, o_goal: Vec<f32>) -> Vec<Vec<f32>> {
        let distance = |state: &[f32]| -> f32 {
            state
                .iter()
                .zip(&o_cur)
                .map(|(a, b)| (a - b) * (a - b))
                .sum()
        };
        let distances: Vec<f32> = self.last_chain.iter().map(|s| distance(s)).collect();
        let ahead = (0..distances.len())
            .min_by(|&a, &b| distances[a].total_cmp(&distances[b]))
            .map_or(0, |nearest| nearest + 1);
        // The previous chain's last state is the goal: o_G itself takes its place.
        let between = self.last_chain.len().saturating_sub(1).max(ahead);
        let mut chain = vec![o_cur];
        chain.extend_from_slice(&self.last_chain[ahead..between]);
        chain.push(o_goal);
        chain
    }
}

impl SubgoalSource for GeneratorSource {
    fn reset(&mut self, episode: &Episode) -> Result<()> {
        self.goal = episode.goal.clone();
        self.scene = self.generator.scene_context(&episode.scene)?;
        self.min_level = 0;
        self.previous = None;
        self.last_chain.clear();
        Ok(())
    }

    fn generate(&mut self, observed: &[f64], seed: u64) -> Result<Generation> {
        let began = Instant::now();
        let distance = stacked_distance(observed, &self.goal);
        if let Some((before, level)) = self.previous
            && self.stall_progress > 0.0
            && before - distance < self.stall_progress
        {
            self.min_level = self.min_level.max(level + 1);
        }
        let coarse = self.coarse(to_f32(observed), to_f32(&self.goal));
        let generated =
            self.generator
                .refine(&coarse, self.scene.as_ref(), seed, self.min_level)?;
        self.previous = Some((distance, generated.level));
        if self.generator.config().warm_start {
            self.last_chain.clone_from(&generated.chain);
        }
        Ok(generated.generation(&self.goal, began.elapsed().as_secs_f64()))
    }
}

/// The oracle: the states the pair's goal script passed through, from the one nearest the
/// observed state onward, thinned to at most `subgoals` evenly spaced ones (the goal last).
pub struct Oracle {
    subgoals: usize,
    path: Vec<Vec<f64>>,
    goal: Vec<f64>,
}

impl Oracle {
    /// An oracle of at most `subgoals` subgoals a chain.
    pub fn new(subgoals: usize) -> Self {
        Self {
            subgoals: subgoals.max(1),
            path: Vec::new(),
            goal: Vec::new(),
        }
    }
}

impl SubgoalSource for Oracle {
    fn reset(&mut self, episode: &Episode) -> Result<()> {
        if episode.goal_path.is_empty() {
            return Err(Error::Models(format!(
                "the oracle needs the goal path of `{}`, which the episode does not hold",
                episode.name
            )));
        }
        self.path = episode.goal_path.clone();
        self.goal = episode.goal.clone();
        Ok(())
    }

    fn generate(&mut self, observed: &[f64], _seed: u64) -> Result<Generation> {
        let began = Instant::now();
        // The first of the nearest path states (each distance computed once).
        let distances: Vec<f64> = self
            .path
            .iter()
            .map(|state| stacked_distance(observed, state))
            .collect();
        let nearest = (0..distances.len())
            .min_by(|&a, &b| distances[a].total_cmp(&distances[b]))
            .ok_or_else(|| Error::Models("the oracle has no goal path: reset it first".into()))?;
        let last = self.path.len() - 1;
        let count = (last - nearest).min(self.subgoals);
        let mut chain: Vec<Vec<f64>> = if count == 0 {
            Vec::new()
        } else {
            // count + 1 indices from the nearest (left out: it is where we are) to the end.
            even_indices(nearest, last, count + 1)[1..]
                .iter()
                .map(|&i| self.path[i].clone())
                .collect()
        };
        chain.pop();
        chain.push(self.goal.clone());
        Ok(Generation {
            max_distance: f64::NAN,
            level: 0,
            chain,
            seconds: began.elapsed().as_secs_f64(),
        })
    }
}
