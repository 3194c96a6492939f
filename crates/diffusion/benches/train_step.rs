//! One training step of the pinned anchor net — dim 32, dim_mults (1, 2, 4), kernel 5,
//! GroupNorm with 8 groups, Mish, 30 channels, length 16, batch 32, conditioned on the time
//! step only — split into forward (with the loss), forward + backward, and the whole step with
//! AdamW; the batch-1 forward without a gradient (the samplers' path); and the step at batch
//! 128. Each at 1 and 2 threads (`unet_train/<part>/<threads>`). Beside them the machine's
//! attainable rate: a 1024³ f32 GEMM through the same `gemm` crate and wrapper as the
//! network's kernels, single-threaded, and two at once on 2 threads, as the network's chunks
//! run (`gemm/<threads>`); and the step's operation count (`TemporalUnet::step_flops`),
//! written to `unet_train/flops.json` in criterion's folder.
//! `benches/peer/unet_train.py` times the same net in PyTorch and prints the tables, the
//! step's achieved rate as a fraction of the GEMM's among them.

use candle_core::{Device, Tensor};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use subdiff_diffusion::{TemporalUnet, UnetConfig, gaussian};
use subdiff_nn::cpu::{View, matmul};
use subdiff_nn::{AdamW, AdamWConfig, Params};

const BATCH: usize = 32;
const LENGTH: usize = 16;
/// The side of the rate-measuring GEMM's square matrices.
const GEMM: usize = 1024;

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

/// Criterion's output folder, as criterion finds it: `CRITERION_HOME`, or `criterion` in the
/// target folder.
fn criterion_home() -> std::path::PathBuf {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return home.into();
    }
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(
        || std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target"),
        Into::into,
    );
    target.join("criterion")
}

/// Writes the anchor step's operation count for the peer's table.
fn write_flops() {
    let net = TemporalUnet::new(&anchor(), Params::new(0, &Device::Cpu)).unwrap();
    let flops = net.step_flops(BATCH, LENGTH);
    let folder = criterion_home().join("unet_train");
    std::fs::create_dir_all(&folder).unwrap();
    let json = format!(
        "{{\"forward\": {}, \"backward\": {}, \"optimiser\": {}, \"gemm\": {}}}\n",
        flops.forward,
        flops.backward,
        flops.optimiser,
        2.0 * (GEMM * GEMM * GEMM) as f64
    );
    std::fs::write(folder.join("flops.json"), json).unwrap();
    eprintln!(
        "anchor step: {:.3} GFLOP (forward {:.3}, backward {:.3}, AdamW {:.4})",
        flops.total() * 1e-9,
        flops.forward * 1e-9,
        flops.backward * 1e-9,
        flops.optimiser * 1e-9
    );
}

/// The machine's attainable GEMM rate: `gemm/1` one product, `gemm/2` two at once.
fn gemm_rate(c: &mut Criterion) {
    write_flops();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let a = gaussian(&[GEMM, GEMM], &mut rng, &Device::Cpu).unwrap();
    let a = a.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let product = |out: &mut Vec<f32>| {
        let view = View::row_major(&a, GEMM, GEMM);
        matmul(out, view, view.t(), false);
    };
    let mut group = c.benchmark_group("gemm");
    group.sample_size(20);
    let (mut first, mut second) = (vec![0f32; GEMM * GEMM], vec![0f32; GEMM * GEMM]);
    group.bench_function(BenchmarkId::from_parameter(1), |b| {
        b.iter(|| product(&mut first))
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    group.bench_function(BenchmarkId::from_parameter(2), |b| {
        b.iter(|| pool.install(|| rayon::join(|| product(&mut first), || product(&mut second))))
    });
    group.finish();
}

criterion_group!(benches, train_step, gemm_rate);
criterion_main!(benches);
