//! `Simulator`: one MuJoCo instance stepped one control at a time (an episode's real world).

use mujoco_rs::prelude::MjData;

use crate::control::{self, Data};
use crate::error::{Divergence, DynamicsError, Result};
use crate::model::Model;
use crate::observation::{self, Observation};
use crate::state::PhysicsState;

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
        control::advance(&self.model, &mut self.data, u).map_err(diverged)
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
