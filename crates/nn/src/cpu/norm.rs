//! Group normalisation on channels-last sequences: y = γ_c (x − μ) / √(σ² + ε) + β_c with μ and
//! σ² over every position of one sample and C/G consecutive channels. Statistics accumulate in
//! f64.

/// The shape of a group normalisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroupNorm {
    /// Channels (a multiple of `groups`).
    pub channels: usize,
    /// Groups.
    pub groups: usize,
    /// ε, added to the variance.
    pub epsilon: f64,
}

/// One group's mean and 1/σ, kept from the forward pass for the backward pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Statistics {
    /// μ.
    pub mean: f32,
    /// 1 / √(σ² + ε).
    pub rstd: f32,
}

impl GroupNorm {
    /// `y` for `x` `[samples · length, channels]`, and the statistics per (sample, group).
    pub fn forward(
        &self,
        x: &[f32],
        length: usize,
        gamma: &[f32],
        beta: &[f32],
        y: &mut [f32],
    ) -> Vec<Statistics> {
        let (c, width) = (self.channels, self.channels / self.groups);
        let mut stats = Vec::with_capacity(x.len() / (length * width).max(1));
        for (x, y) in x
            .chunks_exact(length * c)
            .zip(y.chunks_exact_mut(length * c))
        {
            for g in 0..self.groups {
                let first = g * width;
                let group = || x.chunks_exact(c).flat_map(|row| &row[first..first + width]);
                let n = (length * width) as f64;
                let mean = group().map(|&v| v as f64).sum::<f64>() / n;
                let variance = group().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
                let s = Statistics {
                    mean: mean as f32,
                    rstd: (1.0 / (variance + self.epsilon).sqrt()) as f32,
                };
                for (x, y) in x.chunks_exact(c).zip(y.chunks_exact_mut(c)) {
                    for i in first..first + width {
                        let scale = gamma[i] * s.rstd;
                        y[i] = x[i] * scale + (beta[i] - s.mean * scale);
                    }
                }
                stats.push(s);
            }
        }
        stats
    }

    /// Adds the gradients of the input, γ and β for `dy`.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &self,
        x: &[f32],
        length: usize,
        gamma: &[f32],
        stats: &[Statistics],
        dy: &[f32],
        dx: &mut [f32],
        dgamma: &mut [f32],
        dbeta: &mut [f32],
    ) {
        let (c, width) = (self.channels, self.channels / self.groups);
        let n = (length * width) as f64;
        let mut sums = vec![(0f64, 0f64); width];
        let samples = x
            .chunks_exact(length * c)
            .zip(dy.chunks_exact(length * c))
            .zip(dx.chunks_exact_mut(length * c));
        for (((x, dy), dx), stats) in samples.zip(stats.chunks_exact(self.groups)) {
            for (g, s) in stats.iter().enumerate() {
                let first = g * width;
                // Per channel: Σ dy and Σ dy · x̂.
                sums.fill((0.0, 0.0));
                for (x, dy) in x.chunks_exact(c).zip(dy.chunks_exact(c)) {
                    for (i, (sum_dy, sum_dyx)) in sums.iter_mut().enumerate() {
                        let x_hat = ((x[first + i] - s.mean) * s.rstd) as f64;
                        *sum_dy += dy[first + i] as f64;
                        *sum_dyx += dy[first + i] as f64 * x_hat;
                    }
                }
                // mean(g) and mean(g · x̂) over the group, g = dy · γ.
                let (mut sum_g, mut sum_gx) = (0f64, 0f64);
                for (i, &(sum_dy, sum_dyx)) in sums.iter().enumerate() {
                    dbeta[first + i] += sum_dy as f32;
                    dgamma[first + i] += sum_dyx as f32;
                    sum_g += sum_dy * gamma[first + i] as f64;
                    sum_gx += sum_dyx * gamma[first + i] as f64;
                }
                let (mean_g, mean_gx) = ((sum_g / n) as f32, (sum_gx / n) as f32);
                for ((x, dy), dx) in x
                    .chunks_exact(c)
                    .zip(dy.chunks_exact(c))
                    .zip(dx.chunks_exact_mut(c))
                {
                    for i in first..first + width {
                        let x_hat = (x[i] - s.mean) * s.rstd;
                        dx[i] += s.rstd * (dy[i] * gamma[i] - mean_g - x_hat * mean_gx);
                    }
                }
            }
        }
    }
}
