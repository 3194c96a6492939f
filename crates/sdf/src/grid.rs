//! `VoxelGrid`: a scene's signed distance sampled on a regular grid of nodes, queried by
//! trilinear interpolation (values and analytic gradients).
//!
//! Nodes sit at `min + resolution · (i, j, k)`, `dims` per axis, covering at least the
//! requested bounds. A query outside the grid returns the value at the nearest point of the
//! grid plus the distance to it (an upper bound that keeps growing away from the grid).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::SignedDistance;
use crate::error::{Result, SdfError};

/// Where and how finely to sample a grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridSpec {
    /// The lower corner, metres.
    pub min: [f64; 3],
    /// The upper corner, metres (rounded up to a whole number of voxels).
    pub max: [f64; 3],
    /// The edge of a voxel, metres. Halving it divides the interpolation error by about four
    /// in smooth regions and multiplies the memory by eight.
    pub resolution: f64,
}

/// A signed distance sampled on a regular grid.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelGrid {
    min: [f64; 3],
    resolution: f64,
    dims: [usize; 3],
    values: Vec<f64>,
}

impl VoxelGrid {
    /// Samples `field` at every node of `spec` (in parallel; the result does not depend on the
    /// thread count).
    pub fn from_field(field: &(impl SignedDistance + Sync), spec: &GridSpec) -> Result<Self> {
        let invalid = |problem: String| SdfError::Invalid {
            what: "grid".into(),
            problem,
        };
        if !(spec.resolution.is_finite() && spec.resolution > 0.0) {
            return Err(invalid(format!(
                "resolution must be positive, got {}",
                spec.resolution
            )));
        }
        let mut dims = [0; 3];
        for (axis, dim) in dims.iter_mut().enumerate() {
            let extent = spec.max[axis] - spec.min[axis];
            if !(extent.is_finite() && extent > 0.0 && spec.min[axis].is_finite()) {
                return Err(invalid(format!(
                    "bounds must be finite with min < max on axis {axis}"
                )));
            }
            *dim = (extent / spec.resolution - 1e-9).ceil() as usize + 1;
        }
        let nodes = dims[0] * dims[1] * dims[2];
        if nodes > 1 << 28 {
            return Err(invalid(format!(
                "{nodes} nodes is too many; coarsen the resolution"
            )));
        }
        let mut values = vec![0.0; nodes];
        let (min, resolution) = (spec.min, spec.resolution);
        values
            .par_chunks_mut(dims[1] * dims[2])
            .enumerate()
            .for_each(|(i, plane)| {
                for (jk, value) in plane.iter_mut().enumerate() {
                    let (j, k) = (jk / dims[2], jk % dims[2]);
                    let node = [i, j, k].map(|n| n as f64);
                    *value = field.distance(std::array::from_fn(|a| min[a] + resolution * node[a]));
                }
            });
        Ok(Self {
            min,
            resolution,
            dims,
            values,
        })
    }

    /// Nodes per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The voxel edge, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The lower corner (node (0, 0, 0)), metres.
    pub fn min(&self) -> [f64; 3] {
        self.min
    }

    /// Node values, x-major (`[dims[0], dims[1], dims[2]]`), metres: for example the input of
    /// a 3-D convolutional scene encoder.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    fn value(&self, [i, j, k]: [usize; 3]) -> f64 {
        self.values[(i * self.dims[1] + j) * self.dims[2] + k]
    }

    /// The distance and gradient by trilinear interpolation at `point`.
    pub fn distance_and_gradient(&self, point: [f64; 3]) -> (f64, [f64; 3]) {
        let cell = self.locate(point);
        let mut value = 0.0;
        let mut gradient = [0.0; 3];
        for (corner, v, w) in self.corners(&cell) {
            value += v * w[0] * w[1] * w[2];
            for (axis, g) in gradient.iter_mut().enumerate() {
                let sign = if corner[axis] == 1 { 1.0 } else { -1.0 };
                let others: f64 = (0..3).filter(|&b| b != axis).map(|b| w[b]).product();
                *g += sign * v * others / self.resolution;
            }
        }
        let gap = crate::pose::norm(cell.outside);
        if gap > 0.0 {
            // Beyond the grid: grow with the distance to it, along the way out.
            return (value + gap, cell.outside.map(|o| o / gap));
        }
        (value, gradient)
    }

    /// The cell holding `point` (clamped into the grid) and the offset from the grid to it.
    fn locate(&self, point: [f64; 3]) -> Cell {
        let axes: [(usize, f64, f64); 3] = std::array::from_fn(|axis| {
            let cells = (self.dims[axis] - 1) as f64;
            let x = (point[axis] - self.min[axis]) / self.resolution;
            let clamped = x.clamp(0.0, cells);
            let lower = clamped.floor().min(cells - 1.0).max(0.0);
            (
                lower as usize,
                clamped - lower,
                (x - clamped) * self.resolution,
            )
        });
        Cell {
            base: axes.map(|a| a.0),
            fraction: axes.map(|a| a.1),
            outside: axes.map(|a| a.2),
        }
    }

    /// The 8 corners of `cell`: offset (0 or 1 per axis), node value, per-axis weights.
    fn corners<'a>(
        &'a self,
        cell: &'a Cell,
    ) -> impl Iterator<Item = ([usize; 3], f64, [f64; 3])> + 'a {
        (0..8).map(move |corner| {
            let offset = [corner >> 2 & 1, corner >> 1 & 1, corner & 1];
            let value = self.value(std::array::from_fn(|a| cell.base[a] + offset[a]));
            let t = cell.fraction;
            let weights = std::array::from_fn(|a| if offset[a] == 1 { t[a] } else { 1.0 - t[a] });
            (offset, value, weights)
        })
    }
}

/// Where a query falls: the lower node of its cell, the fractions within it, and the offset
/// from the nearest point of the grid (zero inside).
struct Cell {
    base: [usize; 3],
    fraction: [f64; 3],
    outside: [f64; 3],
}

impl SignedDistance for VoxelGrid {
    fn distance(&self, point: [f64; 3]) -> f64 {
        let cell = self.locate(point);
        let value: f64 = self
            .corners(&cell)
            .map(|(_, v, w)| v * w[0] * w[1] * w[2])
            .sum();
        value + crate::pose::norm(cell.outside)
    }

    fn gradient(&self, point: [f64; 3]) -> [f64; 3] {
        self.distance_and_gradient(point).1
    }
}
