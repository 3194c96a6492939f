//! The shipped rope diffuser, trained and exported through the candle composition of the
//! U-Net, samples the same chains through the fused network (and its gradient-free path).

use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use subdiff_diffusion::{
    Denoiser, Held, Result, Sampler, SubgoalDiffuser, even_positions, gaussian, sample,
};

mod reference;

/// The composed network with a level's conditioning.
struct Composed<'a> {
    model: &'a SubgoalDiffuser,
    global: &'a Tensor,
    local: &'a Tensor,
}

impl Denoiser for Composed<'_> {
    fn predict(&self, x: &Tensor, k: &Tensor) -> Result<Tensor> {
        Ok(reference::forward(
            self.model.unet(),
            x,
            k,
            self.global,
            Some(self.local),
        ))
    }
}

#[test]
fn the_shipped_rope_model_samples_the_same_chains_through_the_fused_network() {
    let dir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/checkpoints/rope/diffuser"
    );
    let device = Device::Cpu;
    let model = SubgoalDiffuser::load(std::path::Path::new(dir), &device).unwrap();
    let d = model.config().unet.state_dim;
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for (previous, length) in [(2, 3), (5, 7), (9, 17)] {
        // Normalised ends and a previous level drawn near the data (within ±1).
        let states = |m: usize, rng: &mut ChaCha8Rng| -> Tensor {
            (gaussian(&[4, d, m], rng, &device).unwrap() * 0.5).unwrap()
        };
        let coarse = states(previous, &mut rng);
        let ends = states(length, &mut rng);
        let local = model
            .local_conditioning(&coarse, &even_positions(previous), length)
            .unwrap();
        let global = model.global_conditioning(&ends, None).unwrap();
        let config = model.config();
        let run = |net: &dyn Fn(&Tensor, &Tensor) -> Tensor| {
            struct Net<'a>(&'a dyn Fn(&Tensor, &Tensor) -> Tensor);
            impl Denoiser for Net<'_> {
                fn predict(&self, x: &Tensor, k: &Tensor) -> Result<Tensor> {
                    Ok((self.0)(x, k))
                }
            }
            let chains = sample(
                &Net(net),
                model.schedule(),
                &ends,
                Held::Ends,
                Sampler::Ddim(10),
                config.prediction,
                config.clip_denoised,
                7,
                &mut |_, _| {},
            )
            .unwrap();
            chains.flatten_all().unwrap().to_vec1::<f32>().unwrap()
        };
        let composed = Composed {
            model: &model,
            global: &global,
            local: &local,
        };
        let fused = model.denoiser(&global, &local);
        let by_composition = run(&|x, k| composed.predict(x, k).unwrap());
        let by_fused = run(&|x, k| fused.predict(x, k).unwrap());
        let by_inference = run(&|x, k| fused.infer(x, k).unwrap());
        assert_eq!(
            by_fused, by_inference,
            "forward and infer agree bit for bit"
        );
        let worst = by_fused
            .iter()
            .zip(&by_composition)
            .fold(0f32, |m, (a, b)| m.max((a - b).abs()));
        // Normalised units: the data's range is [−1, 1], about a metre of workspace.
        assert!(worst < 1e-4, "level {length}: the chains differ by {worst}");
    }
}
