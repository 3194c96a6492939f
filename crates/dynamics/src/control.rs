//! The control u: the change in gripper position over one control step (the paper's u).
//!
//! One control step spans [`ControlConfig::substeps`] physics steps. Across them the gripper's
//! mocap target moves linearly from its position p to p + u (substep j of S sets p + u·j/S),
//! so the equality constraint never sees a jump. |u| is bounded by
//! [`ControlConfig::max_delta`]: a longer u is scaled down to that length, keeping its direction.

use crate::error::{DynamicsError, Result};

/// How one control maps onto physics steps.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlConfig {
    /// Physics steps per control step (default 10). With the models' timestep of 0.002 s, a
    /// control step lasts 20 ms. Raising it makes each control step longer and costlier.
    pub substeps: usize,
    /// Largest gripper displacement per control step, in metres (default 0.02, i.e. 1 m/s at
    /// the default period). Raising it lets the gripper move faster.
    pub max_delta: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            substeps: 10,
            max_delta: 0.02,
        }
    }
}

impl ControlConfig {
    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        if self.substeps == 0 {
            return Err(DynamicsError::Config("substeps must be at least 1".into()));
        }
        if !(self.max_delta.is_finite() && self.max_delta > 0.0) {
            return Err(DynamicsError::Config(format!(
                "max_delta must be positive and finite, got {}",
                self.max_delta
            )));
        }
        Ok(())
    }

    /// The control actually applied for `u`: `u` scaled down to length `max_delta` if longer.
    pub fn clamp(&self, u: [f64; 3]) -> [f64; 3] {
        let norm = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        if norm <= self.max_delta {
            return u;
        }
        let scale = self.max_delta / norm;
        u.map(|x| x * scale)
    }
}
