//! A model's static geometry as an sdf [`Scene`]: what the collision term of the MPC cost and
//! the scene encoder see.
//!
//! Static geoms are those of bodies welded to the world (no joint between them and the world,
//! not mocap) that take part in collisions (`contype` or `conaffinity` non-zero). Planes,
//! spheres, capsules, cylinders and boxes convert exactly, at their pose in the model's initial
//! state; other kinds (meshes, height fields, ellipsoids) are skipped with a warning in the log.

use mujoco_rs::prelude::{MjData, MjtGeomBase};
use mujoco_rs::wrappers::fun::utility::mju_mat_2_quat;
use subdiff_sdf::{Pose, Scene, Shape};

use crate::error::{DynamicsError, Result};
use crate::model::Model;

impl Model {
    /// The static collision geometry of the model, as a union of exact primitives.
    pub fn static_scene(&self) -> Result<Scene> {
        let raw = self.raw();
        let mut data =
            MjData::try_new(raw).map_err(|err| DynamicsError::Allocation(err.to_string()))?;
        data.kinematics();
        let mut shapes = Vec::new();
        for geom in 0..raw.ffi().ngeom as usize {
            let body = raw.geom_bodyid()[geom] as usize;
            let fixed = raw.body_weldid()[body] == 0 && raw.body_mocapid()[body] < 0;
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
                        self.source_name()
                    );
                    continue;
                }
            };
            shapes.push(shape);
        }
        Scene::new(shapes).map_err(|err| DynamicsError::Model {
            source_name: self.source_name().to_string(),
            problem: format!("static geometry: {err}"),
        })
    }
}
