//! A model's static geoms as an sdf scene, on a model of known geometry.

use subdiff_dynamics::{ControlConfig, Model};
use subdiff_sdf::{Shape, SignedDistance};

const KNOWN: &str = r#"<mujoco><worldbody>
    <geom name="floor" type="plane" size="1 1 0.1" pos="0 0 -0.1"/>
    <geom name="table" type="box" size="0.3 0.2 0.05" pos="1 0 0.4" euler="0 0 90"/>
    <geom name="rail" type="capsule" fromto="0 -1 1 0 1 1" size="0.05"/>
    <geom name="ghost" type="sphere" size="0.3" pos="3 3 3" contype="0" conaffinity="0"/>
    <body name="fixture" pos="-1 0 0.5">
      <geom name="post" type="cylinder" size="0.1 0.2" pos="0 0 0.1"/>
      <body name="knob" pos="0 0 0.5"><geom type="sphere" size="0.05"/></body>
    </body>
    <body name="loose" pos="2 0 1"><freejoint/><geom type="box" size="0.1 0.1 0.1"/><site name="k0"/></body>
    <body name="gripper" mocap="true" pos="0 0 2"><geom type="sphere" size="0.02"/></body>
  </worldbody></mujoco>"#;

#[test]
fn static_geoms_become_exact_primitives_at_their_world_pose() {
    let model = Model::from_xml_str(KNOWN, ControlConfig::default()).unwrap();
    let scene = model.static_scene().unwrap();
    let kinds: Vec<_> = scene.shapes().iter().map(Shape::kind).collect();
    // Floor, table, rail, post, knob: not the collision-free ghost, the free box or the gripper.
    assert_eq!(kinds, ["plane", "box", "capsule", "cylinder", "sphere"]);
    let [floor, table, rail, post, knob] = scene.shapes() else {
        unreachable!()
    };

    assert!((floor.distance([0.3, 0.2, 0.4]) - 0.5).abs() < 1e-12);
    // The table is turned 90 degrees: 0.3 m half-length along world y, 0.2 along x.
    assert!((table.distance([1.0, 0.5, 0.4]) - 0.2).abs() < 1e-9);
    assert!((table.distance([1.4, 0.0, 0.4]) - 0.2).abs() < 1e-9);
    assert!((table.distance([1.0, 0.0, 0.6]) - 0.15).abs() < 1e-9);
    // The rail runs along y at height 1: radius 0.05, half-length 1.
    assert!((rail.distance([0.0, 0.5, 1.25]) - 0.2).abs() < 1e-9);
    assert!((rail.distance([0.0, 1.3, 1.0]) - 0.25).abs() < 1e-9);
    // The post sits on a body welded to the world at (-1, 0, 0.5), itself 0.1 higher.
    assert!((post.distance([-1.0, 0.0, 1.0]) - 0.2).abs() < 1e-9);
    assert!((post.distance([-0.7, 0.0, 0.6]) - 0.2).abs() < 1e-9);
    assert!((knob.distance([-1.0, 0.0, 1.2]) - 0.15).abs() < 1e-9);

    // The union: inside the table, outside everything at the loose box.
    assert!(scene.distance([1.0, 0.0, 0.4]) < 0.0);
    assert!(scene.distance([2.0, 0.0, 1.0]) > 0.5);
}

#[test]
fn the_chain_has_no_static_geometry() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models/chain.xml");
    let model = Model::from_xml_path(path, ControlConfig::default()).unwrap();
    assert!(model.static_scene().unwrap().shapes().is_empty());
}

const PLACED: &str = r#"<mujoco><worldbody>
    <geom type="plane" size="1 1 0.1"/>
    <body name="post" mocap="true" pos="5 5 5"><geom type="box" size="0.1 0.1 0.2"/></body>
    <body name="plate" pos="0 0 0.5">
      <geom type="box" size="0.1 0.1 0.01"/><site name="k0"/>
      <body name="flap" pos="0.12 0 0"><joint name="hinge" type="hinge" axis="0 1 0"/><geom type="box" pos="0.1 0 0" size="0.1 0.1 0.01"/></body>
    </body>
    <body name="gripper" mocap="true"/>
  </worldbody></mujoco>"#;

#[test]
fn placed_mocap_obstacles_join_the_scene_where_they_stand() {
    let model = Model::from_xml_str(PLACED, ControlConfig::default()).unwrap();
    let mut sim = subdiff_dynamics::Simulator::new(&model).unwrap();
    let quarter_turn = [0.5f64.sqrt(), 0.0, 0.0, 0.5f64.sqrt()];
    sim.set_mocap_pose("post", [1.0, 0.0, 0.2], quarter_turn)
        .unwrap();
    let scene = sim.scene().unwrap();
    // The plane, the welded plate and the placed post; not the hinged flap.
    assert_eq!(
        scene.shapes().iter().map(Shape::kind).collect::<Vec<_>>(),
        ["plane", "box", "box"]
    );
    // Turned about z, the post is still 0.1 from its centre along x and y.
    assert!((scene.distance([1.3, 0.0, 0.2]) - 0.2).abs() < 1e-9);
    assert!(scene.distance([1.0, 0.0, 0.2]) < 0.0);
    // The obstacles alone: the post, not the plane or the plate.
    let obstacles = sim.obstacles().unwrap();
    assert_eq!(obstacles.shapes().len(), 1);
    assert!((obstacles.distance([1.3, 0.0, 0.2]) - 0.2).abs() < 1e-9);
    assert!(obstacles.distance([0.0, 0.0, 0.5]) > 0.5);
    // The placement is part of the physics state.
    let state = sim.state();
    let mut other = subdiff_dynamics::Simulator::new(&model).unwrap();
    other.restore(&state).unwrap();
    assert!(other.scene().unwrap().distance([1.0, 0.0, 0.2]) < 0.0);

    assert!(
        sim.set_mocap_pose("gripper", [0.0; 3], [1.0, 0.0, 0.0, 0.0])
            .is_err()
    );
    assert!(
        sim.set_mocap_pose("plate", [0.0; 3], [1.0, 0.0, 0.0, 0.0])
            .is_err()
    );
    assert!(
        sim.set_mocap_pose("post", [f64::NAN; 3], [1.0, 0.0, 0.0, 0.0])
            .is_err()
    );
}

#[test]
fn hinge_angles_are_read_by_joint_name() {
    let model = Model::from_xml_str(PLACED, ControlConfig::default()).unwrap();
    let mut sim = subdiff_dynamics::Simulator::new(&model).unwrap();
    assert_eq!(sim.joint_position("hinge"), Some(0.0));
    for _ in 0..10 {
        sim.step([0.0; 3]).unwrap(); // the flap falls about its hinge from the welded plate
    }
    let angle = sim.joint_position("hinge").unwrap();
    assert!(angle.abs() > 0.05, "{angle}");
    assert_eq!(sim.joint_position("nope"), None);
}
