//! `PhysicsState`: a full MuJoCo snapshot, taken with `mj_getState` and restored with
//! `mj_setState`.
//!
//! The spec is `mjSTATE_INTEGRATION`: time, qpos, qvel, act, history, the solver's warm start
//! (qacc_warmstart), ctrl, applied forces, active equalities, mocap position and orientation,
//! user data and plugin state: everything `mj_step` reads. Restoring a snapshot and stepping
//! therefore reproduces the original run bit for bit.

use mujoco_rs::prelude::MjtState;

use crate::error::{DynamicsError, Result};
use crate::model::{Data, Model};

/// The state components a snapshot holds (`mjSTATE_INTEGRATION`).
pub const STATE_SPEC: u32 = MjtState::mjSTATE_INTEGRATION as u32;

/// `mjSTATE_FULLPHYSICS`, the state's physics components: what `mujoco.rollout` records
/// after every physics step (the benchmarks use it to compare like for like).
pub const FULL_PHYSICS_SPEC: u32 = MjtState::mjSTATE_FULLPHYSICS as u32;

/// A full physics snapshot of one model.
#[derive(Debug, Clone, PartialEq)]
pub struct PhysicsState {
    values: Box<[f64]>,
    signature: u64,
}

impl PhysicsState {
    pub(crate) fn capture(data: &Data) -> Self {
        Self {
            values: data.state(STATE_SPEC),
            signature: data.model().signature(),
        }
    }

    /// A snapshot of `model` from raw values in `mj_getState` order for [`STATE_SPEC`] (what
    /// `mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)` writes).
    /// Fails if the length is not the model's state size or a value is NaN or infinite.
    pub fn from_values(model: &Model, values: &[f64]) -> Result<Self> {
        let expected = model.state_size();
        if values.len() != expected {
            return Err(DynamicsError::Shape {
                name: "state (mjSTATE_INTEGRATION)",
                expected,
                got: values.len(),
            });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(DynamicsError::Restore(format!(
                "value {index} is {}, not finite",
                values[index]
            )));
        }
        Ok(Self {
            values: values.into(),
            signature: model.raw().signature(),
        })
    }

    /// Writes the snapshot into `data`, checking that it belongs to the same model.
    pub(crate) fn restore_into(&self, data: &mut Data) -> Result<()> {
        let expected = data.model().signature();
        if self.signature != expected {
            return Err(DynamicsError::ForeignState {
                expected,
                got: self.signature,
            });
        }
        data.set_state(&self.values, STATE_SPEC)
            .map_err(|err| DynamicsError::Restore(err.to_string()))
    }

    /// The simulated time, in seconds (the first component of the spec).
    pub fn time(&self) -> f64 {
        self.values[0]
    }

    /// The raw values in `mj_getState` order for [`STATE_SPEC`].
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }
}
