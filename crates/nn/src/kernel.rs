//! Access to the CPU buffers of candle tensors, for the fused ops.

use candle_core::backend::BackendStorage;
use candle_core::{CpuStorage, Layout};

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
