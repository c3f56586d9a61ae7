//! The variables the graph estimates: planar poses (SE(2)) and their rotation part (SO(2)).
pub mod se2;
pub mod so2;

pub use se2::Pose2;
pub use so2::{circular_mean, weighted_circular_mean, wrap_angle};
