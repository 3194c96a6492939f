//! Loading an MJCF model and finding what the planners drive and observe in it.
//!
//! A model this crate can drive has:
//! - a mocap body named `gripper` (the robot: its position is the robot state r), tied to the
//!   held object by a `connect` equality constraint in the MJCF (a point grasp);
//! - keypoint sites named `k0`, `k1`, … (contiguous from `k0`): the object state o, `[K,3]`.

use std::path::Path;
use std::sync::{Arc, Once};

use mujoco_rs::prelude::{MjData, MjModel, MjModelError, MjtObjBase};
use sha2::{Digest, Sha256};

use crate::control::ControlConfig;
use crate::error::{DynamicsError, Result};

/// The name of the gripper's mocap body.
pub const GRIPPER_BODY: &str = "gripper";
/// The prefix of the keypoint sites: `k0`, `k1`, …
pub const KEYPOINT_PREFIX: &str = "k";

/// Physics data of a model, as the simulator and the rollout workers hold it.
pub(crate) type Data = MjData<Arc<MjModel>>;

/// A compiled MuJoCo model plus the indices of its gripper and keypoints. Cheap to clone.
#[derive(Clone)]
pub struct Model {
    raw: Arc<MjModel>,
    source_name: String,
    /// SHA-256 of the MJCF text.
    source_hash: [u8; 32],
    gripper_mocap: usize,
    keypoint_sites: Vec<usize>,
    control: ControlConfig,
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model")
            .field("source", &self.source_name)
            .field("keypoints", &self.keypoint_sites.len())
            .field("control", &self.control)
            .finish_non_exhaustive()
    }
}

impl Model {
    /// Loads an MJCF file. Errors carry the path and MuJoCo's message.
    pub fn from_xml_path(path: impl AsRef<Path>, control: ControlConfig) -> Result<Self> {
        let path = path.as_ref();
        let source_name = path.display().to_string();
        let text = std::fs::read(path).map_err(|err| DynamicsError::Load {
            source_name: source_name.clone(),
            message: err.to_string(),
        })?;
        route_mujoco_log();
        let raw = MjModel::from_xml(path).map_err(|err| load_error(&source_name, err))?;
        Self::from_raw(raw, source_name, Sha256::digest(text).into(), control)
    }

    /// Compiles an MJCF document given as text (relative asset paths cannot resolve).
    pub fn from_xml_str(xml: &str, control: ControlConfig) -> Result<Self> {
        let source_name = "<string>".to_string();
        route_mujoco_log();
        let raw = MjModel::from_xml_string(xml).map_err(|err| load_error(&source_name, err))?;
        Self::from_raw(raw, source_name, Sha256::digest(xml).into(), control)
    }

    fn from_raw(
        raw: MjModel,
        source_name: String,
        source_hash: [u8; 32],
        control: ControlConfig,
    ) -> Result<Self> {
        control.validate()?;
        let problem = |problem: String| DynamicsError::Model {
            source_name: source_name.clone(),
            problem,
        };
        let body = raw
            .name_to_id(MjtObjBase::mjOBJ_BODY, GRIPPER_BODY)
            .ok_or_else(|| problem(format!("no body named `{GRIPPER_BODY}`")))?;
        let gripper_mocap = usize::try_from(raw.body_mocapid()[body]).map_err(|_| {
            problem(format!(
                "body `{GRIPPER_BODY}` is not a mocap body (add mocap=\"true\")"
            ))
        })?;
        let keypoint_sites: Vec<usize> = (0..)
            .map_while(|i| raw.name_to_id(MjtObjBase::mjOBJ_SITE, &format!("{KEYPOINT_PREFIX}{i}")))
            .collect();
        if keypoint_sites.is_empty() {
            return Err(problem(format!(
                "no keypoint sites (`{KEYPOINT_PREFIX}0`, `{KEYPOINT_PREFIX}1`, ...)"
            )));
        }
        Ok(Self {
            raw: Arc::new(raw),
            source_name,
            source_hash,
            gripper_mocap,
            keypoint_sites,
            control,
        })
    }

    /// The file the model came from, or `<string>`.
    pub fn source_name(&self) -> &str {
        &self.source_name
    }

    /// The number of keypoints K.
    pub fn num_keypoints(&self) -> usize {
        self.keypoint_sites.len()
    }

    /// The length of a [`PhysicsState`](crate::PhysicsState)'s values (`mj_stateSize` of
    /// [`STATE_SPEC`](crate::STATE_SPEC)).
    pub fn state_size(&self) -> usize {
        self.raw.state_size(crate::STATE_SPEC)
    }

    /// How a control maps onto physics steps.
    pub fn control(&self) -> &ControlConfig {
        &self.control
    }

    /// The physics timestep, in seconds, from the MJCF.
    pub fn timestep(&self) -> f64 {
        self.raw.opt().timestep
    }

    /// The duration of one control step, in seconds: timestep × substeps.
    pub fn control_period(&self) -> f64 {
        self.timestep() * self.control.substeps as f64
    }

    /// A SHA-256 fingerprint (hex) of what the model simulates: of the MJCF text it was
    /// compiled from (any edit counts, comments too; files it includes do not) and of the
    /// control config. Checkpoints and kept results record it, so that a changed model is
    /// noticed. The same on every machine, unlike the compiled model's bytes.
    pub fn fingerprint(&self) -> String {
        let mut hash = Sha256::new();
        hash.update(self.source_hash);
        hash.update((self.control.substeps as u64).to_le_bytes());
        hash.update(self.control.max_delta.to_le_bytes());
        format!("{:x}", hash.finalize())
    }

    /// The underlying MuJoCo model (escape hatch).
    pub fn raw(&self) -> &MjModel {
        &self.raw
    }

    pub(crate) fn shared_raw(&self) -> Arc<MjModel> {
        Arc::clone(&self.raw)
    }

    pub(crate) fn gripper_mocap(&self) -> usize {
        self.gripper_mocap
    }

    pub(crate) fn keypoint_sites(&self) -> &[usize] {
        &self.keypoint_sites
    }
}

fn load_error(source_name: &str, err: MjModelError) -> DynamicsError {
    let message = match err {
        MjModelError::LoadFailed(message) => message,
        other => other.to_string(),
    };
    DynamicsError::Load {
        source_name: source_name.to_string(),
        message,
    }
}

/// Sends MuJoCo's messages to the `log` crate (target `mujoco`) instead of stdout and
/// `MUJOCO_LOG.TXT`. Warnings still count in `mjData.warning`, which is how this crate
/// detects divergence.
fn route_mujoco_log() {
    static ROUTE: Once = Once::new();
    ROUTE.call_once(|| {
        // SAFETY: every use of MuJoCo in this crate starts with loading a model, and this runs
        // before the first load, under a `Once` that makes concurrent first loads wait for it.
        unsafe { mujoco_rs::prelude::install_logging_hook() };
    });
}
