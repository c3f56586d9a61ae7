//! Measurement noise: information matrices and their square roots.
pub mod information;

pub use information::{Information, Information6, InformationError, InformationOf};
