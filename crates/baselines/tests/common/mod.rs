//! The toy data both baselines learn from.

use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};

/// Forty trajectories of one keypoint pushed at 1 cm a step, half of them towards +x and
/// half towards −x, from starts spread over [−0.2, 0.2]; the gripper 5 cm behind it.
pub fn pushes() -> Dataset {
    let meta = DatasetMeta {
        task: "push".into(),
        timestep: 0.02,
        substeps: 1,
        seed: 0,
        keypoint_names: vec!["k0".into()],
        model: None,
        policy: None,
    };
    let mut dataset = Dataset::new(meta, 30, 0).unwrap();
    for id in 0..40u64 {
        let direction = if id % 2 == 0 { 1.0 } else { -1.0 };
        let start = -0.2 + 0.01 * id as f64;
        let at = |t: usize| start + direction * 0.01 * t as f64;
        let keypoints = (0..=30).flat_map(|t| [at(t), 0.0, 0.0]).collect();
        let gripper = (0..=30)
            .flat_map(|t| [at(t) - 0.05 * direction, 0.0, 0.0])
            .collect();
        let actions = (0..30).flat_map(|_| [0.01 * direction, 0.0, 0.0]).collect();
        dataset
            .push(&Trajectory {
                id,
                keypoints,
                gripper,
                actions,
                obstacles: vec![],
            })
            .unwrap();
    }
    dataset
}
