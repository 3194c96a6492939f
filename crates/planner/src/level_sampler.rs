//! What samples one level of the hierarchy: the trained [`SubgoalDiffuser`] (the method), or
//! the straight line between o_cur and o_G at the level's even positions (the control row that
//! tells the tracker's limits from the subgoals').

use std::sync::Arc;

use subdiff_diffusion::{LevelQuery, Sampler, SceneContext, SubgoalDiffuser, even_positions};
use subdiff_sdf::Scene;

use crate::error::Result;

/// Samples chains of one level, `[samples][M][D]` in metres, each from `query.o_cur` to
/// `query.o_goal` exactly.
pub trait LevelSampler {
    /// Chain lengths per level, M₀ = 2 first.
    fn hierarchy(&self) -> &[usize];

    /// `samples` chains of `query.length` states refining `query.previous`.
    fn sample_level(
        &self,
        query: &LevelQuery,
        samples: usize,
        seed: u64,
    ) -> Result<Vec<Vec<Vec<f32>>>>;

    /// An episode's `scene` made ready for the queries, if the sampler is conditioned on it
    /// (by default it is not).
    fn scene_context(&self, scene: &Scene) -> Result<Option<SceneContext>> {
        let _ = scene;
        Ok(None)
    }
}

/// The subgoal diffuser with its reverse process.
pub struct DiffuserSampler {
    model: Arc<SubgoalDiffuser>,
    sampler: Sampler,
}

impl DiffuserSampler {
    /// Samples `model` with `sampler`.
    pub fn new(model: Arc<SubgoalDiffuser>, sampler: Sampler) -> Self {
        Self { model, sampler }
    }
}

impl LevelSampler for DiffuserSampler {
    fn hierarchy(&self) -> &[usize] {
        &self.model.config().hierarchy
    }

    fn sample_level(
        &self,
        query: &LevelQuery,
        samples: usize,
        seed: u64,
    ) -> Result<Vec<Vec<Vec<f32>>>> {
        Ok(self
            .model
            .sample_level(query, samples, self.sampler, seed)?)
    }

    fn scene_context(&self, scene: &Scene) -> Result<Option<SceneContext>> {
        if !self.model.config().scene.is_enabled() {
            return Ok(None);
        }
        Ok(Some(self.model.scene_context(scene)?))
    }
}

/// The straight line from o_cur to o_G, at even positions: one chain, whatever `samples`.
pub struct StraightLine {
    hierarchy: Vec<usize>,
}

impl StraightLine {
    /// The straight line over the levels of `hierarchy`.
    pub fn new(hierarchy: Vec<usize>) -> Self {
        Self { hierarchy }
    }
}

impl LevelSampler for StraightLine {
    fn hierarchy(&self) -> &[usize] {
        &self.hierarchy
    }

    fn sample_level(
        &self,
        query: &LevelQuery,
        _samples: usize,
        _seed: u64,
    ) -> Result<Vec<Vec<Vec<f32>>>> {
        let chain = even_positions(query.length)
            .into_iter()
            .map(|t| {
                query
                    .o_cur
                    .iter()
                    .zip(query.o_goal)
                    .map(|(&a, &b)| a + (t as f32) * (b - a))
                    .collect()
            })
            .collect();
        Ok(vec![chain])
    }
}
