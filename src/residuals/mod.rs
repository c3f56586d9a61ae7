//! Residuals of the pose graph. The objective is defined here once and used by every backend and report.
pub mod between;
pub mod between3;

pub use between::{edge_error, edge_error_and_jacobians, EdgeJacobians};
pub use between3::{edge_error3, edge_error_and_jacobians3, EdgeJacobians3};
