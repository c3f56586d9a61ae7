//! The application's errors are the backend's: every failure names what the user gave (file, line) and
//! what is wrong.
pub use rfslam_graph::error::{read_text, Error, Result};
