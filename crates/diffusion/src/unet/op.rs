//! The U-Net as one candle op: forward and backward run [`Program`] on fixed chunks of the
//! batch in parallel, the tape kept inside the op between the two passes. The chunks do not
//! depend on the thread count, and each chunk's parameter gradient is summed in chunk order,
//! so the bits are the same whatever the number of threads.

use std::sync::{Arc, Mutex};

use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};
use rayon::prelude::*;

use subdiff_nn::cpu::contiguous_f32;

use super::layers::Weights;
use super::program::{Program, Tape};

/// Samples per chunk: enough rows for efficient GEMMs at the coarsest level (length 4), and
/// two chunks for the default batch of 32 on two cores.
const CHUNK: usize = 16;

/// One application of the network: (chains `[B, inputs, M]`, global `[B, G]`, flat parameters
/// `[P]`) ↦ ε̂ `[B, D, M]`.
pub(super) struct UnetOp {
    program: Arc<Program>,
    /// The diffusion step of each chain.
    steps: Vec<f32>,
    /// Each chunk's tape, from the forward pass.
    tapes: Mutex<Option<Vec<Tape>>>,
    /// The network's per-chunk gradient buffers, reused from step to step.
    gradients: Gradients,
}

/// Per-chunk parameter-gradient buffers kept across steps: fresh zeroed pages, read and
/// written by the accumulating backward passes, cost a page fault and a TLB shootdown on every
/// core per page, which took more time than the arithmetic.
pub(super) type Gradients = Arc<Mutex<Vec<Vec<f32>>>>;

impl UnetOp {
    pub fn new(program: Arc<Program>, steps: Vec<f32>, gradients: Gradients) -> Self {
        Self {
            program,
            steps,
            tapes: Mutex::new(None),
            gradients,
        }
    }
}

/// The forward pass on every chunk of the batch: the outputs `[B, D, M]` and the tapes.
pub(super) fn forward_chunks(
    program: &Program,
    weights: &Weights,
    chains: &[f32],
    global: &[f32],
    steps: &[f32],
    length: usize,
) -> (Vec<f32>, Vec<Tape>) {
    let (inputs, g, d) = (program.inputs, program.global_dim, program.state_dim);
    let results: Vec<(Vec<f32>, Tape)> = steps
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(i, steps)| {
            let (first, n) = (i * CHUNK, steps.len());
            program.forward(
                weights,
                &chains[first * inputs * length..][..n * inputs * length],
                &global[first * g..][..n * g],
                steps,
                length,
            )
        })
        .collect();
    let mut out = Vec::with_capacity(steps.len() * d * length);
    let mut tapes = Vec::with_capacity(results.len());
    for (y, tape) in results {
        out.extend_from_slice(&y);
        tapes.push(tape);
    }
    (out, tapes)
}

impl CustomOp3 for UnetOp {
    fn name(&self) -> &'static str {
        "subdiff-temporal-unet"
    }

    fn cpu_fwd(
        &self,
        chains: &CpuStorage,
        chains_layout: &Layout,
        global: &CpuStorage,
        global_layout: &Layout,
        params: &CpuStorage,
        params_layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (batch, _, length) = chains_layout.shape().dims3()?;
        let weights = self
            .program
            .weights(contiguous_f32(params, params_layout, "parameters")?);
        let (out, tapes) = forward_chunks(
            &self.program,
            &weights,
            contiguous_f32(chains, chains_layout, "chains")?,
            contiguous_f32(global, global_layout, "global conditioning")?,
            &self.steps,
            length,
        );
        *self.tapes.lock().expect("tapes lock") = Some(tapes);
        let shape = Shape::from((batch, self.program.state_dim, length));
        Ok((CpuStorage::F32(out), shape))
    }

    fn bwd(
        &self,
        chains: &Tensor,
        global: &Tensor,
        params: &Tensor,
        _: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (batch, inputs, length) = chains.dims3()?;
        let g = self.program.global_dim;
        let (storage, layout) = params.storage_and_layout();
        let candle_core::Storage::Cpu(storage) = &*storage else {
            candle_core::bail!("unet: parameters must be on the CPU");
        };
        let flat = contiguous_f32(storage, layout, "parameters")?;
        let p = &self.program.weights(flat)[..];
        let grad = grad.contiguous()?;
        let (dout, dout_layout) = grad.storage_and_layout();
        let candle_core::Storage::Cpu(dout) = &*dout else {
            candle_core::bail!("unet: gradients must be on the CPU");
        };
        let dout = contiguous_f32(dout, dout_layout, "output gradient")?;
        // A second backward pass through the same graph recomputes the tapes.
        let tapes = match self.tapes.lock().expect("tapes lock").take() {
            Some(tapes) => tapes,
            None => {
                let x = chains.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
                let gl = global.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
                forward_chunks(&self.program, p, &x, &gl, &self.steps, length).1
            }
        };
        let d = self.program.state_dim;
        let mut buffers = self.gradients.lock().expect("gradient buffers lock");
        let count = tapes.len().max(buffers.len());
        buffers.resize_with(count, Vec::new);
        let inputs_grads: Vec<_> = tapes
            .par_iter()
            .zip(buffers.par_iter_mut())
            .enumerate()
            .map(|(i, (tape, dparams))| {
                let first = i * CHUNK;
                let n = (batch - first).min(CHUNK);
                dparams.clear();
                dparams.resize(flat.len(), 0.0);
                self.program.backward(
                    p,
                    tape,
                    &dout[first * d * length..][..n * d * length],
                    dparams,
                )
            })
            .collect();
        let mut dchains = Vec::with_capacity(batch * inputs * length);
        let mut dglobal = Vec::with_capacity(batch * g);
        for dx in &inputs_grads {
            dchains.extend_from_slice(&dx.chains);
            dglobal.extend_from_slice(&dx.global);
        }
        // Σ over chunks in chunk order, parallel over the parameters, each element written
        // once (not accumulated into fresh zeroed pages).
        let chunks = &buffers[..tapes.len()];
        let mut dparams = vec![0f32; flat.len()];
        dparams
            .par_chunks_mut(1 << 14)
            .enumerate()
            .for_each(|(block, out)| {
                let start = block << 14;
                out.copy_from_slice(&chunks[0][start..start + out.len()]);
                for chunk in &chunks[1..] {
                    for (o, &v) in out.iter_mut().zip(&chunk[start..]) {
                        *o += v;
                    }
                }
            });
        let device = chains.device();
        Ok((
            Some(Tensor::from_vec(dchains, (batch, inputs, length), device)?),
            Some(Tensor::from_vec(dglobal, (batch, g), device)?),
            Some(Tensor::from_vec(dparams, flat.len(), device)?),
        ))
    }
}
