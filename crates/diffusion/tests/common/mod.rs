//! The toy 2-D dataset shared by the integration tests.
// Each test binary uses part of this module.
#![allow(dead_code)]

use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};

/// Steps per trajectory.
const T: usize = 16;

/// 64 trajectories of 16 steps, alternately on side +1 and −1 with heights h from 0.5 to 1:
/// `state(side, h, x)` the stacked keypoints at x = −1 … 1, `obstacles(side)` the scene.
fn arcs(
    task: &str,
    keypoints: usize,
    max_obstacles: usize,
    state: impl Fn(f64, f64, f64) -> Vec<f64>,
    obstacles: impl Fn(f64) -> Vec<subdiff_sdf::Shape>,
) -> Dataset {
    let meta = DatasetMeta {
        task: task.into(),
        timestep: 0.01,
        substeps: 1,
        seed: 0,
        keypoint_names: (0..keypoints).map(|k| format!("k{k}")).collect(),
        model: None,
        policy: None,
    };
    let mut dataset = Dataset::new(meta, T, max_obstacles).unwrap();
    for id in 0..64u64 {
        let side = if id % 2 == 0 { 1.0 } else { -1.0 };
        let h = 0.5 + 0.5 * ((id / 2) as f64 / 31.0);
        let keypoints = (0..=T)
            .flat_map(|t| state(side, h, -1.0 + 2.0 * t as f64 / T as f64))
            .collect();
        dataset
            .push(&Trajectory {
                id,
                keypoints,
                gripper: vec![0.0; (T + 1) * 3],
                actions: vec![0.0; T * 3],
                obstacles: obstacles(side),
            })
            .unwrap();
    }
    dataset
}

/// The toy task's 64 trajectories of 16 steps from (−1, 0, 0) to (1, 0, 0): y = side · h ·
/// (1 − x²) with h in [0.5, 1], the arcs round an obstacle at the origin, alternately above
/// and below.
pub fn toy_dataset() -> Dataset {
    arcs(
        "toy",
        1,
        0,
        |side, h, x| vec![x, side * h * (1.0 - x * x), 0.0],
        |_| vec![],
    )
}

/// Toy trajectories that only a scene tells apart: a stick of two keypoints (k0, and k1 0.2
/// above it in y) slides from (−1, 0, 0) along the axis to x = −0.4, then round an arc
/// y = side · h · (1 − ((x − 0.3) / 0.7)²) (h in [0.5, 1]) to (1, 0, 0). Its scene is a ball
/// of 0.12 at (−0.75, ∓0.4, 0), beside the straight part on the side the arc does not take:
/// near the ball, its distance to k1 (0.08 or 0.48) tells the way round; nothing else does.
pub fn toy_dataset_with_obstacles() -> Dataset {
    arcs(
        "toy-scene",
        2,
        1,
        |side, h, x| {
            let y = side * h * (1.0 - ((x - 0.3) / 0.7).powi(2)).max(0.0);
            vec![x, y, 0.0, x, y + 0.2, 0.0]
        },
        |side| vec![toy_obstacle(-side)],
    )
}

/// The toy scene's ball on `side` (+1 above the axis, −1 below).
pub fn toy_obstacle(side: f64) -> subdiff_sdf::Shape {
    subdiff_sdf::Shape::Sphere {
        center: [-0.75, 0.4 * side, 0.0],
        radius: 0.12,
    }
}
