//! What the scene encoders see (Method 4.1): the scene's signed distance on a voxel grid (the
//! global 3-D CNN's input), and a point cloud sampled and grouped as PointNet++'s
//! set-abstraction levels do (the local encoder's).

mod cloud;
mod cnn;
mod pointnet;
mod sampling;
mod volume;

pub use cloud::{CloudSpec, point_distances};
pub use cnn::{SceneCnn, SceneCnnConfig};
pub use pointnet::{PointNet, PointNetConfig, SetAbstraction};
pub use sampling::{ball_query, farthest_point_sampling};
pub use volume::SceneVolume;
