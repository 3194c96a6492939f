//! `Mlp`: a stack of linear layers with Mish between them (none after the last), its
//! parameters drawn from a [`Params`] under stable names: `{prefix}hidden{i}` for the hidden
//! layers and `{prefix}{output}` for the last.

use candle_core::Tensor;

use crate::activation::mish;
use crate::error::Result;
use crate::params::Params;

/// A multilayer perceptron (Linear + Mish per hidden layer, then Linear).
#[derive(Clone)]
pub struct Mlp {
    layers: Vec<(Tensor, Tensor)>,
}

impl Mlp {
    /// Creates its layers in `params`: `inputs` features, a hidden layer per entry of `hidden`
    /// (its width), and `outputs` features out of the layer named `{prefix}{output}`.
    pub fn new(
        params: &mut Params,
        prefix: &str,
        inputs: usize,
        hidden: &[usize],
        output: &str,
        outputs: usize,
    ) -> Result<Self> {
        let mut layers = Vec::with_capacity(hidden.len() + 1);
        let mut width = inputs;
        for (i, &h) in hidden.iter().enumerate() {
            layers.push(params.linear(&format!("{prefix}hidden{i}"), width, h)?);
            width = h;
        }
        layers.push(params.linear(&format!("{prefix}{output}"), width, outputs)?);
        Ok(Self { layers })
    }

    /// `[N, outputs]` for inputs `x` `[N, inputs]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let last = self.layers.len() - 1;
        let mut x = x.clone();
        for (i, (w, bias)) in self.layers.iter().enumerate() {
            x = x.matmul(&w.t()?)?.broadcast_add(bias)?;
            if i < last {
                x = mish(&x)?;
            }
        }
        Ok(x)
    }
}

#[cfg(test)]
mod tests {
    use candle_core::Device;

    use super::*;

    #[test]
    fn layers_are_named_and_shaped_and_mish_sits_between_them() {
        let mut params = Params::new(0, &Device::Cpu);
        let mlp = Mlp::new(&mut params, "inv.", 4, &[8, 6], "out", 2).unwrap();
        let names: Vec<&str> = params.vars().map(|(n, _)| n).collect();
        assert_eq!(
            names,
            [
                "inv.hidden0.bias",
                "inv.hidden0.weight",
                "inv.hidden1.bias",
                "inv.hidden1.weight",
                "inv.out.bias",
                "inv.out.weight"
            ]
        );
        assert_eq!(params.count(), 4 * 8 + 8 + 8 * 6 + 6 + 6 * 2 + 2);
        let x = Tensor::ones((3, 4), candle_core::DType::F32, &Device::Cpu).unwrap();
        let y = mlp.forward(&x).unwrap();
        assert_eq!(y.dims(), [3, 2]);
        // By hand: the same layers with Mish between them.
        let layer = |x: &Tensor, name: &str| {
            let w = params.get(&format!("inv.{name}.weight")).unwrap();
            let b = params.get(&format!("inv.{name}.bias")).unwrap();
            x.matmul(&w.as_tensor().t().unwrap())
                .unwrap()
                .broadcast_add(b.as_tensor())
                .unwrap()
        };
        let h = mish(&layer(&x, "hidden0")).unwrap();
        let h = mish(&layer(&h, "hidden1")).unwrap();
        let expected = layer(&h, "out");
        let diff = (y - expected).unwrap().abs().unwrap().max_all().unwrap();
        assert!(diff.to_scalar::<f32>().unwrap() < 1e-6);
    }
}
