//! Turning identification and matching (the paper's section of that name): turns are found from the
//! heading change across a window of poses, and two candidate turns are compared by aligning their track
//! segments with point-to-point ICP; a low fitness makes the pair a turning-based loop.
pub mod detect;
pub mod icp;
pub mod matching;

pub use detect::{Turn, TurnDetector};
pub use icp::{Icp, IcpResult};
pub use matching::{TurnMatch, TurnMatcher};
