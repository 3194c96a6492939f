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
