//! The diffusion process: inpainting holds at every sampler step, and training reduces the
//! denoising loss on chains of 2-D points.

use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use subdiff_diffusion::{
    Conditioned, Denoiser, Held, LossWeighting, LrSchedule, NoiseSchedule, Prediction, Sampler,
    ScheduleConfig, TemporalUnet, UnetConfig, denoising_loss, prefix_mask, sample,
};
use subdiff_nn::{AdamW, AdamWConfig, Params};

fn toy_config() -> UnetConfig {
    UnetConfig {
        state_dim: 2,
        local_dim: 0,
        global_dim: 4,
        dim: 16,
        dim_mults: vec![1, 2],
        kernel: 3,
        groups: 8,
    }
}

/// Chains of 5 points from (−1, 0) to (1, 0) bowing above (y > 0) or below, `[B, 2, 5]`.
/// The toy U-Net (seeded) and a 20-step cosine schedule.
fn toy_net(device: &Device) -> (TemporalUnet, NoiseSchedule) {
    let unet = TemporalUnet::new(&toy_config(), Params::new(3, device)).unwrap();
    let schedule = NoiseSchedule::cosine(&ScheduleConfig {
        steps: 20,
        ..Default::default()
    });
    (unet, schedule)
}

fn chains(batch: usize, device: &Device) -> (Tensor, Tensor) {
    let mut data = Vec::new();
    let mut global = Vec::new();
    for b in 0..batch {
        let side = if b % 2 == 0 { 1.0f32 } else { -1.0 };
        let xs: Vec<f32> = (0..5).map(|i| -1.0 + 0.5 * i as f32).collect();
        let ys: Vec<f32> = xs.iter().map(|x| side * (1.0 - x * x)).collect();
        data.extend(xs);
        data.extend(ys);
        global.extend([-1.0f32, 0.0, 1.0, 0.0]);
    }
    (
        Tensor::from_vec(data, (batch, 2, 5), device).unwrap(),
        Tensor::from_vec(global, (batch, 4), device).unwrap(),
    )
}

#[test]
fn sampled_chains_keep_their_ends_at_every_step() {
    let device = Device::Cpu;
    let unet = TemporalUnet::new(&toy_config(), Params::new(2, &device)).unwrap();
    let schedule = NoiseSchedule::cosine(&ScheduleConfig {
        steps: 20,
        ..Default::default()
    });
    let (ends, global) = chains(3, &device);
    let net = Conditioned {
        unet: &unet,
        global: &global,
        local: None,
    };
    let runs = [Prediction::Epsilon, Prediction::Sample]
        .into_iter()
        .flat_map(|p| [(Sampler::Ddpm, p), (Sampler::Ddim(5), p)]);
    for (sampler, prediction) in runs {
        let mut steps = Vec::new();
        let out = sample(
            &net,
            &schedule,
            &ends,
            Held::Ends,
            sampler,
            prediction,
            4.0,
            7,
            &mut |k, x| {
                for position in [0, 4] {
                    let got = x
                        .narrow(2, position, 1)
                        .unwrap()
                        .flatten_all()
                        .unwrap()
                        .to_vec1::<f32>()
                        .unwrap();
                    let want = ends
                        .narrow(2, position, 1)
                        .unwrap()
                        .flatten_all()
                        .unwrap()
                        .to_vec1::<f32>()
                        .unwrap();
                    assert_eq!(got, want, "step {k}, position {position}");
                }
                steps.push(k);
            },
        )
        .unwrap();
        assert_eq!(out.dims(), [3, 2, 5]);
        let expected: Vec<usize> = match sampler {
            Sampler::Ddpm => (1..=20).rev().collect(),
            Sampler::Ddim(_) => vec![17, 13, 9, 5, 1],
        };
        assert_eq!(steps, expected);
        // The same seed, the same chains.
        let again = sample(
            &net,
            &schedule,
            &ends,
            Held::Ends,
            sampler,
            prediction,
            4.0,
            7,
            &mut |_, _| {},
        )
        .unwrap();
        assert_eq!(
            again.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            out.flatten_all().unwrap().to_vec1::<f32>().unwrap()
        );
    }
}

#[test]
fn training_reduces_the_denoising_loss() {
    for prediction in [Prediction::Epsilon, Prediction::Sample] {
        training_reduces_the_loss(prediction);
    }
}

fn training_reduces_the_loss(prediction: Prediction) {
    let device = Device::Cpu;
    let (unet, schedule) = toy_net(&device);
    let mut adam = AdamW::new(
        AdamWConfig {
            learning_rate: 2e-3,
            ..Default::default()
        },
        unet.params(),
    )
    .unwrap();
    let (x0, global) = chains(16, &device);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut losses = Vec::new();
    for step in 0..300 {
        let k: Vec<usize> = (0..16).map(|b| 1 + (b * 7 + step * 3) % 20).collect();
        let net = Conditioned {
            unet: &unet,
            global: &global,
            local: None,
        };
        let loss = denoising_loss(
            &net,
            &schedule,
            &x0,
            Held::Ends,
            &k,
            prediction,
            LossWeighting::Uniform,
            &mut rng,
        )
        .unwrap();
        losses.push(loss.to_scalar::<f32>().unwrap());
        adam.step(unet.params(), &loss.backward().unwrap()).unwrap();
    }
    let mean = |s: &[f32]| s.iter().sum::<f32>() / s.len() as f32;
    let (first, last) = (mean(&losses[..30]), mean(&losses[270..]));
    assert!(last < 0.7 * first, "{prediction:?}: loss {first} -> {last}");
    assert!(losses.iter().all(|l| l.is_finite()));
}

#[test]
fn min_snr_weights_cap_the_clean_levels_and_cosine_decays_to_zero() {
    let schedule = NoiseSchedule::cosine(&ScheduleConfig::default());
    let weight = |k, p| LossWeighting::MinSnr(5.0).weight(&schedule, k, p);
    // x₀-prediction: γ at the nearly clean levels, the SNR (below γ, towards 0) at the noisiest.
    assert_eq!(weight(1, Prediction::Sample), 5.0);
    assert!(weight(100, Prediction::Sample) < 1e-3);
    // ε-prediction: γ / SNR below 1 where the SNR exceeds γ, 1 where it does not.
    assert!(weight(1, Prediction::Epsilon) < 0.01);
    assert_eq!(weight(100, Prediction::Epsilon), 1.0);
    for k in 1..=100 {
        assert_eq!(
            LossWeighting::Uniform.weight(&schedule, k, Prediction::Sample),
            1.0
        );
    }
    let cosine = |step| LrSchedule::Cosine.factor(step, 100);
    assert_eq!(cosine(0), 1.0);
    assert!((cosine(50) - 0.5).abs() < 1e-12);
    assert!(cosine(100).abs() < 1e-12 && cosine(150).abs() < 1e-12);
    assert!((1..100).all(|t| cosine(t) < cosine(t - 1)));
    assert_eq!(LrSchedule::Constant.factor(70, 100), 1.0);
}

#[test]
fn a_weighted_loss_weighs_each_chain_by_its_level() {
    let device = Device::Cpu;
    let (unet, schedule) = toy_net(&device);
    let (x0, global) = chains(2, &device);
    let net = Conditioned {
        unet: &unet,
        global: &global,
        local: None,
    };
    let loss = |k: &[usize], weighting| {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        denoising_loss(
            &net,
            &schedule,
            &x0,
            Held::Ends,
            k,
            Prediction::Sample,
            weighting,
            &mut rng,
        )
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
    };
    // At a middle level alone (SNR about 1, under γ), min-SNR scales the uniform loss by
    // that level's SNR.
    let snr = {
        let a = schedule.alphas_cumprod[9];
        (a / (1.0 - a)) as f32
    };
    let (uniform, weighted) = (
        loss(&[10, 10], LossWeighting::Uniform),
        loss(&[10, 10], LossWeighting::MinSnr(5.0)),
    );
    assert!(snr > 0.2 && snr < 5.0, "SNR {snr}");
    assert!(
        (weighted - snr * uniform).abs() <= 1e-4 * uniform,
        "{weighted} vs {snr} × {uniform}"
    );
}

/// A denoiser that "predicts" a fixed chain, off by one at the first position.
struct Fixed(Tensor);

impl Denoiser for Fixed {
    fn predict(&self, _: &Tensor, _: &Tensor) -> subdiff_diffusion::Result<Tensor> {
        let m = self.0.dim(2)?;
        let first = (self.0.narrow(2, 0, 1)? + 1.0)?;
        Ok(Tensor::cat(&[&first, &self.0.narrow(2, 1, m - 1)?], 2)?)
    }
}

#[test]
fn held_positions_are_kept_out_of_the_loss_and_nothing_held_generates_every_position() {
    let device = Device::Cpu;
    let schedule = NoiseSchedule::cosine(&ScheduleConfig {
        steps: 20,
        ..ScheduleConfig::default()
    });
    let x0 = Tensor::arange(0f32, 24.0, &device)
        .unwrap()
        .reshape((2, 3, 4))
        .unwrap();
    let net = Fixed(x0.clone());
    let loss = |held| {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        denoising_loss(
            &net,
            &schedule,
            &x0,
            held,
            &[3, 7],
            Prediction::Sample,
            LossWeighting::Uniform,
            &mut rng,
        )
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
    };
    // Off by one at the first of four positions: nothing there with the ends held, a quarter
    // with nothing held.
    assert_eq!(loss(Held::Ends), 0.0);
    assert!((loss(Held::Nothing) - 0.25).abs() < 1e-6);
    // A mask per chain: the first chain holds its last position alone (a third of its three
    // generated positions off by one), the second its first two and its last (none off).
    let mask = prefix_mask(&[0, 2], 4, &device).unwrap();
    assert_eq!(
        mask.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
        [0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0]
    );
    assert!((loss(Held::Mask(&mask)) - 1.0 / 6.0).abs() < 1e-6);
    let everything = Tensor::ones((2, 1, 4), candle_core::DType::F32, &device).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let refused = denoising_loss(
        &net,
        &schedule,
        &x0,
        Held::Mask(&everything),
        &[3, 7],
        Prediction::Sample,
        LossWeighting::Uniform,
        &mut rng,
    );
    assert!(
        refused
            .unwrap_err()
            .to_string()
            .contains("nothing to learn")
    );
    // Sampling: the ends are the known ones only where held.
    let known = Tensor::zeros((2, 3, 4), candle_core::DType::F32, &device).unwrap();
    let ends = |held| {
        let out = sample(
            &net,
            &schedule,
            &known,
            held,
            Sampler::Ddim(4),
            Prediction::Sample,
            100.0,
            3,
            &mut |_, _| {},
        )
        .unwrap();
        out.narrow(2, 3, 1)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
    };
    assert!(ends(Held::Ends).iter().all(|&v| v == 0.0));
    // With the mask, the held positions are the known ones, chain by chain.
    let out = sample(
        &net,
        &schedule,
        &known,
        Held::Mask(&mask),
        Sampler::Ddim(4),
        Prediction::Sample,
        100.0,
        3,
        &mut |_, _| {},
    )
    .unwrap()
    .to_vec3::<f32>()
    .unwrap();
    for d in 0..3 {
        assert_eq!(
            (out[0][d][3], out[1][d][0], out[1][d][1], out[1][d][3]),
            (0.0, 0.0, 0.0, 0.0)
        );
        assert!(
            (out[0][d][0] - (4.0 * d as f32 + 1.0)).abs() < 1e-3,
            "{out:?}"
        );
    }
    // Deterministic DDIM from x̂₀ = the fixed chain: its last position, 3, 7, 11, ….
    let generated = ends(Held::Nothing);
    let want = x0
        .narrow(2, 3, 1)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    for (g, w) in generated.iter().zip(&want) {
        assert!((g - w).abs() < 1e-3, "{generated:?} against {want:?}");
    }
}
