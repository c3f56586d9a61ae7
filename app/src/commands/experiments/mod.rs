//! Whole-pipeline experiments, above the pipeline: localisation's leave-one-walk-out on a floor, and
//! parameter sweeps.
pub mod leave_one_out;
pub mod sweep;

pub use leave_one_out::{leave_one_out, LeaveOneOut, LeftOut, MapPositions};
