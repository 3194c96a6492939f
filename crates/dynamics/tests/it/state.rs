//! PhysicsState: restore exactness.

use subdiff_dynamics::{DynamicsError, Simulator};

use crate::common::{chain, moving_chain, wiggle};

#[test]
fn restoring_a_snapshot_and_stepping_reproduces_the_run_bit_for_bit() {
    let mut sim = moving_chain(15);
    let snapshot = sim.state();
    let mut original = Vec::new();
    for t in 15..40 {
        sim.step(wiggle(t)).unwrap();
        original.push((sim.state(), sim.observe()));
    }

    // Into the same simulation, and into a fresh one.
    for mut replay in [sim, Simulator::new(&chain()).unwrap()] {
        replay.restore(&snapshot).unwrap();
        for (t, (state, observation)) in (15..40).zip(&original) {
            replay.step(wiggle(t)).unwrap();
            assert_eq!(
                replay.state().as_slice(),
                state.as_slice(),
                "state at step {t}"
            );
            assert_eq!(&replay.observe(), observation, "observation at step {t}");
        }
    }
}

#[test]
fn the_snapshot_holds_the_time_and_changes_as_the_chain_moves() {
    let sim = moving_chain(5);
    let later = moving_chain(6);
    assert!((sim.state().time() - 5.0 * sim.model().control_period()).abs() < 1e-9);
    assert_ne!(sim.state().as_slice()[1..], later.state().as_slice()[1..]);
}

#[test]
fn a_snapshot_of_another_model_is_refused() {
    let xml = r#"<mujoco><worldbody><body name="b"><freejoint/><geom size="0.1"/><site name="k0"/></body>
        <body name="gripper" mocap="true"/></worldbody></mujoco>"#;
    let other = subdiff_dynamics::Model::from_xml_str(xml, Default::default()).unwrap();
    let foreign = Simulator::new(&other).unwrap().state();
    let mut sim = moving_chain(1);
    assert!(matches!(
        sim.restore(&foreign),
        Err(DynamicsError::ForeignState { .. })
    ));
}
