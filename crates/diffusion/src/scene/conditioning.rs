//! Scene conditioning (Method 4.1): which features of the scene join the diffuser's global
//! conditioning (the global one from the 3-D CNN over the scene's SDF volume, the local one
//! from PointNet++ over the object's cloud at o_cur, both, or none), and the encoders that
//! compute them, trained end to end with the diffuser.

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};
use subdiff_nn::Params;
use subdiff_sdf::Scene;

use super::cloud::{CloudSpec, point_distances};
use super::cnn::{SceneCnn, SceneCnnConfig};
use super::pointnet::{PointNet, PointNetConfig};
use super::volume::{SceneVolume, VolumeSpec};
use crate::error::{DiffusionError, Result};

/// The scene features the diffuser is conditioned on; none by default. In a training config
/// (`subdiff train --scene both` writes the same for the notebook from its workspace and
/// surface):
///
/// ```toml
/// [diffusion.model.scene.global.volume]   # the 3-D CNN's grid, over the workspace
/// min = [-0.45, -0.45, 0.005]
/// max = [0.75, 0.45, 0.7]
///
/// [diffusion.model.scene.local.cloud]     # PointNet++'s cloud, from the keypoints
/// quads = [[0, 1, 2, 3], [5, 6, 7, 8]]
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    /// The global feature: the 3-D CNN over the scene's distance on a grid (absent: off).
    pub global: Option<GlobalScene>,
    /// The local feature: PointNet++ over the object's cloud at o_cur (absent: off).
    pub local: Option<LocalScene>,
}

/// The global feature's input grid and network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlobalScene {
    /// The voxel grid (over the task's workspace).
    pub volume: VolumeSpec,
    /// The 3-D CNN.
    #[serde(default)]
    pub cnn: SceneCnnConfig,
}

/// The local feature's point cloud and network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalScene {
    /// How the object's cloud is spanned by its keypoints.
    pub cloud: CloudSpec,
    /// Each point's feature is its signed distance divided by this (metres, 0.2), clamped to
    /// [−1, 1], like the volume's values.
    #[serde(default = "LocalScene::default_truncation")]
    pub truncation: f64,
    /// The PointNet++ encoder.
    #[serde(default)]
    pub pointnet: PointNetConfig,
}

impl LocalScene {
    fn default_truncation() -> f64 {
        0.2
    }

    /// The cloud `spec` with the default truncation and encoder.
    pub fn over(cloud: CloudSpec) -> Self {
        Self {
            cloud,
            truncation: Self::default_truncation(),
            pointnet: PointNetConfig::default(),
        }
    }
}

impl SceneConfig {
    /// The size of the scene feature in the global conditioning (0 without encoders).
    pub fn feature(&self) -> usize {
        self.global.as_ref().map_or(0, |g| g.cnn.feature)
            + self.local.as_ref().map_or(0, |l| l.pointnet.feature())
    }

    /// Whether the diffuser sees the scene at all.
    pub fn is_enabled(&self) -> bool {
        self.global.is_some() || self.local.is_some()
    }

    /// Checks the encoders, for objects of `keypoints` keypoints.
    pub fn validate(&self, keypoints: usize) -> Result<()> {
        if let Some(global) = &self.global {
            global.volume.validate()?;
            global.cnn.validate()?;
        }
        if let Some(local) = &self.local {
            local.cloud.validate(keypoints)?;
            local.pointnet.validate()?;
            if !(local.truncation.is_finite() && local.truncation > 0.0) {
                return Err(DiffusionError::Config(format!(
                    "the local scene feature's truncation must be positive, got {}",
                    local.truncation
                )));
            }
        }
        Ok(())
    }
}

/// The encoders a [`SceneConfig`] names, their parameters under `scene.global` and
/// `scene.local`.
pub(crate) struct SceneEncoders {
    config: SceneConfig,
    global: Option<SceneCnn>,
    local: Option<PointNet>,
}

impl SceneEncoders {
    pub(crate) fn new(config: &SceneConfig, params: &mut Params) -> Result<Self> {
        let global = config
            .global
            .as_ref()
            .map(|g| SceneCnn::new(&g.cnn, params, "scene.global"))
            .transpose()?;
        let local = config
            .local
            .as_ref()
            .map(|l| PointNet::new(&l.pointnet, 1, params, "scene.local"))
            .transpose()?;
        Ok(Self {
            config: config.clone(),
            global,
            local,
        })
    }

    /// The volume the global encoder reads for `scene`, if it has one.
    pub(crate) fn volume(&self, scene: &Scene) -> Result<Option<SceneVolume>> {
        self.config
            .global
            .as_ref()
            .map(|g| SceneVolume::new(scene, &g.volume))
            .transpose()
    }

    /// The global features `[B, F_g]` of one volume per sample (none without the encoder).
    pub(crate) fn global(
        &self,
        volumes: &[&SceneVolume],
        device: &Device,
    ) -> Result<Option<Tensor>> {
        let Some(cnn) = &self.global else {
            return Ok(None);
        };
        let Some(dims) = volumes.first().map(|v| v.dims) else {
            return Err(DiffusionError::Shape(
                "no scene volume for the global feature".into(),
            ));
        };
        if volumes.iter().any(|v| v.dims != dims) {
            return Err(DiffusionError::Shape(format!(
                "scene volumes of different grids in one batch (the first {dims:?})"
            )));
        }
        let values: Vec<f32> = volumes
            .iter()
            .flat_map(|v| v.values.iter().copied())
            .collect();
        let [x, y, z] = dims;
        let volumes = Tensor::from_vec(values, (volumes.len(), 1, x, y, z), device)?;
        Ok(Some(cnn.forward(&volumes)?))
    }

    /// The local features `[B, F_l]` of the object at the stacked keypoints `states` (one per
    /// sample, metres) in `scenes` (none without the encoder).
    pub(crate) fn local(
        &self,
        scenes: &[&Scene],
        states: &[&[f32]],
        device: &Device,
    ) -> Result<Option<Tensor>> {
        let (Some(net), Some(config)) = (&self.local, &self.config.local) else {
            return Ok(None);
        };
        let clouds: Vec<Vec<[f32; 3]>> = states.iter().map(|s| config.cloud.points(s)).collect();
        let n = config.cloud.len();
        let features: Vec<f32> = clouds
            .iter()
            .zip(scenes)
            .flat_map(|(cloud, scene)| point_distances(cloud, scene))
            .map(|d| (f64::from(d) / config.truncation).clamp(-1.0, 1.0) as f32)
            .collect();
        let features = Tensor::from_vec(features, (clouds.len(), n, 1), device)?;
        Ok(Some(net.forward(&clouds, &features)?))
    }

    /// The scene feature `[B, F]`: the global part, then the local (none without encoders).
    pub(crate) fn join(global: Option<Tensor>, local: Option<Tensor>) -> Result<Option<Tensor>> {
        Ok(match (global, local) {
            (Some(g), Some(l)) => Some(Tensor::cat(&[&g, &l], 1)?),
            (g, l) => g.or(l),
        })
    }
}

/// A scene made ready for sampling by
/// [`SubgoalDiffuser::scene_context`](crate::SubgoalDiffuser::scene_context): its solids (for
/// the local feature's distances, which follow o_cur) and its global feature, computed once.
#[derive(Debug, Clone)]
pub struct SceneContext {
    pub(crate) scene: Scene,
    pub(crate) global: Option<Tensor>,
}

impl SceneContext {
    /// The scene's solids.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
}
