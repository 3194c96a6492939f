//! The scene's solids as an sdf [`Scene`]: what the collision term of the MPC cost and the
//! scene encoder see.
//!
//! Solids are the geoms that take part in collisions (`contype` or `conaffinity` non-zero) of
//! bodies that do not move with the dynamics: bodies welded to the world (no joint between
//! them and the world), and mocap bodies other than the gripper (obstacles a task places per
//! episode). Planes, spheres, capsules, cylinders and boxes convert exactly, at their current
//! pose; other kinds (meshes, height fields, ellipsoids) are skipped with a warning in the log.

use mujoco_rs::prelude::{MjData, MjtGeomBase};
use mujoco_rs::wrappers::fun::utility::mju_mat_2_quat;
use subdiff_sdf::{Pose, Scene, Shape};

use crate::error::{DynamicsError, Result};
use crate::model::{Data, Model};
use crate::simulator::Simulator;

impl Model {
    /// The solids of the model at its initial state, as a union of exact primitives.
    pub fn static_scene(&self) -> Result<Scene> {
        let mut data = MjData::try_new(self.shared_raw())
            .map_err(|err| DynamicsError::Allocation(err.to_string()))?;
        data.kinematics();
        solids(self, &data, Solids::All)
    }
}

impl Simulator {
    /// The solids at their current poses (mocap obstacles where the task placed them).
    pub fn scene(&self) -> Result<Scene> {
        solids(self.model(), self.raw(), Solids::All)
    }

    /// The obstacles alone: the solids of the mocap bodies a task places, at their current
    /// poses (not the floor, the table or anything else welded to the world).
    pub fn obstacles(&self) -> Result<Scene> {
        solids(self.model(), self.raw(), Solids::Obstacles)
    }
}

/// Which solids a scene holds.
#[derive(Clone, Copy, PartialEq)]
enum Solids {
    /// Every solid.
    All,
    /// Those of the placed mocap bodies.
    Obstacles,
}

/// The solids of `data` (kinematics up to date) as a scene.
fn solids(model: &Model, data: &Data, which: Solids) -> Result<Scene> {
    let raw = model.raw();
    let mut shapes = Vec::new();
    for geom in 0..raw.ffi().ngeom as usize {
        let body = raw.geom_bodyid()[geom] as usize;
        let mocap = raw.body_mocapid()[body];
        let welded = raw.body_weldid()[body] == 0 && mocap < 0;
        let obstacle = mocap >= 0 && mocap as usize != model.gripper_mocap();
        let fixed = obstacle || (welded && which == Solids::All);
        let collides = raw.geom_contype()[geom] != 0 || raw.geom_conaffinity()[geom] != 0;
        if !(fixed && collides) {
            continue;
        }
        let mut orientation = [0.0; 4];
        mju_mat_2_quat(&mut orientation, &data.geom_xmat()[geom]);
        let pose = Pose {
            position: data.geom_xpos()[geom],
            orientation,
        };
        let size = raw.geom_size()[geom];
        let shape = match raw.geom_type()[geom] {
            MjtGeomBase::mjGEOM_PLANE => {
                let m = data.geom_xmat()[geom];
                let normal = [m[2], m[5], m[8]]; // the geom's local z axis
                let offset = (0..3).map(|a| normal[a] * pose.position[a]).sum();
                Shape::Plane { normal, offset }
            }
            MjtGeomBase::mjGEOM_SPHERE => Shape::Sphere {
                center: pose.position,
                radius: size[0],
            },
            MjtGeomBase::mjGEOM_CAPSULE => Shape::Capsule {
                pose,
                radius: size[0],
                half_length: size[1],
            },
            MjtGeomBase::mjGEOM_CYLINDER => Shape::Cylinder {
                pose,
                radius: size[0],
                half_height: size[1],
            },
            MjtGeomBase::mjGEOM_BOX => Shape::Box {
                pose,
                half_extents: size,
            },
            other => {
                log::warn!(
                    "{}: static geom {geom} ({other:?}) has no sdf primitive; skipped",
                    model.source_name()
                );
                continue;
            }
        };
        shapes.push(shape);
    }
    Scene::new(shapes).map_err(|err| DynamicsError::Model {
        source_name: model.source_name().to_string(),
        problem: format!("static geometry: {err}"),
    })
}
