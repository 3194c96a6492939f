//! `conv3d` against PyTorch's `conv3d` on fixed inputs (the reference made once by
//! `benches/peer/conv3d_reference.py`, committed beside this test), forward and backward, and
//! its gradients against finite differences.

use std::collections::HashMap;

use candle_core::{Device, Tensor, Var};
use subdiff_nn::conv3d;

mod common;
use common::{max_gap, on_threads};

const REFERENCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/conv3d_reference.safetensors"
);

fn reference() -> HashMap<String, Tensor> {
    candle_core::safetensors::load(REFERENCE, &Device::Cpu).expect("the committed reference")
}

#[test]
fn conv3d_matches_pytorch_forward_and_backward() {
    let tensors = reference();
    for case in ["a", "b"] {
        let get = |name: &str| tensors[&format!("{case}.{name}")].clone();
        let geometry = get("geometry").to_vec1::<f32>().unwrap();
        let (stride, padding) = (geometry[0] as usize, geometry[1] as usize);
        let x = Var::from_tensor(&get("x")).unwrap();
        let w = Var::from_tensor(&get("weight")).unwrap();
        let b = Var::from_tensor(&get("bias")).unwrap();
        let y = conv3d(
            x.as_tensor(),
            w.as_tensor(),
            Some(b.as_tensor()),
            stride,
            padding,
        )
        .unwrap();
        let gap = max_gap(&y, &get("y"));
        assert!(gap < 1e-5, "case {case}: y differs by {gap}");
        let grads = (y * get("g"))
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        for (var, name) in [(&x, "dx"), (&w, "dweight"), (&b, "dbias")] {
            let gap = max_gap(grads.get(var.as_tensor()).unwrap(), &get(name));
            assert!(gap < 1e-4, "case {case}: {name} differs by {gap}");
        }
    }
}

#[test]
fn conv3d_gradients_match_finite_differences_and_bad_shapes_are_errors() {
    let tensors = reference();
    let (x, w, b, g) = ["a.x", "a.weight", "a.bias", "a.g"]
        .map(|n| tensors[n].clone())
        .into();
    let loss = |x: &Tensor, w: &Tensor| {
        (conv3d(x, w, Some(&b), 2, 1).unwrap() * &g)
            .unwrap()
            .sum_all()
            .unwrap()
    };
    let (xv, wv) = (Var::from_tensor(&x).unwrap(), Var::from_tensor(&w).unwrap());
    let grads = loss(xv.as_tensor(), wv.as_tensor()).backward().unwrap();
    for (input, var, is_x) in [(&x, &xv, true), (&w, &wv, false)] {
        let analytic = grads.get(var.as_tensor()).unwrap().flatten_all().unwrap();
        let analytic = analytic.to_vec1::<f32>().unwrap();
        let values = input.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        for i in (0..values.len()).step_by(values.len() / 23 + 1) {
            let at = |delta: f32| {
                let mut v = values.clone();
                v[i] += delta;
                let moved = Tensor::from_vec(v, input.shape(), &Device::Cpu).unwrap();
                let l = if is_x {
                    loss(&moved, &w)
                } else {
                    loss(&x, &moved)
                };
                f64::from(l.to_scalar::<f32>().unwrap())
            };
            let numeric = ((at(1e-2) - at(-1e-2)) / 2e-2) as f32;
            assert!(
                (analytic[i] - numeric).abs() < 1e-2 * numeric.abs().max(1.0),
                "{} [{i}]: {} against {numeric}",
                if is_x { "x" } else { "weight" },
                analytic[i]
            );
        }
    }
    // A kernel larger than the padded input, or a channel mismatch, is an error.
    let small = Tensor::zeros((1, 3, 1, 1, 1), candle_core::DType::F32, &Device::Cpu).unwrap();
    assert!(conv3d(&small, &w, Some(&b), 1, 0).is_err());
    let two = Tensor::zeros((1, 2, 5, 5, 5), candle_core::DType::F32, &Device::Cpu).unwrap();
    assert!(conv3d(&two, &w, Some(&b), 1, 1).is_err());
}

#[test]
fn conv3d_gives_the_same_bits_on_any_thread_count_and_without_a_bias() {
    // Seven samples: one chunk of the gradient's sums and a partial one.
    let device = Device::Cpu;
    let values = |n: usize, scale: f32| -> Vec<f32> {
        (0..n)
            .map(|i| ((i * 37 % 101) as f32 / 50.0 - 1.0) * scale)
            .collect()
    };
    let x = Tensor::from_vec(values(7 * 2 * 6 * 5 * 4, 1.0), (7, 2, 6, 5, 4), &device).unwrap();
    let w = Tensor::from_vec(values(3 * 2 * 27, 0.3), (3, 2, 3, 3, 3), &device).unwrap();
    let b = Tensor::new(&[0.1f32, -0.2, 0.3], &device).unwrap();
    let run = |threads: usize, bias: bool| {
        on_threads(threads, || {
            let (xv, wv, bv) = (
                Var::from_tensor(&x).unwrap(),
                Var::from_tensor(&w).unwrap(),
                Var::from_tensor(&b).unwrap(),
            );
            let bias = bias.then(|| bv.as_tensor());
            let y = conv3d(xv.as_tensor(), wv.as_tensor(), bias, 2, 1).unwrap();
            let grads = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
            let mut out = vec![y.flatten_all().unwrap().to_vec1::<f32>().unwrap()];
            for v in [&xv, &wv, &bv] {
                if let Some(g) = grads.get(v.as_tensor()) {
                    out.push(g.flatten_all().unwrap().to_vec1::<f32>().unwrap());
                }
            }
            out
        })
    };
    let one = run(1, true);
    assert_eq!(one.len(), 4, "gradients of x, the weight and the bias");
    assert_eq!(one, run(3, true), "1 thread against 3");
    // Without a bias: the same output less the bias, and no bias gradient to find.
    let unbiased = run(2, false);
    assert_eq!(unbiased.len(), 3);
    let outputs = one[0].len() / 7 / 3;
    for (i, (&with, &without)) in one[0].iter().zip(&unbiased[0]).enumerate() {
        let channel = i / outputs % 3;
        let bias = [0.1f32, -0.2, 0.3][channel];
        assert!(
            (with - bias - without).abs() < 1e-5,
            "[{i}] {with} − {bias} ≠ {without}"
        );
    }
}

#[test]
fn conv3d_leaves_out_the_gradient_of_an_input_that_needs_none() {
    let tensors = reference();
    let (x, w, b) = ["a.x", "a.weight", "a.bias"]
        .map(|n| tensors[n].clone())
        .into();
    let wv = Var::from_tensor(&w).unwrap();
    let y = conv3d(&x, wv.as_tensor(), Some(&b), 2, 1).unwrap();
    let grads = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
    assert!(grads.get(&x).is_none(), "a plain input has no gradient");
    // The weight's gradient is the one a tracked input gets.
    let xv = Var::from_tensor(&x).unwrap();
    let tracked = conv3d(xv.as_tensor(), wv.as_tensor(), Some(&b), 2, 1).unwrap();
    let both = tracked
        .sqr()
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    assert!(both.get(xv.as_tensor()).is_some());
    let (dw, dw_tracked) = (grads.get(wv.as_tensor()), both.get(wv.as_tensor()));
    assert_eq!(max_gap(dw.unwrap(), dw_tracked.unwrap()), 0.0);
}
