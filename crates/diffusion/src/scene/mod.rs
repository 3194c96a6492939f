//! What the scene encoders see and are (Method 4.1): the scene's signed distance on a voxel
//! grid and the global 3-D CNN over it; the object's point cloud, sampled and grouped as
//! PointNet++'s set-abstraction levels do, and the local encoder over it; and the
//! conditioning that joins their features to the diffuser's.

mod cloud;
mod cnn;
mod conditioning;
mod pointnet;
mod sampling;
mod volume;

pub(crate) use conditioning::SceneEncoders;

pub use cloud::{CloudSpec, point_distances};
pub use cnn::{SceneCnn, SceneCnnConfig};
pub use conditioning::{GlobalScene, LocalScene, SceneConfig, SceneContext};
pub use pointnet::{PointNet, PointNetConfig, SetAbstraction};
pub use sampling::{ball_query, farthest_point_sampling};
pub use volume::{SceneVolume, VolumeSpec};
