//! `Dataset`: N trajectories of T control steps in memory, as the file format lays them out
//! (its file: [`crate::file`]; merging shards: [`crate::merge`]; the checks of a file's values:
//! [`crate::validate`]).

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
    pub(crate) meta: DatasetMeta,
    pub(crate) steps: usize,
    pub(crate) max_obstacles: usize,
    pub(crate) ids: Vec<i64>,
    pub(crate) keypoints: Vec<f32>,
    pub(crate) gripper: Vec<f32>,
    pub(crate) actions: Vec<f32>,
    pub(crate) obstacles: Vec<f32>,
    pub(crate) obstacle_count: Vec<i64>,
}

impl Dataset {
    /// An empty dataset of trajectories of `steps` (T) control steps with up to
    /// `max_obstacles` (B) obstacles each; K is the number of keypoint names.
    pub fn new(meta: DatasetMeta, steps: usize, max_obstacles: usize) -> Result<Self> {
        meta.validate().map_err(DatasetError::Invalid)?;
        if steps == 0 {
            return Err(DatasetError::Invalid(
                "a trajectory must be at least one step long".into(),
            ));
        }
        Ok(Self {
            meta,
            steps,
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
        let (t, k) = (self.steps, self.num_keypoints());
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
    pub fn steps(&self) -> usize {
        self.steps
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
        let len = (self.steps + 1) * self.num_keypoints() * 3;
        &self.keypoints[i * len..(i + 1) * len]
    }

    /// The keypoints `[K×3]` of state `t` of trajectory `i`.
    pub fn state(&self, i: usize, t: usize) -> &[f32] {
        let len = self.num_keypoints() * 3;
        &self.keypoints(i)[t * len..(t + 1) * len]
    }

    /// Gripper positions of trajectory `i`, `[T+1, 3]`.
    pub fn gripper(&self, i: usize) -> &[f32] {
        let len = (self.steps + 1) * 3;
        &self.gripper[i * len..(i + 1) * len]
    }

    /// Actions of trajectory `i`, `[T, 3]`.
    pub fn actions(&self, i: usize) -> &[f32] {
        let len = self.steps * 3;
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
}
