//! The diffusion process over chains (Ho et al. 2020; DDIM: Song et al. 2021). The positions a
//! [`Held`] names are inpainted: held at their given values in the input of every denoising
//! step, and left out of the loss — for the subgoal chains, the first and last states, o_cur
//! and o_G; for a policy's action chunk, none; for a receding horizon, a mask per chain (its
//! past states and its goal).
//!
//! Chains are `[B, D, M]` in the normaliser's units. The network is any [`Denoiser`]: the
//! process knows nothing of its architecture, and the network nothing of the schedule.

use candle_core::{D, Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{DiffusionError, Result};
use crate::schedule::NoiseSchedule;

/// The network's estimate for chains `x` `[B, D, M]` at steps `k` `[B]` (f32, 1…K): ε̂ or
/// x̂₀, as its [`Prediction`] says; the conditioning is the implementor's.
pub trait Denoiser {
    /// Predicts the noise in `x`, or the clean chain.
    fn predict(&self, x: &Tensor, k: &Tensor) -> Result<Tensor>;

    /// The same prediction where no gradient will be asked for (sampling); a network may skip
    /// its backward bookkeeping.
    fn infer(&self, x: &Tensor, k: &Tensor) -> Result<Tensor> {
        self.predict(x, k)
    }
}

/// What the network is trained to predict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Prediction {
    /// The noise ε (DDPM's choice; the paper's Eq. 2).
    #[default]
    Epsilon,
    /// The clean chain x₀ (Diffuser's choice for its planning tasks): the loss ‖x₀ − x̂₀‖²,
    /// and no 1/√ᾱ amplification of the network's error early in the reverse process.
    Sample,
}

/// How the denoising loss weighs the noise levels of a batch.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LossWeighting {
    /// Every sampled level alike (DDPM's simple loss).
    #[default]
    Uniform,
    /// Min-SNR-γ (Hang et al., 2023): each level's loss weighted as the x₀ loss times
    /// min(SNR_k, γ), SNR_k = ᾱ_k / (1 − ᾱ_k), so that the nearly clean levels do not dominate
    /// (the weight is min(SNR_k, γ) for x₀-prediction and min(SNR_k, γ) / SNR_k for ε).
    MinSnr(f64),
}

impl LossWeighting {
    /// The weight of noise level `k` (1-based) for a network predicting `prediction`.
    pub fn weight(self, schedule: &NoiseSchedule, k: usize, prediction: Prediction) -> f64 {
        match self {
            Self::Uniform => 1.0,
            Self::MinSnr(gamma) => {
                let a_bar = schedule.alphas_cumprod[k - 1];
                let snr = a_bar / (1.0 - a_bar).max(1e-12);
                match prediction {
                    Prediction::Sample => snr.min(gamma),
                    Prediction::Epsilon => snr.min(gamma) / snr.max(1e-12),
                }
            }
        }
    }
}

/// The U-Net with its conditioning for a batch: global `[B, G]`, local `[B, C_l, M]` (or
/// none), as a [`Denoiser`].
pub struct Conditioned<'a> {
    /// The network.
    pub unet: &'a crate::unet::TemporalUnet,
    /// o_cur, o_G and any scene feature.
    pub global: &'a Tensor,
    /// The previous level, encoded and interpolated to the chain's positions.
    pub local: Option<&'a Tensor>,
}

impl Denoiser for Conditioned<'_> {
    fn predict(&self, x: &Tensor, k: &Tensor) -> Result<Tensor> {
        self.unet.forward(x, k, self.global, self.local)
    }

    fn infer(&self, x: &Tensor, k: &Tensor) -> Result<Tensor> {
        self.unet.infer(x, k, self.global, self.local)
    }
}

/// Standard normal draws `[shape]` from a seeded stream (candle's CPU generator cannot be
/// seeded).
pub fn gaussian(shape: &[usize], rng: &mut ChaCha8Rng, device: &Device) -> Result<Tensor> {
    let count: usize = shape.iter().product();
    let values: Vec<f32> = (0..count).map(|_| StandardNormal.sample(rng)).collect();
    Ok(Tensor::from_vec(values, shape, device)?)
}

/// Which positions of the chains are given rather than generated.
#[derive(Debug, Clone, Copy)]
pub enum Held<'a> {
    /// The first and last (o_cur and o_G, of a subgoal chain).
    Ends,
    /// None: every position is generated (a policy's action chunk).
    Nothing,
    /// Per chain and position, `[B, 1, M]`: 1 where given, 0 where generated (a receding
    /// horizon's past states and its goal). Every chain must leave a position to generate.
    Mask(&'a Tensor),
}

impl Held<'_> {
    /// The first generated position and how many there are, of chains of `m` positions, when
    /// the same for every chain (not for a mask).
    fn free(self, m: usize) -> Option<(usize, usize)> {
        match self {
            Held::Ends => Some((1, m.saturating_sub(2))),
            Held::Nothing => Some((0, m)),
            Held::Mask(_) => None,
        }
    }
}

/// A mask for [`Held::Mask`]: chains of `m` positions, chain b holding its first `given[b]`
/// and its last.
pub fn prefix_mask(given: &[usize], m: usize, device: &Device) -> Result<Tensor> {
    let values: Vec<f32> = given
        .iter()
        .flat_map(|&g| (0..m).map(move |j| f32::from(u8::from(j < g || j + 1 == m))))
        .collect();
    Ok(Tensor::from_vec(values, (given.len(), 1, m), device)?)
}

/// `x` with its first and last positions replaced by those of `ends` (both `[B, D, M]`).
pub fn inpaint(x: &Tensor, ends: &Tensor) -> Result<Tensor> {
    let m = x.dim(D::Minus1)?;
    let middle = x.narrow(2, 1, m - 2)?;
    Ok(Tensor::cat(
        &[&ends.narrow(2, 0, 1)?, &middle, &ends.narrow(2, m - 1, 1)?],
        2,
    )?)
}

/// `x` with the positions `held` names replaced by those of `known` (both `[B, D, M]`).
fn hold(x: Tensor, known: &Tensor, held: Held) -> Result<Tensor> {
    match held {
        Held::Ends => inpaint(&x, known),
        Held::Nothing => Ok(x),
        Held::Mask(mask) => {
            let kept = x.broadcast_mul(&(1.0 - mask)?)?;
            Ok((kept + known.broadcast_mul(mask)?)?)
        }
    }
}

/// x_k = √ᾱ_k x₀ + √(1 − ᾱ_k) ε for per-chain steps `k` (1…K).
pub fn q_sample(
    schedule: &NoiseSchedule,
    x0: &Tensor,
    noise: &Tensor,
    k: &[usize],
) -> Result<Tensor> {
    let device = x0.device();
    let a: Vec<f32> = k
        .iter()
        .map(|&k| schedule.alphas_cumprod[k - 1].sqrt() as f32)
        .collect();
    let b: Vec<f32> = k
        .iter()
        .map(|&k| (1.0 - schedule.alphas_cumprod[k - 1]).sqrt() as f32)
        .collect();
    let a = Tensor::from_vec(a, (k.len(), 1, 1), device)?;
    let b = Tensor::from_vec(b, (k.len(), 1, 1), device)?;
    Ok((x0.broadcast_mul(&a)? + noise.broadcast_mul(&b)?)?)
}

/// The simplified DDPM loss ‖ε − ε̂‖² (or ‖x₀ − x̂₀‖² for [`Prediction::Sample`]), averaged
/// over the generated positions (held ones carry no noise to predict), each chain's share
/// weighted by `weighting` at its level. `x0` `[B, D, M]`, `k` per chain.
#[allow(clippy::too_many_arguments)]
pub fn denoising_loss(
    net: &impl Denoiser,
    schedule: &NoiseSchedule,
    x0: &Tensor,
    held: Held,
    k: &[usize],
    prediction: Prediction,
    weighting: LossWeighting,
    rng: &mut ChaCha8Rng,
) -> Result<Tensor> {
    let (b, d, m) = x0.dims3()?;
    let free = match held {
        Held::Mask(mask) => {
            if mask.dims() != [b, 1, m] {
                return Err(DiffusionError::Shape(format!(
                    "a mask for [{b}, {d}, {m}] chains must be [{b}, 1, {m}], got {:?}",
                    mask.dims()
                )));
            }
            let free = (1.0 - mask)?.sum((1, 2))?.to_vec1::<f32>()?;
            if free.iter().any(|&f| f < 1.0) {
                return Err(DiffusionError::Shape(
                    "a mask holds every state of a chain: nothing to learn".into(),
                ));
            }
            None
        }
        _ => held.free(m),
    };
    if let Some((_, 0)) = free {
        return Err(DiffusionError::Shape(format!(
            "a chain of {m} states holding {held:?} has no state to learn"
        )));
    }
    let noise = gaussian(x0.dims(), rng, x0.device())?;
    let noisy = hold(q_sample(schedule, x0, &noise, k)?, x0, held)?;
    let steps = Tensor::from_vec(
        k.iter().map(|&k| k as f32).collect::<Vec<_>>(),
        k.len(),
        x0.device(),
    )?;
    let predicted = net.predict(&noisy, &steps)?;
    let target = match prediction {
        Prediction::Epsilon => noise,
        Prediction::Sample => x0.clone(),
    };
    let squared = (predicted - target)?.sqr()?;
    // Each chain's mean over its generated positions.
    let per_chain = match (free, held) {
        (Some((first, free)), _) => {
            let generated = squared.narrow(2, first, free)?;
            if weighting == LossWeighting::Uniform {
                return Ok(generated.mean_all()?);
            }
            generated.mean((1, 2))?
        }
        (None, Held::Mask(mask)) => {
            let generated = (1.0 - mask)?;
            let count = (generated.sum((1, 2))? * d as f64)?;
            (squared.broadcast_mul(&generated)?.sum((1, 2))? / count)?
        }
        (None, _) => unreachable!("only a mask differs by chain"),
    };
    if weighting == LossWeighting::Uniform {
        return Ok(per_chain.mean_all()?);
    }
    let weights: Vec<f32> = k
        .iter()
        .map(|&k| weighting.weight(schedule, k, prediction) as f32)
        .collect();
    let weights = Tensor::from_vec(weights, k.len(), x0.device())?;
    Ok((per_chain * weights)?.mean_all()?)
}

/// Which reverse process to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampler {
    /// Ancestral DDPM over all K steps.
    Ddpm,
    /// Deterministic DDIM (η = 0) over n evenly spaced steps 1 + iK/n, i = n − 1 … 0 (for
    /// K = 100, n = 10: 91, 81, …, 1). The spacing leaves out the schedule's last steps,
    /// whose ᾱ is nearly 0 (β is clipped to β_max there): a deterministic first step from
    /// there multiplies the network's error by 1/√ᾱ, and on the toy task sent one chain in
    /// five off the data (see `tests/toy.rs`).
    Ddim(usize),
}

/// Samples chains `[B, D, M]` whose `held` positions are those of `known` (the others only
/// give the shape), from noise seeded by `seed`.
/// Each step's estimate of x₀ is clamped to ±`clip` (normalised units; the noise estimate is
/// made consistent with it): early in the reverse process √ᾱ is tiny and x̂₀ would amplify
/// the network's error without bound. `observe` sees the chain after every step (for tests
/// and visualisation).
#[allow(clippy::too_many_arguments)]
pub fn sample(
    net: &impl Denoiser,
    schedule: &NoiseSchedule,
    known: &Tensor,
    held: Held,
    sampler: Sampler,
    prediction: Prediction,
    clip: f64,
    seed: u64,
    observe: &mut dyn FnMut(usize, &Tensor),
) -> Result<Tensor> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let device = known.device();
    let batch = known.dim(0)?;
    let mut x = hold(gaussian(known.dims(), &mut rng, device)?, known, held)?;
    let k_max = schedule.steps();
    let steps: Vec<usize> = match sampler {
        Sampler::Ddpm => (1..=k_max).rev().collect(),
        Sampler::Ddim(n) => {
            let n = n.clamp(1, k_max);
            let mut s: Vec<usize> = (0..n).map(|i| 1 + (i * k_max) / n).collect();
            s.dedup();
            s.reverse();
            s
        }
    };
    for (i, &k) in steps.iter().enumerate() {
        let steps_tensor = Tensor::full(k as f32, batch, device)?;
        let out = net.infer(&x, &steps_tensor)?;
        let a_bar = schedule.alphas_cumprod[k - 1];
        let x0 = match prediction {
            Prediction::Epsilon => ((&x - (&out * (1.0 - a_bar).sqrt())?)? / a_bar.sqrt())?,
            Prediction::Sample => out,
        }
        .clamp(-clip, clip)?;
        let eps = ((&x - (&x0 * a_bar.sqrt())?)? / (1.0 - a_bar).sqrt())?;
        x = match sampler {
            Sampler::Ddpm => {
                let a_prev = if k > 1 {
                    schedule.alphas_cumprod[k - 2]
                } else {
                    1.0
                };
                let beta = schedule.betas[k - 1];
                let mean = ((&x0 * (a_prev.sqrt() * beta / (1.0 - a_bar)))?
                    + (&x * ((1.0 - beta).sqrt() * (1.0 - a_prev) / (1.0 - a_bar)))?)?;
                if k > 1 {
                    let sigma = (beta * (1.0 - a_prev) / (1.0 - a_bar)).sqrt();
                    (mean + (gaussian(known.dims(), &mut rng, device)? * sigma)?)?
                } else {
                    mean
                }
            }
            Sampler::Ddim(_) => {
                let a_prev = steps
                    .get(i + 1)
                    .map_or(1.0, |&p| schedule.alphas_cumprod[p - 1]);
                ((&x0 * a_prev.sqrt())? + (&eps * (1.0 - a_prev).sqrt())?)?
            }
        };
        x = hold(x, known, held)?;
        observe(k, &x);
    }
    Ok(x)
}
