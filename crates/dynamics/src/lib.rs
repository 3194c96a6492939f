//! MuJoCo for the Subgoal Diffuser: the only crate of the workspace that touches the simulator.
//!
//! - [`Model`]: an MJCF model with a mocap body `gripper` (the robot) tied to the object by a
//!   `connect` equality, and keypoint sites `k0…k{K-1}` (the object state, the paper's o).
//! - [`PhysicsState`]: a full `mj_getState` snapshot; restoring and stepping is bit-exact.
//! - [`Observation`]: keypoints `[K,3]` and gripper position `[3]`, metres.
//! - [`Simulator`]: one simulation stepped by gripper displacements u (see [`ControlConfig`]);
//!   [`Simulator::fit_keypoints`] fits its configuration to observed keypoints ([`Fit`]).
//! - [`RolloutPool`]: N control sequences `[N,H,3]` from one start, in parallel, into
//!   preallocated [`Rollouts`] `[N,H,K,3]`; diverged rollouts are flagged, never a panic.
//!
//! ```
//! use subdiff_dynamics::{ControlConfig, Model, RolloutPool, Rollouts, Simulator};
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models/chain.xml");
//! let model = Model::from_xml_path(path, ControlConfig::default())?;
//! let mut sim = Simulator::new(&model)?;
//! sim.step([0.01, 0.0, 0.0])?; // move the gripper 1 cm along x over one 20 ms control step
//!
//! // Two rollouts of three steps each from the current state.
//! let pool = RolloutPool::new(&model, 2)?;
//! let controls = [[0.0, 0.0, 0.01]; 6].concat();
//! let mut out = Rollouts::new(2, 3, model.num_keypoints());
//! pool.rollout(&sim.state(), &controls, &mut out)?;
//! assert_eq!(out.keypoints_at(0, 2), out.keypoints_at(1, 2));
//! assert!(out.divergence().iter().all(Option::is_none));
//! # Ok::<(), subdiff_dynamics::DynamicsError>(())
//! ```
#![warn(missing_docs)]

mod control;
mod error;
mod fit;
mod model;
mod observation;
mod rollout;
mod scene;
mod simulator;
mod state;
mod step;

pub use control::ControlConfig;
pub use error::{Divergence, DivergenceCause, DynamicsError, Result};
pub use fit::Fit;
pub use model::{GRIPPER_BODY, KEYPOINT_PREFIX, Model};
pub use observation::Observation;
pub use rollout::{RolloutPool, Rollouts};
pub use simulator::Simulator;
pub use state::{FULL_PHYSICS_SPEC, PhysicsState, STATE_SPEC};

/// The version of the MuJoCo library linked at run time (`mj_versionString`, e.g. "3.17.0").
pub fn mujoco_version() -> &'static str {
    mujoco_rs::mujoco_version()
}
