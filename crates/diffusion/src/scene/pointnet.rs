//! The local scene encoder (Method 4.1): a PointNet++ over the object's point cloud with each
//! point's features (its signed distance to the scene). Each set-abstraction level picks
//! centres by farthest point sampling, groups each centre's neighbours by ball query, runs a
//! shared MLP (Linear + Mish) on every neighbour's position relative to its centre and its
//! features, and max-pools over the neighbours; a global level does the same over all the
//! remaining centres at once, giving one feature vector per cloud.

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};
use subdiff_nn::{Params, group_max, linear, mish};

use super::sampling::{ball_query, farthest_point_sampling};
use crate::error::{DiffusionError, Result};

/// One set-abstraction level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetAbstraction {
    /// Centres kept (by farthest point sampling).
    pub centers: usize,
    /// The ball query's radius, metres.
    pub radius: f32,
    /// Neighbours per centre.
    pub neighbours: usize,
    /// The shared MLP's widths.
    pub widths: Vec<usize>,
}

/// The encoder's levels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PointNetConfig {
    /// The set-abstraction levels, finest first.
    pub levels: Vec<SetAbstraction>,
    /// The global level's MLP widths; the last is the feature's size.
    pub global: Vec<usize>,
}

impl Default for PointNetConfig {
    fn default() -> Self {
        Self {
            levels: vec![
                SetAbstraction {
                    centers: 32,
                    radius: 0.08,
                    neighbours: 16,
                    widths: vec![16, 32],
                },
                SetAbstraction {
                    centers: 8,
                    radius: 0.2,
                    neighbours: 8,
                    widths: vec![32, 64],
                },
            ],
            global: vec![64, 32],
        }
    }
}

impl PointNetConfig {
    /// Checks the sizes.
    pub fn validate(&self) -> Result<()> {
        let widths = self
            .levels
            .iter()
            .flat_map(|l| &l.widths)
            .chain(&self.global);
        let bad_level = self.levels.iter().any(|l| {
            l.centers == 0
                || l.neighbours == 0
                || l.widths.is_empty()
                || !(l.radius.is_finite() && l.radius > 0.0)
        });
        let too_wide = widths
            .clone()
            .any(|&w| w == 0 || w > crate::UnetConfig::MAX_WIDTH);
        if self.global.is_empty() || bad_level || too_wide {
            return Err(DiffusionError::Config(format!(
                "PointNet++: levels need centres, neighbours, a positive radius and widths, the \
                 global level widths, each width in 1..={}: {self:?}",
                crate::UnetConfig::MAX_WIDTH
            )));
        }
        Ok(())
    }

    /// The feature's size.
    pub fn feature(&self) -> usize {
        self.global.last().copied().unwrap_or(0)
    }
}

/// A shared MLP: Linear + Mish layers on the last dimension.
struct Mlp(Vec<(Tensor, Tensor)>);

impl Mlp {
    fn new(params: &mut Params, name: &str, mut inputs: usize, widths: &[usize]) -> Result<Self> {
        let mut layers = Vec::new();
        for (i, &width) in widths.iter().enumerate() {
            layers.push(params.linear(&format!("{name}.{i}"), inputs, width)?);
            inputs = width;
        }
        Ok(Self(layers))
    }

    /// `x` `[rows, in]` ↦ `[rows, out]`.
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut x = x.clone();
        for (weight, bias) in &self.0 {
            x = mish(&linear(&x, weight, bias)?)?;
        }
        Ok(x)
    }
}

/// The local scene encoder.
pub struct PointNet {
    config: PointNetConfig,
    levels: Vec<Mlp>,
    global: Mlp,
}

impl PointNet {
    /// A fresh encoder for points with `features` values each, its parameters drawn from
    /// `params` under `prefix`.
    pub fn new(
        config: &PointNetConfig,
        features: usize,
        params: &mut Params,
        prefix: &str,
    ) -> Result<Self> {
        config.validate()?;
        let mut channels = features;
        let mut levels = Vec::new();
        for (i, level) in config.levels.iter().enumerate() {
            let name = format!("{prefix}.level{i}");
            levels.push(Mlp::new(params, &name, 3 + channels, &level.widths)?);
            channels = *level.widths.last().unwrap_or(&channels);
        }
        let global = Mlp::new(
            params,
            &format!("{prefix}.global"),
            3 + channels,
            &config.global,
        )?;
        Ok(Self {
            config: config.clone(),
            levels,
            global,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PointNetConfig {
        &self.config
    }

    /// The features `[B, feature]` of `clouds` (B clouds of N points each, metres) whose points
    /// carry `features` `[B, N, F]`.
    pub fn forward(&self, clouds: &[Vec<[f32; 3]>], features: &Tensor) -> Result<Tensor> {
        let (batch, n, _) = features.dims3()?;
        if clouds.len() != batch || clouds.iter().any(|c| c.len() != n) || n == 0 {
            return Err(DiffusionError::Shape(format!(
                "PointNet++: {} clouds for features of {batch} × {n} points",
                clouds.len()
            )));
        }
        let device = features.device().clone();
        let mut points = std::borrow::Cow::Borrowed(clouds);
        let mut feats = features.clone();
        for (level, mlp) in self.config.levels.iter().zip(&self.levels) {
            let (centers, groups) = group(&points, level);
            let m = centers[0].len();
            let grouped = gather(&points, &feats, &groups, &device)?;
            // Positions relative to their centre, then the MLP, then the max over neighbours.
            let k = level.neighbours;
            let inputs = relative(&grouped, &centers, &device)?;
            let out = mlp.forward(&inputs.flatten_to(2)?)?;
            let width = out.dim(1)?;
            feats = group_max(&out.reshape((batch * m, k, width))?)?.reshape((batch, m, width))?;
            points = std::borrow::Cow::Owned(centers);
        }
        let m = points[0].len();
        let xyz: Vec<f32> = points.iter().flatten().flatten().copied().collect();
        let xyz = Tensor::from_vec(xyz, (batch, m, 3), &device)?;
        let inputs = Tensor::cat(&[&xyz, &feats], 2)?;
        let width = inputs.dim(2)?;
        let out = self.global.forward(&inputs.reshape((batch * m, width))?)?;
        let feature = out.dim(1)?;
        Ok(group_max(&out.reshape((batch, m, feature))?)?)
    }
}

/// Per cloud: the centres' positions, and each centre's neighbours (indices into the cloud).
type Centres = Vec<Vec<[f32; 3]>>;

fn group(points: &[Vec<[f32; 3]>], level: &SetAbstraction) -> (Centres, Vec<Vec<Vec<usize>>>) {
    points
        .iter()
        .map(|cloud| {
            let chosen = farthest_point_sampling(cloud, level.centers);
            let centers: Vec<[f32; 3]> = chosen.iter().map(|&i| cloud[i]).collect();
            let groups = ball_query(cloud, &centers, level.radius, level.neighbours);
            (centers, groups)
        })
        .unzip()
}

/// Each neighbour's position and features: `[B, M, K, 3 + C]`.
fn gather(
    points: &[Vec<[f32; 3]>],
    feats: &Tensor,
    groups: &[Vec<Vec<usize>>],
    device: &Device,
) -> Result<Tensor> {
    let (batch, n, channels) = feats.dims3()?;
    let (m, k) = (groups[0].len(), groups[0].first().map_or(0, Vec::len));
    let index: Vec<u32> = groups
        .iter()
        .enumerate()
        .flat_map(|(b, g)| g.iter().flatten().map(move |&i| (b * n + i) as u32))
        .collect();
    let index = Tensor::from_vec(index, batch * m * k, device)?;
    let xyz: Vec<f32> = points.iter().flatten().flatten().copied().collect();
    let xyz = Tensor::from_vec(xyz, (batch * n, 3), device)?;
    let rows = Tensor::cat(&[&xyz, &feats.reshape((batch * n, channels))?], 1)?;
    Ok(rows
        .index_select(&index, 0)?
        .reshape((batch, m, k, 3 + channels))?)
}

/// `grouped` with each neighbour's position made relative to its centre.
fn relative(grouped: &Tensor, centers: &Centres, device: &Device) -> Result<Tensor> {
    let (batch, m, _, width) = grouped.dims4()?;
    let offsets: Vec<f32> = centers
        .iter()
        .flatten()
        .flat_map(|c| c.iter().copied().chain(std::iter::repeat_n(0.0, width - 3)))
        .collect();
    let offsets = Tensor::from_vec(offsets, (batch, m, 1, width), device)?;
    Ok(grouped.broadcast_sub(&offsets)?)
}
