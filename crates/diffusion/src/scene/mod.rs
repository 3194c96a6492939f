//! The scene encoders' geometry (Method 4.1's local feature): sampling a point cloud and
//! grouping its neighbourhoods, as PointNet++'s set-abstraction levels do.

mod sampling;

pub use sampling::{ball_query, farthest_point_sampling};
