//! The variables the graph estimates: planar poses (SE(2)) with their rotation part (SO(2)), and
//! poses in space (SE(3)).
pub mod se2;
pub mod se3;
pub mod so2;

pub use se2::Pose2;
pub use se3::Pose3;
pub use so2::{circular_mean, weighted_circular_mean, wrap_angle};

use crate::noise::InformationOf;

/// A pose a graph can hold, with the information of its measurements: [`Pose2`] or [`Pose3`].
pub trait Pose: Copy + std::fmt::Debug + PartialEq + Send + Sync + 'static {
    /// Degrees of freedom (the tangent space's dimension).
    const DOF: usize;
    /// The information of one measurement of it.
    type Information: Copy + std::fmt::Debug + PartialEq + Send + Sync;
    /// The identity (the origin).
    const IDENTITY: Self;
    /// Whether every number is finite.
    fn is_finite(&self) -> bool;
    /// `self * other`.
    fn compose(&self, other: &Self) -> Self;
    /// `X^-1`.
    fn inverse(&self) -> Self;
}

impl Pose for Pose2 {
    const DOF: usize = 3;
    type Information = InformationOf<3>;
    const IDENTITY: Self = Pose2::IDENTITY;
    fn is_finite(&self) -> bool {
        Pose2::is_finite(self)
    }
    fn compose(&self, other: &Self) -> Self {
        Pose2::compose(self, other)
    }
    fn inverse(&self) -> Self {
        Pose2::inverse(self)
    }
}

impl Pose for Pose3 {
    const DOF: usize = 6;
    type Information = InformationOf<6>;
    const IDENTITY: Self = Pose3::IDENTITY;
    fn is_finite(&self) -> bool {
        Pose3::is_finite(self)
    }
    fn compose(&self, other: &Self) -> Self {
        Pose3::compose(self, other)
    }
    fn inverse(&self) -> Self {
        Pose3::inverse(self)
    }
}
