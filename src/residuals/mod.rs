//! Residuals of the pose graph. The objective is defined here once and used by every backend and report.
pub mod between;
pub mod between3;

pub use between::{edge_error, edge_error_and_jacobians, EdgeJacobians};
pub use between3::{edge_error3, edge_error_and_jacobians3, EdgeJacobians3};

use crate::variables::{Pose, Pose2, Pose3};

/// A pose type with its measurement's residual: the objective's one term.
pub trait Residual: Pose {
    /// `e^T Omega e` of measurement `z` of `Xi^-1 Xj` (of `Xj`, for a prior with `xi` `None`).
    fn edge_chi2(xi: Option<&Self>, xj: &Self, z: &Self, information: &Self::Information) -> f64;
}

impl Residual for Pose2 {
    fn edge_chi2(xi: Option<&Self>, xj: &Self, z: &Self, information: &Self::Information) -> f64 {
        information.mahalanobis_sq(&edge_error(xi, xj, z))
    }
}

impl Residual for Pose3 {
    fn edge_chi2(xi: Option<&Self>, xj: &Self, z: &Self, information: &Self::Information) -> f64 {
        information.mahalanobis_sq(&edge_error3(xi, xj, z))
    }
}
