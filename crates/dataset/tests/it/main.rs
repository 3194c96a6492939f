//! Integration tests of the dataset format: real files on disk.

mod files;
mod trajectories;

use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};
use subdiff_sdf::{Pose, Shape};

pub const T: usize = 4;
pub const K: usize = 3;

pub fn meta() -> DatasetMeta {
    DatasetMeta {
        task: "notebook".into(),
        timestep: 0.002,
        substeps: 10,
        seed: 11,
        keypoint_names: vec!["k0".into(), "k1".into(), "k2".into()],
        model: None,
        policy: None,
    }
}

/// Trajectory `id`: values that depend on the id, and `id % 3` obstacles of varied kinds.
pub fn trajectory(id: u64) -> Trajectory {
    let value = |j: usize| (id as f64) * 0.1 + j as f64 * 0.001;
    let shapes = [
        Shape::Box {
            pose: Pose {
                position: [0.5, 0.1, 0.2],
                orientation: [0.8, 0.0, 0.6, 0.0],
            },
            half_extents: [0.1, 0.2, 0.05],
        },
        Shape::Capsule {
            pose: Pose::at([0.0, 0.3, 0.4]),
            radius: 0.02,
            half_length: 0.1,
        },
        Shape::Sphere {
            center: [0.2, 0.2, 0.2],
            radius: 0.05,
        },
    ];
    Trajectory {
        id,
        keypoints: ((0..(T + 1) * K * 3).map(value)).collect(),
        gripper: ((0..(T + 1) * 3).map(|j| value(j + 100))).collect(),
        actions: ((0..T * 3).map(|j| value(j + 200))).collect(),
        obstacles: shapes[..(id % 3) as usize].to_vec(),
    }
}

pub fn dataset(ids: impl IntoIterator<Item = u64>) -> Dataset {
    let mut dataset = Dataset::new(meta(), T, 3).unwrap();
    for id in ids {
        dataset.push(&trajectory(id)).unwrap();
    }
    dataset
}
