//! rfslam-graph: SE(2) and SE(3) pose-graph optimisation with g2o's objective.
//!
//! A [`PoseGraph`] holds poses and edges; each edge is an odometry, loop or prior measurement
//! ([`EdgeKind`]) in a group the caller names ([`GroupId`]), and robust losses and variance
//! components are chosen per group. [`io`] reads and writes g2o and TORO files; [`optimizers::solve`]
//! minimises `sum e^T Omega e` with any [`Backend`]: Ceres Solver through a C++ bridge (feature
//! `ceres`) or a pure-Rust Levenberg–Marquardt on faer's sparse Cholesky ([`RustBackend`]).
//!
//! ```no_run
//! use rfslam_graph::{backends, io, optimizers};
//! let loaded = io::read_graph("M3500.g2o".as_ref()).unwrap();
//! let backend = backends::by_name("rust").unwrap();
//! let sol = optimizers::solve(&loaded.graph, backend.as_ref(), &Default::default()).unwrap();
//! println!("{}", sol.summary.full_report());
//! ```
#![warn(missing_docs)]
pub mod backends;
#[cfg(feature = "ceres")]
pub mod ceres;
pub mod error;
pub mod graph;
pub mod io;
pub(crate) mod linear;
mod names;
pub mod noise;
pub mod optimizers;
pub mod outliers;
pub mod residuals;
pub mod robust;
pub mod synth;
pub mod variables;

pub use error::{Error, Result};
pub use graph::{Edge, EdgeKind, GroupId, PoseGraph, PoseGraph3, Vertex};
pub use noise::{Information, Information6};
pub use optimizers::{Backend, RustBackend, Solution, SolveSummary, SolverOptions};
pub use variables::{Pose, Pose2, Pose3};
