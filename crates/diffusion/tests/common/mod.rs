//! The toy 2-D dataset shared by the integration tests.

use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};

/// Steps per trajectory.
const T: usize = 16;

/// The toy task's 64 trajectories of 16 steps from (−1, 0, 0) to (1, 0, 0): y = side · h ·
/// (1 − x²) with h in [0.5, 1], the arcs round an obstacle at the origin, alternately above
/// and below.
pub fn toy_dataset() -> Dataset {
    let meta = DatasetMeta {
        task: "toy".into(),
        timestep: 0.01,
        substeps: 1,
        seed: 0,
        keypoint_names: vec!["k0".into()],
        model: None,
    };
    let mut dataset = Dataset::new(meta, T, 0).unwrap();
    for id in 0..64u64 {
        let side = if id % 2 == 0 { 1.0 } else { -1.0 };
        let h = 0.5 + 0.5 * ((id / 2) as f64 / 31.0);
        let keypoints = (0..=T)
            .flat_map(|t| {
                let x = -1.0 + 2.0 * t as f64 / T as f64;
                [x, side * h * (1.0 - x * x), 0.0]
            })
            .collect();
        dataset
            .push(&Trajectory {
                id,
                keypoints,
                gripper: vec![0.0; (T + 1) * 3],
                actions: vec![0.0; T * 3],
                obstacles: vec![],
            })
            .unwrap();
    }
    dataset
}
