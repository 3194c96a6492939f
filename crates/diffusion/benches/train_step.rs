//! One training step of the pinned anchor net — dim 32, dim_mults (1, 2, 4), kernel 5,
//! GroupNorm with 8 groups, Mish, 30 channels, length 16, batch 32, conditioned on the time
//! step only — split into forward (with the loss), forward + backward, and the whole step with
//! AdamW. `benches/peer/unet_train.py` times the same net in PyTorch and prints the table.

use candle_core::{Device, Tensor};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use subdiff_diffusion::{TemporalUnet, UnetConfig, gaussian};
use subdiff_nn::{AdamW, AdamWConfig, Params};

const BATCH: usize = 32;
const LENGTH: usize = 16;

/// The anchor net's shape.
fn anchor() -> UnetConfig {
    UnetConfig {
        state_dim: 30,
        local_dim: 0,
        global_dim: 0,
        ..UnetConfig::default()
    }
}

fn train_step(c: &mut Criterion) {
    let device = Device::Cpu;
    let net = TemporalUnet::new(&anchor(), Params::new(0, &device)).unwrap();
    eprintln!("anchor net: {} parameters", net.params().count());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let x = gaussian(&[BATCH, 30, LENGTH], &mut rng, &device).unwrap();
    let target = gaussian(&[BATCH, 30, LENGTH], &mut rng, &device).unwrap();
    let k = Tensor::arange(0f32, BATCH as f32, &device).unwrap();
    let global = Tensor::zeros((BATCH, 0), candle_core::DType::F32, &device).unwrap();
    let loss = || {
        let eps = net.forward(&x, &k, &global, None).unwrap();
        (eps - &target).unwrap().sqr().unwrap().mean_all().unwrap()
    };
    let mut optimizer = AdamW::new(AdamWConfig::default(), net.params()).unwrap();
    let mut group = c.benchmark_group("unet_train");
    group.sample_size(20);
    group.bench_function("forward", |b| b.iter(&loss));
    group.bench_function("forward_backward", |b| {
        b.iter(|| loss().backward().unwrap())
    });
    group.bench_function("step", |b| {
        b.iter(|| {
            let grads = loss().backward().unwrap();
            optimizer.step(net.params(), &grads).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, train_step);
criterion_main!(benches);
