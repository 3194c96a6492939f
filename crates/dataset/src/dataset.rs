//! `Dataset`: N trajectories of T control steps in memory, written to and read from one
//! safetensors file.

use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use subdiff_sdf::{Scene, Shape};

use crate::error::{DatasetError, Result};
use crate::meta::DatasetMeta;
use crate::obstacle::{self, OBSTACLE_COLUMNS};

/// One trajectory to add, in f64 as the physics produced it (stored as f32).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Its index in the whole collection run (trajectory i's random stream is (seed, i)).
    pub id: u64,
    /// Object keypoints of states 0…T, `[T+1, K, 3]`, metres.
    pub keypoints: Vec<f64>,
    /// Gripper positions of states 0…T, `[T+1, 3]`, metres.
    pub gripper: Vec<f64>,
    /// Gripper displacements, `[T, 3]`, metres; action t takes state t to t+1.
    pub actions: Vec<f64>,
    /// The episode's scene: every solid, planes included (`Simulator::scene`).
    pub obstacles: Vec<Shape>,
}

/// An in-memory dataset: the tensors of the file format, plus its metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    meta: DatasetMeta,
    horizon: usize,
    max_obstacles: usize,
    ids: Vec<i64>,
    keypoints: Vec<f32>,
    gripper: Vec<f32>,
    actions: Vec<f32>,
    obstacles: Vec<f32>,
    obstacle_count: Vec<i64>,
}

impl Dataset {
    /// An empty dataset of trajectories of `horizon` (T) steps with up to `max_obstacles` (B)
    /// obstacles each; K is the number of keypoint names.
    pub fn new(meta: DatasetMeta, horizon: usize, max_obstacles: usize) -> Result<Self> {
        meta.validate().map_err(DatasetError::Invalid)?;
        if horizon == 0 {
            return Err(DatasetError::Invalid(
                "the horizon must be at least one step".into(),
            ));
        }
        Ok(Self {
            meta,
            horizon,
            max_obstacles,
            ids: Vec::new(),
            keypoints: Vec::new(),
            gripper: Vec::new(),
            actions: Vec::new(),
            obstacles: Vec::new(),
            obstacle_count: Vec::new(),
        })
    }

    /// Appends a trajectory after checking its shapes, finiteness and obstacles.
    pub fn push(&mut self, trajectory: &Trajectory) -> Result<()> {
        let (t, k) = (self.horizon, self.num_keypoints());
        let invalid = |problem: String| {
            DatasetError::Invalid(format!("trajectory {}: {problem}", trajectory.id))
        };
        for (name, got, expected) in [
            ("keypoints", trajectory.keypoints.len(), (t + 1) * k * 3),
            ("gripper", trajectory.gripper.len(), (t + 1) * 3),
            ("actions", trajectory.actions.len(), t * 3),
        ] {
            if got != expected {
                return Err(invalid(format!(
                    "{name} has {got} values, expected {expected}"
                )));
            }
        }
        let values = trajectory
            .keypoints
            .iter()
            .chain(&trajectory.gripper)
            .chain(&trajectory.actions);
        if !values.into_iter().all(|x| x.is_finite()) {
            return Err(invalid("holds NaN or infinite values".into()));
        }
        if trajectory.obstacles.len() > self.max_obstacles {
            return Err(invalid(format!(
                "{} obstacles, at most {}",
                trajectory.obstacles.len(),
                self.max_obstacles
            )));
        }
        let id = i64::try_from(trajectory.id).map_err(|_| invalid("id too large".into()))?;
        let mut rows = vec![0.0; self.max_obstacles * OBSTACLE_COLUMNS];
        for (row, shape) in rows
            .chunks_exact_mut(OBSTACLE_COLUMNS)
            .zip(&trajectory.obstacles)
        {
            row.copy_from_slice(&obstacle::encode(shape).map_err(invalid)?);
        }
        let to_f32 = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
        self.ids.push(id);
        self.keypoints.extend(to_f32(&trajectory.keypoints));
        self.gripper.extend(to_f32(&trajectory.gripper));
        self.actions.extend(to_f32(&trajectory.actions));
        self.obstacles.extend(rows);
        self.obstacle_count.push(trajectory.obstacles.len() as i64);
        Ok(())
    }

    /// The collection metadata.
    pub fn meta(&self) -> &DatasetMeta {
        &self.meta
    }

    /// N, the number of trajectories.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the dataset holds no trajectory.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// T, the control steps per trajectory (states 0…T).
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// K, the keypoints per state.
    pub fn num_keypoints(&self) -> usize {
        self.meta.keypoint_names.len()
    }

    /// B, the obstacle rows per trajectory.
    pub fn max_obstacles(&self) -> usize {
        self.max_obstacles
    }

    /// The id of trajectory `i` (its index in the whole collection run).
    pub fn id(&self, i: usize) -> u64 {
        self.ids[i] as u64
    }

    /// Keypoints of trajectory `i`, `[T+1, K, 3]`.
    pub fn keypoints(&self, i: usize) -> &[f32] {
        let len = (self.horizon + 1) * self.num_keypoints() * 3;
        &self.keypoints[i * len..(i + 1) * len]
    }

    /// The keypoints `[K×3]` of state `t` of trajectory `i`.
    pub fn state(&self, i: usize, t: usize) -> &[f32] {
        let len = self.num_keypoints() * 3;
        &self.keypoints(i)[t * len..(t + 1) * len]
    }

    /// Gripper positions of trajectory `i`, `[T+1, 3]`.
    pub fn gripper(&self, i: usize) -> &[f32] {
        let len = (self.horizon + 1) * 3;
        &self.gripper[i * len..(i + 1) * len]
    }

    /// Actions of trajectory `i`, `[T, 3]`.
    pub fn actions(&self, i: usize) -> &[f32] {
        let len = self.horizon * 3;
        &self.actions[i * len..(i + 1) * len]
    }

    /// The obstacles of trajectory `i` as a scene.
    pub fn scene(&self, i: usize) -> Scene {
        let rows = &self.obstacles[i * self.max_obstacles * OBSTACLE_COLUMNS..]
            [..self.obstacle_count[i] as usize * OBSTACLE_COLUMNS];
        let shapes = rows
            .chunks_exact(OBSTACLE_COLUMNS)
            .filter_map(|row| obstacle::decode(row).ok().flatten())
            .collect();
        Scene::new(shapes).expect("obstacles are validated when pushed or read")
    }

    /// Concatenates datasets of one collection run (for example its shards) in id order;
    /// refuses parts of different runs or repeated ids.
    pub fn merge(parts: Vec<Dataset>) -> Result<Self> {
        let mut parts = parts.into_iter();
        let mut merged = parts
            .next()
            .ok_or_else(|| DatasetError::Invalid("nothing to merge".into()))?;
        for part in parts {
            let mut differences = merged.meta.differences(&part.meta);
            for (name, ours, theirs) in [
                ("horizon", merged.horizon, part.horizon),
                ("max_obstacles", merged.max_obstacles, part.max_obstacles),
            ] {
                if ours != theirs {
                    differences.push(format!("{name}: {ours} vs {theirs}"));
                }
            }
            if !differences.is_empty() {
                return Err(DatasetError::Invalid(format!(
                    "cannot merge datasets of different runs: {}",
                    differences.join("; ")
                )));
            }
            merged.ids.extend(part.ids);
            merged.keypoints.extend(part.keypoints);
            merged.gripper.extend(part.gripper);
            merged.actions.extend(part.actions);
            merged.obstacles.extend(part.obstacles);
            merged.obstacle_count.extend(part.obstacle_count);
        }
        merged.sort_by_id()?;
        Ok(merged)
    }

    /// Orders the trajectories by id; fails on a repeated id.
    fn sort_by_id(&mut self) -> Result<()> {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&i| self.ids[i]);
        if let Some(pair) = order.windows(2).find(|w| self.ids[w[0]] == self.ids[w[1]]) {
            return Err(DatasetError::Invalid(format!(
                "trajectory id {} appears twice",
                self.ids[pair[0]]
            )));
        }
        let gather = |data: &[f32], len: usize| {
            order
                .iter()
                .flat_map(|&i| data[i * len..(i + 1) * len].iter().copied())
                .collect()
        };
        let (t, k, b) = (self.horizon, self.num_keypoints(), self.max_obstacles);
        self.keypoints = gather(&self.keypoints, (t + 1) * k * 3);
        self.gripper = gather(&self.gripper, (t + 1) * 3);
        self.actions = gather(&self.actions, t * 3);
        self.obstacles = gather(&self.obstacles, b * OBSTACLE_COLUMNS);
        self.obstacle_count = order.iter().map(|&i| self.obstacle_count[i]).collect();
        self.ids = order.iter().map(|&i| self.ids[i]).collect();
        Ok(())
    }

    /// Writes the dataset to `path` atomically (a temporary file renamed into place).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let (n, t, k, b) = (
            self.len(),
            self.horizon,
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

    /// Checks finiteness, obstacle rows and ids of freshly read tensors.
    fn validate_values(&mut self) -> Result<(), String> {
        for (name, values) in [
            ("keypoints", &self.keypoints),
            ("gripper", &self.gripper),
            ("actions", &self.actions),
            ("obstacles", &self.obstacles),
        ] {
            if let Some(at) = values.iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "{name} holds a non-finite value at flat index {at}"
                ));
            }
        }
        let row_len = self.max_obstacles * OBSTACLE_COLUMNS;
        for (i, &count) in self.obstacle_count.iter().enumerate() {
            if count < 0 || count as usize > self.max_obstacles {
                return Err(format!(
                    "trajectory {i} has obstacle_count {count}, outside 0..={}",
                    self.max_obstacles
                ));
            }
            let rows = &self.obstacles[i * row_len..(i + 1) * row_len];
            let mut shapes = Vec::new();
            for (j, row) in rows.chunks_exact(OBSTACLE_COLUMNS).enumerate() {
                let decoded = obstacle::decode(row)
                    .map_err(|e| format!("trajectory {i}, obstacle row {j}: {e}"))?;
                match (decoded, j < count as usize) {
                    (Some(shape), true) => shapes.push(shape),
                    (None, false) => {}
                    _ => {
                        return Err(format!(
                            "trajectory {i}: obstacle row {j} disagrees with obstacle_count {count}"
                        ));
                    }
                }
            }
            Scene::new(shapes).map_err(|e| format!("trajectory {i}: {e}"))?;
        }
        if self.ids.iter().any(|&id| id < 0) {
            return Err("trajectory ids must be non-negative".into());
        }
        self.sort_by_id().map_err(|e| e.to_string())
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
