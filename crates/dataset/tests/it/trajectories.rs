//! Building datasets: validation on push, accessors, obstacles, merging shards.

use subdiff_dataset::{Dataset, DatasetError};
use subdiff_sdf::{Shape, SignedDistance};

use crate::{K, T, dataset, meta, trajectory};

#[test]
fn accessors_return_each_trajectory_as_pushed_in_f32() {
    let data = dataset([0, 1, 2]);
    assert_eq!(
        (
            data.len(),
            data.steps(),
            data.num_keypoints(),
            data.max_obstacles()
        ),
        (3, T, K, 3)
    );
    let source = trajectory(2);
    let expected: Vec<f32> = source.keypoints.iter().map(|&x| x as f32).collect();
    assert_eq!(data.keypoints(2), expected.as_slice());
    assert_eq!(data.state(2, 1), &expected[K * 3..2 * K * 3]);
    assert_eq!(data.actions(1).len(), T * 3);
    assert_eq!(data.gripper(0)[0], trajectory(0).gripper[0] as f32);
    assert_eq!(data.gripper(2)[3], source.gripper[3] as f32);
    // Trajectory 2 holds a box and a capsule.
    let scene = data.scene(2);
    assert_eq!(
        scene.shapes().iter().map(Shape::kind).collect::<Vec<_>>(),
        ["box", "capsule"]
    );
    assert!(scene.distance([0.5, 0.1, 0.2]) < 0.0);
    assert!(data.scene(0).shapes().is_empty());
}

#[test]
fn pushing_a_malformed_trajectory_names_the_problem() {
    let mut data = Dataset::new(meta(), T, 1).unwrap();
    let mut short = trajectory(5);
    short.actions.pop();
    assert_eq!(
        data.push(&short).unwrap_err().to_string(),
        "trajectory 5: actions has 11 values, expected 12"
    );
    let mut nan = trajectory(6);
    nan.gripper[4] = f64::NAN;
    assert!(data.push(&nan).unwrap_err().to_string().contains("NaN"));
    let crowded = trajectory(8); // two obstacles, one allowed
    assert!(
        data.push(&crowded)
            .unwrap_err()
            .to_string()
            .contains("2 obstacles, at most 1")
    );
    assert!(data.is_empty());
    // A plane is a row of the scene like any solid, and comes back as it went in.
    let mut plane = trajectory(9);
    let floor = Shape::Plane {
        normal: [0.0, 0.0, 1.0],
        offset: -0.25,
    };
    plane.obstacles = vec![floor.clone()];
    data.push(&plane).unwrap();
    assert_eq!(data.scene(0).shapes(), [floor]);
}

#[test]
fn shards_merge_into_the_whole_run() {
    let whole = dataset(0..9);
    let shards = vec![dataset([2, 5, 8]), dataset([0, 3, 6]), dataset([1, 4, 7])];
    assert_eq!(Dataset::merge(shards).unwrap(), whole);
    let err = Dataset::merge(vec![dataset([0, 1]), dataset([1, 2])]).unwrap_err();
    assert!(
        err.to_string().contains("trajectory id 1 appears twice"),
        "{err}"
    );

    let mut other_meta = meta();
    other_meta.seed = 12;
    other_meta.model = Some("abc".into());
    let other = Dataset::new(other_meta, T + 1, 3).unwrap();
    // The error names each differing field with both values, and nothing else.
    match Dataset::merge(vec![dataset([0]), other]) {
        Err(DatasetError::Invalid(message)) => assert_eq!(
            message,
            format!(
                "cannot merge datasets of different runs: seed: {} vs 12; model: unrecorded vs \
                 abc; steps: {T} vs {}",
                meta().seed,
                T + 1
            ),
        ),
        other => panic!("expected a merge error, got {other:?}"),
    }
    assert!(Dataset::merge(vec![]).is_err());
}

#[test]
fn invalid_metadata_is_refused() {
    let mut bad = meta();
    bad.keypoint_names = vec!["k,0".into()];
    assert!(Dataset::new(bad, T, 0).is_err());
    let mut bad = meta();
    bad.timestep = 0.0;
    assert!(Dataset::new(bad, T, 0).is_err());
    assert!(Dataset::new(meta(), 0, 0).is_err());
}
