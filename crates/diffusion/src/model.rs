//! `SubgoalDiffuser`: p_θ(τ^l | o_cur, o_G, τ^{l−1}) — the temporal U-Net conditioned
//! globally on (o_cur, o_G) by FiLM and per position on the previous level, encoded state by
//! state by f_φ (a two-layer MLP, trained jointly) and interpolated to the M_l positions of
//! level l by an interpolation matrix from the previous level's fractional positions (evenly
//! spaced in training; redistributed by reachability at inference).
//!
//! States enter normalised (the dataset's statistics, stored with the model). The global
//! conditioning is (o_cur, o_G) and, when [`SceneConfig`] names encoders, the scene feature
//! they compute (the global 3-D CNN's, then the local PointNet++'s), trained jointly. With
//! `coarse_to_fine` off, the per-position conditioning is zero: the paper's "w/o
//! coarse-to-fine" ablation.

use candle_core::{DType, Tensor};
use serde::{Deserialize, Serialize};
use subdiff_nn::{Normalizer, Params, mish};
use subdiff_sdf::Scene;

use crate::error::{DiffusionError, Result};
use crate::interpolation::{even_positions, interpolation_matrix};
use crate::process::{Conditioned, Denoiser, Held, Prediction, Sampler, prefix_mask, sample};
use crate::scene::{SceneConfig, SceneContext, SceneEncoders, SceneVolume};
use crate::schedule::{NoiseSchedule, ScheduleConfig};
use crate::unet::{TemporalUnet, UnetConfig};

/// The diffuser's configuration; the paper's hierarchy by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DiffuserConfig {
    /// The network (its `local_dim` is f_φ's latent size; `global_dim` must be
    /// 2 × state_dim + the scene feature's size).
    pub unet: UnetConfig,
    /// The scene encoders whose features join the global conditioning (none by default).
    pub scene: SceneConfig,
    /// The noise schedule.
    pub schedule: ScheduleConfig,
    /// Chain lengths per level, M₀ = 2 first (paper: 2, 3, 5, 7, 9, 17).
    pub hierarchy: Vec<usize>,
    /// Hidden width of the level encoder f_φ.
    pub encoder_hidden: usize,
    /// Condition on the previous level (off: the "w/o coarse-to-fine" ablation).
    pub coarse_to_fine: bool,
    /// Learn chains whose first states are given (the "fixed number of subgoals + receding
    /// horizon" ablation): each training chain holds its first h states, h uniform in
    /// 1 ..= M − 2, and its last; in sampling, [`LevelQuery::history`] fills those before o_cur.
    pub history: bool,
    /// Standard deviation of the noise added to the previous level in training, in normalised
    /// units (to mimic prediction errors at test time).
    pub condition_noise: f64,
    /// Sampling clamps each step's estimate of the clean chain to ±this, in normalised units
    /// (standard deviations with [`Normalization::Standard`]; with [`Normalization::Range`],
    /// 1 is the edge of the training data's range).
    pub clip_denoised: f64,
    /// How states are normalised (fit on the training trajectories).
    pub normalization: Normalization,
    /// What the network predicts: the noise (the paper's), or the clean chain.
    pub prediction: Prediction,
}

/// How the diffuser normalises states, per coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Normalization {
    /// (x − mean) / std.
    #[default]
    Standard,
    /// The data's range onto [−1, 1] (Diffuser's min–max normaliser): with `clip_denoised`
    /// = 1, every x̂₀ stays inside the box of the training states.
    Range,
}

impl Default for DiffuserConfig {
    fn default() -> Self {
        Self {
            unet: UnetConfig::default(),
            scene: SceneConfig::default(),
            schedule: ScheduleConfig::default(),
            hierarchy: vec![2, 3, 5, 7, 9, 17],
            encoder_hidden: 64,
            coarse_to_fine: true,
            history: false,
            condition_noise: 0.1,
            clip_denoised: 4.0,
            normalization: Normalization::Standard,
            prediction: Prediction::Epsilon,
        }
    }
}

impl DiffuserConfig {
    /// The longest chain a level may have (the paper's finest is 17).
    pub const MAX_CHAIN: usize = 1_000;

    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        self.unet.validate()?;
        let fail = |m: String| Err(DiffusionError::Config(m));
        let global = 2 * self.unet.state_dim + self.scene.feature();
        if self.unet.global_dim != global {
            return fail(format!(
                "global_dim is {}, but 2 × state_dim + the scene feature = {global}",
                self.unet.global_dim
            ));
        }
        if self.scene.local.is_some() && !self.unet.state_dim.is_multiple_of(3) {
            return fail(format!(
                "the local scene feature builds the object from 3-D keypoints, but state_dim is {}",
                self.unet.state_dim
            ));
        }
        self.scene.validate(self.unet.state_dim / 3)?;
        if self.hierarchy.len() < 2
            || self.hierarchy[0] != 2
            || self.hierarchy.windows(2).any(|w| w[1] <= w[0])
            || self.hierarchy.last().is_some_and(|&m| m > Self::MAX_CHAIN)
        {
            return fail(format!(
                "the hierarchy must start at 2 and grow, to at most {} subgoals: {:?}",
                Self::MAX_CHAIN,
                self.hierarchy
            ));
        }
        self.schedule.validate()?;
        if !(self.condition_noise.is_finite() && self.condition_noise >= 0.0) {
            return fail(format!(
                "condition_noise must be non-negative, got {}",
                self.condition_noise
            ));
        }
        if !(self.clip_denoised.is_finite() && self.clip_denoised > 0.0) {
            return fail(format!(
                "clip_denoised must be positive, got {}",
                self.clip_denoised
            ));
        }
        if self.encoder_hidden > UnetConfig::MAX_WIDTH {
            return fail(format!(
                "encoder_hidden must be at most {}",
                UnetConfig::MAX_WIDTH
            ));
        }
        if self.unet.local_dim == 0 || self.encoder_hidden == 0 {
            return fail("local_dim (f_φ's latent) and encoder_hidden must be positive".into());
        }
        Ok(())
    }
}

/// The subgoal diffuser.
pub struct SubgoalDiffuser {
    config: DiffuserConfig,
    unet: TemporalUnet,
    encoder: [(Tensor, Tensor); 2],
    scene: SceneEncoders,
    normalizer: Normalizer,
    schedule: NoiseSchedule,
}

impl SubgoalDiffuser {
    /// A fresh model drawing its parameters from `params`, for states normalised by
    /// `normalizer`.
    pub fn new(
        config: &DiffuserConfig,
        normalizer: Normalizer,
        mut params: Params,
    ) -> Result<Self> {
        config.validate()?;
        let d = config.unet.state_dim;
        if normalizer.dim() != d {
            return Err(DiffusionError::Config(format!(
                "the normaliser has {} features, the states {d}",
                normalizer.dim()
            )));
        }
        let encoder = [
            params.linear("encoder.0", d, config.encoder_hidden)?,
            params.linear("encoder.1", config.encoder_hidden, config.unet.local_dim)?,
        ];
        let scene = SceneEncoders::new(&config.scene, &mut params)?;
        let unet = TemporalUnet::new(&config.unet, params)?;
        Ok(Self {
            schedule: NoiseSchedule::cosine(&config.schedule),
            config: config.clone(),
            unet,
            encoder,
            scene,
            normalizer,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DiffuserConfig {
        &self.config
    }

    /// The U-Net (its parameters include f_φ's and the scene encoders').
    pub fn unet(&self) -> &TemporalUnet {
        &self.unet
    }

    /// The state normaliser.
    pub fn normalizer(&self) -> &Normalizer {
        &self.normalizer
    }

    /// The same model sampling with x̂₀ clamped to ±`clip` (normalised units) instead of the
    /// config's `clip_denoised`.
    pub fn with_clip_denoised(mut self, clip: f64) -> Self {
        self.config.clip_denoised = clip;
        self
    }

    pub(crate) fn set_normalizer(&mut self, normalizer: Normalizer) {
        self.normalizer = normalizer;
    }

    /// The noise schedule.
    pub fn schedule(&self) -> &NoiseSchedule {
        &self.schedule
    }

    /// The per-position conditioning `[B, C_l, M]`: the previous level `previous`
    /// `[B, D, M_prev]` (normalised) encoded by f_φ and interpolated from its `positions`
    /// to M evenly spaced ones; zeros without coarse-to-fine.
    pub fn local_conditioning(
        &self,
        previous: &Tensor,
        positions: &[f64],
        length: usize,
    ) -> Result<Tensor> {
        let (batch, _, m_prev) = previous.dims3()?;
        if !self.config.coarse_to_fine {
            return Ok(Tensor::zeros(
                (batch, self.config.unet.local_dim, length),
                DType::F32,
                previous.device(),
            )?);
        }
        if positions.len() != m_prev {
            return Err(DiffusionError::Shape(format!(
                "{} positions for a previous level of {m_prev}",
                positions.len()
            )));
        }
        // Every state of the batch as one row of a [B·M_prev, D] matrix: two plain GEMMs (a
        // batched product would broadcast the weights, and their gradients, over the batch).
        let d = self.config.unet.state_dim;
        let states = previous.transpose(1, 2)?.reshape((batch * m_prev, d))?;
        let [(w0, b0), (w1, b1)] = &self.encoder;
        let hidden = mish(&states.matmul(&w0.t()?)?.broadcast_add(b0)?)?;
        let latents = hidden
            .matmul(&w1.t()?)?
            .broadcast_add(b1)?
            .reshape((batch, m_prev, self.config.unet.local_dim))?
            .transpose(1, 2)?; // [B, C_l, M_prev]
        let r = interpolation_matrix(positions, &even_positions(length));
        let r = Tensor::from_vec(r, (length, m_prev), previous.device())?;
        Ok(latents.broadcast_matmul(&r.t()?)?)
    }

    /// The global conditioning `[B, 2D + S]`: the chains' normalised ends (from `chains`
    /// `[B, D, M]`), then the scene features `[B, S]` ([`Self::scene_features`]), required
    /// exactly when the model has scene encoders (S > 0).
    pub fn global_conditioning(&self, chains: &Tensor, scene: Option<&Tensor>) -> Result<Tensor> {
        let (batch, _, m) = chains.dims3()?;
        let mut parts = vec![
            chains.narrow(2, 0, 1)?.squeeze(2)?,
            chains.narrow(2, m - 1, 1)?.squeeze(2)?,
        ];
        match (scene, self.config.scene.feature()) {
            (None, 0) => {}
            (Some(scene), s) if s > 0 && scene.dims() == [batch, s] => parts.push(scene.clone()),
            (scene, s) => {
                return Err(DiffusionError::Shape(format!(
                    "the model takes scene features of size {s} ([{batch}, {s}], or none for 0), got {:?}",
                    scene.map(Tensor::dims)
                )));
            }
        }
        Ok(Tensor::cat(&parts, 1)?)
    }

    /// The volume the global encoder reads for `scene` (none without a global encoder).
    pub fn scene_volume(&self, scene: &Scene) -> Result<Option<SceneVolume>> {
        self.scene.volume(scene)
    }

    /// The scene features `[B, S]` of B samples, each the object at o_cur (`states`, stacked
    /// keypoints in metres) in its scene (`scenes`, with its [`Self::scene_volume`] in
    /// `volumes` when the model has a global encoder); none when the model has no encoders.
    pub fn scene_features(
        &self,
        volumes: &[&SceneVolume],
        scenes: &[&Scene],
        states: &[&[f32]],
    ) -> Result<Option<Tensor>> {
        let device = self.unet.params().device();
        let global = self.scene.global(volumes, device)?;
        let local = self.scene.local(scenes, states, device)?;
        SceneEncoders::join(global, local)
    }

    /// `scene` made ready for sampling: its global feature computed once (the scene is an
    /// episode's, fixed while the object moves).
    pub fn scene_context(&self, scene: &Scene) -> Result<SceneContext> {
        let global = match self.scene.volume(scene)? {
            Some(volume) => self.scene.global(&[&volume], self.unet.params().device())?,
            None => None,
        };
        Ok(SceneContext {
            scene: scene.clone(),
            global,
        })
    }

    /// The scene feature `[samples, S]` of a query, from its context and the chain's first
    /// state; none when the model has no encoders (a given context is then unused).
    fn query_scene(&self, query: &LevelQuery, samples: usize) -> Result<Option<Tensor>> {
        if !self.config.scene.is_enabled() {
            return Ok(None);
        }
        let context = query.scene.ok_or_else(|| {
            DiffusionError::Shape(
                "the model is conditioned on the scene: the query needs its scene context \
                 (SubgoalDiffuser::scene_context)"
                    .into(),
            )
        })?;
        let device = self.unet.params().device();
        // At the chain's first state, as in training: o_cur, or the history's first.
        let first = query.history.first().map_or(query.o_cur, Vec::as_slice);
        let local = self.scene.local(&[&context.scene], &[first], device)?;
        let feature = SceneEncoders::join(context.global.clone(), local)?;
        feature.map(|f| Ok(f.repeat((samples, 1))?)).transpose()
    }

    /// The network with a batch's conditioning: `global` from [`Self::global_conditioning`],
    /// `local` from [`Self::local_conditioning`].
    pub fn denoiser<'a>(&'a self, global: &'a Tensor, local: &'a Tensor) -> impl Denoiser + 'a {
        Conditioned {
            unet: &self.unet,
            global,
            local: Some(local),
        }
    }

    /// Samples chains of one level for `query`: `samples` chains, `[samples, M − h, D]` in
    /// metres (h the query's history states, given before o_cur and not returned), each from
    /// `query.o_cur` to `query.o_goal` exactly.
    pub fn sample_level(
        &self,
        query: &LevelQuery,
        samples: usize,
        sampler: Sampler,
        seed: u64,
    ) -> Result<Vec<Vec<Vec<f32>>>> {
        let d = self.config.unet.state_dim;
        let (length, given) = (query.length, query.history.len());
        if !query.history.is_empty() && !self.config.history {
            return Err(DiffusionError::Shape(
                "the model was not trained with a history: the query's must be empty".into(),
            ));
        }
        if given + 2 >= length {
            return Err(DiffusionError::Shape(format!(
                "a chain of {length} states cannot hold {given} history states, o_cur, a \
                 state to generate and o_G"
            )));
        }
        if length < 2 || query.previous.len() < 2 || samples == 0 {
            return Err(DiffusionError::Shape(format!(
                "a level needs M >= 2, a previous level of >= 2 states and samples >= 1: got M = {length}, {} states, {samples} samples",
                query.previous.len()
            )));
        }
        let states = || {
            [query.o_cur, query.o_goal]
                .into_iter()
                .chain(query.previous.iter().map(Vec::as_slice))
                .chain(query.history.iter().map(Vec::as_slice))
        };
        if let Some(bad) = states().find(|s| s.len() != d) {
            return Err(DiffusionError::Shape(format!(
                "states must have {d} values, one has {}",
                bad.len()
            )));
        }
        let device = self.unet.params().device();
        let to_chain = |states: Vec<&[f32]>| -> Result<Tensor> {
            let m = states.len();
            let flat: Vec<f32> = states.into_iter().flatten().copied().collect();
            let t = Tensor::from_vec(flat, (1, m, d), device)?;
            Ok(self
                .normalizer
                .normalize(&t)?
                .transpose(1, 2)?
                .repeat((samples, 1, 1))?)
        };
        let mut ends_states: Vec<&[f32]> = vec![query.o_cur; length];
        for (slot, state) in ends_states.iter_mut().zip(query.history) {
            *slot = state;
        }
        ends_states[length - 1] = query.o_goal;
        let ends = to_chain(ends_states)?;
        let mask = prefix_mask(&vec![given + 1; samples], length, device)?;
        let held = if given == 0 {
            Held::Ends
        } else {
            Held::Mask(&mask)
        };
        let previous = to_chain(query.previous.iter().map(Vec::as_slice).collect())?;
        let local = self.local_conditioning(&previous, query.positions, length)?;
        let scene = self.query_scene(query, samples)?;
        let global = self.global_conditioning(&ends, scene.as_ref())?;
        let chains = sample(
            &self.denoiser(&global, &local),
            &self.schedule,
            &ends,
            held,
            sampler,
            self.config.prediction,
            self.config.clip_denoised,
            seed,
            &mut |_, _| {},
        )?;
        let metres = self
            .normalizer
            .denormalize(&chains.transpose(1, 2)?.contiguous()?)?;
        let mut chains = metres.to_vec3::<f32>()?;
        // From o_cur on; the ends are the given states exactly, not their round trip through
        // the normaliser.
        for chain in &mut chains {
            chain.drain(..given);
            chain[0] = query.o_cur.to_vec();
            *chain.last_mut().expect("o_G") = query.o_goal.to_vec();
        }
        Ok(chains)
    }
}

/// What one level of the hierarchy is sampled from (states in metres, D values each).
#[derive(Debug, Clone, Copy)]
pub struct LevelQuery<'a> {
    /// o_cur, the chain's first state.
    pub o_cur: &'a [f32],
    /// o_G, its last.
    pub o_goal: &'a [f32],
    /// The previous level's M_prev states.
    pub previous: &'a [Vec<f32>],
    /// Their positions in [0, 1] (evenly spaced in training; moved by reachability at
    /// inference).
    pub positions: &'a [f64],
    /// M, the states of the chain sampled, the history's included.
    pub length: usize,
    /// States given before o_cur, oldest first (empty but for a model trained with
    /// [`DiffuserConfig::history`]): the chain's first slots.
    pub history: &'a [Vec<f32>],
    /// The scene, required when the model is conditioned on it (ignored otherwise).
    pub scene: Option<&'a SceneContext>,
}
