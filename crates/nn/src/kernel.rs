//! Access to the CPU buffers of candle tensors, for the fused ops.

use candle_core::backend::BackendStorage;
use candle_core::{CpuStorage, Layout, Shape, Tensor};

/// The f32 values of a contiguous tensor's CPU storage, for ops written against candle's
/// storage (`CustomOp`s); `op` names the op in the error.
pub fn contiguous_f32<'a>(
    storage: &'a CpuStorage,
    layout: &Layout,
    op: &str,
) -> candle_core::Result<&'a [f32]> {
    let CpuStorage::F32(values) = storage else {
        candle_core::bail!("{op}: expected f32, got {:?}", storage.dtype());
    };
    let Some((start, end)) = layout.contiguous_offsets() else {
        candle_core::bail!("{op}: expected a contiguous tensor");
    };
    Ok(&values[start..end])
}

/// Fails unless the two layouts have one shape.
pub(crate) fn same_shape(a: &Layout, b: &Layout, op: &str) -> candle_core::Result<()> {
    if a.shape() != b.shape() {
        candle_core::bail!("{op}: shapes {:?} and {:?} differ", a.shape(), b.shape());
    }
    Ok(())
}

/// A fused op's packed gradient `[dx, dW, db]` (flattened, one buffer) split into the three,
/// each in its input's shape: what a `CustomOp3::bwd` over (x, W, b) returns.
pub(crate) fn unpack_gradients(
    packed: &Tensor,
    x: &Tensor,
    weight: &Tensor,
    bias: &Tensor,
) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
    let (n_x, n_w) = (x.elem_count(), weight.elem_count());
    let dx = packed.narrow(0, 0, n_x)?.reshape(x.shape())?;
    let dw = packed.narrow(0, n_x, n_w)?.reshape(weight.shape())?;
    let db = packed
        .narrow(0, n_x + n_w, bias.elem_count())?
        .reshape(bias.shape())?;
    Ok((Some(dx), Some(dw), Some(db)))
}

/// `dx` followed by the parameters' gradients summed over fixed chunks of the batch, in chunk
/// order (the same bits whatever the thread count that made them): a packed gradient for
/// [`unpack_gradients`].
pub(crate) fn pack_gradients(dx: Vec<f32>, chunk_sums: &[Vec<f32>]) -> (CpuStorage, Shape) {
    let mut packed = dx;
    let start = packed.len();
    packed.resize(start + chunk_sums.first().map_or(0, Vec::len), 0.0);
    for sums in chunk_sums {
        packed[start..]
            .iter_mut()
            .zip(sums)
            .for_each(|(t, s)| *t += s);
    }
    let len = packed.len();
    (CpuStorage::F32(packed), Shape::from(len))
}
