//! The schedule against its formula, interpolation matrices, and the U-Net's shapes and
//! gradients, against its candle composition and against PyTorch's twin (the reference made once
//! by `benches/peer/unet_reference.py`, committed in `tests/data/`).

use candle_core::{DType, Device, Tensor};
use subdiff_diffusion::{
    NoiseSchedule, ScheduleConfig, TemporalUnet, UnetConfig, even_positions, interpolation_matrix,
};
use subdiff_nn::Params;

mod reference;

#[test]
fn the_cosine_schedule_follows_its_formula_and_clips_beta() {
    let config = ScheduleConfig::default();
    let schedule = NoiseSchedule::cosine(&config);
    assert_eq!(schedule.steps(), 100);
    let f = |t: f64| {
        ((t / 100.0 + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2)
            .cos()
            .powi(2)
    };
    for t in [1usize, 10, 50, 90, 99] {
        let expected = f(t as f64) / f(0.0);
        assert!(
            (schedule.alphas_cumprod[t - 1] - expected).abs() < 1e-12,
            "t = {t}"
        );
    }
    assert_eq!(*schedule.betas.last().unwrap(), 0.999); // f(K) = 0 would make β = 1
    assert!(schedule.betas.iter().all(|b| *b > 0.0 && *b <= 0.999));
    assert!(schedule.alphas_cumprod.windows(2).all(|w| w[1] < w[0]));
    assert!(schedule.alphas_cumprod[99] < 1e-4);
}

#[test]
fn interpolation_matrices_resample_between_any_lengths() {
    // 3 → 5, evenly spaced: halfway rows mix neighbours equally.
    let r = interpolation_matrix(&even_positions(3), &even_positions(5));
    assert_eq!(
        r,
        [
            1.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 1.0
        ]
    );
    for (from, to) in [(5, 7), (9, 5), (2, 17), (17, 9), (1, 3)] {
        let r = interpolation_matrix(&even_positions(from), &even_positions(to));
        for row in r.chunks_exact(from) {
            assert!(
                (row.iter().sum::<f32>() - 1.0).abs() < 1e-6,
                "{from} -> {to}"
            );
            assert!(row.iter().all(|&w| (0.0..=1.0).contains(&w)));
        }
    }
    // Moved source positions (redistribution): a target at a source position copies it.
    let r = interpolation_matrix(&[0.0, 0.8, 1.0], &[0.8, 0.9]);
    assert_eq!(r, [0.0, 1.0, 0.0, 0.0, 0.5, 0.5]);
    let same = interpolation_matrix(&even_positions(4), &even_positions(4));
    assert_eq!(
        same,
        [
            1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.
        ]
    );
}

fn inputs(
    batch: usize,
    length: usize,
    config: &UnetConfig,
    seed: u64,
) -> (Tensor, Tensor, Tensor, Tensor) {
    let device = Device::Cpu;
    let mut p = Params::new(seed, &device);
    let x = p
        .uniform("x", &[batch, config.state_dim, length], 1.0)
        .unwrap();
    let k = Tensor::new(
        (0..batch)
            .map(|i| (i * 13 % 100) as f32)
            .collect::<Vec<_>>()
            .as_slice(),
        &device,
    )
    .unwrap();
    let global = p.uniform("g", &[batch, config.global_dim], 1.0).unwrap();
    let local = p
        .uniform("l", &[batch, config.local_dim, length], 1.0)
        .unwrap();
    (x, k, global, local)
}

#[test]
fn every_length_of_the_hierarchy_keeps_its_shape_and_conditioning_matters() {
    let config = UnetConfig {
        dim: 16,
        ..UnetConfig::default()
    };
    let unet = TemporalUnet::new(&config, Params::new(1, &Device::Cpu)).unwrap();
    for length in [2, 3, 5, 7, 9, 17] {
        let (x, k, global, local) = inputs(2, length, &config, length as u64);
        let eps = unet.forward(&x, &k, &global, Some(&local)).unwrap();
        assert_eq!(eps.dims(), [2, 30, length]);
        let changed_local = unet
            .forward(&x, &k, &global, Some(&(&local * 2.0).unwrap()))
            .unwrap();
        let changed_global = unet
            .forward(&x, &k, &(&global + 1.0).unwrap(), Some(&local))
            .unwrap();
        let diff = |a: &Tensor| {
            (a - &eps)
                .unwrap()
                .abs()
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar::<f32>()
                .unwrap()
        };
        assert!(
            diff(&changed_local) > 1e-3 && diff(&changed_global) > 1e-3,
            "length {length}"
        );
    }
    let (x, k, global, _) = inputs(2, 1, &config, 0);
    assert!(
        unet.forward(&x, &k, &global, None).is_err(),
        "a single state is not a chain"
    );
}

/// The largest |a − b| over two tensors of one shape, relative to the largest |b|.
fn relative_difference(a: &Tensor, b: &Tensor) -> f32 {
    assert_eq!(a.dims(), b.dims());
    let a = a.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let b = b.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let scale = b.iter().fold(1e-6f32, |m, v| m.max(v.abs()));
    let worst = a
        .iter()
        .zip(&b)
        .fold(0f32, |m, (a, b)| m.max((a - b).abs()));
    worst / scale
}

/// Every tensor a loss of the network's output has a gradient for: its parameters by name, then
/// its inputs `x`, `global` and `local`.
fn named_tensors(unet: &TemporalUnet, inputs: &[candle_core::Var; 3]) -> Vec<(String, Tensor)> {
    let params = unet
        .params()
        .vars()
        .map(|(n, v)| (n.to_string(), v.as_tensor().clone()));
    let names = ["x", "global", "local"].map(String::from);
    let inputs = names
        .into_iter()
        .zip(inputs.iter().map(|v| v.as_tensor().clone()));
    params.chain(inputs).collect()
}

#[test]
fn the_fused_network_matches_the_candle_composition_forward_and_backward() {
    // Batch 19 runs as a full chunk and a partial one; every length of the hierarchy (and 4,
    // whose coarsest level is 1) goes through its resamplings; the chains come in transposed
    // (not contiguous); gradients reach every parameter and every input.
    let config = UnetConfig {
        local_dim: 4,
        global_dim: 6,
        dim: 16,
        dim_mults: vec![1, 2, 4],
        ..UnetConfig::default()
    };
    let device = Device::Cpu;
    let unet = TemporalUnet::new(&config, Params::new(7, &device)).unwrap();
    for length in [2, 3, 4, 5, 7, 9, 17] {
        let (x, k, global, local) = inputs(19, length, &config, 40 + length as u64);
        let x = x
            .transpose(1, 2)
            .unwrap()
            .contiguous()
            .unwrap()
            .transpose(1, 2)
            .unwrap();
        assert!(!x.is_contiguous());
        let weights = Params::new(3, &device)
            .uniform("w", &[19, config.state_dim, length], 1.0)
            .unwrap();
        let inputs = [
            candle_core::Var::from_tensor(&x).unwrap(),
            candle_core::Var::from_tensor(&global).unwrap(),
            candle_core::Var::from_tensor(&local).unwrap(),
        ];
        let [x, global, local] = inputs.each_ref().map(|v| v.as_tensor().clone());
        let fused = unet.forward(&x, &k, &global, Some(&local)).unwrap();
        let composed = reference::forward(&unet, &x, &k, &global, Some(&local));
        let forward = relative_difference(&fused, &composed);
        assert!(
            forward < 1e-5,
            "length {length}: forward differs by {forward}"
        );
        let loss = |y: &Tensor| (y * &weights).unwrap().sum_all().unwrap();
        // Chains of 2 and 4 reach a coarsest level of one position, where GroupNorm's groups
        // hold two values and the two summation orders part further.
        let tolerance = if length <= 4 { 1e-3 } else { 1e-5 };
        let fused_grads = loss(&fused).backward().unwrap();
        let composed_grads = loss(&composed).backward().unwrap();
        for (name, tensor) in named_tensors(&unet, &inputs) {
            let (a, b) = (fused_grads.get(&tensor), composed_grads.get(&tensor));
            let (Some(a), Some(b)) = (a, b) else {
                panic!("length {length}: no gradient for {name}");
            };
            let difference = relative_difference(a, b);
            assert!(
                difference < tolerance,
                "length {length}, {name}: gradients differ by {difference}"
            );
        }
    }
}

#[test]
fn gradients_match_finite_differences_on_a_tiny_net() {
    let config = UnetConfig {
        state_dim: 3,
        local_dim: 2,
        global_dim: 4,
        dim: 8,
        dim_mults: vec![1, 2],
        kernel: 3,
        groups: 4,
    };
    let device = Device::Cpu;
    let unet = TemporalUnet::new(&config, Params::new(5, &device)).unwrap();
    let (x, k, global, local) = inputs(2, 5, &config, 9);
    let weights = Params::new(11, &device)
        .uniform("w", &[2, 3, 5], 1.0)
        .unwrap();
    let loss = |unet: &TemporalUnet| -> Tensor {
        (unet.forward(&x, &k, &global, Some(&local)).unwrap() * &weights)
            .unwrap()
            .sum_all()
            .unwrap()
    };
    let grads = loss(&unet).backward().unwrap();
    let mut checked = 0;
    for (name, var) in unet
        .params()
        .vars()
        .filter(|(n, _)| n.contains("weight"))
        .step_by(3)
        .take(8)
    {
        let grad = grads
            .get(var.as_tensor())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let original = var
            .as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let shape = var.as_tensor().dims().to_vec();
        for index in [0, original.len() / 2] {
            let h = 1e-2f32;
            let at = |delta: f32| {
                let mut values = original.clone();
                values[index] += delta;
                var.set(
                    &Tensor::from_vec(values, shape.as_slice(), &device)
                        .unwrap()
                        .to_dtype(DType::F32)
                        .unwrap(),
                )
                .unwrap();
                loss(&unet).to_scalar::<f32>().unwrap()
            };
            let numeric = (at(h) - at(-h)) / (2.0 * h);
            at(0.0);
            let analytic = grad[index];
            let scale = analytic.abs().max(numeric.abs()).max(1e-2);
            assert!(
                (analytic - numeric).abs() / scale < 0.05,
                "{name}[{index}]: autograd {analytic}, finite differences {numeric}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "{checked} gradients checked");
}

#[test]
fn outputs_and_gradients_are_the_same_bits_at_any_thread_count() {
    let config = UnetConfig {
        dim: 16,
        ..UnetConfig::default()
    };
    let unet = TemporalUnet::new(&config, Params::new(2, &Device::Cpu)).unwrap();
    let (x, k, global, local) = inputs(37, 9, &config, 5);
    let run = |threads: usize| -> Vec<Vec<f32>> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let y = unet.forward(&x, &k, &global, Some(&local)).unwrap();
            let grads = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
            let flat = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let mut all = vec![
                flat(&y),
                flat(&unet.infer(&x, &k, &global, Some(&local)).unwrap()),
            ];
            all.extend(
                unet.params()
                    .vars()
                    .map(|(_, v)| flat(grads.get(v.as_tensor()).unwrap())),
            );
            all
        })
    };
    let one = run(1);
    assert_eq!(one[0], one[1], "forward and infer agree");
    assert!(
        one == run(2) && one == run(3),
        "the bits depend on the thread count"
    );
}

/// The committed reference of `benches/peer/unet_reference.py`: PyTorch's twin of the network.
fn pytorch_reference() -> std::collections::HashMap<String, Tensor> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/unet_reference.safetensors"
    );
    candle_core::safetensors::load(path, &Device::Cpu).expect("the committed reference")
}

#[test]
fn the_fused_network_matches_pytorch_forward_and_backward() {
    // The reference script's SHAPE: every conditioning input, three levels, batch 19 (a full
    // chunk and a partial one), an even and an odd length. Measured: forward within 1.7e-6,
    // gradients within 6.5e-6 of PyTorch's float64 values (relative to each tensor's largest).
    let config = UnetConfig {
        state_dim: 6,
        local_dim: 3,
        global_dim: 4,
        dim: 8,
        dim_mults: vec![1, 2, 3],
        kernel: 5,
        groups: 4,
    };
    let tensors = pytorch_reference();
    let unet = TemporalUnet::new(&config, Params::new(0, &Device::Cpu)).unwrap();
    let mut ours = 0;
    for (name, var) in unet.params().vars() {
        let weight = &tensors[&format!("weight.{name}")];
        var.set(weight).unwrap();
        ours += 1;
    }
    let theirs = tensors.keys().filter(|k| k.starts_with("weight.")).count();
    assert_eq!(ours, theirs, "the two networks' parameters pair by name");
    for case in ["len16", "len9"] {
        let get = |name: &str| tensors[&format!("{case}.{name}")].clone();
        let inputs =
            ["x", "global", "local"].map(|n| candle_core::Var::from_tensor(&get(n)).unwrap());
        let [x, global, local] = inputs.each_ref().map(|v| v.as_tensor().clone());
        let y = unet.forward(&x, &get("k"), &global, Some(&local)).unwrap();
        let forward = relative_difference(&y, &get("y"));
        assert!(forward < 1e-5, "{case}: forward differs by {forward}");
        let grads = (y * get("g"))
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        for (name, tensor) in named_tensors(&unet, &inputs) {
            let grad = grads
                .get(&tensor)
                .unwrap_or_else(|| panic!("no gradient for {name}"));
            let difference = relative_difference(grad, &get(&format!("grad.{name}")));
            assert!(
                difference < 5e-5,
                "{case}, {name}: gradient differs by {difference}"
            );
        }
    }
}

#[test]
fn the_anchor_net_has_as_many_parameters_as_its_pytorch_twin() {
    // The anchor net of benches/ (crates/diffusion/benches/train_step.rs).
    let config = UnetConfig {
        state_dim: 30,
        local_dim: 0,
        global_dim: 0,
        ..UnetConfig::default()
    };
    let unet = TemporalUnet::new(&config, Params::new(0, &Device::Cpu)).unwrap();
    let ours: usize = unet
        .params()
        .vars()
        .map(|(_, v)| v.as_tensor().elem_count())
        .sum();
    let theirs = pytorch_reference()["anchor.parameters"]
        .to_vec1::<f32>()
        .unwrap()[0];
    assert_eq!(ours, theirs as usize);
}

#[test]
fn the_step_flops_count_every_product_of_a_small_net() {
    // Counted by hand, multiply-adds × 2: the time MLP 256; down level 0 (length 4) 704 + 832;
    // level 1 (length 2) 1,408 + 1,664; the middle 2 × 1,664; up level 1 (length 2) 2,944 +
    // 1,664; up level 0 (length 4) 1,984 + 832; the head 448.
    let config = UnetConfig {
        state_dim: 2,
        local_dim: 0,
        global_dim: 0,
        dim: 4,
        dim_mults: vec![1, 2],
        kernel: 3,
        groups: 2,
    };
    let unet = TemporalUnet::new(&config, Params::new(0, &Device::Cpu)).unwrap();
    let parameters: usize = unet
        .params()
        .vars()
        .map(|(_, v)| v.as_tensor().elem_count())
        .sum();
    for batch in [1, 3] {
        let flops = unet.step_flops(batch, 4);
        assert_eq!(flops.forward, 16_064.0 * batch as f64);
        assert_eq!(flops.backward, 2.0 * flops.forward);
        assert_eq!(flops.optimiser, 15.0 * parameters as f64);
    }
    // A length that halves unevenly: 5 → 3 and back.
    assert!(unet.step_flops(1, 5).forward > unet.step_flops(1, 4).forward);
}
