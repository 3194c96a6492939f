//! Mish, AdamW (against PyTorch's, the reference of `benches/peer/unet_reference.py`, and against
//! candle's composition of the same update), AdamW resumption, checkpoints and normalisers.

use candle_core::{Device, Tensor, Var};
use subdiff_nn::checkpoint::{self, Origin};
use subdiff_nn::{AdamW, AdamWConfig, NnError, Normalizer, Params, mish};

mod common;
use common::{max_gap, on_threads};

#[test]
fn mish_matches_its_definition_and_keeps_finite_gradients_for_large_inputs() {
    let device = Device::Cpu;
    let xs = [-100.0f32, -5.0, -0.5, 0.0, 0.7, 3.0, 100.0];
    let x = Var::from_slice(&xs, xs.len(), &device).unwrap();
    let y = mish(x.as_tensor()).unwrap();
    for (&x, y) in xs.iter().zip(y.to_vec1::<f32>().unwrap()) {
        let expected = x as f64 * (x as f64).exp().ln_1p().tanh();
        assert!(
            (y as f64 - expected).abs() < 1e-5,
            "mish({x}) = {y}, expected {expected}"
        );
    }
    let grads = y.sum_all().unwrap().backward().unwrap();
    let g = grads.get(x.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
    assert!(g.iter().all(|v| v.is_finite()), "{g:?}");
    assert!((g[6] - 1.0).abs() < 1e-5 && g[0].abs() < 1e-5, "{g:?}");
}

/// A small least-squares problem; returns the parameters after `steps` AdamW steps.
fn fit(params: &Params, adam: &mut AdamW, steps: usize) {
    let device = Device::Cpu;
    let x = Tensor::new(&[[1.0f32, 2.0], [3.0, -1.0], [0.5, 0.5]], &device).unwrap();
    let y = Tensor::new(&[[1.0f32], [-2.0], [0.3]], &device).unwrap();
    for _ in 0..steps {
        let w = params.get("w").unwrap().as_tensor();
        let loss = (x.matmul(w).unwrap() - &y)
            .unwrap()
            .sqr()
            .unwrap()
            .mean_all()
            .unwrap();
        adam.step(params, &loss.backward().unwrap()).unwrap();
    }
}

fn values(params: &Params) -> Vec<f32> {
    params
        .get("w")
        .unwrap()
        .as_tensor()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap()
}

#[test]
fn a_resumed_optimiser_continues_exactly_and_checkpoints_round_trip() {
    let device = Device::Cpu;
    let config = AdamWConfig {
        learning_rate: 0.01,
        weight_decay: 0.1,
        ..Default::default()
    };
    let fresh = || {
        let mut params = Params::new(9, &device);
        params.uniform("w", &[2, 1], 0.5).unwrap();
        params
    };
    let whole = fresh();
    let mut adam = AdamW::new(config.clone(), &whole).unwrap();
    fit(&whole, &mut adam, 20);

    // 10 steps, a checkpoint, then a new process's worth of objects for the other 10.
    let first = fresh();
    let mut adam = AdamW::new(config.clone(), &first).unwrap();
    fit(&first, &mut adam, 10);
    let dir = tempfile::tempdir().unwrap();
    let mut tensors: Vec<(String, Tensor)> = first
        .vars()
        .map(|(n, v)| (n.to_string(), v.as_tensor().clone()))
        .collect();
    tensors.extend(adam.state().unwrap());
    let mut config_table = toml::Table::new();
    config_table.insert("width".into(), 3.into());
    checkpoint::save(
        dir.path(),
        "toy",
        adam.steps(),
        config_table.clone(),
        None,
        &tensors,
    )
    .unwrap();

    let loaded = checkpoint::load(dir.path(), "toy", &device).unwrap();
    assert_eq!((loaded.step, &loaded.config), (10, &config_table));
    let second = fresh();
    second.get("w").unwrap().set(&loaded.tensors["w"]).unwrap();
    let mut resumed = AdamW::new(config, &second).unwrap();
    resumed.restore(loaded.step, &loaded.tensors).unwrap();
    fit(&second, &mut resumed, 10);
    assert_eq!(values(&second), values(&whole));
    assert_ne!(values(&fresh()), values(&whole));
}

#[test]
fn a_save_stopped_at_any_point_leaves_one_whole_checkpoint() {
    let device = Device::Cpu;
    let save = |dir: &std::path::Path, step: u64, value: f32| {
        let t = Tensor::new(&[value; 4], &device).unwrap();
        checkpoint::save(
            dir,
            "toy",
            step,
            toml::Table::new(),
            None,
            &[("w".into(), t)],
        )
        .unwrap();
    };
    let loaded = |dir: &std::path::Path| {
        let c = checkpoint::load(dir, "toy", &device).unwrap();
        (c.step, c.tensors["w"].to_vec1::<f32>().unwrap()[0])
    };
    let (old, new) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    save(old.path(), 25, 1.0);
    save(new.path(), 50, 2.0);
    let copy = |from: &str, to: &str| {
        std::fs::copy(new.path().join(from), old.path().join(to)).unwrap();
    };
    // Stopped after the next tensors were written, before the commit: the old checkpoint.
    copy("tensors.safetensors", "tensors.next.safetensors");
    assert_eq!(loaded(old.path()), (25, 1.0));
    let before = checkpoint::content_hash(old.path()).unwrap();
    // Stopped after the commit, before the tensors moved into place: the new one.
    copy("checkpoint.toml", "checkpoint.toml");
    assert_eq!(loaded(old.path()), (50, 2.0));
    let after = checkpoint::content_hash(old.path()).unwrap();
    assert_ne!(before, after);
    assert_eq!(after, checkpoint::content_hash(new.path()).unwrap());
    // A header whose tensors are nowhere is refused, naming the tensors' file.
    std::fs::remove_file(old.path().join("tensors.next.safetensors")).unwrap();
    let err = checkpoint::load(old.path(), "toy", &device).unwrap_err();
    assert!(
        matches!(&err, NnError::Checkpoint { path, .. } if path.ends_with("tensors.safetensors")),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("step 25, checkpoint.toml those of step 50"),
        "{err}"
    );
}

#[test]
fn bad_checkpoints_name_the_file_and_the_problem() {
    let device = Device::Cpu;
    let dir = tempfile::tempdir().unwrap();
    let t = Tensor::new(&[1.0f32, 2.0], &device).unwrap();
    checkpoint::save(
        dir.path(),
        "toy",
        3,
        toml::Table::new(),
        None,
        &[("a".into(), t)],
    )
    .unwrap();
    let err = checkpoint::load(dir.path(), "diffuser", &device).unwrap_err();
    assert!(
        err.to_string()
            .ends_with("a `toy` checkpoint, not `diffuser`"),
        "{err}"
    );

    let toml_path = dir.path().join("checkpoint.toml");
    let text = std::fs::read_to_string(&toml_path)
        .unwrap()
        .replace("format_version = 1", "format_version = 7");
    std::fs::write(&toml_path, text).unwrap();
    let err = checkpoint::load(dir.path(), "toy", &device).unwrap_err();
    assert!(
        matches!(&err, NnError::Checkpoint { path, .. } if path == &toml_path),
        "{err}"
    );
    assert!(err.to_string().contains("format version Some(7)"), "{err}");

    checkpoint::save(dir.path(), "toy", 3, toml::Table::new(), None, &[]).unwrap();
    std::fs::write(dir.path().join("tensors.safetensors"), b"garbage").unwrap();
    let err = checkpoint::load(dir.path(), "toy", &device).unwrap_err();
    assert!(err.to_string().contains("not a safetensors file"), "{err}");
    let missing = checkpoint::load(&dir.path().join("nowhere"), "toy", &device).unwrap_err();
    assert!(matches!(missing, NnError::Io { .. }));
}

#[test]
fn the_normalizer_standardises_each_feature() {
    let rows: Vec<[f32; 2]> = vec![[1.0, 10.0], [3.0, 10.0], [5.0, 10.0]];
    let norm = Normalizer::fit(rows.iter().map(|r| r.as_slice()), 2, 1e-3);
    let x = Tensor::new(&[[3.0f32, 10.0], [5.0, 10.0]], &Device::Cpu).unwrap();
    let z = norm.normalize(&x).unwrap().to_vec2::<f32>().unwrap();
    assert!(
        (z[0][0]).abs() < 1e-6 && (z[1][0] - 1.2247449).abs() < 1e-5,
        "{z:?}"
    );
    assert_eq!(z[0][1], 0.0); // a constant feature: std floored, no division by zero
    let back = norm
        .denormalize(&norm.normalize(&x).unwrap())
        .unwrap()
        .to_vec2::<f32>()
        .unwrap();
    assert!((back[1][0] - 5.0).abs() < 1e-5);
}

#[test]
fn the_range_normalizer_sends_the_data_into_minus_one_one() {
    let rows: Vec<[f32; 2]> = vec![[1.0, 10.0], [3.0, 10.0], [5.0, 10.0], [2.0, 10.0]];
    let norm = Normalizer::fit_range(rows.iter().map(|r| r.as_slice()), 2, 1e-3);
    let x = Tensor::new(&[[1.0f32, 10.0], [5.0, 10.0], [2.0, 10.0]], &Device::Cpu).unwrap();
    let z = norm.normalize(&x).unwrap().to_vec2::<f32>().unwrap();
    assert_eq!((z[0][0], z[1][0], z[2][0]), (-1.0, 1.0, -0.5), "{z:?}");
    assert_eq!(z[0][1], 0.0); // a constant feature: half-range floored
    let empty = Normalizer::fit_range(std::iter::empty(), 2, 1e-3);
    assert!(empty.normalize(&x).unwrap().to_vec2::<f32>().unwrap()[0][0].is_finite());
}

#[test]
fn conv1d_matches_candle_forward_and_finite_differences_backward_for_batches() {
    let device = Device::Cpu;
    let mut p = Params::new(4, &device);
    let x = p.uniform("x", &[3, 5, 7], 1.0).unwrap();
    let w = p.uniform("w", &[8, 5, 3], 0.5).unwrap();
    let b = p.uniform("b", &[8], 0.5).unwrap();
    let probe = p.uniform("probe", &[3, 8, 7], 1.0).unwrap();
    let ours = subdiff_nn::conv1d(&x, &w, Some(&b), 1).unwrap();
    let candle = x
        .conv1d(&w, 1, 1, 1, 1)
        .unwrap()
        .broadcast_add(&b.reshape((1, 8, 1)).unwrap())
        .unwrap();
    let gap = max_gap(&ours, &candle);
    assert!(gap < 1e-5, "{gap}");

    let var = p.get("w").unwrap().clone();
    let loss = || {
        (subdiff_nn::conv1d(&x, var.as_tensor(), Some(&b), 1).unwrap() * &probe)
            .unwrap()
            .sum_all()
            .unwrap()
    };
    let grad = loss()
        .backward()
        .unwrap()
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
    for i in (0..original.len()).step_by(13) {
        let at = |delta: f32| {
            let mut v = original.clone();
            v[i] += delta;
            var.set(&Tensor::from_vec(v, (8, 5, 3), &device).unwrap())
                .unwrap();
            loss().to_scalar::<f32>().unwrap()
        };
        let numeric = (at(1e-2) - at(-1e-2)) / 2e-2;
        at(0.0);
        assert!(
            (grad[i] - numeric).abs() < 1e-2 * numeric.abs().max(1.0),
            "w[{i}]: {} vs {numeric}",
            grad[i]
        );
    }
}

/// Uniform values in [−scale, scale] from a seeded stream.
fn seeded(shape: &[usize], seed: u64, scale: f32) -> Tensor {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let n: usize = shape.iter().product();
    let values: Vec<f32> = (0..n).map(|_| rng.random_range(-scale..scale)).collect();
    Tensor::from_vec(values, shape, &Device::Cpu).unwrap()
}

fn max_difference(a: &Tensor, b: &Tensor) -> f32 {
    (a - b)
        .unwrap()
        .abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_scalar()
        .unwrap()
}

#[test]
fn fused_group_norm_matches_candle_nn_forward_and_backward() {
    let (batch, channels, length, groups) = (3, 8, 5, 4);
    let x = Var::from_tensor(&seeded(&[batch, channels, length], 1, 2.0)).unwrap();
    let w = Var::from_tensor(&seeded(&[channels], 2, 1.5)).unwrap();
    let b = Var::from_tensor(&seeded(&[channels], 3, 1.0)).unwrap();
    let probe = seeded(&[batch, channels, length], 4, 1.0);
    let ours = subdiff_nn::group_norm(&x, &w, &b, groups, 1e-5).unwrap();
    let reference = candle_nn::GroupNorm::new(
        w.as_tensor().clone(),
        b.as_tensor().clone(),
        channels,
        groups,
        1e-5,
    )
    .unwrap();
    let theirs = candle_core::Module::forward(&reference, x.as_tensor()).unwrap();
    assert!(max_difference(&ours, &theirs) < 1e-5);
    let ours = (ours * &probe)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    let theirs = (theirs * &probe)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    for (name, var) in [("x", &x), ("weight", &w), ("bias", &b)] {
        let (a, b) = (ours.get(var).unwrap(), theirs.get(var).unwrap());
        assert!(max_difference(a, b) < 1e-4, "d{name}: {a} vs {b}");
    }
    // A transposed (non-contiguous) input gives the same values as its contiguous copy.
    let t = seeded(&[batch, length, channels], 5, 1.0)
        .transpose(1, 2)
        .unwrap();
    let (a, b) = (
        subdiff_nn::group_norm(&t, &w, &b, groups, 1e-5).unwrap(),
        subdiff_nn::group_norm(&t.contiguous().unwrap(), &w, &b, groups, 1e-5).unwrap(),
    );
    assert_eq!(max_difference(&a, &b), 0.0);
    assert!(matches!(
        subdiff_nn::group_norm(x.as_tensor(), &w, &b, 3, 1e-5),
        Err(NnError::Shape(_))
    ));
}

#[test]
fn fused_mish_gradient_matches_finite_differences() {
    let x = Var::from_tensor(&seeded(&[64], 6, 6.0)).unwrap();
    let probe = seeded(&[64], 7, 1.0);
    let loss = |x: &Tensor| (mish(x).unwrap() * &probe).unwrap().sum_all().unwrap();
    let grads = loss(x.as_tensor()).backward().unwrap();
    let analytic = grads.get(&x).unwrap().to_vec1::<f32>().unwrap();
    let values = x.as_tensor().to_vec1::<f32>().unwrap();
    let probe = probe.to_vec1::<f32>().unwrap();
    let f = |v: f64| v * v.exp().ln_1p().tanh();
    for (i, (&v, &p)) in values.iter().zip(&probe).enumerate() {
        let h = 1e-4;
        let (v, p) = (v as f64, p as f64);
        let numeric = p * (f(v + h) - f(v - h)) / (2.0 * h);
        assert!(
            (analytic[i] as f64 - numeric).abs() < 1e-4,
            "x = {v}: {} vs {numeric}",
            analytic[i]
        );
    }
}

#[test]
fn checkpoints_carry_their_origin_and_refuse_another() {
    let device = Device::Cpu;
    let dir = tempfile::tempdir().unwrap();
    let t = Tensor::new(&[1.0f32], &device).unwrap();
    let rope = Origin::new("rope", Some("abc123"));
    let save = |origin: Option<&Origin>| {
        checkpoint::save(
            dir.path(),
            "toy",
            1,
            toml::Table::new(),
            origin,
            &[("a".into(), t.clone())],
        )
        .unwrap()
    };
    save(Some(&rope));
    let loaded = checkpoint::load(dir.path(), "toy", &device).unwrap();
    assert_eq!(loaded.origin.as_ref(), Some(&rope));
    assert_eq!(checkpoint::origin(dir.path()).unwrap(), Some(rope.clone()));
    assert!(loaded.ensure_origin(dir.path(), &rope).is_ok());
    // Another task, or another simulation model, is refused with the folder named.
    let err = loaded
        .ensure_origin(dir.path(), &Origin::new("notebook", Some("abc123")))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("made for the `rope` task, not `notebook`"),
        "{err}"
    );
    assert!(err.contains(&dir.path().display().to_string()), "{err}");
    let err = rope.mismatch(&Origin::new("rope", Some("def456"))).unwrap();
    assert!(err.contains("made on another rope model"), "{err}");
    // An unknown fingerprint on either side is not a mismatch.
    assert_eq!(rope.mismatch(&Origin::new("rope", None)), None);

    // A checkpoint saved without an origin gets one by migration, once.
    save(None);
    assert_eq!(checkpoint::origin(dir.path()).unwrap(), None);
    checkpoint::set_origin(dir.path(), &rope).unwrap();
    assert_eq!(checkpoint::origin(dir.path()).unwrap(), Some(rope.clone()));
    checkpoint::set_origin(dir.path(), &rope).unwrap();
    let err = checkpoint::set_origin(dir.path(), &Origin::new("notebook", None)).unwrap_err();
    assert!(
        err.to_string().contains("already records another origin"),
        "{err}"
    );
    let loaded = checkpoint::load(dir.path(), "toy", &device).unwrap();
    assert_eq!(loaded.tensors["a"].to_vec1::<f32>().unwrap(), [1.0]);
}

/// The committed reference of `benches/peer/unet_reference.py`: `torch.optim.AdamW`'s steps.
fn adamw_reference() -> std::collections::HashMap<String, Tensor> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/adamw_reference.safetensors"
    );
    candle_core::safetensors::load(path, &Device::Cpu).expect("the committed reference")
}

/// The reference's parameters `a` and `b` at their initial values.
fn reference_params(reference: &std::collections::HashMap<String, Tensor>) -> Params {
    let mut params = Params::new(0, &Device::Cpu);
    for name in ["a", "b"] {
        let initial = &reference[&format!("{name}.initial")];
        params.uniform(name, initial.dims(), 1.0).unwrap();
        params.get(name).unwrap().set(initial).unwrap();
    }
    params
}

/// A loss whose gradient with respect to each parameter is the reference's gradient of `step`.
fn with_gradients(
    params: &Params,
    reference: &std::collections::HashMap<String, Tensor>,
    step: usize,
) -> candle_core::backprop::GradStore {
    let term = |name: &str| {
        let grad = &reference[&format!("{name}.grad{step}")];
        let p = params.get(name).unwrap().as_tensor().clone();
        (p * grad).unwrap().sum_all().unwrap()
    };
    (term("a") + term("b")).unwrap().backward().unwrap()
}

#[test]
fn adamw_follows_pytorchs_adamw_step_by_step() {
    let reference = adamw_reference();
    let hyper = reference["hyper"].to_vec1::<f32>().unwrap();
    let config = AdamWConfig {
        learning_rate: hyper[0] as f64,
        beta1: hyper[1] as f64,
        beta2: hyper[2] as f64,
        epsilon: hyper[3] as f64,
        weight_decay: hyper[4] as f64,
    };
    let params = reference_params(&reference);
    let mut adam = AdamW::new(config, &params).unwrap();
    for step in 0..4 {
        adam.step(&params, &with_gradients(&params, &reference, step))
            .unwrap();
        for name in ["a", "b"] {
            let ours = params.get(name).unwrap().as_tensor().flatten_all().unwrap();
            let theirs = reference[&format!("{name}.after{step}")]
                .flatten_all()
                .unwrap();
            let gap = max_gap(&ours, &theirs);
            // The same update in another order of f32 operations (PyTorch lerps the first
            // moment and divides by √v / √(1 − β₂ᵗ)): a few ulps of values below 1.
            assert!(gap < 1e-6, "step {step}, {name}: differs by {gap}");
        }
    }
}

#[test]
fn the_fused_adamw_is_bit_identical_to_candles_composition_of_it() {
    let reference = adamw_reference();
    let config = AdamWConfig {
        learning_rate: 0.01,
        weight_decay: 0.1,
        ..Default::default()
    };
    let fused = reference_params(&reference);
    let mut adam = AdamW::new(config.clone(), &fused).unwrap();
    let composed = reference_params(&reference);
    let zeros = |name: &str| {
        composed
            .get(name)
            .unwrap()
            .as_tensor()
            .zeros_like()
            .unwrap()
    };
    let mut moments: Vec<(Tensor, Tensor)> = ["a", "b"].map(|n| (zeros(n), zeros(n))).into();
    for step in 0..4 {
        adam.step(&fused, &with_gradients(&fused, &reference, step))
            .unwrap();
        let t = step as i32 + 1;
        let (c1, c2) = (
            1.0 / (1.0 - config.beta1.powi(t)),
            1.0 / (1.0 - config.beta2.powi(t)),
        );
        for (name, (m, v)) in ["a", "b"].into_iter().zip(&mut moments) {
            let g = &reference[&format!("{name}.grad{step}")];
            let var = composed.get(name).unwrap();
            *m = ((&*m * config.beta1).unwrap() + (g * (1.0 - config.beta1)).unwrap()).unwrap();
            *v = ((&*v * config.beta2).unwrap()
                + (g.sqr().unwrap() * (1.0 - config.beta2)).unwrap())
            .unwrap();
            let update = ((&*m * c1).unwrap()
                / ((&*v * c2).unwrap().sqrt().unwrap() + config.epsilon).unwrap())
            .unwrap();
            let decayed =
                (var.as_tensor() * (1.0 - config.learning_rate * config.weight_decay)).unwrap();
            var.set(&(decayed - (update * config.learning_rate).unwrap()).unwrap())
                .unwrap();
            let bits = |p: &Params| {
                let values = p.get(name).unwrap().as_tensor().flatten_all().unwrap();
                values
                    .to_vec1::<f32>()
                    .unwrap()
                    .iter()
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&fused), bits(&composed), "step {step}, {name}");
        }
    }
}

#[test]
fn fused_linear_matches_candles_composition_and_keeps_its_bits_on_any_thread_count() {
    // 5,000 rows: two full chunks of the gradient's sums and a partial one.
    let (x, w, b) = (
        seeded(&[5000, 7], 21, 1.0),
        seeded(&[5, 7], 22, 0.5),
        seeded(&[5], 23, 0.5),
    );
    let g = seeded(&[5000, 5], 24, 1.0);
    let run = |threads: usize, fused: bool| {
        on_threads(threads, || {
            let vars = [&x, &w, &b].map(|t| Var::from_tensor(t).unwrap());
            let [xv, wv, bv] = &vars;
            let y = if fused {
                subdiff_nn::linear(xv.as_tensor(), wv.as_tensor(), bv.as_tensor()).unwrap()
            } else {
                let product = xv.as_tensor().matmul(&wv.as_tensor().t().unwrap());
                product.unwrap().broadcast_add(bv.as_tensor()).unwrap()
            };
            let grads = (&y * &g).unwrap().sum_all().unwrap().backward().unwrap();
            let mut out = vec![y];
            out.extend(
                vars.iter()
                    .map(|v| grads.get(v.as_tensor()).unwrap().clone()),
            );
            out
        })
    };
    let (fused, composed) = (run(1, true), run(1, false));
    for (name, (a, b)) in ["y", "dx", "dW", "db"]
        .iter()
        .zip(fused.iter().zip(&composed))
    {
        let gap = max_gap(a, b);
        assert!(gap < 2e-4, "{name}: {gap}");
    }
    let bits = |ts: &[Tensor]| -> Vec<Vec<f32>> {
        ts.iter()
            .map(|t| t.flatten_all().unwrap().to_vec1::<f32>().unwrap())
            .collect()
    };
    assert_eq!(bits(&fused), bits(&run(3, true)), "1 thread against 3");
    // A weight of the wrong width is an error, not a panic.
    assert!(subdiff_nn::linear(&x, &seeded(&[5, 6], 1, 1.0), &b).is_err());
}

#[test]
fn group_max_matches_candles_max_and_sends_a_tie_to_the_first_member() {
    let x = Var::from_tensor(&seeded(&[6, 4, 3], 31, 1.0)).unwrap();
    let g = seeded(&[6, 3], 32, 1.0);
    let y = subdiff_nn::group_max(x.as_tensor()).unwrap();
    let expected = x.as_tensor().max(1).unwrap();
    assert_eq!(max_gap(&y, &expected), 0.0);
    let ours = (&y * &g).unwrap().sum_all().unwrap().backward().unwrap();
    let theirs = (&expected * &g)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    let (ours, theirs) = (ours.get(x.as_tensor()), theirs.get(x.as_tensor()));
    assert_eq!(max_gap(ours.unwrap(), theirs.unwrap()), 0.0);
    // Two equal largest members: the gradient goes to the first alone.
    let tied = Tensor::new(&[[[1f32], [3.0], [3.0]]], &Device::Cpu).unwrap();
    let tied = Var::from_tensor(&tied).unwrap();
    let tied_y = subdiff_nn::group_max(tied.as_tensor()).unwrap();
    let grads = tied_y.sum_all().unwrap().backward().unwrap();
    let dx = grads.get(tied.as_tensor()).unwrap();
    assert_eq!(
        dx.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
        [0.0, 1.0, 0.0]
    );
}

#[test]
fn fused_group_norm_and_mish_keep_their_bits_on_any_thread_count() {
    // 40,000 elements: several of Mish's parallel chunks, 20 groups of GroupNorm.
    let x = seeded(&[5, 8, 1000], 41, 2.0);
    let (w, b) = (seeded(&[8], 42, 1.0), seeded(&[8], 43, 1.0));
    let g = seeded(&[5, 8, 1000], 44, 1.0);
    let run = |threads: usize| {
        on_threads(threads, || {
            let vars = [&x, &w, &b].map(|t| Var::from_tensor(t).unwrap());
            let [xv, wv, bv] = &vars;
            let normed =
                subdiff_nn::group_norm(xv.as_tensor(), wv.as_tensor(), bv.as_tensor(), 4, 1e-5);
            let y = mish(&normed.unwrap()).unwrap();
            let grads = (&y * &g).unwrap().sum_all().unwrap().backward().unwrap();
            let mut out = vec![y];
            out.extend(
                vars.iter()
                    .map(|v| grads.get(v.as_tensor()).unwrap().clone()),
            );
            out.iter()
                .map(|t| t.flatten_all().unwrap().to_vec1::<f32>().unwrap())
                .collect::<Vec<_>>()
        })
    };
    assert_eq!(run(1), run(3));
}

/// A trainer that counts its steps: what `Trainer::open` needs and nothing more.
struct Counter {
    budget: u64,
    steps: u64,
}

impl subdiff_nn::Trainer for Counter {
    type Data = ();
    type Config = u64;
    type Error = subdiff_nn::NnError;

    fn start(budget: &u64, (): (), _: &Device) -> subdiff_nn::Result<Self> {
        Ok(Self {
            budget: *budget,
            steps: 0,
        })
    }

    fn resume(dir: &std::path::Path, (): (), device: &Device) -> subdiff_nn::Result<Self> {
        let saved = checkpoint::load(dir, "counter", device)?;
        Ok(Self {
            budget: saved.step,
            steps: saved.step,
        })
    }

    fn config(&self) -> &u64 {
        &self.budget
    }

    fn budget(budget: &u64) -> u64 {
        *budget
    }

    fn with_budget(_: &u64, steps: u64) -> u64 {
        steps
    }

    fn steps(&self) -> u64 {
        self.steps
    }

    fn step(&mut self) -> subdiff_nn::Result<f32> {
        self.steps += 1;
        Ok(0.0)
    }

    fn save(&self, dir: &std::path::Path) -> subdiff_nn::Result<()> {
        let t = Tensor::new(&[self.steps as f32], &Device::Cpu)?;
        checkpoint::save(
            dir,
            "counter",
            self.steps,
            toml::Table::new(),
            None,
            &[("n".into(), t)],
        )
    }
}

#[test]
fn checkpoints_record_their_kernel_level_and_a_run_resumes_only_at_it() {
    use subdiff_nn::{KernelLevel, Trainer};
    let device = Device::Cpu;
    let (dir, export) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let here = KernelLevel::detect();
    let mut run = Counter::open(dir.path(), &3, (), &device).unwrap().0;
    run.step().unwrap();
    run.save(dir.path()).unwrap();
    let header_path = dir.path().join("checkpoint.toml");
    let header = std::fs::read_to_string(&header_path).unwrap();
    assert!(
        header.contains(&format!("kernels = \"{}\"", here.name())),
        "{header}"
    );
    assert_eq!(checkpoint::trained_at(dir.path()).unwrap(), Some(here));
    let (resumed, was) = Counter::open(dir.path(), &3, (), &device).unwrap();
    assert!(was && resumed.steps() == 1);

    // A run of another level is refused, named; a model of another level still loads, and an
    // export keeps the level it was trained at, not the exporter's.
    let other = KernelLevel::ALL.into_iter().find(|l| *l != here).unwrap();
    let moved = header.replace(here.name(), other.name());
    std::fs::write(&header_path, &moved).unwrap();
    let err = Counter::open(dir.path(), &3, (), &device)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains(other.name()) && err.contains(here.name()) && err.contains("another folder"),
        "{err}"
    );
    assert!(err.contains(&dir.path().display().to_string()), "{err}");
    assert_eq!(
        checkpoint::load(dir.path(), "counter", &device)
            .unwrap()
            .kernels,
        Some(other)
    );
    checkpoint::export(dir.path(), export.path(), "counter", |_| true).unwrap();
    assert_eq!(checkpoint::trained_at(export.path()).unwrap(), Some(other));

    // A checkpoint from before levels were recorded resumes anywhere; a bad level is named.
    let before: String = header
        .lines()
        .filter(|l| !l.starts_with("kernels"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&header_path, &before).unwrap();
    assert_eq!(checkpoint::trained_at(dir.path()).unwrap(), None);
    assert!(Counter::open(dir.path(), &3, (), &device).unwrap().1);
    std::fs::write(&header_path, header.replace(here.name(), "avx9000")).unwrap();
    let err = checkpoint::load(dir.path(), "counter", &device)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("checkpoint.toml") && err.contains("kernels") && err.contains("avx9000"),
        "{err}"
    );
}
