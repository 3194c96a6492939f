//! A dataset's file: one safetensors file, its header canonical (the same dataset gives the
//! same bytes in every process), written whole or not at all, and checked when read.

use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::dataset::Dataset;
use crate::error::{DatasetError, Result};
use crate::meta::DatasetMeta;
use crate::obstacle::OBSTACLE_COLUMNS;

impl Dataset {
    /// Writes the dataset to `path` atomically (a temporary file renamed into place).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let (n, t, k, b) = (
            self.len(),
            self.steps,
            self.num_keypoints(),
            self.max_obstacles,
        );
        let f32_bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let i64_bytes = |v: &[i64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let tensors = [
            (
                "keypoints",
                Dtype::F32,
                vec![n, t + 1, k, 3],
                f32_bytes(&self.keypoints),
            ),
            (
                "gripper",
                Dtype::F32,
                vec![n, t + 1, 3],
                f32_bytes(&self.gripper),
            ),
            (
                "actions",
                Dtype::F32,
                vec![n, t, 3],
                f32_bytes(&self.actions),
            ),
            (
                "obstacles",
                Dtype::F32,
                vec![n, b, OBSTACLE_COLUMNS],
                f32_bytes(&self.obstacles),
            ),
            (
                "obstacle_count",
                Dtype::I64,
                vec![n],
                i64_bytes(&self.obstacle_count),
            ),
            ("trajectory_id", Dtype::I64, vec![n], i64_bytes(&self.ids)),
        ];
        let views = tensors
            .iter()
            .map(|(name, dtype, shape, bytes)| {
                Ok((*name, TensorView::new(*dtype, shape.clone(), bytes)?))
            })
            .collect::<std::result::Result<Vec<_>, safetensors::SafeTensorError>>()
            .map_err(|err| DatasetError::Invalid(format!("cannot lay out the tensors: {err}")))?;
        let bytes = safetensors::serialize(views, Some(self.meta.to_header()))
            .map_err(|err| DatasetError::Invalid(format!("cannot serialise the dataset: {err}")))?;
        let bytes = canonical_header(bytes);
        let io = |source| DatasetError::Io {
            path: path.to_path_buf(),
            source,
        };
        subdiff_files::write(path, &bytes).map_err(io)
    }

    /// Reads and validates a dataset file: format and version, tensor names, dtypes and
    /// shapes, finiteness, obstacle rows and unique ids.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| DatasetError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let problem = |problem: String| DatasetError::File {
            path: path.to_path_buf(),
            problem,
        };
        let (_, metadata) = SafeTensors::read_metadata(&bytes)
            .map_err(|err| problem(format!("not a safetensors file: {err}")))?;
        let header: HashMap<String, String> = metadata.metadata().clone().unwrap_or_default();
        let meta = DatasetMeta::from_header(&header).map_err(problem)?;
        let file = SafeTensors::deserialize(&bytes)
            .map_err(|err| problem(format!("not a safetensors file: {err}")))?;

        let keypoints = tensor(&file, "keypoints", Dtype::F32, 4).map_err(problem)?;
        let [n, t1, k, three] = keypoints.shape()[..] else {
            unreachable!()
        };
        if three != 3 || t1 < 2 || k != meta.keypoint_names.len() {
            return Err(problem(format!(
                "keypoints have shape {:?}, expected [N, T+1 >= 2, {}, 3]",
                keypoints.shape(),
                meta.keypoint_names.len()
            )));
        }
        let t = t1 - 1;
        let obstacles = tensor(&file, "obstacles", Dtype::F32, 3).map_err(problem)?;
        let b = obstacles.shape()[1];
        let mut dataset = Self::new(meta, t, b).map_err(|err| problem(err.to_string()))?;
        dataset.keypoints = f32_values(&keypoints);
        let expect = |name: &str, dtype, shape: Vec<usize>| -> Result<TensorView<'_>> {
            let view = tensor(&file, name, dtype, shape.len()).map_err(problem)?;
            if view.shape() != shape.as_slice() {
                return Err(problem(format!(
                    "{name} has shape {:?}, expected {shape:?}",
                    view.shape()
                )));
            }
            Ok(view)
        };
        expect("obstacles", Dtype::F32, vec![n, b, OBSTACLE_COLUMNS])?;
        dataset.obstacles = f32_values(&obstacles);
        dataset.gripper = f32_values(&expect("gripper", Dtype::F32, vec![n, t + 1, 3])?);
        dataset.actions = f32_values(&expect("actions", Dtype::F32, vec![n, t, 3])?);
        dataset.obstacle_count = i64_values(&expect("obstacle_count", Dtype::I64, vec![n])?);
        dataset.ids = i64_values(&expect("trajectory_id", Dtype::I64, vec![n])?);
        dataset.validate_values().map_err(problem)?;
        Ok(dataset)
    }
}

/// The file with its JSON header re-emitted with sorted keys: safetensors writes the metadata
/// map in hash order, and the same dataset must give the same bytes in every process.
fn canonical_header(bytes: Vec<u8>) -> Vec<u8> {
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("an 8-byte length")) as usize;
    let header: serde_json::Value =
        serde_json::from_slice(&bytes[8..8 + n]).expect("safetensors wrote valid JSON");
    // serde_json's maps are sorted (BTreeMap); pad with spaces to 8 bytes, as safetensors does.
    let mut json = serde_json::to_vec(&header).expect("JSON values serialise");
    json.resize(json.len().div_ceil(8) * 8, b' ');
    let mut out = Vec::with_capacity(8 + json.len() + bytes.len() - 8 - n);
    out.extend((json.len() as u64).to_le_bytes());
    out.extend(json);
    out.extend(&bytes[8 + n..]);
    out
}

/// The tensor `name`, checked for its dtype and rank.
fn tensor<'a>(
    file: &SafeTensors<'a>,
    name: &str,
    dtype: Dtype,
    rank: usize,
) -> Result<TensorView<'a>, String> {
    let view = file
        .tensor(name)
        .map_err(|_| format!("missing tensor `{name}`"))?;
    if view.dtype() != dtype || view.shape().len() != rank {
        return Err(format!(
            "tensor `{name}` is {:?} {:?}, expected {dtype:?} of rank {rank}",
            view.dtype(),
            view.shape()
        ));
    }
    Ok(view)
}

fn f32_values(view: &TensorView<'_>) -> Vec<f32> {
    view.data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

fn i64_values(view: &TensorView<'_>) -> Vec<i64> {
    view.data()
        .chunks_exact(8)
        .map(|b| i64::from_le_bytes(b.try_into().expect("8 bytes")))
        .collect()
}
