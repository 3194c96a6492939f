//! Observation readout against known geometry, and the gripper control.

use subdiff_dynamics::{ControlConfig, Model, Simulator};

use crate::common::chain;

const LINK: f64 = 0.05;

fn assert_close(a: [f64; 3], b: [f64; 3], what: &str) {
    let d = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-12, "{what}: {a:?} vs {b:?}");
}

#[test]
fn keypoints_sit_at_the_link_centres_of_the_initial_pose() {
    let sim = Simulator::new(&chain()).unwrap();
    let observation = sim.observe();
    assert_eq!(observation.keypoints.len(), 10);
    for (i, &k) in observation.keypoints.iter().enumerate() {
        assert_close(k, [LINK * (i as f64 + 0.5), 0.0, 0.5], &format!("k{i}"));
    }
    assert_close(observation.gripper, [10.0 * LINK, 0.0, 0.5], "gripper");
}

#[test]
fn keypoints_follow_a_rotated_pose() {
    // The same chain with its root turned 90 degrees about z: the links lie along +y.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models/chain.xml");
    let xml = std::fs::read_to_string(path).unwrap().replace(
        r#"<body name="link0" pos="0 0 0.5">"#,
        r#"<body name="link0" pos="0 0 0.5" euler="0 0 90">"#,
    );
    let model = Model::from_xml_str(&xml, ControlConfig::default()).unwrap();
    let observation = Simulator::new(&model).unwrap().observe();
    for (i, &k) in observation.keypoints.iter().enumerate() {
        assert_close(k, [0.0, LINK * (i as f64 + 0.5), 0.5], &format!("k{i}"));
    }
}

#[test]
fn the_gripper_moves_by_the_control_clamped_to_max_delta() {
    let mut sim = Simulator::new(&chain()).unwrap();
    let before = sim.observe().gripper;
    let applied = sim.step([0.003, -0.004, 0.0]).unwrap();
    assert_eq!(applied, [0.003, -0.004, 0.0]);
    let after = sim.observe().gripper;
    assert_close(
        after,
        [before[0] + 0.003, before[1] - 0.004, before[2]],
        "small step",
    );

    let applied = sim.step([0.0, 0.0, 0.1]).unwrap();
    assert_close(applied, [0.0, 0.0, 0.02], "clamped to 2 cm");
    assert_close(
        sim.observe().gripper,
        [after[0], after[1], after[2] + 0.02],
        "clamped step",
    );
}

#[test]
fn the_held_end_follows_the_gripper() {
    let mut sim = Simulator::new(&chain()).unwrap();
    for _ in 0..30 {
        sim.step([0.0, 0.0, 0.005]).unwrap();
    }
    let observation = sim.observe();
    let tip = observation.keypoints[9];
    let gap = (0..3)
        .map(|c| (tip[c] - observation.gripper[c]).powi(2))
        .sum::<f64>()
        .sqrt();
    // k9 is half a link from the held end; the point grasp keeps it within a link of the gripper.
    assert!(gap < LINK, "k9 is {gap} m from the gripper");
    assert!(observation.gripper[2] > 0.64, "the gripper rose 15 cm");
}
