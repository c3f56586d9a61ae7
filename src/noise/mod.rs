//! Measurement noise: information matrices and their square roots.
pub mod information;
pub mod variance_components;

pub use information::{Information, InformationError};
