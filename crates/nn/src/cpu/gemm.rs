//! Matrix products through the `gemm` crate (candle's own CPU GEMM), on strided views so that
//! transposes cost nothing. Single-threaded: callers parallelise over independent work.
//!
//! The sum over k is split into blocks by a rule of this module, not the CPU's cache: `gemm`
//! 0.19 sizes the k blocks of its cache-blocked path from the L1 cache that the kernel reports
//! (512 at least: 512 on a 32 KiB 8-way L1, 1024 on a 48 KiB 12-way one at the AVX2 level), and
//! each block's partial sum rounds on its own, so one product had different last bits on two
//! CPUs of one SIMD level. Here every product that `gemm` would block is cut into the blocks it
//! takes at its floor of 512 and summed in order; `gemm` never splits a block again.

use gemm::Parallelism;

use crate::KernelLevel;

/// The longest k that `gemm` sums in one block whatever the cache: its floor.
const K_BLOCK: usize = 512;

/// A read-only matrix: element (i, j) at `data[i · row_stride + j · col_stride]`.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    /// The elements.
    pub data: &'a [f32],
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Distance between rows.
    pub row_stride: usize,
    /// Distance between columns.
    pub col_stride: usize,
}

impl<'a> View<'a> {
    /// A contiguous row-major `[rows, cols]` matrix.
    pub fn row_major(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self {
            data,
            rows,
            cols,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Self {
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
            ..self
        }
    }

    /// Panics unless every element lies inside `data` (the GEMM reads through raw pointers).
    fn check(&self) {
        if self.rows > 0 && self.cols > 0 {
            let last = (self.rows - 1) * self.row_stride + (self.cols - 1) * self.col_stride;
            assert!(
                last < self.data.len(),
                "matrix view [{}, {}] outside its {} elements",
                self.rows,
                self.cols,
                self.data.len()
            );
        }
    }
}

/// `dst = a · b`, or `dst += a · b` when `accumulate`; `dst` is row-major `[a.rows, b.cols]`.
pub fn matmul(dst: &mut [f32], a: View, b: View, accumulate: bool) {
    assert_eq!(a.cols, b.rows, "matmul: inner dimensions differ");
    assert_eq!(dst.len(), a.rows * b.cols, "matmul: output size");
    a.check();
    b.check();
    let (m, n, k) = (a.rows, b.cols, a.cols);
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst.fill(0.0);
        }
        return;
    }
    if k > K_BLOCK && cache_blocked(&a, &b) {
        // gemm's own split at its floor: ceil(k / 512) blocks of equal length, the last shorter.
        let block = k.div_ceil(k.div_ceil(K_BLOCK));
        for start in (0..k).step_by(block) {
            let len = block.min(k - start);
            let a_block = View {
                data: &a.data[start * a.col_stride..],
                cols: len,
                ..a
            };
            let b_block = View {
                data: &b.data[start * b.row_stride..],
                rows: len,
                ..b
            };
            product(dst, a_block, b_block, accumulate || start > 0);
        }
        return;
    }
    product(dst, a, b, accumulate);
}

/// Whether `gemm` 0.19 takes `dst = a · b` (`dst` row-major) to its cache-blocked path: not a
/// matrix-vector product, not its x86 kernels for an output of at most 256 elements with both
/// operands contiguous along k, not an output of at most 64 × 64 (whose k blocks are 512 long on
/// any CPU). Its own tests, in its order, after it transposes the product so that `dst` is
/// column-major.
fn cache_blocked(a: &View, b: &View) -> bool {
    let (m, n) = (a.rows, b.cols);
    // gemm transposes when dst's column stride (1) is below its row stride (n).
    let (m, n, dst_cs, dst_rs, lhs_cs, lhs_rs, rhs_cs, rhs_rs) = if n > 1 {
        let (b_rs, b_cs, a_rs, a_cs) = (b.row_stride, b.col_stride, a.row_stride, a.col_stride);
        (n, m, n, 1, b_rs, b_cs, a_rs, a_cs)
    } else {
        (
            m,
            n,
            1,
            1,
            a.col_stride,
            a.row_stride,
            b.col_stride,
            b.row_stride,
        )
    };
    // Its kernels for small outputs, at the x86 levels: k in blocks of 1024, whatever the cache.
    let horizontal = matches!(
        KernelLevel::detect(),
        KernelLevel::X86V3 | KernelLevel::X86V4
    ) && lhs_cs == 1
        && rhs_rs == 1
        && m * n <= 16 * 16;
    let vector = (n <= 1 && lhs_rs == 1 && dst_rs == 1)
        || (n <= 1 && lhs_cs == 1 && rhs_rs == 1)
        || (m <= 1 && rhs_cs == 1 && dst_cs == 1)
        || (m <= 1 && rhs_rs == 1 && lhs_cs == 1);
    !(horizontal || vector || (m <= 64 && n <= 64))
}

/// One call of `gemm` for `dst = a · b` (`+=` when `accumulate`), the views checked.
fn product(dst: &mut [f32], a: View, b: View, accumulate: bool) {
    let (m, n, k) = (a.rows, b.cols, a.cols);
    // SAFETY: the views were checked to lie inside their slices (a block's view lies inside
    // its matrix's), `dst` holds m × n elements with row stride n, and `dst` cannot alias `a`
    // or `b` (a `&mut` and two `&`).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a.col_stride as isize,
            a.row_stride as isize,
            b.data.as_ptr(),
            b.col_stride as isize,
            b.row_stride as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic `[rows, cols]` matrix of values in [-1, 1).
    fn matrix(rows: usize, cols: usize, seed: u32) -> Vec<f32> {
        (0..rows * cols)
            .map(|i| {
                let x = (i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) >> 8;
                x as f32 / (1 << 23) as f32 - 1.0
            })
            .collect()
    }

    #[test]
    fn a_long_cache_blocked_product_is_the_ordered_sum_of_its_blocks_of_at_most_512() {
        let (m, n) = (100, 128);
        for (k, blocks) in [(640, vec![320, 320]), (1280, vec![427, 427, 426])] {
            let (a, b) = (matrix(m, k, 1), matrix(k, n, 2));
            let (av, bv) = (View::row_major(&a, m, k), View::row_major(&b, k, n));
            assert!(cache_blocked(&av, &bv));
            let mut dst = vec![0.0; m * n];
            matmul(&mut dst, av, bv, false);

            // Each block is one gemm call of k <= 512, which gemm sums in one block on any CPU.
            let mut expected = vec![0.0; m * n];
            let mut start = 0;
            for len in blocks {
                let a_block = View {
                    data: &a[start..],
                    cols: len,
                    ..av
                };
                let b_block = View::row_major(&b[start * n..], len, n);
                product(&mut expected, a_block, b_block, start > 0);
                start += len;
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&dst), bits(&expected), "k = {k}");

            // And it is the product.
            for (i, j) in [(0, 0), (37, 91), (m - 1, n - 1)] {
                let exact: f64 = (0..k)
                    .map(|p| f64::from(a[i * k + p]) * f64::from(b[p * n + j]))
                    .sum();
                assert!(
                    (f64::from(dst[i * n + j]) - exact).abs() < 1e-3,
                    "({i}, {j})"
                );
            }
        }
    }

    #[test]
    fn products_that_gemm_blocks_alike_on_every_cpu_are_left_to_it() {
        let k = 700;
        let (a, b) = (matrix(40, k, 3), matrix(k, 30, 4));
        let (av, bv) = (View::row_major(&a, 40, k), View::row_major(&b, k, 30));
        // A 40 × 30 output: gemm's blocks of 512 then the rest, whatever the cache.
        assert!(!cache_blocked(&av, &bv));
        let (mut dst, mut once) = (vec![0.0; 40 * 30], vec![0.0; 40 * 30]);
        matmul(&mut dst, av, bv, false);
        product(&mut once, av, bv, false);
        assert_eq!(dst, once);
        // A matrix-vector product.
        let column = View::row_major(&b[..k], k, 1);
        assert!(!cache_blocked(&View::row_major(&a, 40, k), &column));
        // A larger output is blocked by the cache.
        let wide = matrix(k, 100, 5);
        assert!(cache_blocked(&av, &View::row_major(&wide, k, 100)));
    }
}
