//! Residuals of the pose graph. The objective is defined here once and used by every backend and report.
pub mod between;

pub use between::{edge_error, edge_error_and_jacobians, EdgeJacobians};
