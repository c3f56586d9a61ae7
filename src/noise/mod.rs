//! Measurement noise: information matrices and their square roots.
pub mod information;

pub use information::{Information, InformationError};
