//! `Params`: named trainable tensors, created from a seeded stream (candle's CPU generator
//! cannot be seeded) and kept in name order (so that optimiser state and EMA weights pair by
//! name, and files come out the same).

use std::collections::BTreeMap;

use candle_core::{DType, Device, Tensor, Var};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{NnError, Result};

/// Named parameters and the seeded stream that initialises them. Cloning shares the
/// parameters (candle variables are reference-counted).
#[derive(Clone)]
pub struct Params {
    vars: BTreeMap<String, Var>,
    rng: ChaCha8Rng,
    device: Device,
    /// The most scalars the parameters may hold in all, if bounded.
    limit: Option<usize>,
}

impl Params {
    /// An empty store whose initialisations draw from `seed`.
    pub fn new(seed: u64, device: &Device) -> Self {
        Self {
            vars: BTreeMap::new(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            device: device.clone(),
            limit: None,
        }
    }

    /// The same store, refusing to create parameters beyond `limit` scalars in all: a model
    /// rebuilt to load a checkpoint needs no more than the checkpoint holds, so a corrupt
    /// config (a width of 10¹¹) is an error instead of an allocation that ends the process.
    pub fn with_limit(mut self, limit: usize) -> Self {
        self.limit = Some(limit);
        self
    }

    /// The scalars of `shape`, if the store has room for them.
    fn room_for(&self, name: &str, shape: &[usize]) -> Result<usize> {
        let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
        let total = count.and_then(|c| c.checked_add(self.count()));
        match (count, total, self.limit) {
            (Some(count), Some(total), limit) if limit.is_none_or(|l| total <= l) => Ok(count),
            _ => Err(NnError::Shape(format!(
                "parameter `{name}` of shape {shape:?} would exceed the {} scalars the model \
                 may hold",
                self.limit
                    .map_or("addressable".to_string(), |l| l.to_string())
            ))),
        }
    }

    /// A new parameter `name` of `shape`, uniform in ±`bound` (f32).
    pub fn uniform(&mut self, name: &str, shape: &[usize], bound: f64) -> Result<Tensor> {
        let count = self.room_for(name, shape)?;
        let values: Vec<f32> = (0..count)
            .map(|_| self.rng.random_range(-bound..=bound) as f32)
            .collect();
        self.insert(name, Tensor::from_vec(values, shape, &self.device)?)
    }

    /// A new parameter `name` filled with `value`.
    pub fn constant(&mut self, name: &str, shape: &[usize], value: f32) -> Result<Tensor> {
        self.room_for(name, shape)?;
        self.insert(name, Tensor::full(value, shape, &self.device)?)
    }

    /// The weight `[out, in]` and bias `[out]` of a linear layer, initialised like PyTorch's
    /// (uniform in ±1/√in).
    pub fn linear(
        &mut self,
        name: &str,
        inputs: usize,
        outputs: usize,
    ) -> Result<(Tensor, Tensor)> {
        let bound = 1.0 / (inputs as f64).sqrt();
        let weight = self.uniform(&format!("{name}.weight"), &[outputs, inputs], bound)?;
        let bias = self.uniform(&format!("{name}.bias"), &[outputs], bound)?;
        Ok((weight, bias))
    }

    fn insert(&mut self, name: &str, tensor: Tensor) -> Result<Tensor> {
        let var = Var::from_tensor(&tensor.to_dtype(DType::F32)?)?;
        let view = var.as_tensor().clone();
        assert!(
            self.vars.insert(name.to_string(), var).is_none(),
            "parameter {name} defined twice"
        );
        Ok(view)
    }

    /// The parameters in name order.
    pub fn vars(&self) -> impl Iterator<Item = (&str, &Var)> {
        self.vars.iter().map(|(n, v)| (n.as_str(), v))
    }

    /// The parameter `name`.
    pub fn get(&self, name: &str) -> Option<&Var> {
        self.vars.get(name)
    }

    /// Every parameter's values, flattened, in name order (to compare two models).
    pub fn flat_values(&self) -> Result<Vec<f32>> {
        let mut values = Vec::with_capacity(self.count());
        for var in self.vars.values() {
            values.extend(var.as_tensor().flatten_all()?.to_vec1::<f32>()?);
        }
        Ok(values)
    }

    /// The number of scalar parameters.
    pub fn count(&self) -> usize {
        self.vars.values().map(|v| v.as_tensor().elem_count()).sum()
    }

    /// Sets every parameter `name` from `tensors["{prefix}{name}"]`; the problem, if one is
    /// missing or of another shape.
    pub fn load(
        &self,
        tensors: &std::collections::BTreeMap<String, Tensor>,
        prefix: &str,
    ) -> Result<()> {
        for (name, var) in &self.vars {
            let key = format!("{prefix}{name}");
            let saved = tensors.get(&key).ok_or_else(|| NnError::missing(&key))?;
            NnError::check_shape(&key, saved.dims(), var.as_tensor().dims())?;
            var.set(saved).map_err(|e| NnError::malformed(&key, e))?;
        }
        Ok(())
    }

    /// The device the parameters live on.
    pub fn device(&self) -> &Device {
        &self.device
    }
}
