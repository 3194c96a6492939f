//! `Simulator`: one MuJoCo instance stepped one control at a time (an episode's real world).

use mujoco_rs::prelude::{MjData, MjtJoint, MjtObjBase};
use subdiff_sdf::Pose;

use crate::error::{Divergence, DynamicsError, Result};
use crate::model::{Data, Model};
use crate::observation::{self, Observation};
use crate::state::PhysicsState;
use crate::step;

/// One simulation of a [`Model`].
pub struct Simulator {
    model: Model,
    data: Data,
    steps: usize,
}

impl Simulator {
    /// A simulation at the model's initial state (the MJCF's `qpos0`, zero velocity).
    pub fn new(model: &Model) -> Result<Self> {
        let mut data = MjData::try_new(model.shared_raw())
            .map_err(|err| DynamicsError::Allocation(err.to_string()))?;
        data.kinematics();
        Ok(Self {
            model: model.clone(),
            data,
            steps: 0,
        })
    }

    /// The model simulated.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// A full snapshot of the current state.
    pub fn state(&self) -> PhysicsState {
        PhysicsState::capture(&self.data)
    }

    /// Returns to a snapshot taken from a simulation of the same model.
    pub fn restore(&mut self, state: &PhysicsState) -> Result<()> {
        state.restore_into(&mut self.data)?;
        self.data.kinematics();
        Ok(())
    }

    /// The keypoints and the gripper position now.
    pub fn observe(&self) -> Observation {
        observation::read(&self.model, &self.data)
    }

    /// Applies one control u (the gripper's displacement, metres) and returns the control
    /// actually applied (clamped to [`ControlConfig::max_delta`](crate::ControlConfig)).
    ///
    /// A non-finite `u`, a MuJoCo warning or a non-finite state gives
    /// [`DynamicsError::Diverged`]; after it, restore a snapshot before stepping again.
    pub fn step(&mut self, u: [f64; 3]) -> Result<[f64; 3]> {
        let step = self.steps;
        self.steps += 1;
        let diverged = |cause| DynamicsError::Diverged(Divergence { step, cause });
        step::advance(&self.model, &mut self.data, u).map_err(diverged)
    }

    /// Places the mocap body `body` (not the gripper: an obstacle, say) at `position` with
    /// orientation `quaternion` (w, x, y, z). It stays there: only the gripper is driven.
    pub fn set_mocap_pose(
        &mut self,
        body: &str,
        position: [f64; 3],
        quaternion: [f64; 4],
    ) -> Result<()> {
        let raw = self.model.raw();
        let problem = |problem: String| self.model_problem(problem);
        let id = raw
            .name_to_id(MjtObjBase::mjOBJ_BODY, body)
            .ok_or_else(|| problem(format!("no body named `{body}`")))?;
        let mocap = usize::try_from(raw.body_mocapid()[id])
            .map_err(|_| problem(format!("body `{body}` is not a mocap body")))?;
        if mocap == self.model.gripper_mocap() {
            return Err(problem(
                "the gripper moves by controls, not by placement".into(),
            ));
        }
        let unit = unit_quaternion(position, quaternion).ok_or_else(|| {
            problem(format!(
                "invalid pose for `{body}`: {position:?}, {quaternion:?}"
            ))
        })?;
        self.data.mocap_pos_mut()[mocap] = position;
        self.data.mocap_quat_mut()[mocap] = unit;
        self.data.kinematics();
        Ok(())
    }

    /// Moves the gripper to `position` at once. For building start states: during an episode
    /// the gripper moves only by controls.
    pub fn place_gripper(&mut self, position: [f64; 3]) -> Result<()> {
        if !position.iter().all(|x| x.is_finite()) {
            return Err(self.model_problem(format!("invalid gripper position {position:?}")));
        }
        self.data.mocap_pos_mut()[self.model.gripper_mocap()] = position;
        self.data.kinematics();
        Ok(())
    }

    /// Sets the free joint `joint` to `position` and the orientation `quaternion` (w, x, y, z),
    /// at rest. For building start states.
    pub fn set_free_joint(
        &mut self,
        joint: &str,
        position: [f64; 3],
        quaternion: [f64; 4],
    ) -> Result<()> {
        let unit = unit_quaternion(position, quaternion).ok_or_else(|| {
            self.model_problem(format!(
                "invalid pose for joint `{joint}`: {position:?}, {quaternion:?}"
            ))
        })?;
        let (qpos, dof) = self.joint_address(joint, &[MjtJoint::mjJNT_FREE])?;
        self.data.qpos_mut()[qpos..qpos + 3].copy_from_slice(&position);
        self.data.qpos_mut()[qpos + 3..qpos + 7].copy_from_slice(&unit);
        self.data.qvel_mut()[dof..dof + 6].fill(0.0);
        self.data.kinematics();
        Ok(())
    }

    /// Sets the 1-dof joint `joint` (a hinge's angle in radians, a slide's offset in metres),
    /// at rest. For building start states.
    pub fn set_joint_position(&mut self, joint: &str, value: f64) -> Result<()> {
        if !value.is_finite() {
            return Err(self.model_problem(format!("invalid position {value} for `{joint}`")));
        }
        let (qpos, dof) =
            self.joint_address(joint, &[MjtJoint::mjJNT_HINGE, MjtJoint::mjJNT_SLIDE])?;
        self.data.qpos_mut()[qpos] = value;
        self.data.qvel_mut()[dof] = 0.0;
        self.data.kinematics();
        Ok(())
    }

    /// The qpos and dof addresses of the joint `joint`, which must be of one of `kinds`.
    fn joint_address(&self, joint: &str, kinds: &[MjtJoint]) -> Result<(usize, usize)> {
        let raw = self.model.raw();
        let id = raw
            .name_to_id(MjtObjBase::mjOBJ_JOINT, joint)
            .ok_or_else(|| self.model_problem(format!("no joint named `{joint}`")))?;
        if !kinds.contains(&raw.jnt_type()[id]) {
            return Err(self.model_problem(format!(
                "joint `{joint}` is a {:?}, not one of {kinds:?}",
                raw.jnt_type()[id]
            )));
        }
        Ok((
            raw.jnt_qposadr()[id] as usize,
            raw.jnt_dofadr()[id] as usize,
        ))
    }

    fn model_problem(&self, problem: String) -> DynamicsError {
        DynamicsError::Model {
            source_name: self.model.source_name().to_string(),
            problem,
        }
    }

    /// The position (qpos) of the 1-dof joint `joint` (a hinge's angle in radians, a slide's
    /// offset in metres); `None` if there is no such hinge or slide joint.
    pub fn joint_position(&self, joint: &str) -> Option<f64> {
        let raw = self.model.raw();
        let id = raw.name_to_id(MjtObjBase::mjOBJ_JOINT, joint)?;
        let one_dof = matches!(
            raw.jnt_type()[id],
            MjtJoint::mjJNT_HINGE | MjtJoint::mjJNT_SLIDE
        );
        one_dof.then(|| self.data.qpos()[raw.jnt_qposadr()[id] as usize])
    }

    /// The simulated time, in seconds.
    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// The underlying MuJoCo data (escape hatch).
    pub fn raw(&self) -> &MjData<std::sync::Arc<mujoco_rs::prelude::MjModel>> {
        &self.data
    }

    /// The underlying MuJoCo data, mutable (escape hatch: what it changes bypasses the control
    /// clamp and the divergence checks).
    pub fn raw_mut(&mut self) -> &mut MjData<std::sync::Arc<mujoco_rs::prelude::MjModel>> {
        &mut self.data
    }
}

/// `quaternion` scaled to unit length; `None` if it is zero or the pose is not finite.
fn unit_quaternion(position: [f64; 3], quaternion: [f64; 4]) -> Option<[f64; 4]> {
    let pose = Pose {
        position,
        orientation: quaternion,
    };
    pose.normalized().map(|p| p.orientation)
}
