//! Divergence: flagged per rollout, an error for the simulator, never a panic.

use subdiff_dynamics::{
    ControlConfig, DivergenceCause, DynamicsError, Model, RolloutPool, Rollouts, Simulator,
};

use crate::common::{batch_controls, moving_chain};

/// A stiff spring integrated with a far too long explicit step: qacc explodes at once.
const UNSTABLE: &str = r#"<mujoco><option timestep="0.05" integrator="Euler"/><worldbody>
    <body name="b"><joint type="slide" axis="1 0 0" stiffness="1e9" springref="1"/>
      <geom type="sphere" size="0.1" mass="0.001"/><site name="k0"/></body>
    <body name="gripper" mocap="true"/></worldbody></mujoco>"#;

#[test]
fn a_nan_control_is_flagged_in_its_rollout_only() {
    let sim = moving_chain(4);
    let pool = RolloutPool::new(sim.model(), 2).unwrap();
    let (n, h) = (4, 6);
    let mut controls = batch_controls(n, h);
    controls[(2 * h + 3) * 3 + 1] = f64::NAN; // rollout 2, step 3, y
    let mut out = Rollouts::new(n, h, sim.model().num_keypoints());
    pool.rollout(&sim.state(), &controls, &mut out).unwrap();

    let flagged = out.divergence()[2].as_ref().expect("rollout 2 is flagged");
    assert_eq!(flagged.step, 3);
    assert_eq!(flagged.cause, DivergenceCause::NonFiniteControl);
    for i in [0, 1, 3] {
        assert!(out.divergence()[i].is_none(), "rollout {i}");
        assert!(out.keypoints_at(i, h - 1).iter().all(|x| x.is_finite()));
    }
    // Steps before the NaN are kept; from it on the rollout holds NaN, never stale values.
    assert!(out.keypoints_at(2, 2).iter().all(|x| x.is_finite()));
    assert!((3..h).all(|t| out.keypoints_at(2, t).iter().all(|x| x.is_nan())));
}

#[test]
fn a_nan_control_is_a_divergence_error_for_the_simulator() {
    let mut sim = moving_chain(2);
    let err = sim.step([0.0, f64::INFINITY, 0.0]).unwrap_err();
    assert!(
        matches!(&err, DynamicsError::Diverged(d) if d.cause == DivergenceCause::NonFiniteControl && d.step == 2),
        "{err}"
    );
}

#[test]
fn exploding_physics_is_flagged_with_mujocos_warning() {
    let model = Model::from_xml_str(UNSTABLE, ControlConfig::default()).unwrap();
    let mut sim = Simulator::new(&model).unwrap();
    let err = sim.step([0.0; 3]).unwrap_err();
    assert!(
        matches!(&err, DynamicsError::Diverged(d) if matches!(d.cause, DivergenceCause::Warning(w) if w.starts_with("BADQACC"))),
        "{err}"
    );

    let pool = RolloutPool::new(&model, 2).unwrap();
    let mut out = Rollouts::new(3, 2, 1);
    pool.rollout(
        &Simulator::new(&model).unwrap().state(),
        &[0.0; 18],
        &mut out,
    )
    .unwrap();
    assert!(
        out.divergence()
            .iter()
            .all(|d| d.as_ref().is_some_and(|d| d.step == 0))
    );
}
