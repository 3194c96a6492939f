//! One training step of the pinned anchor net — dim 32, dim_mults (1, 2, 4), kernel 5,
//! GroupNorm with 8 groups, Mish, 30 channels, length 16, batch 32, conditioned on the time
//! step only — split into forward (with the loss), forward + backward, and the whole step with
//! AdamW; the batch-1 forward without a gradient (the samplers' path); and the step at batch
//! 128. Each at 1 and 2 threads (`unet_train/<part>/<threads>`).
//! `benches/peer/unet_train.py` times the same net in PyTorch and prints the tables.

use candle_core::{Device, Tensor};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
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

/// A batch of `batch` chains, targets and steps.
struct Batch {
    x: Tensor,
    target: Tensor,
    k: Tensor,
    global: Tensor,
}

impl Batch {
    fn new(batch: usize) -> Self {
        let device = Device::Cpu;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        Self {
            x: gaussian(&[batch, 30, LENGTH], &mut rng, &device).unwrap(),
            target: gaussian(&[batch, 30, LENGTH], &mut rng, &device).unwrap(),
            k: Tensor::arange(0u32, batch as u32, &device)
                .unwrap()
                .to_dtype(candle_core::DType::F32)
                .unwrap(),
            global: Tensor::zeros((batch, 0), candle_core::DType::F32, &device).unwrap(),
        }
    }

    fn loss(&self, net: &TemporalUnet) -> Tensor {
        let eps = net.forward(&self.x, &self.k, &self.global, None).unwrap();
        (eps - &self.target)
            .unwrap()
            .sqr()
            .unwrap()
            .mean_all()
            .unwrap()
    }
}

fn train_step(c: &mut Criterion) {
    let net = TemporalUnet::new(&anchor(), Params::new(0, &Device::Cpu)).unwrap();
    eprintln!("anchor net: {} parameters", net.params().count());
    let mut optimizer = AdamW::new(AdamWConfig::default(), net.params()).unwrap();
    let (batch, large, single) = (Batch::new(BATCH), Batch::new(128), Batch::new(1));
    let mut group = c.benchmark_group("unet_train");
    group.sample_size(20);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut bench = |name: &str, run: &mut (dyn FnMut() + Send)| {
            group.bench_function(BenchmarkId::new(name, threads), |b| {
                pool.install(|| b.iter(&mut *run))
            });
        };
        bench("forward", &mut || drop(batch.loss(&net)));
        bench("forward_backward", &mut || {
            drop(batch.loss(&net).backward().unwrap())
        });
        bench("step", &mut || {
            let grads = batch.loss(&net).backward().unwrap();
            optimizer.step(net.params(), &grads).unwrap()
        });
        bench("forward_batch1", &mut || {
            drop(
                net.infer(&single.x, &single.k, &single.global, None)
                    .unwrap(),
            )
        });
        bench("step_batch128", &mut || {
            let grads = large.loss(&net).backward().unwrap();
            optimizer.step(net.params(), &grads).unwrap()
        });
    }
    group.finish();
}

criterion_group!(benches, train_step);
criterion_main!(benches);
