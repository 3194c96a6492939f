//! The networks' matrix products at this build's kernel level, saved, or compared with what
//! another level's build saved (`subdiff_nn::KernelLevel`): a long and a short product through
//! `subdiff_nn::cpu::matmul`, an MLP through candle's own product, the anchor U-Net's loss and
//! gradients, and DDIM chains of the shipped rope diffuser. Levels sum in other orders, so
//! their last bits differ; what they compute must not.
//!
//! ```sh
//! # the default build (x86-64-v3 on every x86-64 CPU), then an AVX-512 build against it
//! cargo run -p subdiff-diffusion --example kernel_probe -- save target/kernel-check/v3
//! CARGO_TARGET_DIR=target/x86-64-v4 cargo run -p subdiff-diffusion \
//!     --features subdiff-nn/avx512 --example kernel_probe -- compare target/kernel-check/v3
//! ```
//!
//! `compare` fails unless the two runs are of different levels, every output agrees within
//! [`TOLERANCE`] of its largest value, and some output differs in its bits (else the other
//! level's kernels did not run). `cargo xtask test` runs both on a CPU with AVX-512.

use std::path::Path;
use std::process::ExitCode;

use candle_core::{DType, Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use subdiff_diffusion::{
    Held, Sampler, SubgoalDiffuser, TemporalUnet, UnetConfig, even_positions, gaussian, sample,
};
use subdiff_nn::cpu::{View, matmul};
use subdiff_nn::{KernelLevel, Mlp, Params, checkpoint};

/// The largest difference between two levels' outputs allowed, relative to the output's
/// largest magnitude.
const TOLERANCE: f32 = 1e-4;

/// The checkpoint kind of a probe's folder.
const KIND: &str = "kernel-probe";

type Outputs = Vec<(String, Tensor)>;

/// `dst = a · b` of seeded Gaussian matrices through the network kernels' wrapper.
fn product(
    m: usize,
    k: usize,
    n: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Tensor, Box<dyn std::error::Error>> {
    let device = Device::Cpu;
    let a = gaussian(&[m, k], rng, &device)?
        .flatten_all()?
        .to_vec1::<f32>()?;
    let b = gaussian(&[k, n], rng, &device)?
        .flatten_all()?
        .to_vec1::<f32>()?;
    let mut dst = vec![0.0; m * n];
    matmul(
        &mut dst,
        View::row_major(&a, m, k),
        View::row_major(&b, k, n),
        false,
    );
    Ok(Tensor::from_vec(dst, (m, n), &device)?)
}

/// Every output of the probe, by name.
fn probe() -> Result<Outputs, Box<dyn std::error::Error>> {
    let device = Device::Cpu;
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let mut outputs = vec![
        // k past gemm's block of 512: the cut into blocks of cpu::matmul.
        (
            "gemm/blocked".to_string(),
            product(192, 1300, 72, &mut rng)?,
        ),
        ("gemm/small".to_string(), product(12, 40, 9, &mut rng)?),
    ];

    // Candle's own product, as in the reachability model and the encoders' linear layers.
    let mut params = Params::new(3, &device);
    let mlp = Mlp::new(&mut params, "mlp.", 64, &[256, 256], "out", 40)?;
    let x = gaussian(&[128, 64], &mut rng, &device)?;
    outputs.push(("mlp/forward".into(), mlp.forward(&x)?));

    // The anchor U-Net's loss and every gradient, one batch.
    let config = UnetConfig {
        state_dim: 30,
        local_dim: 0,
        global_dim: 0,
        ..UnetConfig::default()
    };
    let net = TemporalUnet::new(&config, Params::new(0, &device))?;
    let (batch, length) = (8, 16);
    let x = gaussian(&[batch, 30, length], &mut rng, &device)?;
    let target = gaussian(&[batch, 30, length], &mut rng, &device)?;
    let k = Tensor::arange(0u32, batch as u32, &device)?.to_dtype(DType::F32)?;
    let global = Tensor::zeros((batch, 0), DType::F32, &device)?;
    let eps = net.forward(&x, &k, &global, None)?;
    let loss = (&eps - &target)?.sqr()?.mean_all()?;
    let grads = loss.backward()?;
    outputs.push(("unet/eps".into(), eps));
    outputs.push(("unet/loss".into(), loss.reshape(1)?));
    for (name, var) in net.params().vars() {
        let grad = grads
            .get(var.as_tensor())
            .ok_or_else(|| format!("no gradient of {name}"))?;
        outputs.push((format!("unet/grad/{name}"), grad.clone()));
    }

    // DDIM-10 chains of the shipped rope diffuser's finest level, in normalised units.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/checkpoints/rope/diffuser");
    let model = SubgoalDiffuser::load(&dir, &device)?;
    let d = model.config().unet.state_dim;
    let coarse = (gaussian(&[4, d, 9], &mut rng, &device)? * 0.5)?;
    let ends = (gaussian(&[4, d, 17], &mut rng, &device)? * 0.5)?;
    let local = model.local_conditioning(&coarse, &even_positions(9), 17)?;
    let global = model.global_conditioning(&ends, None)?;
    let config = model.config();
    let chains = sample(
        &model.denoiser(&global, &local),
        model.schedule(),
        &ends,
        Held::Ends,
        Sampler::Ddim(10),
        config.prediction,
        config.clip_denoised,
        7,
        &mut |_, _| {},
    )?;
    outputs.push(("rope/chains".into(), chains));
    Ok(outputs)
}

/// The largest |a − b| and the largest |b|.
fn difference(a: &Tensor, b: &Tensor) -> candle_core::Result<(f32, f32)> {
    let a = a.flatten_all()?.to_vec1::<f32>()?;
    let b = b.flatten_all()?.to_vec1::<f32>()?;
    let largest = |v: &mut dyn Iterator<Item = f32>| v.fold(0.0f32, f32::max);
    let diff = largest(&mut a.iter().zip(&b).map(|(x, y)| (x - y).abs()));
    Ok((diff, largest(&mut b.iter().map(|y| y.abs()))))
}

/// Compares this run's outputs with the level saved in `dir`: whether they agree.
fn compare(outputs: &Outputs, dir: &Path) -> Result<bool, Box<dyn std::error::Error>> {
    let saved = checkpoint::load(dir, KIND, &Device::Cpu)?;
    let here = KernelLevel::detect();
    let theirs = saved
        .kernels
        .ok_or("the saved probe records no kernel level")?;
    println!(
        "kernel probe: {} here against {} in {}",
        here,
        theirs,
        dir.display()
    );
    let mut agree = theirs != here;
    if !agree {
        println!("both runs are at {here}: nothing to compare across levels");
    }
    let (mut identical, mut worst) = (0, (0.0f32, String::new()));
    for (name, ours) in outputs {
        let Some(reference) = saved.tensors.get(name) else {
            println!("{name}: missing from the saved probe");
            agree = false;
            continue;
        };
        if reference.dims() != ours.dims() {
            println!(
                "{name}: shape {:?} against {:?}",
                ours.dims(),
                reference.dims()
            );
            agree = false;
            continue;
        }
        let (diff, scale) = difference(ours, reference)?;
        let relative = diff / scale.max(f32::MIN_POSITIVE);
        identical += usize::from(diff == 0.0);
        if relative > worst.0 || worst.1.is_empty() {
            worst = (relative, name.clone());
        }
        if !name.starts_with("unet/grad/") || relative > TOLERANCE {
            println!(
                "{name:>40}: largest difference {diff:.3e}, {relative:.3e} of its largest value {scale:.3e}"
            );
        }
        agree &= relative <= TOLERANCE;
    }
    println!(
        "{} outputs, {identical} the same bits; the largest relative difference {:.3e} ({}), \
         tolerance {TOLERANCE:.0e}",
        outputs.len(),
        worst.0,
        worst.1
    );
    if identical == outputs.len() {
        println!("every output is the same bits: the other level's kernels did not run");
        agree = false;
    }
    Ok(agree)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mode, dir) = match args.as_slice() {
        [mode, dir] if mode == "save" || mode == "compare" => (mode.as_str(), Path::new(dir)),
        _ => {
            eprintln!("usage: kernel_probe save|compare <folder>");
            return ExitCode::FAILURE;
        }
    };
    let run = || -> Result<bool, Box<dyn std::error::Error>> {
        let outputs = probe()?;
        if mode == "compare" {
            return compare(&outputs, dir);
        }
        checkpoint::save(dir, KIND, 0, toml::Table::new(), None, &outputs)?;
        println!(
            "kernel probe: {} outputs at {} saved in {}",
            outputs.len(),
            KernelLevel::detect(),
            dir.display()
        );
        Ok(true)
    };
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
